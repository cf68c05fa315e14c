"""SWIFT-format snapshots: swiftsimio reads them unmodified with the right units; writes are atomic."""
import os

import h5py
import numpy as np
import pytest
import swiftsimio

from sphcore.fields import FieldSpec
from sphcore.particles import ParticleSet
from sphcore.snapshot import read_snapshot, snapshot_name, write_snapshot
from sphcore.units import UnitSystem

KPC_MSUN_KMS = UnitSystem.from_config({"UnitMass_in_cgs": 1.98841e33, "UnitLength_in_cgs": 3.08567758e21,
                                       "UnitVelocity_in_cgs": 1e5, "UnitCurrent_in_cgs": 1,
                                       "UnitTemp_in_cgs": 1})
PARAMETERS = {"InternalUnitSystem": {"UnitMass_in_cgs": 1.0}, "SPH": {"resolution_eta": 1.2348, "CFL_condition": 0.1},
              "Scheme": {"name": "sphenix"}, "Snapshots": {"basename": "sedov", "subdir": [1, 2]}}
HYDRO = {"Scheme": "SPHENIX (Borrow+ 2020)", "Kernel function": "Quartic spline (M5)", "Adiabatic index": 5 / 3,
         "Kernel eta": 1.2348, "Kernel target N_ngb": 57.76, "CFL parameter": 0.1, "Alpha viscosity (max)": 2.0,
         "Use diffusion": True}
# swiftsimio rounds the file's units to 5 significant figures of the nearest unyt unit (1.98841e33 g
# becomes 1 Msun = 1.988416e33 g), so cgs values agree to ~3e-6, not to round-off.
UNIT_RTOL = 1e-5


def make_particles(n=20, dim=3, seed=1):
    rng = np.random.default_rng(seed)
    p = ParticleSet(n, dim, box_size=2.0, periodic=True)
    x = np.zeros((n, 3))
    x[:, :dim] = rng.random((n, dim)) * 2.0
    v = np.zeros((n, 3))
    v[:, :dim] = rng.normal(size=(n, dim))
    p["x"], p["v"] = x, v
    p["m"], p["h"], p["u"] = rng.random(n) + 1, rng.random(n) * 0.1 + 0.05, rng.random(n) + 0.5
    p["rho"], p["P"], p["ids"] = rng.random(n) + 1, rng.random(n), np.arange(1, n + 1)
    return p


def write(path, p, units=UnitSystem.cgs(), **kw):
    write_snapshot(path, p, time=kw.pop("time", 0.25), step=kw.pop("step", 7), units=units,
                   parameters=PARAMETERS, hydro_scheme=HYDRO, **kw)


def test_swiftsimio_reads_cgs_snapshot(tmp_path):
    """In cgs units swiftsimio returns the stored arrays with cm, g/cm^3, cm/s units, h (not H) as written."""
    p = make_particles()
    path = tmp_path / "snap_0000.hdf5"
    write(path, p)
    data = swiftsimio.load(str(path))
    np.testing.assert_allclose(data.gas.coordinates.to_value("cm"), p.x, rtol=1e-14)
    np.testing.assert_allclose(data.gas.densities.to_value("g/cm**3"), p.rho, rtol=1e-14)
    np.testing.assert_allclose(data.gas.smoothing_lengths.to_value("cm"), p.h, rtol=1e-14)
    np.testing.assert_allclose(data.gas.velocities.to_value("cm/s"), p.v, rtol=1e-14)
    np.testing.assert_allclose(data.gas.internal_energies.to_value("cm**2/s**2"), p.u, rtol=1e-14)
    np.testing.assert_array_equal(data.gas.particle_ids.value, p.ids)
    assert data.metadata.n_gas == p.n and data.metadata.dimension == 3
    assert data.metadata.time.to_value("s") == pytest.approx(0.25)
    np.testing.assert_allclose(data.metadata.boxsize.to_value("cm"), [2.0, 2.0, 2.0])
    assert data.gas.densities.name.startswith("Co-moving mass densities")


