"""SPHENIX's diffusion (conduction) limiter and what it is for (spec/problems/feedback_event.md,
"Expected behaviour"; SWIFT sphenix_sph.rst: the limiter is "used to prevent energy leakage out of
EAGLE supernovae").

The limiter caps alpha_D <= alpha_D,max (1 - max_ngb alpha_V / alpha_V,max). The feedback reset
gives the heated particle alpha_V = alpha_V,max = 2, so every particle that has it as a neighbour
gets alpha_D = 0, and the viscous blast keeps it there. The purpose: conduction must not carry the
injected energy into cool neighbours, which then sit at 10^5-10^6 K and radiate it at once.

Set-up: configs/feedback_event_3d.yml (1e6 M_sun particles, 0.1 m_H cm^-3 at 3187.5 K, one
particle heated to 10^7.5 K by the Feedback section at t = 0, Lambda cooling 1e-22 above the
3187.5 K floor) at resolution 16 (1024 particles, box 7.5 kpc: the adiabatic blast radius at
10 Myr, 2.3 kpc, stays inside the half box 3.7 kpc, and up to then the run is identical to the
default 2 x 16^3 box, which the runs confirmed to 3 figures), to 10 Myr (2-10 s per run with
OMP_NUM_THREADS=1, depending on the machine's load), for three variants: the default limiter, the reference without conduction
(SPH:diffusion_alpha_max=0) and the ablation (SPH:diffusion_limiter=0).

Radiated fraction = 1 - (E_kin + E_th - E_th,bg)/E_inj, the energy that is no longer in the gas.
It is used rather than the Cooling effect's E_rad because E_rad currently undercounts (it credits
at most u_full - u_floor per kick and so misses what shock-heated gas near the floor radiates; see
test_feedback_event.py); both agree on the comparisons below (E_rad-based: 0.2954, 0.2956, 0.2963).

Measured at 10 Myr (deterministic, single thread): radiated fraction 0.4573 (limiter), 0.4575
(alpha_D,max = 0), 0.4585 (no limiter); the heated particle's entropy A/A0 at 3 Myr 0.9381,
0.9381, 0.9371, at 10 Myr 0.8183, 0.8183, 0.8158; largest alpha_D among the heated particle's
neighbours (r < 2 h) at ~1 Myr 0.020, 0, 1.000. So the limiter works as designed (conduction off
next to the heated particle; at alpha_D = 1 without it), the limited run matches the
no-conduction reference, but switching the limiter off changes the radiated energy by only 0.3
per cent: the spec's "clearly larger (> 1.5 f_0)" is not visible here. The reason is in the pair
coefficient alpha_D,ij = (P_i alpha_D,i + P_j alpha_D,j)/(P_i + P_j): the heated particle's own
alpha_D stays 0 (reset to 0, and its lap u < 0 gives no growth), and with P_hot ~ 10^4 P_ngb the
neighbours' alpha_D = 1 enters alpha_D,ij with a weight 1e-4. The two assertions of the effect are
kept as the spec states them and marked xfail(strict=True), so a change that makes the leakage
appear (or a core fix of its cause) is noticed.
"""
from __future__ import annotations

import warnings

import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.problems import feedback_event as fe, get_problem
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation

VARIANTS = {"limiter": [], "reference": ["SPH:diffusion_alpha_max=0"],
            "no_limiter": ["SPH:diffusion_limiter=0"]}
T_END_MYR = 10.0
T_ALPHA_MYR = 1.0    # about one sound crossing of the heated particle's kernel (H/c_hot ~ 1.2 Myr)
T_HOT_MYR = 3.0      # before the heated particle's own cooling (t_cool = 41.5 Myr) takes 10 per cent


