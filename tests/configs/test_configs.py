"""Every scene of configs/ runs with every registered scheme and `sph plot` draws it over its
problem's solution: each problem module and dimension has its `configs/<problem>_<d>d.yml`, and each
scene (at a tiny resolution, for a few steps) conserves mass exactly and energy to the stated
tolerance, ends with positive, finite densities and smoothing lengths, has a computable metric and
gives a PNG. The `check_*` scenes are `sph check`'s inputs (drivers/check.py builds or rewrites their
particles) and are tested there."""
import contextlib
import io
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from drivers.cli import main
from drivers.compare import problem_params, read_statistics, run_options, snapshot_fields
from sphcore.problems import PROBLEMS, get_problem
from sphcore.scheme import registry
from sphcore.snapshot import read_snapshot

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = sorted(p for p in (ROOT / "configs").glob("*.yml") if not p.name.startswith("check_"))
SCHEMES = sorted(registry())

#: (generator, dimension) -> (size key, tiny size, end time). Sizes: the smallest whose kernel
#: support fits in half the periodic box (Sod 3D: the right half's 0.5-side tiles need 10 per side,
#: i.e. resolution 20, with the quintic spline of the SPHENIX preset). End times: 1-8 steps of each
#: scene's own time-step.
TINY = {
    ("sod_shock", 1): ("resolution", 96, 0.01), ("sod_shock", 2): ("resolution", 32, 0.01),
    ("sod_shock", 3): ("resolution", 20, 0.005),
    ("sedov_blast", 1): ("resolution", 101, 0.001), ("sedov_blast", 2): ("resolution", 24, 0.002),
    ("sedov_blast", 3): ("resolution", 10, 0.002),
    ("noh", 1): ("resolution", 101, 0.01), ("noh", 2): ("resolution", 24, 0.02),
    ("noh", 3): ("resolution", 10, 0.03),
    ("gresho_chan", 2): ("resolution", 24, 0.01), ("gresho_chan", 3): ("resolution", 10, 0.02),
    ("kelvin_helmholtz", 2): ("resolution", 24, 0.01), ("kelvin_helmholtz", 3): ("resolution", 10, 0.03),
    ("square_test", 2): ("resolution", 16, 0.01),
    ("blob_test", 3): ("resolution", 8, 0.03),
    ("feedback_event", 3): ("resolution", 8, 3e-7),
    ("cooling_multidt", 3): ("resolution", 8, 0.001),
    ("vacuum", 1): ("resolution", 64, 0.005), ("vacuum", 2): ("resolution", 32, 0.005),
    ("vacuum", 3): ("resolution", 32, 0.005),
    ("interacting_blast_waves", 1): ("resolution", 100, 0.0005),
}

#: Energy drift |E(end) - E(0)|/E(0), E = E_kin + E_int, allowed after these few steps of a scene
#: without Cooling or Feedback. Measured: below 1e-4 for smooth flows, up to 4e-4 where a shock forms
#: (Noh 1D/2D, SPHENIX and ANARCHY-PE); 1e-3 leaves a margin of 2.5 and would catch any dropped
#: term of the energy equation (a dropped viscous heating loses the whole dissipated energy).
ENERGY_TOLERANCE = 1e-3
#: ANARCHY-PE's known energy error in shocks (its dissipation goes into dA/dt at fixed weighted
#: density, which depends on the neighbours' A: tests/sphcore/test_individual_timesteps.py measures
#: 23 per cent in Sedov by t = 0.05, `sph check` allows 0.1 in its shock cases): in these few steps
#: 3.6e-2 (Sedov 1D), 1.6e-3 (Noh 3D) and 5.1e-3 (interacting blast waves) measured. Allowed: 0.1,
#: as `sph check`.
ANARCHY_SHOCK_TOLERANCE = 0.1
ANARCHY_SHOCK_PROBLEMS = ("sedov_blast", "noh", "interacting_blast_waves")


def _scene(path: Path) -> dict:
    return yaml.safe_load(path.read_text())


def _canonical(path: Path) -> bool:
    """`<problem>_<d>d.yml`: run with every scheme. A longer name (`sod_shock_3d_sphenix`) is a
    preset of one scheme (its SPH keys may exist only there): run with its own scheme."""
    return re.fullmatch(r".+_[123]d", path.stem) is not None