def test_swiftsimio_reads_astro_units(tmp_path):
    """In a kpc/Msun/km/s system the same numbers mean kpc, Msun/kpc^3, km/s; time unit L/V = 0.97779 Gyr."""
    p = make_particles()
    path = tmp_path / "snap_0001.hdf5"
    write(path, p, units=KPC_MSUN_KMS, time=0.5)
    data = swiftsimio.load(str(path))
    us = KPC_MSUN_KMS
    np.testing.assert_allclose(data.gas.coordinates.to_value("cm"), p.x * us.length, rtol=UNIT_RTOL)
    np.testing.assert_allclose(data.gas.densities.to_value("g/cm**3"), p.rho * us.mass / us.length ** 3, rtol=UNIT_RTOL)
    np.testing.assert_allclose(data.gas.smoothing_lengths.to_value("kpc"), p.h, rtol=UNIT_RTOL)
    np.testing.assert_allclose(data.gas.velocities.to_value("km/s"), p.v, rtol=UNIT_RTOL)
    np.testing.assert_allclose(data.gas.masses.to_value("Msun"), p.m, rtol=UNIT_RTOL)
    assert data.metadata.time.to_value("Gyr") == pytest.approx(0.5 * 0.977792, rel=UNIT_RTOL)
    with h5py.File(path) as f:
        attrs = f["PartType0/Densities"].attrs
        assert attrs["Conversion factor to CGS (not including cosmological corrections)"][0] == \
            pytest.approx(us.mass / us.length ** 3, rel=1e-12)
        assert attrs["Expression for physical CGS units"] == b"a^-3 U_M U_L^-3  [ g cm^-3 ]"


@pytest.mark.parametrize("dim", [1, 2])
def test_low_dimension_keeps_three_columns(tmp_path, dim):
    """1D/2D runs still write 3 coordinate columns (SWIFT's layout), the unused ones zero, and Dimension."""
    p = make_particles(dim=dim)
    path = tmp_path / "snap.hdf5"
    write(path, p)
    data = swiftsimio.load(str(path))
    assert data.gas.coordinates.shape == (p.n, 3)
    assert np.all(data.gas.coordinates[:, dim:].value == 0)
    assert data.metadata.dimension == dim


def test_header_numbers_are_arrays_and_readers_groups_exist(tmp_path):
    """Every numeric attribute is an array (SWIFT writes no scalars); the groups yt's SWIFT frontend reads
    (RuntimePars/PeriodicBoundariesOn, Policy/cosmological integration, SubgridScheme) exist."""
    path = tmp_path / "snap.hdf5"
    write(path, make_particles())
    with h5py.File(path) as f:
        for group in ("Header", "Cosmology", "Units", "InternalCodeUnits", "HydroScheme", "Policy", "RuntimePars"):
            for name, value in f[group].attrs.items():
                assert isinstance(value, bytes) or (isinstance(value, np.ndarray) and value.ndim == 1), (group, name)
        assert f["Header"].attrs["Code"] == b"SWIFT" and f["Code"].attrs["Code"] == b"SWIFT"
        assert f["RuntimePars"].attrs["PeriodicBoundariesOn"][0] == 1
        assert f["Policy"].attrs["cosmological integration"][0] == 0
        assert f["Cosmology"].attrs["Cosmological run"][0] == 0
        assert "SubgridScheme" in f
        assert f["Header"].attrs["NumPart_Total"].tolist()[:2] == [20, 0]
    assert swiftsimio.validate_file(str(path))


def test_parameters_and_hydro_scheme_round_trip(tmp_path):
    """The resolved configuration comes back as "Section:key" strings, the scheme parameters as written."""
    path = tmp_path / "snap.hdf5"
    write(path, make_particles())
    snap = read_snapshot(path)
    assert snap["parameters"]["SPH:resolution_eta"] == "1.2348"
    assert snap["parameters"]["Scheme:name"] == "sphenix"
    assert snap["parameters"]["Snapshots:subdir"] == "[1, 2]"
    assert snap["hydro_scheme"]["Scheme"] == HYDRO["Scheme"]
    assert snap["hydro_scheme"]["Adiabatic index"] == pytest.approx(5 / 3)
    assert snap["hydro_scheme"]["Use diffusion"] == 1
    assert snap["hydro_scheme"]["Dimension"] == 3
    assert snap["header"]["Step"] == 7 and snap["header"]["Time"] == 0.25
    meta = swiftsimio.load(str(path)).metadata
    assert meta.parameters["SPH:CFL_condition"] == b"0.1"
    assert meta.gas_gamma[0] == pytest.approx(5 / 3)
    assert "Quartic spline (M5) in 3D" in meta.hydro_info


def test_read_snapshot_fields_by_swift_name(tmp_path):
    """read_snapshot returns every written field under its SWIFT dataset name, values unchanged."""
    p = make_particles()
    path = tmp_path / "snap.hdf5"
    write(path, p)
    fields = read_snapshot(path)["fields"]
    assert set(fields) == {"Coordinates", "Velocities", "Masses", "SmoothingLengths", "InternalEnergies",
                           "Densities", "Pressures", "ParticleIDs", "TimeBins", "Entropies"}
    np.testing.assert_array_equal(fields["SmoothingLengths"], p.h)


