"""Interacting blast waves (Woodward & Colella 1984), 1D: two strong blasts between reflecting walls.

Dimensionless units, gamma = 1.4. Gas at rest with rho = 1 on [0, 1] between reflecting walls;
P = 1000 for x < 0.1, 0.01 for 0.1 < x < 0.9 and 100 for x > 0.9. Two blast waves run into the
middle, reflect off the walls and collide; at t = 0.038 the collision has left two contacts, two
shocks and a dense shell near x = 0.8 (rho ~ 6), the hardest 1D shock test in common use.

SPH has no walls, so the walls are symmetry planes: the box is [0, 2], periodic, and the gas on
[1, 2] is the mirror image of the gas on [0, 1] (x -> 2 - x, v -> -v), so x = 0 (= 2) and x = 1 are
mirror planes across which no mass moves. Only [0, 1] is measured.

No closed-form solution exists. The reference is a run of this package at high resolution, binned:
tests/data/interacting_blast_waves_reference.txt (see :data:`REFERENCE_FILE` for how it was made);
the metrics interpolate it at the particles. Equal-mass particles on a uniform lattice.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from . import ProblemParameter, resolve_parameters
from .lattices import lattice
from ..initial_conditions import InitialConditions

NAME = "interacting_blast_waves"
DIMENSIONS = (1,)
PARAMETERS = (
    ProblemParameter("resolution", int, {1: 800}, "particles on [0, 1] (as many again in the mirror "
                     "image on [1, 2])", minimum=10),
)

GAMMA = 1.4
RHO0 = 1.0
PRESSURES = (1000.0, 0.01, 100.0)      # left blast, middle, right blast
BOUNDS = (0.1, 0.9)                    # where the pressure changes
END_TIME = 0.038
QUANTITIES = ("rho", "v", "P")
#: The metrics `sph compare` plots by default.
PRIMARY_METRICS = ("L1_rho", "L1_v", "L1_P")
#: The reference profile: columns x, rho, v, P on 400 bins of [0, 1] at t = 0.038. Made with
#: ``sph run configs/interacting_blast_waves_1d.yml --scheme sphenix --set
#: InitialConditions:resolution=3200`` (6400 particles with the mirror image, 4x the scene's
#: resolution) and the bin means of the particles' rho, v_x and P
#: (tests/data/make_interacting_blast_waves_reference.py).
REFERENCE_FILE = Path(__file__).resolve().parents[2] / "tests" / "data" / "interacting_blast_waves_reference.txt"

_THIS = sys.modules[__name__]


def pressure(x) -> np.ndarray:
    """Initial pressure at positions x in [0, 1]."""
    x = np.asarray(x, dtype=float)
    return np.select([x < BOUNDS[0], x < BOUNDS[1]], PRESSURES[:2], PRESSURES[2])


def particle_count(dim: int = 1, **params) -> int:
    """2 n of :func:`generate` (n = resolution and as many mirror images), without making them."""
    return 2 * resolve_parameters(_THIS, dim, params)["resolution"]


def generate(dim: int, gamma: float = GAMMA, eta: float = 1.2348, **params) -> InitialConditions:
    """``resolution`` particles on [0, 1] and their mirror images on [1, 2] (ids 1..n on [0, 1],
    n+1..2n their images in reverse order); m = rho0 / n, u = P/((gamma-1) rho0), h = eta m/rho0."""
    p = resolve_parameters(_THIS, dim, params)
    n = p["resolution"]
    x = lattice("cubic", (n,), np.zeros(1), np.ones(1))
    mirrored = x.copy()
    mirrored[:, 0] = 2.0 - x[:, 0]
    x = np.concatenate([x, mirrored[::-1]])
    u = pressure(np.minimum(x[:, 0], 2.0 - x[:, 0])) / ((gamma - 1.0) * RHO0)
    m = RHO0 / n
    ic = InitialConditions(
        x=x, v=np.zeros((2 * n, 3)), m=np.full(2 * n, m), u=u, h=np.full(2 * n, eta * m / RHO0),
        ids=np.arange(1, 2 * n + 1, dtype=np.int64), box_size=np.array([2.0, 1.0, 1.0]),
        periodic=np.array([True, False, False]), dim=1,
        source=f"interacting_blast_waves generator (resolution {n}, mirrored)")
    ic.validate()
    return ic


def reference_solution(path=None) -> dict:
    """The stored reference profile at t = END_TIME: arrays x, rho, v, P. FileNotFoundError when it
    is not there (an installed package without its tests folder)."""
    path = Path(path or REFERENCE_FILE)
    if not path.is_file():
        raise FileNotFoundError(f"interacting_blast_waves: reference profile {path} not found (it is "
                                f"part of the source tree's tests/data)")
    data = np.loadtxt(path)
    return dict(zip(("x",) + QUANTITIES, data.T))


def _physical(fields: dict):
    """Positions folded onto [0, 1] (the mirror image measured as the original) and v_x with the
    mirror's sign undone."""
    x = fields["x"][:, 0]
    image = x > 1.0
    return np.where(image, 2.0 - x, x), np.where(image, -1.0, 1.0) * fields["v"][:, 0]


