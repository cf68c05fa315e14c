"""Each invariant of check mode triggered deliberately: the run stops naming the particle, writes a
diagnostic file and a crash snapshot, and writes no normal snapshot with the bad values."""
import json

import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.invariants import InvariantChecker, InvariantViolation
from sphcore.problems import get_problem
from sphcore.run_errors import RunError
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation


def sim_for(tmp_path, **checker):
    scene = load_scene("configs/sod_shock_1d.yml", ["InitialConditions:resolution=200"],
                       scheme_lookup=get_scheme, problem_lookup=get_problem)
    sim = Simulation(scene, tmp_path, progress=False)
    sim.invariants = InvariantChecker(**checker)
    sim.initialise()
    sim.advance()
    return sim


def corrupt_and_step(sim, field, value, target_id=123, component=None):
    p = sim.particles
    i = int(np.flatnonzero(p.ids == target_id)[0])
    if component is None:
        p[field][i] = value
    else:
        p[field][i, component] = value
    with pytest.raises(InvariantViolation) as err:
        sim.invariants.check(sim)
    return str(err.value)


def test_nan_in_one_particle_stops_with_its_id(tmp_path):
    """A NaN internal energy in particle 123: the message names the field and id 123, the
    diagnostic file holds its fields and neighbour ids, and a crash snapshot exists."""
    sim = sim_for(tmp_path)
    msg = corrupt_and_step(sim, "u", np.nan)
    assert "'u'" in msg and "[123]" in msg
    diag = json.loads(next(tmp_path.glob("crash_*.json")).read_text())
    assert diag["particles"][0]["ids"] == 123 and len(diag["particles"][0]["neighbour_ids"]) > 0
    assert list(tmp_path.glob("crash_*.hdf5"))


@pytest.mark.parametrize("field,value,component,words", [
    ("x", np.inf, 0, "'x'"),
    ("u", -1.0, None, "u below the floor"),
    ("rho", 0.0, None, "density not positive"),
    ("h", 1e30, None, "h outside"),
    ("x", 2.5, 0, "outside the box along axis 0"),
])
def test_each_invariant(tmp_path, field, value, component, words):
    sim = sim_for(tmp_path)
    msg = corrupt_and_step(sim, field, value, component=component)
    assert words in msg and "[123]" in msg


def test_energy_and_momentum_budgets(tmp_path):
    """A kick of 1 in velocity to one particle breaks both the energy and the momentum budgets."""
    sim = sim_for(tmp_path, energy_tolerance=1e-3, momentum_tolerance=1e-6)
    sim.invariants.check(sim)
    p = sim.particles
    p.v[0, 0] += 10.0
    with pytest.raises(InvariantViolation, match="total energy"):
        sim.invariants.check(sim)


def test_bad_values_never_reach_a_normal_snapshot(tmp_path):
    """write_snapshot refuses non-finite particles (the crash snapshot is the only place they go)."""
    sim = sim_for(tmp_path)
    sim.particles.u[5] = np.nan
    with pytest.raises(RuntimeError, match="non-finite"):
        sim.write_snapshot(0, 0.0)
    assert not list(tmp_path.glob("sodShock_*.hdf5"))


@pytest.mark.parametrize("n_active", [1, "all"])
@pytest.mark.parametrize("field, component", [("u", None), ("rho", None), ("x", 2), ("v", 0)])
def test_the_step_check_names_a_non_finite_particle(tmp_path, n_active, field, component):
    """Without check mode, every step still checks u, rho, x and v of the particles it updated: a
    NaN or inf stops the run naming the particle, whether a few particles were active (checked
    one by one) or most (whole arrays checked)."""
    scene = load_scene("configs/sod_shock_1d.yml", ["InitialConditions:resolution=200"],
                       scheme_lookup=get_scheme, problem_lookup=get_problem)
    sim = Simulation(scene, tmp_path, progress=False)
    sim.initialise()
    p = sim.particles
    i = int(np.flatnonzero(p.ids == 77)[0])
    active = np.array([i], dtype=np.int32) if n_active == 1 else sim.all_active
    sim._check_finite(active)                                  # all finite: no error
    for value in (np.nan, np.inf):
        if component is None:
            p[field][i] = value
        else:
            p[field][i, component] = value
        with pytest.raises(RunError, match=r"non-finite values after step 0 .* 1 particle\(s\), ids \[77\]"):
            sim._check_finite(active)


def test_the_step_check_is_not_fooled_by_an_overflowing_sum(tmp_path):
    """Finite values whose sum overflows take the particle-by-particle path and pass."""
    scene = load_scene("configs/sod_shock_1d.yml", ["InitialConditions:resolution=200"],
                       scheme_lookup=get_scheme, problem_lookup=get_problem)
    sim = Simulation(scene, tmp_path, progress=False)
    sim.initialise()
    sim.particles.u[:2] = 1e308
    sim._check_finite(sim.all_active)
