"""`sph check`: the stability suite (issue 9).

Every case of :func:`cases` runs for every scheme in check mode (``sphcore.invariants``: finite
fields, u floor, positive density, h range, particles in the periodic box, plus the energy and
momentum budgets with per-case tolerances) and the report says, for each case x scheme, whether
it finished, how far the invariants went, and how long it took:

    OUTPUT_DIR/check.md     Markdown table + per-case notes (tolerances, measured values, why)
    OUTPUT_DIR/check.json   every number of the table, the histories' extremes and the settings
    OUTPUT_DIR/energy_<case>.png   energy and momentum error against time, one line per scheme
                            (every step, from the checker's record history.txt)
    OUTPUT_DIR/runs/<case>/<scheme>/   the run (statistics.txt, timesteps.txt, snapshots,
                            crash_<step>.json/.hdf5 after a violation, history.txt, result.json)

Cases: Noh 2D/3D, Sedov 3D with E0 in one particle (energy contrast 1e6), feedback events (10^7.5 K
in 100 K and 1e4 K gas, four repeated events, an event beside a cooling slab), strong cooling on
short steps beside long-step neighbours (cooling_multidt), a dense blob in a near-vacuum (contrast
1e4), gas leaving into a void with open boundaries, a gas slab expanding into vacuum (2D glass), a
14-bin time-step hierarchy, colliding flows at Mach 30, interacting blast waves (1D). Two sizes: the default ("full": 2-90 s per run here, 7.5 min for the 36 runs with
--jobs 2 --threads 1) and ``--quick`` (0.2-4 s per run, ~25 s for all, for the test suite).
Status of a run:

    pass    finished (time_end, or the case's step budget) with every invariant inside tolerance
    xfail   stopped as the case expects for this scheme (a documented failure: see the reason)
    FAIL    a violation, an error, a crash or a timeout nobody expected, or the set-up did not
            reach what the case is meant to stress (the time-bin hierarchy)
    XPASS   an expected failure did not happen: a fix (or a changed set-up); update `expected`
Exit code 1 if any run is FAIL or XPASS. ``--no-tolerances`` records the budgets without enforcing
them, to re-measure the tolerances after a change.

Each run is a child process (multiprocessing "forkserver": the server never runs OpenMP, so its
forked children are safe even when the calling process has, and the modules are imported once),
so a segfault or a hang is reported as that run's status and the other runs go on.

The invariant checker is :class:`SuiteChecker` (built by ``_checker_class``), a thin subclass of
the core's InvariantChecker that records the budget every step and works around three things
reported to the core/scheme owners (see its docstring): the start-up energy offset with cooling,
the momentum test when the gas starts at rest, and the entropy schemes' floor (four, counting the
start-up check of the energy).

Energy tolerances are in units of each case's natural scale (``E0``: the initial total energy;
``E_inj``: the energy the Feedback section injects; ``E_cool``: the energy above the cooling floor
at the start); momentum tolerances relative to the gas's momentum scale (the larger of the largest
sum m|v| and the thermal sum m c_s). Both were measured with this suite (quick and full sizes,
three schemes, ``--no-tolerances``) and set 2-20x above the worst passing run (2x only for the
feedback events at full size); the measured values are in each case's ``why`` and in the report.
"""
from __future__ import annotations

import json
import math
import multiprocessing
import multiprocessing.connection
import os
import platform
import sys
import time
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CONFIGS = ROOT / "configs"
SIZES = ("quick", "full")
#: Relative allowance below the u floor for entropy-variable schemes (see SuiteChecker).
ENTROPY_FLOOR_TOLERANCE = 0.1


# -- the invariant checker ---------------------------------------------------------------------------

def _checker_class():
    """SuiteChecker, defined on first use so that importing this module stays light."""
    global SuiteChecker
    if "SuiteChecker" in globals():
        return SuiteChecker
    from sphcore.invariants import InvariantChecker

    class SuiteChecker(InvariantChecker):
        """The core's InvariantChecker plus a per-step record of the budget, with two work-arounds:

        * momentum relative to a momentum scale of the gas, the larger of the largest sum m|v| so
          far and the thermal sum m c_s at the start (not the current sum m|v|): for gas that starts
          at rest the core divides round-off by round-off (0.01-0.9 in a feedback run before the
          blast moves anything), so any tolerance below 1 would fail on noise.
        * floor_tolerance: schemes whose thermodynamic variable is the entropy apply the floor to
          A with the rhobar of the moment (ANARCHY-PE: at convert_quantities, before the start-up
          density rerun changes rhobar, and at the kicks), so u = A rhobar^(gamma-1)/(gamma-1) is
          below u_min next to hot gas: measured 1.1 per cent (cooling_multidt) and 4.6 per cent
          (feedback_cooling, beside the 1e4 K slab) at t = 0. The floor test allows 10 per cent for
          them; the smallest u/u_min is recorded and reported either way.
        """

        def __init__(self, energy_tolerance=None, momentum_tolerance=None, floor_tolerance=0.0,
                     energy_scale=None):
            super().__init__(None, None)
            self.energy_tolerance_scaled = energy_tolerance     # in units of energy_scale
            self.momentum_tol = momentum_tolerance
            self.floor_tolerance = floor_tolerance
            self.energy_scale = energy_scale                     # None: |E0|
            self.history = []
            self.mv_max = 0.0
            self.p_thermal = 0.0
            self.u_ratio_min = math.inf

        def start(self, sim):
            super().start(sim)
            p = sim.particles
            self.p_thermal = float(np.sum(p.m * np.sqrt(sim.gamma * (sim.gamma - 1.0) * np.maximum(p.u, 0.0))))
            if self.energy_scale is None:
                self.energy_scale = abs(self.E0)
            if self.energy_tolerance_scaled is not None and self.E0 != 0:
                self.energy_tolerance = self.energy_tolerance_scaled * self.energy_scale / abs(self.E0)

        def _bound(self, sim, bad, what):
            if what.startswith("u below the floor") and self.floor_tolerance > 0:
                bad = sim.particles.u < sim.core_params["u_min"] * (1.0 - self.floor_tolerance)
            super()._bound(sim, bad, what)

        def check(self, sim):
            p = sim.particles
            u_min = sim.core_params["u_min"]
            if u_min > 0:
                self.u_ratio_min = min(self.u_ratio_min, float(np.min(p.u)) / u_min)
            dP = None
            if self.E0 is not None:           # recorded first, so that the failing step is in it
                with np.errstate(all="ignore"):
                    E, P, mv = self.budget(sim)
                self.mv_max = max(self.mv_max, mv, self.p_thermal)
                dP = float(np.linalg.norm(P - self.P0) / self.mv_max) if self.mv_max > 0 else 0.0
                dE = (E - self.E0) / self.energy_scale if self.energy_scale else 0.0
                bins = p.time_bin
                self.history.append((sim.step, sim.timeline.time(sim.ti_current), dE, dP,
                                     int(bins.min()), int(bins.max())))
            super().check(sim)
            if dP is None:
                return
            external = any(e.section == "ExternalPotential" for e in sim.effects)
            if self.momentum_tol is not None and not external and dP > self.momentum_tol:
                self.fail(sim, f"total momentum changed by {dP:.3g} of the gas's momentum scale "
                               f"(tolerance {self.momentum_tol:g})", None)

    globals()["SuiteChecker"] = SuiteChecker
    return SuiteChecker


# -- initial conditions built here -------------------------------------------------------------------

