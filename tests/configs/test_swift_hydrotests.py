"""Every parameter file of SWIFT's examples/HydroTests (checked in under tests/data/swift_hydrotests)
reaches one of two ends, run as SWIFT's run.sh runs it (the same physics flags, the file unchanged):

* it runs: its IC file is written where the file names it (our generator's ICs of the same problem
  where there is one, else a uniform periodic lattice of the example's dimension) and two steps are
  taken; or
* it stops before any step with one message naming the SWIFT feature this package does not have.

The list below says which end each file reaches; a file that is added to the folder without an
entry fails the test.
"""
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from drivers.cli import main
from sphcore.ic_file import write_ic_file
from sphcore.initial_conditions import InitialConditions
from sphcore.parameter_file import read_parameter_file
from sphcore.problems import get_problem

FOLDER = Path(__file__).resolve().parents[1] / "data" / "swift_hydrotests"


def lattice(dim):
    """A uniform periodic lattice in the unit box (rho = 1, u = 1), 16 particles per side (8 in 3D)."""
    side = 8 if dim == 3 else 16
    axes = [(np.arange(side) + 0.5) / side] * dim
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, dim)
    n = len(grid)
    x = np.zeros((n, 3))
    x[:, :dim] = grid
    return InitialConditions(x=x, v=np.zeros((n, 3)), m=np.full(n, 1.0 / n), u=np.ones(n),
                             h=np.full(n, 1.2348 / side), ids=np.arange(1, n + 1),
                             box_size=np.ones(3), periodic=np.array([True] * dim + [False] * (3 - dim)),
                             dim=dim)


def generated(problem, dim, **params):
    """Our generator's ICs of the example's problem."""
    return lambda: get_problem(problem).generate(dim, **params)


def stops(message):
    return message


SELF_GRAVITY = r"^sph: error: --self-gravity: this package does not simulate self-gravity"
BOUNDARY = r"section 'BoundaryParticles': this package does not simulate boundary particles"
SINE_WAVE = r"--external-gravity with SineWavePotential: this potential is not simulated"