def _cases():
    for path in CONFIGS:
        schemes = SCHEMES if _canonical(path) else [_scene(path)["Scheme"]["name"]]
        for scheme in schemes:
            yield pytest.param(path, scheme, id=f"{path.stem}-{scheme}")


#: The glass scenes relax their tiny glasses once per module.
pytestmark = pytest.mark.usefixtures("module_glass_cache")


def test_every_problem_and_dimension_has_a_config():
    """Issue: `configs/<problem>_<d>d.yml` for every problem in every dimension it has."""
    have = set()
    for path in CONFIGS:
        ic = _scene(path)["InitialConditions"]
        if "generator" in ic and _canonical(path):
            have.add((ic["generator"], ic.get("dimension", 3)))
    wanted = {(name, dim) for name, module in PROBLEMS.items() for dim in module.DIMENSIONS}
    assert wanted - have == set()
    assert set(TINY) == wanted


@pytest.mark.parametrize("path,scheme", list(_cases()))
def test_config_runs_and_plots_with_every_scheme(path, scheme, tmp_path):
    scene = _scene(path)
    ic = scene["InitialConditions"]
    problem = get_problem(ic["generator"])
    dim = ic.get("dimension", 3)
    key, size, t_end = TINY[(problem.NAME, dim)]
    out = tmp_path / "run"
    args = ["run", str(path), "--scheme", scheme, "--output-dir", str(out), "--no-progress",
            "--set", f"InitialConditions:{key}={size}", "--set", f"TimeIntegration:time_end={t_end}",
            "--set", f"TimeIntegration:dt_max={t_end}", "--set", f"Snapshots:delta_time={t_end}",
            "--set", f"Statistics:delta_time={t_end / 4}"]
    err = io.StringIO()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(err):
        assert main(args) == 0, err.getvalue()

    snaps = sorted(out.glob("*.hdf5"))
    first, last = read_snapshot(snaps[0]), read_snapshot(snaps[-1])
    assert float(np.ravel(last["header"]["Time"])[0]) == pytest.approx(t_end)
    f0, f1 = first["fields"], last["fields"]
    # mass: no particle lost or created, no mass changed (bit for bit)
    assert np.array_equal(np.sort(f0["ParticleIDs"]), np.sort(f1["ParticleIDs"]))
    assert f0["Masses"].sum() == f1["Masses"].sum()
    # a physical state: positive finite density and h, finite non-negative u, finite velocities
    assert np.all(np.isfinite(f1["Densities"])) and np.all(f1["Densities"] > 0)
    assert np.all(np.isfinite(f1["SmoothingLengths"])) and np.all(f1["SmoothingLengths"] > 0)
    assert np.all(np.isfinite(f1["InternalEnergies"])) and np.all(f1["InternalEnergies"] >= 0)
    assert np.all(np.isfinite(f1["Velocities"]))

    stats = read_statistics(out / "statistics.txt")
    E = stats["E_kin"] + stats["E_int"]
    assert len(E) >= 2 and np.all(np.isfinite(E))
    if "Cooling" in scene or "Feedback" in scene:
        # the effect did its work: energy was radiated, less than the thermal energy there was
        assert 0 < stats["E_rad"][-1] < stats["E_int"][0]
    else:
        drift = abs(E[-1] - E[0]) / abs(E[0])
        tolerance = ANARCHY_SHOCK_TOLERANCE if scheme == "anarchy-pe" and \
            problem.NAME in ANARCHY_SHOCK_PROBLEMS else ENERGY_TOLERANCE
        assert drift < tolerance, f"energy drift {drift:.3g}"

    # the metric is computable: floats, and not all of them NaN
    gamma = float(np.ravel(last["hydro_scheme"]["Adiabatic index"])[0])
    metrics = problem.error_metrics(snapshot_fields(last), t_end, gamma, dim=dim,
                                    **problem_params(problem, last["parameters"]),
                                    **run_options(problem.error_metrics, last["hydro_scheme"]))
    values = np.array([float(v) for v in metrics.values()])
    assert values.size and np.isfinite(values).any(), metrics

    png = tmp_path / "plot.png"
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["plot", str(snaps[-1]), "-o", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