def _ics(x, v, m, u, h, box, periodic, dim, source):
    from sphcore.initial_conditions import InitialConditions

    n = len(x)
    ic = InitialConditions(x=np.ascontiguousarray(x, dtype=float), v=np.ascontiguousarray(v, dtype=float),
                           m=np.broadcast_to(np.asarray(m, dtype=float), (n,)).copy(),
                           u=np.broadcast_to(np.asarray(u, dtype=float), (n,)).copy(),
                           h=np.broadcast_to(np.asarray(h, dtype=float), (n,)).copy(),
                           ids=np.arange(1, n + 1, dtype=np.int64), box_size=np.asarray(box, dtype=float),
                           periodic=np.asarray(periodic, dtype=bool), dim=dim, source=source)
    ic.validate()
    return ic


def sedov_point(resolution: int, contrast: float = 1e6, eta: float = 1.2348):
    """3D Sedov blast (configs/sedov_3d.yml's generator with n_inject = 1): E0 = 1 in the central
    particle, the background u raised from P0 = 1e-6 to u_hot / contrast (P = 6.8e-4 at
    resolution 16, 1.8e-2 at 48), so the energy per particle contrast is exactly ``contrast``."""
    from sphcore.problems import sedov_blast

    ic = sedov_blast.generate(3, eta=eta, resolution=resolution, n_inject=1)
    hot = ic.u == ic.u.max()
    ic.u[~hot] = ic.u[hot][0] / contrast
    ic.source = f"sedov_point (sedov_blast n_inject 1, resolution {resolution}, contrast {contrast:g})"
    return ic


def feedback_medium(resolution: int, T_background: float, *, slab_T: float | None = None,
                    eta: float = 1.2348):
    """The feedback_event generator's medium (0.1 m_H cm^-3, 1e6 M_sun particles, particle 1 at the
    box centre) at T_background [K] (mu = 0.5). With ``slab_T``, the particles with
    L/2 + 0.6 d < x < 3L/4 (d the mean spacing: the hot particle's first neighbours in +x and
    beyond) start at slab_T instead: the cooling region next to the event."""
    from sphcore.problems import feedback_event

    c = feedback_event.constants()
    ic = feedback_event.generate(3, eta=eta, resolution=resolution)
    ic.u[:] = T_background * c["u_per_K"]
    if slab_T is not None:
        L = ic.box_size[0]
        d = L / ic.n ** (1.0 / 3.0)
        slab = (ic.x[:, 0] > 0.5 * L + 0.6 * d) & (ic.x[:, 0] < 0.75 * L)
        ic.u[slab] = slab_T * c["u_per_K"]
    ic.source = (f"feedback medium (resolution {resolution}, {T_background:g} K"
                 + (f", slab at {slab_T:g} K" if slab_T else "") + ")")
    return ic


def blob_in_vacuum(n_background: int, radius: float, contrast: float = 1e4, u: float = 1.0,
                   eta: float = 1.2348):
    """A dense sphere in a periodic unit box of near-vacuum, equal-mass particles.

    Background: cubic lattice of n_background^3 points at rho_bg = 1 / contrast, minus any inside
    the sphere; blob: a cubic lattice (spacing ratio
    contrast^(1/3) = 21.5 for 1e4) cut to the sphere of ``radius`` at the centre, with enough
    points that rho_blob / rho_bg >= contrast. Same u everywhere (u = 1, c = 1.054): the blob's
    pressure is ``contrast`` times the background's and it expands into the near-vacuum.
    """
    x_bg = _lattice("cubic", n_background, 3)
    r_bg = np.linalg.norm(x_bg - 0.5, axis=1)
    x_bg = x_bg[r_bg > radius]
    volume = 4.0 / 3.0 * np.pi * radius ** 3
    rho_bg = 1.0 / contrast
    m = rho_bg * (1.0 - volume) / len(x_bg)
    wanted = math.ceil(contrast * len(x_bg) * volume / (1.0 - volume))
    spacing = (volume / wanted) ** (1.0 / 3.0)
    while True:
        k = int(math.ceil(radius / spacing)) + 1
        g = (np.arange(-k, k + 1) + 0.5) * spacing
        blob = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
        blob = blob[np.linalg.norm(blob, axis=1) < radius] + 0.5
        if len(blob) >= wanted:
            break
        spacing *= 0.995
    x = np.concatenate([blob, x_bg])
    rho = np.r_[np.full(len(blob), len(blob) * m / volume), np.full(len(x_bg), rho_bg)]
    h = eta * (m / rho) ** (1.0 / 3.0)
    ratio = (len(blob) * m / volume) / rho_bg
    return _ics(x, np.zeros((len(x), 3)), m, u, h, np.ones(3), np.ones(3, bool), 3,
                f"blob in vacuum ({len(blob)} + {len(x_bg)} particles, contrast {ratio:.4g})")


def _lattice(layout, n, dim, lo=None, hi=None):
    from sphcore.problems.lattices import lattice

    lo = np.zeros(dim) if lo is None else np.asarray(lo, float)
    hi = np.ones(dim) if hi is None else np.asarray(hi, float)
    counts = (n,) * dim if np.isscalar(n) else tuple(n)
    return lattice(layout, counts, lo, hi)


def void_expansion(resolution: int, eta: float = 1.2348):
    """A cube of gas at rest (BCC lattice of ``resolution`` points per side in [0, 1]^3, rho 1,
    u 1, c = 1.054) with open boundaries on every axis and nothing around it: it expands into the
    void, its outer particles leaving the nominal box at up to ~3c."""
    x = _lattice("bcc", resolution, 3)
    n = len(x)
    m = 1.0 / n
    return _ics(x, np.zeros((n, 3)), m, 1.0, eta * m ** (1.0 / 3.0), np.ones(3), np.zeros(3, bool), 3,
                f"void expansion (bcc {resolution}, open boundaries)")


def hot_spot(resolution: int, contrast: float = 1e8, eta: float = 1.2348):
    """2D periodic unit square, square lattice of resolution^2 points at rest, rho 1, u_bg = 1e-8
    except the particle nearest the centre at u_bg * contrast (= 1): a sound-speed contrast of
    contrast^(1/2) = 1e4, i.e. 13.3 time-bins between the hot particle and the far background."""
    x = _lattice("cubic", resolution, 2)
    n = len(x)
    u = np.full(n, 1e-8)
    u[np.argmin(np.linalg.norm(x[:, :2] - 0.5, axis=1))] = 1e-8 * contrast
    m = 1.0 / n
    return _ics(x, np.zeros((n, 3)), m, u, eta * m ** 0.5, np.array([1.0, 1.0, 1.0]),
                np.array([True, True, False]), 2, f"hot spot (2D, {n} particles, u contrast {contrast:g})")


def colliding_flows(resolution: int, width: int, mach: float = 30.0, eta: float = 1.2348):
    """Two cold streams meeting head-on at Mach ``mach`` each: a cubic lattice of resolution x width x
    width points with spacing 1/resolution (rho 1), v_x = +1 for x < 0.5 and -1 beyond, u such that
    c = 1/mach; open along x (the streams' outer ends move in with the flow), periodic along y and
    z. A shock pair leaves x = 0.5 at v/3 with rho = 4, u = 1/2 behind it (strong-shock limit)."""
    w = width / resolution
    x = _lattice("cubic", (resolution, width, width), 3, np.zeros(3), np.array([1.0, w, w]))
    n = len(x)
    v = np.zeros((n, 3))
    v[:, 0] = np.where(x[:, 0] < 0.5, 1.0, -1.0)
    c = 1.0 / mach
    gamma = 5.0 / 3.0
    u = c ** 2 / (gamma * (gamma - 1.0))
    m = w * w / n
    return _ics(x, v, m, u, eta * (m / 1.0) ** (1.0 / 3.0), np.array([1.0, w, w]),
                np.array([False, True, True]), 3,
                f"colliding flows (Mach {mach:g}, {resolution} x {width} x {width})")


# -- the cases ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Expect:
    """An expected failure: the run must stop with a message containing ``match`` (at the sizes
    listed in ``sizes``; at the others the case must pass)."""

    match: str
    reason: str
    sizes: tuple = SIZES


