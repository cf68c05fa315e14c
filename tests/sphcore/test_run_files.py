"""statistics.txt and timesteps.txt in SWIFT's formats, and the conserved quantities they record."""
import numpy as np
import pytest
import swiftsimio

from sphcore.particles import ParticleSet
from sphcore.run_files import STATISTICS_COLUMNS, StatisticsFile, TimestepsFile, compute_statistics
from sphcore.units import UnitSystem

KPC_MSUN_KMS = UnitSystem.from_config({"UnitMass_in_cgs": 1.98841e33, "UnitLength_in_cgs": 3.08567758e21,
                                       "UnitVelocity_in_cgs": 1e5, "UnitCurrent_in_cgs": 1,
                                       "UnitTemp_in_cgs": 1})


def two_particles():
    p = ParticleSet(2, 3, 10.0, True)
    p["x"] = [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]]
    p["v"] = [[0.0, 1.0, 0.0], [3.0, 0.0, 0.0]]
    p["m"] = [1.0, 2.0]
    p["u"] = [4.0, 5.0]
    p["rho"] = [1.0, 8.0]
    return p


def test_compute_statistics_by_hand():
    """Two particles: E_kin = (1*1 + 2*9)/2 = 9.5, E_int = 4 + 10 = 14, p = (6, 1, 0),
    L_z = 1*(1*1) + 2*(0*0 - 2*3) = -11, centre of mass = (1/3, 4/3, 0), all exact in binary."""
    s = compute_statistics(two_particles())
    assert s["total_mass"] == s["gas_mass"] == 3.0
    assert s["E_kin"] == 9.5 and s["E_int"] == 14.0
    np.testing.assert_allclose(s["mom"], [6.0, 1.0, 0.0])
    np.testing.assert_allclose(s["ang_mom"], [0.0, 0.0, -11.0])
    np.testing.assert_allclose(s["com"], [1 / 3, 4 / 3, 0.0], rtol=1e-15)
    assert "entropy" not in s


def test_entropy_statistic():
    """sum m A with A = (gamma-1) u rho^(1-gamma); gamma = 5/3, rho = 8 gives 8^(-2/3) = 1/4 exactly."""
    s = compute_statistics(two_particles(), gamma=5 / 3)
    assert s["entropy"] == pytest.approx(1 * (2 / 3) * 4 * 1 + 2 * (2 / 3) * 5 * 0.25, rel=1e-14)
    p = two_particles()
    p["rho"] = 0.0
    with pytest.raises(ValueError, match="after the density loop"):
        compute_statistics(p, gamma=5 / 3)


class TwoRanks:
    """Stand-in for an MPI communicator of two ranks holding identical particles (allreduce = 2x)."""

    def allreduce(self, value):
        return 2 * value


def test_statistics_reduce_over_ranks():
    """Across ranks the extensive sums add and the centre of mass is formed after the reduction."""
    s1, s2 = compute_statistics(two_particles()), compute_statistics(two_particles(), comm=TwoRanks())
    assert s2["E_kin"] == 2 * s1["E_kin"] and s2["total_mass"] == 6.0
    np.testing.assert_allclose(s2["com"], s1["com"], rtol=1e-15)


def test_statistics_file_is_read_by_swiftsimio(tmp_path):
    """swiftsimio.load_statistics parses our header: names, the 40 SWIFT columns and the two of the
    energy budget (E_inj, E_floor), values and units."""
    path = tmp_path / "statistics.txt"
    with StatisticsFile(path, UnitSystem.cgs()) as f:
        f.write(0, 0.0, compute_statistics(two_particles()))
        f.write(3, 0.125, {**compute_statistics(two_particles()), "E_rad": 0.5})
    st = swiftsimio.load_statistics(str(path))
    assert len(st.header_names) == len(STATISTICS_COLUMNS) == 42
    np.testing.assert_array_equal(st.step.value, [0, 3])
    np.testing.assert_allclose(st.kin_energy.to_value("erg"), [9.5, 9.5])
    np.testing.assert_allclose(st.int_energy.to_value("erg"), [14.0, 14.0])
    np.testing.assert_allclose(st.rad_energy.to_value("erg"), [0.0, 0.5])
    # the mass header's last unit line is in Msun; astropy's and unyt's solar masses differ by 3e-6
    np.testing.assert_allclose(st.total_mass.to_value("g"), [3.0, 3.0], rtol=1e-5)
    np.testing.assert_allclose(st.ang_mom_z.to_value("g*cm**2/s"), [-11.0, -11.0])
    np.testing.assert_allclose(st.a.value, [1.0, 1.0])