def error_metrics(fields: dict, time: float, gamma: float = GAMMA, *, dim: int = 1, **params) -> dict:
    """Errors of a snapshot at t = 0.038 against the reference profile.

    fields: arrays x (N,3), v (N,3), rho, P (N,). Returns rho_max and x_rho_max (the densest
    particle and where it is: 6.5 at 0.78 in the reference), L1_q (per-particle mean |q - q_ref|
    with q_ref interpolated at the particle, q in rho, v, P; both mirror halves count) and
    L1rel_q = sum |q - q_ref| / sum |q_ref|; the L1 values are NaN at other times (the reference is
    for t = 0.038 only) or without the reference file.
    """
    resolve_parameters(_THIS, dim, params)
    x, v = _physical(fields)
    densest = int(np.argmax(fields["rho"]))
    out = {"rho_max": float(fields["rho"][densest]), "x_rho_max": float(x[densest])}
    out.update({f"{kind}_{q}": float("nan") for kind in ("L1", "L1rel") for q in QUANTITIES})
    if abs(time - END_TIME) > 1e-9 * END_TIME or not REFERENCE_FILE.is_file():
        return out
    ref = reference_solution()
    measured = dict(rho=fields["rho"], v=v, P=fields["P"])
    for q in QUANTITIES:
        err = np.abs(measured[q] - np.interp(x, ref["x"], ref[q]))
        out[f"L1_{q}"] = float(np.mean(err))
        out[f"L1rel_{q}"] = float(err.sum() / np.abs(np.interp(x, ref["x"], ref[q])).sum())
    return out


def plot(fields: dict, time: float, path, gamma: float = GAMMA, *, dim: int = 1,
         title: str | None = None, **params) -> None:
    """Write a PNG of rho, v_x, P and u against x on [0, 1] (both mirror halves folded onto it):
    particles as dots, the reference profile as lines at t = 0.038."""
    from matplotlib.figure import Figure   # here, so that generating ICs does not load matplotlib

    resolve_parameters(_THIS, dim, params)
    x, v = _physical(fields)
    ref = None
    if abs(time - END_TIME) <= 1e-9 * END_TIME and REFERENCE_FILE.is_file():
        ref = reference_solution()
        ref["u"] = ref["P"] / ((gamma - 1.0) * ref["rho"])
    measured = dict(rho=fields["rho"], v=v, P=fields["P"], u=fields["u"])
    labels = dict(rho=r"density $\rho$", v="velocity $v_x$", P="pressure $P$", u="internal energy $u$")
    fig = Figure(figsize=(9, 7), layout="constrained")
    for ax, q in zip(fig.subplots(2, 2).ravel(), labels):
        ax.plot(x, measured[q], ".", ms=1.5, color="C0", label="particles")
        if ref is not None:
            ax.plot(ref["x"], ref[q], "-", lw=1, color="C3", label="reference (high resolution)")
        ax.set(xlim=(0.0, 1.0), xlabel="$x$", ylabel=labels[q])
    fig.axes[0].legend(loc="upper left", fontsize="small")
    fig.suptitle(f"Interacting blast waves, t = {time:.4f}" + (f", {title}" if title else ""))
    fig.savefig(path, dpi=150)