@dataclass
class Case:
    """One stability case.

    name        short name (file names, --cases)
    title       one line for the report
    scene       YAML scene under configs/
    overrides   size -> list of Section:key=value
    build       size -> InitialConditions, or None to use the scene's generator
    energy_scale  "E0", "E_inj", "E_cool" or "E_inj+E_cool" (what energy_tolerance is relative to)
    energy_tolerance  size -> tolerance (scheme name -> tolerance overrides in energy_per_scheme)
    momentum_tolerance  relative to the gas's momentum scale (SuiteChecker), None: not checked
    expected    scheme -> Expect
    min_bin_spread  the run must reach at least this many time-bins between its shortest and longest
                step (the case is about the hierarchy), else FAIL
    max_steps   size -> steps after which the run counts as finished (None: run to time_end)
    metrics     (sim, size) -> dict of case-specific numbers for the report (reported, not tested)
    why         the justification of the tolerances and expectations (goes into the report)
    """

    name: str
    title: str
    scene: str
    overrides: dict
    build: Callable | None = None
    energy_scale: str = "E0"
    energy_tolerance: dict = field(default_factory=dict)
    energy_per_scheme: dict = field(default_factory=dict)
    momentum_tolerance: float | None = 1e-12
    expected: dict = field(default_factory=dict)
    min_bin_spread: int = 0
    max_steps: dict = field(default_factory=dict)
    metrics: Callable | None = None
    why: str = ""


def _fields(sim):
    p = sim.particles
    return dict(x=p.x, v=p.v, rho=p.rho, P=p.P, u=p.u, h=p.h, m=p.m)


def _noh_metrics(sim, size):
    from sphcore.problems import noh

    m = noh.error_metrics(_fields(sim), sim.timeline.time(sim.ti_current), sim.gamma, dim=sim.particles.dim)
    return {k: m[k] for k in ("wall_heating_rho", "wall_heating_A", "plateau_density_ratio",
                              "preshock_heating", "shock_offset_h")}


def _sedov_metrics(sim, size):
    from sphcore.problems import sedov_blast

    t = sim.timeline.time(sim.ti_current)
    m = sedov_blast.error_metrics(_fields(sim), t, sim.gamma, dim=3)
    return {"r_shock": m["r_shock"], "r_shock_exact": m["r_shock_exact"], "L1_rho": m["L1_rho"]}


def _feedback_metrics(sim, size):
    from sphcore.problems import feedback_event

    p = sim.particles
    fb = next(e for e in sim.effects if e.section == "Feedback")
    s = sim.statistics()
    T = feedback_event.temperature(p.u, sim.gamma)
    out = {"events": len(fb.events), "E_inj": fb.injected,
           "E_kin_over_E_inj": s["E_kin"] / fb.injected if fb.injected else float("nan"),
           "T_max": float(T.max()), "h_max_over_h_min": float(p.h.max() / p.h.min())}
    if "E_rad" in s:
        out["E_rad_over_E_inj"] = s["E_rad"] / fb.injected if fb.injected else float("nan")
    return out


def _multidt_metrics(sim, size):
    from sphcore.problems import cooling_multidt

    ic = sim.scene.sections["InitialConditions"]
    m = cooling_multidt.error_metrics(_fields(sim), sim.timeline.time(sim.ti_current), sim.gamma, dim=3,
                                      E_rad=sim.statistics()["E_rad"], variant=ic["variant"],
                                      resolution=ic["resolution"], seed=ic["seed"])
    return {"accounting_error": m["accounting_error"], "kinetic_fraction": m["kinetic_fraction"]}


def _blob_metrics(sim, size):
    p = sim.particles
    return {"rho_max_over_rho_min": float(p.rho.max() / p.rho.min()),
            "h_max_over_h_min": float(p.h.max() / p.h.min())}


def _void_metrics(sim, size):
    p = sim.particles
    outside = np.any((p.x[:, :3] < 0) | (p.x[:, :3] > 1), axis=1)
    return {"fraction_outside_box": float(outside.mean()), "v_max": float(np.linalg.norm(p.v, axis=1).max()),
            "h_max_over_h_min": float(p.h.max() / p.h.min())}


def _vacuum_metrics(sim, size):
    from sphcore.problems import vacuum

    ic = sim.scene.sections["InitialConditions"]
    m = vacuum.error_metrics(_fields(sim), sim.timeline.time(sim.ti_current), sim.gamma, dim=sim.particles.dim,
                             resolution=ic["resolution"], layout=ic["layout"])
    return {k: m[k] for k in ("front_lag", "front_velocity", "front_velocity_exact", "L1_rho", "h_max")}


def _blast_waves_metrics(sim, size):
    from sphcore.problems import interacting_blast_waves

    m = interacting_blast_waves.error_metrics(_fields(sim), sim.timeline.time(sim.ti_current), sim.gamma)
    return {k: m[k] for k in ("rho_max", "x_rho_max", "L1rel_rho", "L1rel_P")}


def _colliding_metrics(sim, size):
    p = sim.particles
    t = sim.timeline.time(sim.ti_current)
    core = np.abs(p.x[:, 0] - 0.5) < 0.5 * t / 3.0
    return {"post_shock_rho": float(np.mean(p.rho[core])) if core.any() else float("nan"),
            "post_shock_u": float(np.mean(p.u[core])) if core.any() else float("nan"),
            "mach_initial": 1.0 / float(np.sqrt(sim.gamma * (sim.gamma - 1.0) * np.min(sim.ics.u)))}


_ANARCHY_BLAST = Expect(
    "total energy",
    "ANARCHY-PE does not conserve energy in point explosions: its dissipation is converted to dA/dt "
    "at fixed rhobar, while rhobar of every neighbour depends on A (weights A^(1/gamma)); the "
    "energy swings by +5 / -25 per cent within the first ten steps and ends 29 (quick) to 29-37 "
    "(resolution 48 / 32) per cent low here, 41 per cent in the 2D hot spot (23 per cent on the "
    "15-particle Sedov of tests/sphcore/test_individual_timesteps.py)")

_ANARCHY_INJECTION = Expect(
    "total energy",
    "pressure-entropy injection (schemes/anarchy_pe feedback_reset, 'known limitation'; spec "
    "feedback_event.md metric 1): A is set from u_new at the current rhobar, and at the next density "
    "pass the particle's own weight A^(1/gamma) has risen, so u(A, rhobar) is no longer u_new: "
    "right after the event the budget is 62-66 per cent of E_inj short (100 K and 1e4 K), 18-20 "
    "per cent of the total after the four repeated events, 60-87 per cent of E_inj + E_cool next "
    "to the cooling slab (quick and full sizes)")

#: ANARCHY-PE's energy tolerance in the shock cases (Noh, colliding flows, blob): its
#: pressure-entropy dissipation does not conserve energy exactly (see _ANARCHY_BLAST); measured
#: 2.3e-3 (Noh 2D quick) to 3.2e-2 (colliding flows full) of E0.
_ANARCHY_SHOCKS = {"quick": 0.1, "full": 0.1}

_INDIVIDUAL_STEPS = (
    "with individual time-steps an active particle's force on an inactive neighbour is only "
    "applied when the neighbour is active, so momentum is conserved to round-off only while the "
    "flow stays symmetric enough for those half-pair forces to cancel: ")


#: The vacuum case's energy tolerance in units of E0 (measured: see its `why`).
VACUUM_ENERGY_TOLERANCE = 5e-3
#: The interacting blast waves' energy tolerance in units of E0 (measured: see its `why`).
BLAST_WAVES_ENERGY_TOLERANCE = 1e-2