# file -> (the physics flags of its run.sh, its end: ICs to run it with, or the message it stops with)
ENDS = {
    "BalsaraKim/balsarakim.yml": (("hydro", "cooling", "limiter"),
                                  stops(r"section 'MHD': this package does not simulate magnetohydro")),
    "BlobTest_3D/blob.yml": (("hydro",), generated("blob_test", 3, resolution=8)),
    "BlobTest_Braspenning2022/blob.yml": ((), generated("blob_test", 3, resolution=8)),
    "Diffusion_1D/diffusion.yml": (("hydro", "limiter"), lambda: lattice(1)),
    "Diffusion_1D/diffusion_fixed_alpha.yml": (("hydro", "limiter"), lambda: lattice(1)),
    "EvrardCollapse_3D/evrard.yml": (("hydro", "self-gravity"), stops(SELF_GRAVITY)),
    "Gradients/gradientsCartesian.yml": (("hydro",), lambda: lattice(3)),
    "Gradients/gradientsRandom.yml": (("hydro",), lambda: lattice(3)),
    "Gradients/gradientsStretched.yml": (("hydro",), lambda: lattice(3)),
    "GreshoVortex_2D/gresho.yml": (("hydro",), generated("gresho_chan", 2, resolution=16)),
    "GreshoVortex_3D/gresho.yml": (("hydro",), generated("gresho_chan", 3, resolution=8)),
    "IdealizedAGNJet/idealized_jet.yml": (("hydro", "limiter"), stops(BOUNDARY)),
    "InteractingBlastWaves_1D/interactingBlastWaves.yml": (("hydro", "limiter"), lambda: lattice(1)),
    "KelvinHelmholtzGrowthRate_2D/kelvinHelmholtzGrowthRate.yml": (("hydro",), lambda: lattice(2)),
    "KelvinHelmholtzGrowthRate_3D/kelvinHelmholtzGrowthRate.yml": (("hydro",), lambda: lattice(3)),
    "KelvinHelmholtz_2D/kelvinHelmholtz.yml": (("hydro",), generated("kelvin_helmholtz", 2, resolution=32)),
    "KeplerianRing/keplerian_ring.yml": (("external-gravity", "hydro"), lambda: lattice(3)),
    "NFW_Hydrostatic/NFW_Hydrostatic.yml": (("external-gravity", "hydro", "self-gravity"),
                                            stops(SELF_GRAVITY)),
    "Noh_1D/noh.yml": (("hydro",), generated("noh", 1, resolution=64)),
    "Noh_2D/noh.yml": (("hydro",), generated("noh", 2, resolution=16)),
    "Noh_3D/noh.yml": (("hydro",), generated("noh", 3, resolution=8)),
    "PerturbedBox_2D/perturbedPlane.yml": ((), lambda: lattice(2)),
    "PerturbedBox_3D/perturbedBox.yml": (("hydro",), lambda: lattice(3)),
    "Rayleigh-Taylor_2D/rayleigh_taylor.yml": (("external-gravity", "hydro"), stops(BOUNDARY)),
    "SedovBlast_1D/sedov.yml": (("hydro", "limiter"), generated("sedov_blast", 1, resolution=65)),
    "SedovBlast_2D/sedov.yml": (("hydro", "limiter"), generated("sedov_blast", 2, resolution=32)),
    "SedovBlast_3D/sedov.yml": (("hydro", "limiter"), generated("sedov_blast", 3, resolution=28)),
    "SineWavePotential_1D/sineWavePotential.yml": (("external-gravity", "hydro"), stops(SINE_WAVE)),
    "SineWavePotential_2D/sineWavePotential.yml": (("external-gravity", "hydro"), stops(SINE_WAVE)),
    "SineWavePotential_3D/sineWavePotential.yml": (("external-gravity", "hydro"), stops(SINE_WAVE)),
    "SodShockSpherical_2D/sodShock.yml": (("hydro",), lambda: lattice(2)),
    "SodShockSpherical_3D/sodShock.yml": (("hydro",), lambda: lattice(3)),
    "SodShock_1D/sodShock.yml": (("hydro",), generated("sod_shock", 1, resolution=64)),
    "SodShock_2D/sodShock.yml": (("hydro",), generated("sod_shock", 2, resolution=32)),
    "SodShock_3D/sodShock.yml": (("hydro",), generated("sod_shock", 3, resolution=32)),
    "SodShock_BCC_3D/sodShock.yml": (("hydro",), generated("sod_shock", 3, resolution=32, layout="bcc")),
    "SquareTest_2D/square.yml": (("hydro",), generated("square_test", 2, resolution=16)),
    "ToroTest2_1D/toroTest2.yml": (("hydro",), lambda: lattice(1)),
    "ToroTest2_2D/toroTest2.yml": (("hydro",), lambda: lattice(2)),
    "ToroTest2_3D/toroTest2.yml": (("hydro",), lambda: lattice(3)),
    "UniformBox_2D/uniformPlane.yml": (("hydro",), lambda: lattice(2)),
    "UniformBox_3D/uniformBox.yml": (("hydro",), lambda: lattice(3)),
    "VacuumSpherical_2D/vacuum.yml": (("hydro",), lambda: lattice(2)),
    "VacuumSpherical_3D/vacuum.yml": (("hydro",), lambda: lattice(3)),
    "Vacuum_1D/vacuum.yml": (("hydro",), lambda: lattice(1)),
    "Vacuum_2D/vacuum.yml": (("hydro",), lambda: lattice(2)),
    "Vacuum_3D/vacuum.yml": (("hydro",), lambda: lattice(3)),
}


def test_every_file_has_an_end():
    """The list covers exactly the checked-in files."""
    assert sorted(ENDS) == sorted(str(p.relative_to(FOLDER)) for p in FOLDER.glob("*/*.yml"))


@pytest.mark.parametrize("name", sorted(ENDS))
def test_swift_hydro_test_file_reaches_its_end(tmp_path, capsys, name):
    """The file, unchanged and with its run.sh flags, runs two steps on its ICs (status 0, the
    step lines in timesteps.txt) or stops with status 2 before writing anything, with one error
    line that names the missing feature."""
    flags, end = ENDS[name]
    source = FOLDER / name
    shutil.copy(source, tmp_path / source.name)
    out = tmp_path / "out"
    args = ["run", str(tmp_path / source.name), *(f"--{flag}" for flag in flags), "--no-progress",
            "--output-dir", str(out), "--max-steps", "2"]
    if isinstance(end, str):
        assert main(args) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and re.search(end, err), err
        assert not out.exists()
        return
    ic_name = read_parameter_file(str(source)).sections["InitialConditions"]["file_name"]
    write_ic_file(tmp_path / ic_name, end())
    assert main(args) == 0, capsys.readouterr().err
    steps = [line for line in (out / "timesteps.txt").read_text().splitlines() if not line.startswith("#")]
    assert 1 <= len(steps) <= 2                 # one when the file's run is a single step
    assert (out / "used_parameters.yml").exists() and (out / "unused_parameters.yml").exists()