def _run(tmp_path, overrides):
    c = fe.constants()
    t_end = T_END_MYR * c["myr"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load_scene("configs/feedback_event_3d.yml",
                           ["InitialConditions:resolution=16", f"TimeIntegration:time_end={t_end}",
                            f"Snapshots:delta_time={t_end}", *overrides],
                           scheme="sphenix", scheme_lookup=get_scheme, problem_lookup=get_problem)
        sim = Simulation(scene, tmp_path, overwrite=True, progress=False)
    sim.initialise()
    p = sim.particles
    gamma = sim.gamma

    def hot_index():
        return int(np.flatnonzero(p.ids == fe.HOT_ID)[0])

    i = hot_index()
    A0 = p.u[i] * p.rho[i] ** (1 - gamma)
    out = {}
    while sim.ti_current < 2 ** 57:
        sim.advance()
        t = sim.timeline.time(sim.ti_current) / c["myr"]
        i = hot_index()
        if "alpha_D_ngb" not in out and t >= T_ALPHA_MYR:
            d = p.x - p.x[i]
            d -= p.box_size * np.round(d / p.box_size)
            near = (np.linalg.norm(d, axis=1) < 2 * p.h[i]) & (np.arange(p.n) != i)
            out["alpha_D_ngb"] = float(p.alpha_D[near].max())
            out["alpha_D_hot"] = float(p.alpha_D[i])
        if "A_hot_3" not in out and t >= T_HOT_MYR:
            out["A_hot_3"] = p.u[i] * p.rho[i] ** (1 - gamma) / A0
    m = fe.error_metrics(dict(x=p.x, v=p.v, u=p.u, rho=p.rho), sim.timeline.time(sim.ti_current),
                         gamma, E_rad=sim.statistics()["E_rad"])
    out["radiated"] = 1.0 - m["E_kin"] - m["E_th_excess"]
    out["E_rad"] = m["radiated_fraction"]
    out["A_hot_10"] = p.u[i] * p.rho[i] ** (1 - gamma) / A0
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The three 10-Myr runs (7 s in all on an idle core, up to ~30 s under load)."""
    return {name: _run(tmp_path_factory.mktemp(name), extra) for name, extra in VARIANTS.items()}


def test_limiter_switches_conduction_off_next_to_the_heated_particle(runs):
    """The mechanism: ~1 Myr after the event the heated particle's neighbours have alpha_D <= 0.05
    with the limiter (measured 0.020: capped by the heated particle's alpha_V = 2), exactly 0 in
    the reference, and reach alpha_D,max = 1 without the limiter (their lap u is large). The heated
    particle's own alpha_D is 0 in all three (feedback reset; lap u < 0 there)."""
    assert runs["limiter"]["alpha_D_ngb"] <= 0.05
    assert runs["reference"]["alpha_D_ngb"] == 0.0
    assert runs["no_limiter"]["alpha_D_ngb"] >= 0.9
    for run in runs.values():
        assert run["alpha_D_hot"] == 0.0


def test_limited_run_radiates_like_the_no_conduction_reference(runs):
    """Spec acceptance: with the default limiter the radiated fraction is within 10 per cent
    (relative) of the alpha_D,max = 0 reference f_0 (measured 0.4573 against 0.4575, 0.05 per cent;
    E_rad-based 0.2954 against 0.2956). The blast has radiated a substantial fraction by 10 Myr
    (the shocked shell at ~10^6 K and 4x density cools in ~0.3 Myr): 0.3 < f_0 < 0.6."""
    f0 = runs["reference"]["radiated"]
    assert 0.3 < f0 < 0.6
    assert runs["limiter"]["radiated"] == pytest.approx(f0, rel=0.10)
    assert runs["limiter"]["E_rad"] == pytest.approx(runs["reference"]["E_rad"], rel=0.10)


def test_limited_hot_particle_keeps_its_energy(runs):
    """The issue's form, limiter on: the heated particle keeps its entropy-equivalent energy
    (A/A0, the energy it would have at its initial density; adiabatic expansion does not change it,
    conduction and cooling lower it) to >= 90 per cent for 3 Myr, i.e. about 2.5 sound crossings of
    its kernel, by when it has expanded and shocked its neighbours: measured 0.938 (the loss is its
    own radiative cooling, t_cool = 41.5 Myr, not conduction: the reference gives 0.938 too)."""
    assert runs["limiter"]["A_hot_3"] >= 0.90
    assert runs["limiter"]["A_hot_3"] == pytest.approx(runs["reference"]["A_hot_3"], rel=1e-3)


@pytest.mark.xfail(strict=True, reason="not visible at this set-up: measured radiated fraction "
                   "0.4585 without the limiter against f_0 = 0.4575 (1.002 f_0; E_rad-based 1.002)")
def test_unlimited_run_radiates_clearly_more(runs):
    """Spec: with the limiter disabled (alpha_D,max = 1) the radiated fraction is clearly larger
    than the reference: > 1.5 f_0."""
    assert runs["no_limiter"]["radiated"] > 1.5 * runs["reference"]["radiated"]


@pytest.mark.xfail(strict=True, reason="not visible at this set-up: the heated particle's A/A0 at "
                   "3 Myr is 0.9371 without the limiter against 0.9381 with it (0.1 per cent)")
def test_unlimited_hot_particle_loses_visibly_more(runs):
    """The issue's form, limiter off: the heated particle should keep visibly less of its energy,
    taken here as at least 3 percentage points of A/A0 below the limited run at 3 Myr."""
    assert runs["no_limiter"]["A_hot_3"] < runs["limiter"]["A_hot_3"] - 0.03