def build_cases() -> list[Case]:
    """The suite. Sizes: "quick" (test suite, about a second per run) and "full" (up to a few minutes
    per run on two cores). Measured numbers in the ``why`` texts: OMP_NUM_THREADS=1, this
    machine shared with other jobs; energy errors in the case's scale, momentum errors relative to
    the gas's momentum scale (SuiteChecker)."""
    return [
        Case("noh_2d", "Noh 2D: infinite-Mach implosion (wall heating reported, not failed)", "noh_2d.yml",
             {"quick": ["InitialConditions:resolution=32", "TimeIntegration:time_end=0.3",
                        "Statistics:delta_time=0.003", "Snapshots:delta_time=0.3"],
              "full": ["InitialConditions:resolution=128", "TimeIntegration:time_end=0.6",
                       "Statistics:delta_time=0.006", "Snapshots:delta_time=0.6"]},
             energy_tolerance={"quick": 5e-3, "full": 5e-3}, energy_per_scheme={"anarchy-pe": _ANARCHY_SHOCKS},
             momentum_tolerance=1e-6, metrics=_noh_metrics,
             why="No external force, and the dissipation moves kinetic to thermal energy pair by pair; "
                 "what is left is the time-integration error of the shock. Energy measured (quick / "
                 "full): SPHENIX 4.7e-4 / 4.0e-4, traditional 1.2e-4 / 6.5e-4, ANARCHY-PE 2.3e-3 / "
                 "1.7e-2 of E0 (tolerance 5e-3, ANARCHY-PE 0.1). Momentum: " + _INDIVIDUAL_STEPS +
                 "3.8e-16 (quick), 2.0e-14 to 4.0e-10 (full, traditional largest); tolerance 1e-6. "
                 "Wall heating (rho near the centre / rho_post, from sphcore.problems.noh) is in the "
                 "metrics: 0.72 (SPHENIX), 0.86 (traditional), 0.80 (ANARCHY-PE) at full size."),
        Case("noh_3d", "Noh 3D: infinite-Mach implosion (wall heating reported, not failed)", "noh_3d.yml",
             {"quick": ["InitialConditions:resolution=16", "TimeIntegration:time_end=0.3",
                        "Statistics:delta_time=0.003", "Snapshots:delta_time=0.3"],
              "full": ["InitialConditions:resolution=48", "TimeIntegration:time_end=0.6",
                       "Statistics:delta_time=0.006", "Snapshots:delta_time=0.6"]},
             energy_tolerance={"quick": 5e-3, "full": 5e-3}, energy_per_scheme={"anarchy-pe": _ANARCHY_SHOCKS},
             momentum_tolerance=1e-4, metrics=_noh_metrics,
             why="As Noh 2D. Energy measured (quick / full): SPHENIX 1.6e-4 / 1.5e-4, traditional "
                 "4.1e-5 / 9.8e-5, ANARCHY-PE 1.9e-3 / 2.7e-3 of E0 (tolerance 5e-3, ANARCHY-PE 0.1). "
                 "Momentum: " + _INDIVIDUAL_STEPS + "7.7e-16 (quick); at full size the post-shock "
                 "noise breaks the symmetry and it reaches 4.5e-7 (traditional) to 4.3e-6 (ANARCHY-PE) "
                 "(1.3e-5 at resolution 32), while the SPHENIX resolution-32 run with "
                 "TimeIntegration:global_timestep=1 stays at 1.3e-15; tolerance 1e-4. At 27648 "
                 "particles the post-shock plateau holds a few particles only: the wall-heating "
                 "numbers are a report, not a result."),
        Case("sedov_point_3d", "Sedov 3D: E0 = 1 in one particle, energy contrast 1e6 over the background",
             "sedov_3d.yml",
             {"quick": ["InitialConditions:resolution=16", "InitialConditions:n_inject=1",
                        "Snapshots:delta_time=0.05", "Statistics:delta_time=5e-4"],
              "full": ["InitialConditions:resolution=48", "InitialConditions:n_inject=1",
                       "Snapshots:delta_time=0.05", "Statistics:delta_time=5e-4"]},
             build=lambda size: sedov_point(16 if size == "quick" else 48),
             energy_tolerance={"quick": 1e-2, "full": 1e-2}, momentum_tolerance=1e-10,
             expected={"anarchy-pe": _ANARCHY_BLAST}, metrics=_sedov_metrics,
             why="Energy: the time-integration error of the first steps of a point explosion, with "
                 "the limiter; measured (quick / full) SPHENIX 3.6e-3 / 3.1e-3, traditional 1.2e-3 / "
                 "9.7e-4 of E0 (tolerance 1e-2). Momentum: the blast is symmetric about its "
                 "particle, 5e-16 (quick) to 1.4e-14 (full); tolerance 1e-10. The time-steps are "
                 "capped by dt_max = 1e-2, so the hierarchy is 4 (quick) to 8 (full) bins; the "
                 "timestep_hierarchy_2d case has the deep one."),
    ] + _feedback_cases() + [
        Case("cooling_multidt", "Strong cooling on short steps beside long-step neighbours "
             "(spec cooling_multidt.md part 2, variant single: u 100 in u 1 gas, cooled in ~1e-3)",
             "cooling_multidt_3d.yml",
             {"quick": ["InitialConditions:resolution=16", "Snapshots:delta_time=0.1", "Statistics:delta_time=1e-3"],
              "full": ["InitialConditions:resolution=32", "Snapshots:delta_time=0.1", "Statistics:delta_time=1e-3"]},
             energy_scale="E_cool", energy_tolerance={"quick": 3e-2, "full": 3e-2}, momentum_tolerance=1e-12,
             expected={"anarchy-pe": Expect("total energy", "spec cooling_multidt.md: the inactive "
                       "neighbours' smoothed pressure keeps the cooled particle's energy (x2.95 for a "
                       "100x neighbour), so they are kicked by the wrong pressure; the budget error "
                       "reaches 0.12 (quick) and 0.13 (full) of the radiated energy, the spec's 'of "
                       "the order of E_radiated'")},
             metrics=_multidt_metrics,
             why="E_cool = sum m (u - u_floor) at the start = the energy the hot particle radiates "
                 "(99 m). Budget error measured (quick / full): SPHENIX 2.0e-3 / 9.5e-3, traditional "
                 "2.0e-3 / 9.3e-3, ANARCHY-PE 0.12 / 0.13 of E_cool (the problem module's independent "
                 "accounting_error agrees to 3 digits); tolerance 3e-2, 3x above the passing schemes "
                 "and 4x below ANARCHY-PE's largest error (it stops when it first crosses 3e-2). At full size the density-based schemes' 9e-3 is the "
                 "hot particle's own expansion (1e-4 of E0), not cooling. Momentum: 2.6e-18, "
                 "tolerance 1e-12."),
        Case("blob_vacuum_3d", "Dense blob in a near-vacuum (density contrast 1e4, equal masses, same u: "
             "the blob's pressure is 1e4 times the background's and it expands)", "check_hydro.yml",
             {"quick": ["TimeIntegration:time_end=0.06", "Statistics:delta_time=6e-4", "Snapshots:delta_time=0.06"],
              "full": ["TimeIntegration:time_end=0.15", "Statistics:delta_time=1.5e-3", "Snapshots:delta_time=0.15"]},
             build=lambda size: blob_in_vacuum(6, 0.04) if size == "quick" else blob_in_vacuum(8, 0.06),
             energy_tolerance={"quick": 1e-2, "full": 1e-2}, energy_per_scheme={"anarchy-pe": _ANARCHY_SHOCKS},
             momentum_tolerance=1e-10, metrics=_blob_metrics,
             why="Energy measured (quick / full): SPHENIX 1.9e-3 / 7.7e-4, traditional 1.7e-3 / 5.7e-4, "
                 "ANARCHY-PE 7.0e-3 / 3.4e-3 of E0 (tolerance 1e-2, ANARCHY-PE 0.1). Momentum: "
                 "symmetric, 3e-16 / 9e-16; tolerance 1e-10. h spans a factor 5-10 (metrics)."),
        Case("void_open_3d", "Gas cube leaving into a void, open boundaries (InitialConditions:periodic 0)",
             "check_hydro.yml",
             {"quick": ["InitialConditions:periodic=0", "TimeIntegration:time_end=0.2",
                        "Statistics:delta_time=2e-3", "Snapshots:delta_time=0.2"],
              "full": ["InitialConditions:periodic=0", "TimeIntegration:time_end=0.5",
                       "Statistics:delta_time=5e-3", "Snapshots:delta_time=0.5"]},
             build=lambda size: void_expansion(12 if size == "quick" else 32),
             energy_tolerance={"quick": 1e-2, "full": 1e-2}, momentum_tolerance=1e-10, metrics=_void_metrics,
             why="No force from outside. Energy measured (quick / full): 1.2e-4 / 4.9e-4 (all "
                 "schemes within 1.5x), tolerance 1e-2; momentum 1e-16 / 2.6e-16, tolerance 1e-10. "
                 "42 (quick) and 68 (full) per cent of the particles end outside the initial cube."),
        Case("vacuum_2d", "Gas slab expanding into vacuum (2D glass; the front moves out at 3 c0, "
             "h grows sevenfold at the edge)", "vacuum_2d.yml",
             {"quick": ["InitialConditions:resolution=64", "Statistics:delta_time=1e-3", "Snapshots:delta_time=0.1"],
              "full": ["InitialConditions:resolution=256", "Statistics:delta_time=1e-3", "Snapshots:delta_time=0.1"]},
             energy_tolerance={"quick": VACUUM_ENERGY_TOLERANCE, "full": VACUUM_ENERGY_TOLERANCE},
             momentum_tolerance=5e-4, metrics=_vacuum_metrics,
             why="The hard case of every galaxy simulation's edges: the outer particles' kernels are "
                 "half empty and their h grows from 0.0095 to 0.05 (full). No external force. Energy "
                 "measured (quick / full): SPHENIX 2.0e-4 / 9.1e-5, traditional 2.0e-4 / 5.8e-5, "
                 "ANARCHY-PE 6.7e-4 / 1.7e-4 of E0 (tolerance 5e-3). Momentum: the glass is not "
                 "symmetric and with individual steps the half-pair forces do not cancel: 3.4e-5 to "
                 "4.4e-5 (quick), 1.3e-5 to 1.8e-5 (full); tolerance 5e-4. The front layer ends 0.007 "
                 "(quick) / 0.009 (full) ahead of its exact Lagrangian position, at 2.02 / 2.63 against "
                 "the exact 1.95 / 2.51 (metrics; sphcore.problems.vacuum)."),
        Case("interacting_blast_waves_1d", "Interacting blast waves (Woodward & Colella 1984): pressure "
             "jumps of 1e5 and 1e4, two blasts reflected by mirror walls and colliding", "interacting_blast_waves_1d.yml",
             {"quick": ["InitialConditions:resolution=50", "Statistics:delta_time=3.8e-4", "Snapshots:delta_time=0.038"],
              "full": ["InitialConditions:resolution=800", "Statistics:delta_time=3.8e-4", "Snapshots:delta_time=0.038"]},
             energy_tolerance={"quick": BLAST_WAVES_ENERGY_TOLERANCE, "full": BLAST_WAVES_ENERGY_TOLERANCE},
             energy_per_scheme={"anarchy-pe": _ANARCHY_SHOCKS}, momentum_tolerance=1e-4,
             metrics=_blast_waves_metrics,
             why="Mirror walls let no energy through. Energy measured (quick / full): SPHENIX 3.8e-4 / "
                 "3.3e-4, traditional 1.8e-3 / 3.5e-3, ANARCHY-PE 2.4e-2 / 1.6e-2 of E0 (tolerance "
                 "1e-2, ANARCHY-PE 0.1 as in the other shock cases). Momentum: zero by the mirror "
                 "symmetry, which round-off breaks as the blasts collide: 3e-15 to 9e-14 (quick), "
                 "4e-13 to 1.6e-6 (full); tolerance 1e-4. Full size is the scene's resolution 800: "
                 "relative L1 of rho against the stored reference 0.012 (SPHENIX), 0.023 "
                 "(traditional), 0.066 (ANARCHY-PE, whose contacts overshoot to rho 8.1 against 6.5); "
                 "14 636 to 36 166 steps."),
        Case("timestep_hierarchy_2d", "Time-step hierarchy of 2^12 and more: one particle 1e8 times "
             "hotter than the background (sound-speed contrast 1e4, 13.3 bins)", "check_hydro.yml",
             {size: ["TimeIntegration:time_end=64", "TimeIntegration:dt_max=64",
                     "Statistics:delta_time=0.01", "Snapshots:delta_time=64"] for size in SIZES},
             build=lambda size: hot_spot(32 if size == "quick" else 64),
             energy_tolerance={"quick": 1e-2, "full": 1e-2}, momentum_tolerance=1e-3, min_bin_spread=12,
             max_steps={"quick": 150, "full": 1500}, expected={"anarchy-pe": _ANARCHY_BLAST},
             why="dt_max = time_end = 64 leaves the far background on steps of up to 64, 2^14 hot "
                 "steps; the run counts as finished after 150 (quick) or 1500 (full) steps (traditional "
                 "is then at t = 24.7 at full size, while SPHENIX reaches t = 64 in 1449 "
                 "steps), so the case is mostly the limiter waking particles from the top of a 14-bin "
                 "hierarchy as the blast reaches them. The run FAILs "
                 "unless >= 12 bins are seen (measured 14). Energy (a 2D point explosion) measured "
                 "(quick / full): SPHENIX 2.5e-3 / 2.5e-3, traditional 1.8e-3 / 1.8e-3 of E0, "
                 "tolerance 1e-2. Momentum: the hot particle is one of the four nearest the centre "
                 "of an even lattice, so the blast is not symmetric: 4.8e-15 (quick), 4e-5 to 1.3e-4 "
                 "(full) with individual steps; tolerance 1e-3."),
        Case("colliding_flows_mach30", "Colliding flows at Mach 30 (each stream), open along the "
             "collision axis, periodic across", "check_hydro.yml",
             {"quick": ["TimeIntegration:time_end=0.2", "Statistics:delta_time=2e-3", "Snapshots:delta_time=0.2"],
              "full": ["TimeIntegration:time_end=0.3", "Statistics:delta_time=3e-3", "Snapshots:delta_time=0.3"]},
             build=lambda size: colliding_flows(32, 6) if size == "quick" else colliding_flows(96, 8),
             energy_tolerance={"quick": 1e-2, "full": 1e-2}, energy_per_scheme={"anarchy-pe": _ANARCHY_SHOCKS},
             momentum_tolerance=1e-8, metrics=_colliding_metrics,
             why="Planar Noh problem (post-shock rho 4, u 1/2 in the strong-shock limit; 2.7-3.4 at "
                 "these resolutions, see metrics). Energy measured (quick / full): SPHENIX 2.2e-3 / "
                 "2.0e-3, traditional 6.6e-4 / 5.9e-4, ANARCHY-PE 1.7e-2 / 3.2e-2 of E0 (tolerance "
                 "1e-2, ANARCHY-PE 0.1). Momentum: symmetric, up to 1.5e-12 (ANARCHY-PE full); "
                 "tolerance 1e-8."),
    ]