def test_statistics_columns_at_swift_indices(tmp_path):
    """SWIFT's plotting scripts read columns by index: 1 time, 5 gas mass, 13 E_kin, 14 E_int, 16 E_rad,
    18-20 centre of mass, 24-26 angular momentum (astro units: the header, not the values, carries them)."""
    path = tmp_path / "statistics.txt"
    with StatisticsFile(path, KPC_MSUN_KMS) as f:
        f.write(12, 0.5, compute_statistics(two_particles()))
    row = np.loadtxt(path)
    assert row.shape == (42,)
    assert row[0] == 12 and row[1] == 0.5 and row[5] == 3.0
    assert row[13] == 9.5 and row[14] == 14.0 and row[16] == 0.0
    np.testing.assert_allclose(row[18:21], [1 / 3, 4 / 3, 0.0], rtol=1e-6)
    assert row[26] == -11.0
    st = swiftsimio.load_statistics(str(path))
    assert st.gas_mass.to_value("g")[0] == pytest.approx(3.0 * 1.98841e33, rel=1e-5)
    assert st.time.to_value("Gyr")[0] == pytest.approx(0.5 * 0.977792, rel=1e-5)


def test_statistics_unknown_key_is_an_error(tmp_path):
    """A misspelt statistic fails loudly instead of silently writing 0."""
    with StatisticsFile(tmp_path / "statistics.txt", UnitSystem.cgs()) as f:
        with pytest.raises(KeyError, match="E_kinetic"):
            f.write(0, 0.0, {"E_kinetic": 1.0})


def test_timesteps_file(tmp_path):
    """SWIFT's timesteps.txt: run info, the step-property legend, 15 columns incl. wall-clock and dead time
    in ms; each line is on disk as soon as it is written (flushed), before the file is closed."""
    path = tmp_path / "timesteps.txt"
    f = TimestepsFile(path, info={"Hydrodynamic scheme": "sphenix", "Number of threads": 2})
    f.write(0, 0.0, 1e-3, 40, 42, 1000, 12.5, props=1 + 16)
    f.write(1, 1e-3, 1e-3, 40, 40, 10, 0.25)
    text = path.read_text()
    f.close()
    header = [line for line in text.splitlines() if line.startswith("#")]
    assert "# Hydrodynamic scheme: sphenix" in header
    assert any(line.startswith("# Step Properties: Rebuild=1") for line in header)
    titles = header[-1]
    for title in ("Step", "Time", "Scale-factor", "Redshift", "Time-step", "Time-bins", "Updates", "g-Updates",
                  "s-Updates", "Wall-clock time [ms]", "Props", "Dead time [ms]"):
        assert title in titles
    rows = np.loadtxt(path)
    assert rows.shape == (2, 15)
    np.testing.assert_allclose(rows[0], [0, 0.0, 1.0, 0.0, 1e-3, 40, 42, 1000, 0, 0, 0, 0, 12.5, 17, 0.0])
    assert rows[1, 7] == 10 and rows[1, 12] == 0.25


@pytest.mark.parametrize("make", [lambda p: TimestepsFile(p), lambda p: StatisticsFile(p, UnitSystem.cgs())])
def test_run_files_never_clobber(tmp_path, make):
    """An existing statistics/timesteps file is kept unless overwrite is asked; the error names --overwrite."""
    path = tmp_path / "run.txt"
    path.write_text("previous run\n")
    with pytest.raises(FileExistsError) as err:
        make(path)
    assert str(path) in str(err.value) and "--overwrite" in str(err.value)
    assert path.read_text() == "previous run\n"
    TimestepsFile(path, overwrite=True).close()
    assert path.read_text().startswith("# Host:")
