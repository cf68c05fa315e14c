"""What SPHENIX's conduction limiting is for: the original conduction of ANARCHY-style schemes leaks
a feedback event's energy into cool neighbours, which radiate it at once; SPHENIX does not.

The original conduction takes the arithmetic mean of the two alpha_D as the pair coefficient and
has no shock limiter. It sees the heated particle as a huge contact discontinuity: the neighbours'
Laplacian of u drives their alpha_D to alpha_D,max = 1, and the pair coefficient 1/2 carries the
heated particle's energy into them, where, at 10^5-10^6 K, Lambda cooling removes it in well under
a Myr. SPHENIX has two parts that each suppress most of it here: the shock limiter (alpha_D capped
by alpha_D,max (1 - max_ngb alpha_V / alpha_V,max), and the feedback reset gives the heated particle
alpha_V = alpha_V,max, so its neighbours get alpha_D ~ 0) and the pressure-weighted pair
coefficient (P_i alpha_D,i + P_j alpha_D,j)/(P_i + P_j) (the heated particle's own alpha_D is 0,
reset and never grown since its Laplacian of u is negative, and with P_hot ~ 1e4 P_ngb the
neighbours' alpha_D enters with a weight ~1e-4).

Set-up (drivers.feedback_study): configs/feedback_event_3d.yml at resolution 16 (1 024 particles,
box 7.5 kpc: the adiabatic blast radius at 10 Myr, 2.3 kpc, stays inside the half box 3.7 kpc), to
10 Myr times SPH_TEST_SCALE (default 0.3; at least 3 Myr), one run per variant. A/A0 is the heated particle's
entropy-equivalent energy u rho^(1 - gamma) over its value after the injection (adiabatic expansion
keeps it; conduction and cooling lower it), at 3 Myr, i.e. about 2.5 sound crossings of its kernel
and before its own cooling (t_cool = 41.5 Myr) takes 10 per cent. The radiated fraction is
1 - (E_kin + E_th - E_th,bg) / E_inj, the energy no longer in the gas.

Measured (individual time-steps, deterministic), A/A0 at 3 Myr / radiated fraction at 10 Myr:

| SPH:diffusion_limiter \\ SPH:diffusion_pair_weight | pressure (SWIFT) | mean |
|---|---|---|
| 1 (SWIFT)  | 0.938 / 0.457 (SPHENIX) | 0.930 / 0.462 |
| 0          | 0.937 / 0.458           | 0.179 / 0.944 (the original conduction) |

against 0.938 / 0.457 without conduction (SPH:diffusion_alpha_max = 0) and 0.936 / 0.397 for
traditional SPH. The original conduction's radiated fraction holds the energy its individual
time-steps create (+0.30 E_inj, tests/sphcore/test_energy_budget.py): with a global time-step it is
0.963 against 0.464 for SPHENIX, the same contrast.
"""
from __future__ import annotations

import os

import numpy as np
import pytest

from drivers import feedback_study as study

T_END_MYR = max(study.T_HOT_MYR, study.T_END_MYR * float(os.environ.get("SPH_TEST_SCALE", "0.3")))
LABELS = ("sphenix", "no conduction", "limiter off", "mean coefficient", "original", "traditional")


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Summaries (drivers.feedback_study.summary) of the six variants, each run once."""
    out = {}
    variants = study.variants()
    for label in LABELS:
        scheme, over = variants[label]
        run = study.run_variant(scheme, over, tmp_path_factory.mktemp(label.replace(" ", "_")),
                                t_end_myr=T_END_MYR)
        out[label] = study.summary(run)
    return out


@pytest.mark.slow
def test_conduction_next_to_the_heated_particle(runs):
    """The mechanism, ~1 Myr after the event: the largest alpha_D among the heated particle's
    neighbours (r < 2 h) is <= 0.05 with the limiter (measured 0.020 with either pair weight:
    capped by the heated particle's alpha_V = 2), exactly 0 without conduction, and reaches
    alpha_D,max = 1 without the limiter (measured 1.000, with either pair weight)."""
    assert runs["sphenix"]["alpha_D_ngb"] <= 0.05
    assert runs["mean coefficient"]["alpha_D_ngb"] <= 0.05
    assert runs["no conduction"]["alpha_D_ngb"] == 0.0
    assert runs["limiter off"]["alpha_D_ngb"] >= 0.9
    assert runs["original"]["alpha_D_ngb"] >= 0.9


@pytest.mark.slow
def test_sphenix_matches_the_no_conduction_run(runs):
    """SPHENIX (defaults): radiated fraction within 10 per cent (relative) of the no-conduction
    run's f_0 (measured 0.4573 against 0.4575), the heated particle's A/A0 at 3 Myr within 1 per
    cent (measured 0.9378 against 0.9378)."""
    ref = runs["no conduction"]
    assert ref["radiated"] > 0.05                 # the blast radiates visibly by 3 Myr (0.11)
    assert runs["sphenix"]["radiated"] == pytest.approx(ref["radiated"], rel=0.10)
    assert runs["sphenix"]["A_hot_3"] == pytest.approx(ref["A_hot_3"], rel=0.01)


@pytest.mark.slow
def test_original_conduction_leaks_the_injected_energy(runs):
    """The original conduction (limiter off, mean pair coefficient): the heated particle keeps at
    most half of the no-conduction run's A/A0 at 3 Myr (measured 0.179 against 0.938) and the
    radiated fraction is at least 1.5 f_0 (measured 0.944 = 2.06 f_0)."""
    ref = runs["no conduction"]
    assert runs["original"]["A_hot_3"] <= 0.5 * ref["A_hot_3"]
    assert runs["original"]["radiated"] >= 1.5 * ref["radiated"]


@pytest.mark.slow
@pytest.mark.parametrize("half", ["limiter off", "mean coefficient"])
def test_either_half_alone_suppresses_most_of_the_leak(runs, half):
    """Each part of SPHENIX alone keeps the heated particle's A/A0 at 3 Myr within 2 per cent of
    the no-conduction run (measured 0.937 limiter off, 0.930 mean coefficient: 0.1 and 0.8 per
    cent; 1.1 per cent for the mean coefficient at SPH_TEST_SCALE = 0.3, whose shorter run has
    another time-line) and the radiated fraction within 10 per cent (0.458, 0.462), against the
    original's 0.179 and 0.944."""
    ref = runs["no conduction"]
    assert runs[half]["A_hot_3"] == pytest.approx(ref["A_hot_3"], rel=0.02)
    assert runs[half]["radiated"] == pytest.approx(ref["radiated"], rel=0.10)


@pytest.mark.slow
def test_traditional_sph_behaves_like_the_no_conduction_run(runs):
    """Traditional SPH has no conduction: the heated particle's A/A0 at 3 Myr within 1 per cent of
    the no-conduction run (measured 0.9363 against 0.9378) and the radiated fraction within 20
    per cent (measured 0.397 against 0.457, 13 per cent less: its constant viscosity alpha = 0.8
    against SPHENIX's switch heats the shell differently) and far below the original's."""
    ref = runs["no conduction"]
    assert runs["traditional"]["A_hot_3"] == pytest.approx(ref["A_hot_3"], rel=0.01)
    assert runs["traditional"]["radiated"] == pytest.approx(ref["radiated"], rel=0.20)
    assert runs["traditional"]["radiated"] < runs["original"]["radiated"] / 1.5
    assert np.isnan(runs["traditional"]["alpha_D_ngb"])