def _feedback_overrides(size: str, T_background: float, extra=(), t_end=None) -> list:
    res, t_default = (16, 2e-5) if size == "quick" else (32, 1e-4)
    t_end = t_end or t_default
    return [f"InitialConditions:resolution={res}", f"Feedback:delta_T={10 ** 7.5 - T_background!r}",
            f"TimeIntegration:time_end={t_end!r}", f"Snapshots:delta_time={t_end!r}",
            f"Statistics:delta_time={t_end / 100!r}", *extra]


def _repeated_extra(size: str) -> list:
    from sphcore.problems import feedback_event

    half = 0.5 * feedback_event.box_side(16 if size == "quick" else 32)
    gap = 2e-6 if size == "quick" else 1e-5
    return ["Feedback:particle_ids=''", "Feedback:number_of_particles=1", "Feedback:number_of_events=4",
            f"Feedback:delta_time={gap!r}", *(f"Feedback:position_{c}={half!r}" for c in "xyz")]


_FEEDBACK_SYNC = (
    "The budget error is the time integration of the event's first steps: 1.38e-2 of E_inj at quick "
    "size whether the event fires at t = 0, 1e-8 or 1e-6 (SPHENIX), against 1.35e-3 for the same "
    "particle hot in the initial conditions: the heated particle and its neighbours start the step "
    "after the injection with the accelerations and du/dt computed before it (SWIFT's order: "
    "feedback after the force loop), so ~90 per cent of it comes with the injection path.")


