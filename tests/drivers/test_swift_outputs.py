"""SWIFT's output conventions: where the snapshots go, the final snapshot at time_end and its number,
and the Header, Code and HydroScheme attributes and PartType0 fields SWIFT's plotSolution.py scripts
of the shock tubes, blasts and Noh problems read (listed from those scripts)."""
from pathlib import Path

import h5py
import numpy as np

from drivers.cli import main

ROOT = Path(__file__).resolve().parents[2]
SOD = str(ROOT / "configs/sod_shock_1d.yml")

# What SWIFT's examples/HydroTests/{SodShock,SedovBlast,Noh}_{1,2,3}D and InteractingBlastWaves_1D
# plotSolution.py read from a snapshot (the viscosity and diffusion fields only when present).
SCRIPT_ATTRIBUTES = {"Header": ("BoxSize", "Time"), "Code": ("Git Revision",),
                     "HydroScheme": ("Scheme", "Kernel function", "Kernel target N_ngb", "Kernel eta",
                                     "Adiabatic index")}
SCRIPT_FIELDS = ("Coordinates", "Velocities", "InternalEnergies", "Entropies", "Pressures",
                 "Densities", "Masses", "ParticleIDs", "SmoothingLengths")


def test_final_snapshot_subdir_and_what_the_scripts_read(tmp_path):
    """Snapshots every 0.02 up to time_end = 0.05: SWIFT writes 0, 0.02, 0.04 and a final one at
    0.05 numbered _0003, into Snapshots:subdir inside the run folder (statistics.txt stays in the
    run folder). Each snapshot has the attributes and fields the plotting scripts read, the Header
    has SWIFT's TimeBase_dt and Shift, and Entropies are (gamma-1) u rho^(1-gamma) (1e-6: the
    dataset holds the scheme's own float rounding of u and rho)."""
    out = tmp_path / "run"
    assert main(["run", SOD, "--output-dir", str(out), "--no-progress", "--scheme", "sphenix",
                 "--set", "InitialConditions:resolution=200", "--set", "TimeIntegration:time_end=0.05",
                 "--set", "Snapshots:delta_time=0.02", "--set", "Snapshots:subdir=snaps"]) == 0
    names = sorted(p.name for p in (out / "snaps").glob("*.hdf5"))
    assert names == [f"sodShock_{i:04d}.hdf5" for i in range(4)]
    assert (out / "statistics.txt").exists() and not list(out.glob("*.hdf5"))
    with h5py.File(out / "snaps" / "sodShock_0003.hdf5", "r") as f:
        assert f["Header"].attrs["Time"][0] == 0.05
        for group, names in SCRIPT_ATTRIBUTES.items():
            for name in names:
                assert name in f[group].attrs, f"{group}/{name}"
        assert f["Code"].attrs["Git Revision"].decode()
        assert f["Header"].attrs["TimeBase_dt"][0] > 0
        np.testing.assert_array_equal(f["Header"].attrs["Shift"], [0.0, 0.0, 0.0])
        gas = f["PartType0"]
        for name in SCRIPT_FIELDS + ("ViscosityParameters", "DiffusionParameters"):
            assert name in gas, name
        gamma = f["HydroScheme"].attrs["Adiabatic index"][0]
        u, rho = gas["InternalEnergies"][...], gas["Densities"][...]
        np.testing.assert_allclose(gas["Entropies"][...], (gamma - 1) * u * rho ** (1 - gamma), rtol=1e-6)
        assert np.all(gas["ViscosityParameters"][...] <= gas["ViscosityAlphas"][...])
