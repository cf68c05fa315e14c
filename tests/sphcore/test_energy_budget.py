"""The energy budget of statistics.txt closes: E_kin + E_th(t) = E_kin + E_th(0) + E_inj - E_rad +
E_floor at every statistics line (sphcore.energy_budget), for every variant of the feedback-event
study (the SPHENIX conduction ablations and every registered scheme, drivers.feedback_study) and
every registered scheme on the multiple-time-step cooling scene.

The ledger books every kick exactly (E_rad: the cooling rates' removal less what the floor gave
back; E_floor: what the floors and the kicks' limits added; both referred to the line's time), so
what remains, the residual, is the error of the hydrodynamic time integration alone. With a global
time-step (TimeIntegration:global_timestep=1) that is the leapfrog's, and the budget closes to
1 per cent of E_inj. With individual time-steps it cannot close: a pair of particles on different
steps exchanges work and conducted heat at different times, and right after the injection the
heated particle (a 100x shorter step) and its neighbours (up to 4x longer steps, the limiter's
two bins) do so while its pressure and energy change fastest. The budget gains energy within the
first Myr (SPHENIX 1.4 per cent of E_inj; the original conduction, which drains the hot particle
within a few of its steps into neighbours that keep receiving the first rate for their whole step,
30 per cent) and keeps it: from the first line at >= 1 Myr on, the residual changes by less than
1 per cent of E_inj (measured 0.2 per cent at most, 0.7 for ANARCHY-PE). Those two are what the
tests hold for the individual steps.

Runs: the resolution-16 box (1 024 particles) to 10 Myr times SPH_TEST_SCALE (default 0.3; at least 3 Myr),
one per variant and time-step mode, each once per module.
"""
from __future__ import annotations

import os
import warnings

import numpy as np
import pytest

from drivers import feedback_study as study
from sphcore.config import load_scene
from sphcore.problems import get_problem
from sphcore.run_files import energy_budget_residual, read_statistics
from sphcore.scheme import get_scheme, registry
from sphcore.simulation import Simulation

T_END_MYR = max(study.T_HOT_MYR, study.T_END_MYR * float(os.environ.get("SPH_TEST_SCALE", "0.3")))
VARIANTS = study.variants()
#: What every line's residual is held to where the integration can close it [E_inj].
TOLERANCE = 0.01
#: The largest energy the individual time-steps may create in the first Myr [E_inj] (measured
#: 0.014-0.018 for the SPHENIX variants and traditional SPH, 0.299 for the original conduction;
#: 0.024 and 0.371 at SPH_TEST_SCALE = 0.3, whose shorter run has another time-line and dt_max):
#: a scheme added later is held to the density-energy bound unless it says why here.
CREATION_BOUND = {"original": 0.45}
DEFAULT_CREATION_BOUND = 0.03
#: Schemes whose injection adds another energy than the Feedback effect books, and why.
INJECTION_DEFICIT = {
    "anarchy-pe": (0.7, "its u is derived from the entropy A and the smoothed density rhobar: the "
                        "reset sets A for u_new at the old rhobar, and the next density pass, in "
                        "which the heated particle's own weight A^(1/gamma) has grown 10^2.4 times, "
                        "lowers its rhobar and with it u, without work (measured -0.61 E_inj by "
                        "the first line after the injection, then constant to 0.7 per cent)")}
#: Schemes whose cooling-scene budget cannot close to TOLERANCE, with their bound [E_rad] and why.
COOLING_BOUND = {
    "anarchy-pe": (0.02, "its u is derived from A and rhobar: as the hot particle cools its weight "
                         "in its inactive neighbours' rhobar drops and their u changes without work "
                         "(measured 1.4e-2 of E_rad, from the first line on, then constant)")}


@pytest.fixture(scope="module")
def feedback_runs(tmp_path_factory):
    """label, mode -> run of drivers.feedback_study, each made once."""
    cache = {}

    def get(label, mode):
        if (label, mode) not in cache:
            scheme, over = VARIANTS[label]
            extra = ("TimeIntegration:global_timestep=1",) if mode == "global" else ()
            folder = tmp_path_factory.mktemp(f"{label.replace(' ', '_')}_{mode}")
            cache[label, mode] = study.run_variant(scheme, over + extra, folder, t_end_myr=T_END_MYR)
        return cache[label, mode]
    return get


def after_injection(run, label):
    """The residuals of the lines a budget can be held to: every line, or for a scheme with an
    injection deficit (bounded here) the lines after the first, relative to it."""
    r = run["residual"]
    if label not in INJECTION_DEFICIT:
        return r
    assert r[1] > -INJECTION_DEFICIT[label][0], INJECTION_DEFICIT[label][1]
    return r[1:] - r[1]


@pytest.mark.slow
@pytest.mark.parametrize("label", list(VARIANTS))
def test_feedback_budget_closes_with_a_global_timestep(feedback_runs, label):
    """Global time-step: |residual| <= 1 per cent of E_inj at every statistics line (measured
    1.7e-3 for SPHENIX, traditional SPH and the original conduction alike)."""
    r = after_injection(feedback_runs(label, "global"), label)
    assert np.max(np.abs(r)) <= TOLERANCE


@pytest.mark.slow
@pytest.mark.parametrize("label", list(VARIANTS))
def test_feedback_budget_with_individual_timesteps_is_bounded(feedback_runs, label):
    """Individual time-steps (the module docstring says why the budget cannot close): the energy
    created up to the first line at >= 1 Myr within its bound, and no more than 1 per cent of E_inj
    after it."""
    run = feedback_runs(label, "individual")
    r = after_injection(run, label)
    k = int(np.argmax(run["stats_time_myr"][-len(r):] >= 1.0 - 1e-9))
    assert abs(r[k]) <= CREATION_BOUND.get(label, DEFAULT_CREATION_BOUND)
    assert np.max(np.abs(r[k:] - r[k])) <= TOLERANCE


@pytest.mark.slow
@pytest.mark.parametrize("scheme", list(registry()))
def test_cooling_scene_budget_closes(scheme, tmp_path):
    """configs/cooling_multidt_3d.yml (one particle at 100x the background energy cooled to the
    floor within one of its steps while its neighbours sit on ~10x longer steps; no injection):
    |residual| <= 1 per cent of the energy radiated by the end at every line (measured 4.3e-4 for
    SPHENIX, 4.4e-4 for traditional SPH), or the scheme's bound in COOLING_BOUND."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load_scene("configs/cooling_multidt_3d.yml", [], scheme=scheme, scheme_lookup=get_scheme,
                           problem_lookup=get_problem)
        Simulation(scene, tmp_path, overwrite=True, progress=False).run()
    stats = read_statistics(tmp_path / "statistics.txt")
    assert stats["E_rad"][-1] > 0
    bound, why = COOLING_BOUND.get(scheme, (TOLERANCE, ""))
    assert np.max(np.abs(energy_budget_residual(stats))) <= bound * stats["E_rad"][-1], why