def _feedback_cases() -> list:
    res = {"quick": 16, "full": 32}
    out = []
    for T, measured in ((100.0, "SPHENIX 1.38e-2 / 2.33e-2, traditional 1.35e-2 / 2.12e-2"),
                        (1e4, "SPHENIX 1.38e-2 / 2.40e-2, traditional 1.35e-2 / 2.18e-2")):
        out.append(Case(
            f"feedback_{T:g}K", f"Feedback event: one particle heated to 10^7.5 K in gas at {T:g} K and "
            "0.1 m_H cm^-3 (no cooling; 19.6 Myr quick, 97.8 Myr full)", "check_feedback_3d.yml",
            {size: _feedback_overrides(size, T) for size in SIZES},
            build=(lambda T: lambda size: feedback_medium(res[size], T))(T),
            energy_scale="E_inj", energy_tolerance={"quick": 5e-2, "full": 5e-2}, momentum_tolerance=1e-10,
            metrics=_feedback_metrics, expected={"anarchy-pe": _ANARCHY_INJECTION},
            why=f"E_inj = m delta_u of the event. Energy measured (quick / full): {measured} of E_inj; "
                "tolerance 5e-2 (2x above the full runs). " + _FEEDBACK_SYNC + " Momentum: "
                "symmetric, <= 2.4e-15; tolerance 1e-10."))
    out.append(Case(
        "feedback_repeated", "Repeated feedback events in the same region: 4 events, each heating the "
        "particle nearest the box centre by 10^7.5 K, in gas at 3187.5 K (no cooling)",
        "check_feedback_3d.yml",
        {size: _feedback_overrides(size, 3187.5, _repeated_extra(size), 8e-6 if size == "quick" else 5e-5)
         for size in SIZES},
        build=lambda size: feedback_medium(res[size], 3187.5),
        energy_scale="E_inj", energy_tolerance={"quick": 5e-2, "full": 5e-2}, momentum_tolerance=1e-10,
        metrics=_feedback_metrics, expected={"anarchy-pe": _ANARCHY_INJECTION},
        why="Events 2 Myr (quick) / 9.8 Myr (full) apart; the run ends (7.8 / 48.9 Myr) before the "
            "bubble reaches the box's half side, where the central particle's h would hit h_max. E_inj = "
            "the four events' total. Energy measured (quick / full): SPHENIX 3.9e-3 / 5.8e-3, "
            "traditional 4.3e-3 / 5.3e-3 of E_inj; tolerance 5e-2. Momentum <= 7e-16; tolerance 1e-10."))
    out.append(Case(
        "feedback_cooling", "Feedback event next to a cooling region: 10^7.5 K event in 100 K gas "
        "(the cooling floor) beside a slab at 10^4 K that cools in ~0.03 Myr (Lambda cooling); "
        "2 Myr quick, 9.8 Myr full",
        "check_feedback_cooling_3d.yml",
        {size: _feedback_overrides(size, 100.0, t_end=2e-6 if size == "quick" else 1e-5) for size in SIZES},
        build=lambda size: feedback_medium(res[size], 100.0, slab_T=1e4),
        energy_scale="E_inj+E_cool", energy_tolerance={"quick": 5e-3, "full": 5e-2}, momentum_tolerance=5e-3,
        metrics=_feedback_metrics,
        expected={"anarchy-pe": _ANARCHY_INJECTION},
        why="Scale: E_inj plus what the slab can radiate at the start (0.06 E_inj quick, 0.56 full). "
            "Energy measured (quick / full): SPHENIX 8.8e-4 / 1.81e-2, traditional 8.8e-4 / 1.83e-2; "
            "tolerance 5e-3 / 5e-2. At full size the error is the floor itself: the slab, 100x "
            "overpressured, expands while it cools, and the floor keeps its u where the expansion "
            "would lower it, so the budget gains +1.65e-2 of the scale within the first 5 steps "
            "(E_rad then exceeds the slab's E_cool by as much) and stays there; at quick size the "
            "slab is 10x lighter relative to E_inj. (Before the core's commit 64a945b, whose "
            "Cooling.on_kick counts the kick's hydro du/dt in the room above the floor, the quick "
            "budget was -9.2e-3 / -6.7e-3.) Momentum: the slab makes the flow one-sided, so the "
            "individual steps show: 7.3e-4 (quick) and 9e-5 (full), against 2.7e-16 for the quick "
            "traditional run with TimeIntegration:global_timestep=1; tolerance 5e-3. SPHENIX and traditional run "
            "15800 steps (80-90 s) at full size: the shocked shell cools on 1e-10 steps."))
    return out


CASES_BY_NAME = None


def cases() -> dict:
    global CASES_BY_NAME
    if CASES_BY_NAME is None:
        CASES_BY_NAME = {c.name: c for c in build_cases()}
    return CASES_BY_NAME


# -- one run (in a child process) --------------------------------------------------------------------

def _energy_scale(case: Case, sim) -> float | None:
    """The case's energy unit for this run (None: |E0|, fixed when the checker starts)."""
    if case.energy_scale == "E0":
        return None
    total = 0.0
    if "E_inj" in case.energy_scale:
        fb = next(e for e in sim.effects if e.section == "Feedback")
        n_targets = len(fb.ids) if fb.ids.size else fb.params["number_of_particles"]
        total += len(fb.times) * n_targets * float(np.mean(sim.particles.m)) * fb.delta_u
    if "E_cool" in case.energy_scale:
        floor = sim.core_params["u_min"]
        p = sim.particles
        total += float(np.sum(p.m * np.maximum(p.u - floor, 0.0)))
    return total


def energy_tolerance_for(case: Case, scheme: str, size: str) -> float | None:
    per = case.energy_per_scheme.get(scheme, {})
    if size in per:
        return per[size]
    return case.energy_tolerance.get(size)


