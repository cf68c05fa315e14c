"""Interacting blast waves (sphcore.problems.interacting_blast_waves): the mirrored initial
conditions, the stored reference profile's conservation laws, and every scheme against it."""
import numpy as np
import pytest

from sphcore.config import load_scene
from sphcore.problems import get_problem, interacting_blast_waves as ibw
from sphcore.scheme import get_scheme, registry
from sphcore.simulation import Simulation

SCHEMES = sorted(registry())


def test_generator_mirrors_the_gas_about_the_walls():
    """Every particle x on [0, 1] has an image at 2 - x with the same mass, u and zero velocity, so
    x = 1 and x = 0 (= 2) are mirror planes of the periodic box; the pressure is 1000, 0.01 and 100
    in the three regions (u = P/((gamma-1) rho0) with gamma = 1.4); the mass on [0, 1] is rho0."""
    ic = ibw.generate(1, resolution=40)
    x = ic.x[:, 0]
    assert ic.n == 80 and ic.box_size[0] == 2.0 and ic.periodic[0]
    order, mirror = np.argsort(x), np.argsort(2.0 - x)
    np.testing.assert_allclose(x[order], 2.0 - x[mirror], rtol=0, atol=1e-15)
    assert np.array_equal(ic.u[order], ic.u[mirror])
    half = x < 1.0
    assert ic.m[half].sum() == pytest.approx(ibw.RHO0)
    P = np.round(0.4 * ic.u * ibw.RHO0, 10)
    assert set(P[half]) == {1000.0, 0.01, 100.0}
    assert np.all(P[half & (x < 0.1)] == 1000.0) and np.all(P[half & (x > 0.9)] == 100.0)


def test_reference_profile_holds_the_initial_mass_and_energy():
    """The stored reference (400 bins at t = 0.038, between reflecting walls that let no mass or
    energy through): the integral of rho is the initial mass 1 and the integral of
    P/(gamma-1) + rho v^2/2 the initial energy (1000 * 0.1 + 0.01 * 0.8 + 100 * 0.1)/0.4 = 275.02,
    each to 1 per cent (bin sums of SPH particle values: the densities are kernel estimates, and
    the run's own energy error is 1e-3; measured 0.4 and 0.2 per cent)."""
    ref = ibw.reference_solution()
    dx = np.diff(ref["x"]).mean()
    assert len(ref["x"]) == 400 and ref["x"][0] == pytest.approx(0.5 * dx)
    assert np.sum(ref["rho"]) * dx == pytest.approx(1.0, rel=1e-2)
    energy = np.sum(ref["P"] / 0.4 + 0.5 * ref["rho"] * ref["v"] ** 2) * dx
    assert energy == pytest.approx((1000 * 0.1 + 0.01 * 0.8 + 100 * 0.1) / 0.4, rel=1e-2)
    densest = np.argmax(ref["rho"])
    assert 6.0 < ref["rho"][densest] < 7.0 and 0.76 < ref["x"][densest] < 0.80


#: L1rel of rho, v and P allowed at resolution 400: twice the measured values. SPHENIX 0.020,
#: 0.015, 0.019 and traditional SPH 0.018, 0.015, 0.020 (SPHENIX at the scene's resolution 800:
#: 0.012, 0.009, 0.012, converging to the reference); ANARCHY-PE 0.074, 0.024, 0.034, its
#: pressure-entropy contacts overshoot (peak density 8.3 against the reference's 6.5).
TOLERANCES = {"sphenix": (0.04, 0.03, 0.04), "traditional": (0.04, 0.03, 0.04),
              "anarchy-pe": (0.15, 0.05, 0.07)}


@pytest.mark.slow
@pytest.mark.parametrize("scheme", SCHEMES)
def test_every_scheme_approaches_the_reference(scheme, tmp_path):
    """Resolution 400 (half the scene's 800, an eighth of the reference's 3200) to t = 0.038: the
    relative L1 of rho, v and P against the reference within TOLERANCES (a scheme without an entry
    is held to the density schemes' values)."""
    cfg = load_scene("configs/interacting_blast_waves_1d.yml",
                     ["InitialConditions:resolution=400", "Statistics:delta_time=0.038"],
                     scheme, scheme_lookup=get_scheme, problem_lookup=get_problem)
    sim = Simulation(cfg, tmp_path, progress=False)
    sim.run()
    p = sim.particles
    m = ibw.error_metrics(dict(x=p.x, v=p.v, rho=p.rho, P=p.P), sim.timeline.time(sim.ti_current), sim.gamma)
    allowed = TOLERANCES.get(scheme, TOLERANCES["sphenix"])
    measured = tuple(m[f"L1rel_{q}"] for q in ibw.QUANTITIES)
    assert all(value < limit for value, limit in zip(measured, allowed)), (scheme, m)