def test_swift_derived_fields_have_swifts_meaning(tmp_path):
    """Entropies (A = (gamma-1) u rho^(1-gamma), with the unit exponents of M^(1-gamma) L^(3gamma-1)
    t^-2) is written when no field has the name; ViscosityParameters is alpha_V times the Balsara
    factor b, as SWIFT's SPHENIX writes it. Tolerance 1e-14: one power and two products."""
    extra = [FieldSpec("alpha_V", snapshot_name="ViscosityAlphas", description="Raw alpha"),
             FieldSpec("b", description="Balsara factor")]
    p = ParticleSet(4, 3, 1.0, True, extra_fields=extra)
    p["x"], p["m"], p["h"], p["ids"] = 0.5, 1.0, 0.1, np.arange(4)
    p["u"], p["rho"], p["alpha_V"], p["b"] = [1.0, 2.0, 3.0, 4.0], [1.0, 0.5, 2.0, 8.0], 0.5, 0.2
    path = tmp_path / "snap.hdf5"
    write(path, p)
    gamma = 5.0 / 3.0
    with h5py.File(path, "r") as f:
        gas = f["PartType0"]
        np.testing.assert_allclose(gas["Entropies"][...],
                                   (gamma - 1) * p.u * p.rho ** (1 - gamma), rtol=1e-14)
        assert gas["Entropies"].attrs["U_M exponent"][0] == pytest.approx(1 - gamma)
        assert gas["Entropies"].attrs["U_L exponent"][0] == pytest.approx(3 * gamma - 1)
        np.testing.assert_allclose(gas["ViscosityParameters"][...], 0.1, rtol=1e-14)
        np.testing.assert_array_equal(gas["ViscosityAlphas"][...], 0.5)
        assert f["Code"].attrs["Git Revision"].decode()


def test_scheme_field_is_written_with_its_units(tmp_path):
    """A field a scheme declares with a snapshot name appears in PartType0 with its unit exponents."""
    spec = FieldSpec("alpha_V", snapshot_name="ViscosityParameters", description="Visc. alpha of the particles")
    p = ParticleSet(4, 3, 1.0, True, extra_fields=[spec])
    p["x"], p["m"], p["h"], p["ids"], p["alpha_V"] = 0.5, 1.0, 0.1, np.arange(4), 0.3
    path = tmp_path / "snap.hdf5"
    write(path, p)
    alpha = swiftsimio.load(str(path)).gas.viscosity_parameters
    np.testing.assert_array_equal(alpha.value, 0.3)
    assert alpha.units.is_dimensionless


def test_undescribed_output_field_is_refused(tmp_path):
    """An output field without a description is a declaration error, caught before any file is made."""
    p = ParticleSet(2, 3, 1.0, True, extra_fields=[FieldSpec("q", snapshot_name="Q")])
    with pytest.raises(ValueError, match="no description"):
        write(tmp_path / "snap.hdf5", p)
    assert os.listdir(tmp_path) == []


def test_refuses_to_overwrite(tmp_path):
    """An existing snapshot is never replaced silently: the error names the file and --overwrite."""
    path = tmp_path / "snap.hdf5"
    write(path, make_particles(), time=0.25)
    with pytest.raises(FileExistsError) as err:
        write(path, make_particles(), time=0.5)
    assert str(path) in str(err.value) and "--overwrite" in str(err.value)
    assert read_snapshot(path)["header"]["Time"] == 0.25
    write(path, make_particles(), time=0.5, overwrite=True)
    assert read_snapshot(path)["header"]["Time"] == 0.5


def test_atomic_write_leaves_no_temporary_file(tmp_path):
    """A successful write leaves only the snapshot; a failed one leaves neither a temp file nor the target."""
    write(tmp_path / "good.hdf5", make_particles())
    assert os.listdir(tmp_path) == ["good.hdf5"]
    with pytest.raises(TypeError):
        write(tmp_path / "bad.hdf5", make_particles(), extra_header={"Broken": object()})
    assert os.listdir(tmp_path) == ["good.hdf5"]


def test_snapshot_name():
    """SWIFT's naming: basename, underscore, four-digit index."""
    assert snapshot_name("sedov", 5) == "sedov_0005.hdf5"
    assert snapshot_name("out/kh", 12345) == "out/kh_12345.hdf5"