def run_one(case_name: str, scheme: str, size: str, run_dir: str, threads: int | None,
            enforce: bool = True) -> dict:
    """Run one case x scheme in check mode; returns (and writes to run_dir/result.json) its record.
    enforce=False records the energy and momentum budgets without stopping on them (measuring)."""
    from sphcore.config import ConfigWarning
    from sphcore.invariants import InvariantViolation
    from sphcore.scenes import load
    from sphcore.simulation import Simulation

    if threads:
        from sphcore.openmp import set_num_threads
        set_num_threads(threads)
    case = cases()[case_name]
    out = Path(run_dir)
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("crash_*"):
        old.unlink()
    record = {"case": case_name, "scheme": scheme, "size": size, "run_dir": str(out)}
    t_start = time.perf_counter()
    t_run = None
    sim = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConfigWarning)
            scene = load(CONFIGS / case.scene, case.overrides[size], scheme=scheme)
        ics = case.build(size) if case.build is not None else None
        sim = Simulation(scene, out, overwrite=True, progress=False, ics=ics)
        floor_tol = ENTROPY_FLOOR_TOLERANCE if sim.scheme.thermodynamic_variable == "A" else 0.0
        e_tol, p_tol = energy_tolerance_for(case, scheme, size), case.momentum_tolerance
        checker = _checker_class()(e_tol if enforce else None, p_tol if enforce else None,
                                   floor_tol, _energy_scale(case, sim))
        sim.invariants = checker
        record.update(n_particles=sim.particles.n, dim=sim.particles.dim, time_end=sim.timeline.time_end,
                      ics=sim.ics.source, floor_tolerance=floor_tol)
        t_run = time.perf_counter()
        max_steps = case.max_steps.get(size)
        summary = sim.run(max_steps=max_steps)
        record.update(outcome="finished", message="", steps=summary["steps"], updates=summary["updates"],
                      max_steps=max_steps)
    except InvariantViolation as exc:
        record.update(outcome="violation", message=str(exc))
    except Exception as exc:            # any other stop: an error of the run (or of the set-up)
        record.update(outcome="error", message=f"{type(exc).__name__}: {exc}",
                      traceback=traceback.format_exc(limit=8))
    record["wall_time"] = time.perf_counter() - (t_run if t_run is not None else t_start)
    record["total_time"] = time.perf_counter() - t_start
    if sim is not None and sim.invariants is not None:
        ch = sim.invariants
        h = np.array(ch.history, dtype=float).reshape(-1, 6)
        np.savetxt(out / "history.txt", h, header="step time dE/energy_scale dP/momentum_scale min_bin max_bin")
        record.update(
            steps=sim.step, updates=sim.updates, time=sim.timeline.time(sim.ti_current),
            energy_scale=ch.energy_scale, energy_scale_kind=case.energy_scale,
            energy_tolerance=energy_tolerance_for(case, scheme, size), momentum_tolerance=case.momentum_tolerance,
            enforced=enforce,
            energy_error_max=float(np.max(np.abs(h[:, 2]))) if len(h) else None,
            energy_error_end=float(h[-1, 2]) if len(h) else None,
            momentum_error_max=float(np.max(h[:, 3])) if len(h) else None,
            bin_spread_max=int(np.max(h[:, 5] - h[:, 4])) if len(h) else None,
            u_over_floor_min=ch.u_ratio_min if math.isfinite(ch.u_ratio_min) else None,
            limited=sim.limited, synchronised=sim.synchronised,
            injected=float(sum(getattr(e, "injected", 0.0) for e in sim.effects)),
            events=[ev for e in sim.effects for ev in getattr(e, "events", [])])
        if case.metrics is not None and sim.step > 0:
            try:
                record["metrics"] = {k: float(v) for k, v in case.metrics(sim, size).items()}
            except Exception as exc:
                record["metrics_error"] = f"{type(exc).__name__}: {exc}"
    (out / "result.json").write_text(json.dumps(record, indent=1, default=_json_default))
    return record


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    return str(obj)


def _child(case_name, scheme, size, run_dir, threads, enforce):
    """Child process body (the parent reads result.json; no result.json means a crash)."""
    try:
        run_one(case_name, scheme, size, run_dir, threads, enforce)
    except BaseException:            # noqa: BLE001 - reported by the parent as a crash
        traceback.print_exc()
        raise


# -- status ------------------------------------------------------------------------------------------

def classify(case: Case, record: dict) -> tuple[str, str]:
    """(status, detail) of a run record: pass, xfail, FAIL or XPASS (see the module docstring)."""
    expect = case.expected.get(record["scheme"])
    if expect is not None and record.get("size") not in expect.sizes:
        expect = None
    outcome = record.get("outcome")
    message = record.get("message", "")
    if outcome == "finished":
        short = (record.get("bin_spread_max") or 0) < case.min_bin_spread
        if short:
            return "FAIL", (f"set-up reached only {record.get('bin_spread_max')} time-bins "
                            f"(the case needs >= {case.min_bin_spread})")
        if expect is not None:
            return "XPASS", f"expected to stop ({expect.match}) but finished: {expect.reason}"
        return "pass", ""
    if expect is not None and outcome == "violation" and expect.match in message:
        return "xfail", f"{_first_clause(message)} -- expected: {expect.reason}"
    return "FAIL", message or outcome or "no result"


def _first_clause(message: str) -> str:
    return message.split("; diagnostics in")[0]


# -- the campaign ------------------------------------------------------------------------------------

def _context():
    ctx = multiprocessing.get_context("forkserver")
    from sphcore.scheme import registry

    modules = ["drivers.check", "sphcore.simulation"] + [s.module for s in registry().values()]
    ctx.set_forkserver_preload(modules)
    return ctx


def run_campaign(case_names, schemes, size, output_dir: Path, *, jobs=1, threads=None, timeout=None,
                 enforce=True, log=print) -> list[dict]:
    """Run every case x scheme in child processes (``jobs`` at a time); returns the records."""
    ctx = _context()
    todo = [(c, s) for c in case_names for s in schemes]
    running = {}
    records = {}
    while todo or running:
        while todo and len(running) < max(1, jobs):
            c, s = todo.pop(0)
            run_dir = output_dir / "runs" / c / s
            run_dir.mkdir(parents=True, exist_ok=True)
            result = run_dir / "result.json"
            if result.exists():
                result.unlink()
            proc = ctx.Process(target=_child, args=(c, s, size, str(run_dir), threads, enforce), daemon=True)
            proc.start()
            running[proc.sentinel] = (proc, c, s, run_dir, time.perf_counter())
        wait = 1.0
        if timeout is not None:
            earliest = min(t0 for (_, _, _, _, t0) in running.values()) + timeout
            wait = min(wait, max(0.01, earliest - time.perf_counter()))
        ready = multiprocessing.connection.wait(list(running), timeout=wait)
        now = time.perf_counter()
        for key in list(running):
            proc, c, s, run_dir, t0 = running[key]
            late = timeout is not None and now - t0 > timeout
            if key not in ready and not late:
                continue
            if late and proc.is_alive():
                proc.kill()
            proc.join()
            del running[key]
            result = run_dir / "result.json"
            if result.exists():
                rec = json.loads(result.read_text())
            else:
                why = (f"timeout after {timeout:g} s" if late else
                       f"crashed (exit code {proc.exitcode}"
                       + (f", signal {-proc.exitcode}" if proc.exitcode and proc.exitcode < 0 else "") + ")")
                rec = {"case": c, "scheme": s, "size": size, "run_dir": str(run_dir),
                       "outcome": "timeout" if late else "crash", "message": why, "wall_time": now - t0}
            rec["status"], rec["detail"] = classify(cases()[c], rec)
            records[(c, s)] = rec
            log(f"sph check: {c} / {s}: {rec['status']} ({rec.get('wall_time', 0.0):.1f} s)"
                + (f" - {rec['detail'][:200]}" if rec["status"] != "pass" else ""))
    return [records[(c, s)] for c in case_names for s in schemes]


# -- report ------------------------------------------------------------------------------------------

def _fmt(x, spec=".2g"):
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, spec)


def _history(record: dict):
    """The checker's per-step record of a run (history.txt): columns step, time, dE/energy scale,
    dP/momentum scale, min bin, max bin; None if the run wrote none."""
    path = Path(record["run_dir"]) / "history.txt"
    if not path.exists():
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)       # empty: the run stopped at its first check
        h = np.loadtxt(path, ndmin=2)
    return h if h.size else None


def plot_case(case: Case, records: list[dict], path: Path) -> bool:
    """energy_<case>.png: |energy budget error| and momentum error against time (log-log, every step,
    the checker's own numbers: statistics.txt has too few lines for the runs that stop within
    their first steps), one colour per scheme, its tolerance dotted, a cross where a run stopped."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4), layout="constrained")
    ax_e, ax_p = fig.subplots(1, 2)
    drawn = False
    for k, rec in enumerate(records):
        h = _history(rec)
        if h is None:
            continue
        h = h[h[:, 1] > 0]
        if not len(h):
            continue
        colour = f"C{k}"
        label = f"{rec['scheme']} ({rec['status']})"
        ax_e.plot(h[:, 1], np.maximum(np.abs(h[:, 2]), 1e-18), "-", color=colour, label=label)
        ax_p.plot(h[:, 1], np.maximum(h[:, 3], 1e-20), "-", color=colour, label=label)
        if rec.get("outcome") != "finished":
            ax_e.plot(h[-1, 1], max(abs(h[-1, 2]), 1e-18), "x", color=colour, ms=8)
            ax_p.plot(h[-1, 1], max(h[-1, 3], 1e-20), "x", color=colour, ms=8)
        for ax, tol in ((ax_e, rec.get("energy_tolerance")), (ax_p, rec.get("momentum_tolerance"))):
            if tol:
                ax.axhline(tol, color=colour, ls=":", lw=0.8)
        drawn = True
    if not drawn:
        return False
    unit = records[0].get("energy_scale_kind", "E0")
    ax_e.set(xscale="log", yscale="log", xlabel="t", ylabel=f"|E(t) - E(0)| / {unit}",
             title="energy budget (dotted: tolerance, x: stopped)")
    ax_p.set(xscale="log", yscale="log", xlabel="t", ylabel="|P(t) - P(0)| / momentum scale",
             title="momentum")
    ax_e.legend(fontsize="small")
    fig.suptitle(f"{case.name} ({records[0].get('size', '')})")
    fig.savefig(path, dpi=110)
    return True


def write_report(records, output_dir: Path, *, size, schemes, settings) -> dict:
    """check.md, check.json and the plots; returns the summary counts."""
    by_case = {}
    for rec in records:
        by_case.setdefault(rec["case"], []).append(rec)
    counts = {}
    for rec in records:
        counts[rec["status"]] = counts.get(rec["status"], 0) + 1
    plots = {}
    for name, recs in by_case.items():
        png = output_dir / f"energy_{name}.png"
        try:
            if plot_case(cases()[name], recs, png):
                plots[name] = png.name
        except Exception as exc:       # a plot must not hide the table
            print(f"sph check: warning: plot of {name} failed: {exc}", file=sys.stderr)
    lines = [f"# sph check ({size})", "",
             f"{settings['date']}; schemes {', '.join(schemes)}; threads {settings['threads']}; "
             f"jobs {settings['jobs']}; {settings['cpus']} CPU(s) on {settings['host']}; "
             f"total {settings['total_time']:.1f} s."
             + ("" if settings.get("budgets_enforced", True) else
                " **Measuring (--no-tolerances): the energy and momentum budgets were recorded, not "
                "enforced.**"), "",
             "Status counts: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())) + ".", "",
             "Energy error: max over the run of |E(t) - E(0)| in units of the case's scale (E0 the "
             "initial energy, E_inj the injected, E_cool the energy above the cooling floor), with "
             "E = E_kin + E_int + E_rad - E_injected; momentum error: max |P(t) - P(0)| over the gas's momentum "
             "scale (the larger of the largest sum m|v| and the initial sum m c_s); "
             "bins: largest spread between the shortest and longest time-bin in one step; wall: "
             "wall-clock time of the run (sim.run(): start-up, check mode and outputs included; "
             "building the initial conditions excluded).", "",
             "| case | scheme | status | finished | N | steps | wall [s] | energy err / tol | momentum err / tol | bins | detail |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for rec in records:
        budget = rec.get("max_steps")
        at_budget = budget and (rec.get("steps") or 0) >= budget
        fin = ((f"yes (t = {rec['time']:.3g}" + (f", step budget {budget}" if at_budget else "") + ")")
               if rec.get("outcome") == "finished"
               else f"no (t = {_fmt(rec.get('time'), '.3g')} of {_fmt(rec.get('time_end'), '.3g')})")
        e = f"{_fmt(rec.get('energy_error_max'))} / {_fmt(rec.get('energy_tolerance'))} {rec.get('energy_scale_kind', '')}"
        p = f"{_fmt(rec.get('momentum_error_max'))} / {_fmt(rec.get('momentum_tolerance'))}"
        detail = (rec.get("detail") or "").replace("|", "/").replace("\n", " ")
        if len(detail) > 300:
            detail = detail[:297] + "..."
        lines.append(f"| {rec['case']} | {rec['scheme']} | {rec['status']} | {fin} | {rec.get('n_particles', '-')} | "
                     f"{rec.get('steps', '-')} | {_fmt(rec.get('wall_time'), '.1f')} | {e} | {p} | "
                     f"{rec.get('bin_spread_max', '-')} | {detail} |")
    lines.append("")
    for name, recs in by_case.items():
        case = cases()[name]
        lines += [f"## {name}", "", case.title + ".", ""]
        if case.why:
            lines += [case.why, ""]
        for scheme, exp in case.expected.items():
            at = "" if set(exp.sizes) == set(SIZES) else f" at size {', '.join(exp.sizes)} only"
            lines.append(f"* expected failure for {scheme}{at} (message contains '{exp.match}'): {exp.reason}")
        lines.append(f"* initial conditions: {recs[0].get('ics', '-')}")
        for rec in recs:
            extra = ", ".join(f"{k} {_fmt(v, '.4g')}" for k, v in rec.get("metrics", {}).items())
            floor = rec.get("u_over_floor_min")
            if floor is not None:
                extra += (", " if extra else "") + f"min u/u_floor {floor:.6g}"
            lines.append(f"* {rec['scheme']}: {rec['status']}" + (f"; {extra}" if extra else ""))
        if name in plots:
            lines += ["", f"![{name}]({plots[name]})"]
        lines.append("")
    (output_dir / "check.md").write_text("\n".join(lines))
    (output_dir / "check.json").write_text(json.dumps(
        {"size": size, "schemes": list(schemes), "settings": settings, "counts": counts,
         "runs": records, "plots": plots}, indent=1, default=_json_default))
    return counts


# -- the command -------------------------------------------------------------------------------------

def _split(text):
    return [s.strip() for s in text.split(",") if s.strip()] if text else []


def check_command(args) -> int:
    """`sph check` (the scheme and case names are checked by the command line's options)."""
    from sphcore.scheme import registry

    schemes = _split(args.schemes) or sorted(registry())
    names = _split(args.cases) or list(cases())
    size = "quick" if args.quick else "full"
    output_dir = Path(args.output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    timeout = args.timeout if args.timeout is not None else (300.0 if args.quick else 3600.0)
    t0 = time.perf_counter()
    enforce = not args.no_tolerances
    records = run_campaign(names, schemes, size, output_dir, jobs=args.jobs, threads=args.threads,
                           timeout=timeout, enforce=enforce)
    settings = {"date": time.strftime("%Y-%m-%d %H:%M:%S"), "threads": args.threads or
                os.environ.get("OMP_NUM_THREADS", "all"), "jobs": args.jobs, "cpus": os.cpu_count(),
                "host": platform.node(), "total_time": time.perf_counter() - t0, "timeout": timeout,
                "cases": names, "budgets_enforced": enforce}
    counts = write_report(records, output_dir, size=size, schemes=schemes, settings=settings)
    print(f"sph check: {', '.join(f'{k} {v}' for k, v in sorted(counts.items()))}; report in "
          f"{output_dir / 'check.md'} ({settings['total_time']:.1f} s)")
    return 1 if counts.get("FAIL") or counts.get("XPASS") else 0
