"""Gresho-Chan vortex: generator, the steady exact solution, error
metrics, radial profiles (for overlays in `sph compare`), plot.

Dimensionless units. Periodic unit box (unit cube in 3D, the flow uniform along z) of gas with
rho = 1 and gamma = 5/3; a vortex centred on (0.5, 0.5) with the azimuthal velocity

    v_phi(r) = 5 r (r < 0.2),  2 - 5 r (0.2 <= r < 0.4),  0 (r >= 0.4),

r the cylindrical radius from the axis, held by the pressure P(r) with dP/dr = rho v_phi^2 / r:

    P = P0 + 5 + 12.5 r^2                                   (r < 0.2)
    P = P0 + 9 + 12.5 r^2 - 20 r + 4 ln(r / 0.2)            (0.2 <= r < 0.4)
    P = P0 + 3 + 4 ln 2                                     (r >= 0.4)

(P0 = 0 as in SWIFT's files). The flow is a steady state: the exact solution at any time is the
initial one. Equal-mass particles on a lattice or a glass (SWIFT's choice; see PARAMETERS).
"""
from __future__ import annotations

import sys

import numpy as np

from . import ProblemParameter, ProblemParameterError, resolve_parameters
from .lattices import lattice
from ..initial_conditions import InitialConditions

NAME = "gresho_chan"
DIMENSIONS = (2, 3)
PARAMETERS = (
    ProblemParameter(
        "resolution", int, {2: 64, 3: 32},
        "points per side of the unit box: N = n^2 (2D), n^3 (3D cubic or glass) or 2 (n/2)^3 "
        "(3D bcc, n even)", minimum=2),
    ProblemParameter(
        "layout", str, {2: "cubic", 3: "bcc"},
        "particle layout: square lattice in 2D; bcc or cubic lattice in 3D; or a relaxed glass "
        "(SWIFT's set-up)",
        choices=("bcc", "cubic", "glass")),
    ProblemParameter(
        "P0", float, 0.0, "background pressure added everywhere (SWIFT: 0)", minimum=0.0),
)

RHO0 = 1.0
CENTRE = (0.5, 0.5)                # vortex axis in the x-y plane
R_PEAK, R_OUT = 0.2, 0.4           # velocity peak (v_phi = 1) and outer edge of the vortex
END_TIME = 1.0
METRIC_RANGE = (0.02, 0.6)         # per-particle L1 region (SWIFT-Full-Hydro-Convergence)
BIN_RANGE, BIN_WIDTH = (0.0, 0.5), 0.02   # binned L1 and peak retention
#: The metrics `sph compare` plots by default.
PRIMARY_METRICS = ("L1_vphi", "L1_vphi_binned", "L1_P")

_THIS = sys.modules[__name__]


def azimuthal_velocity(r) -> np.ndarray:
    """v_phi(r) of the vortex (velocity units) at cylindrical radii r (array)."""
    r = np.asarray(r, dtype=float)
    return np.select([r < R_PEAK, r < R_OUT], [5.0 * r, 2.0 - 5.0 * r], 0.0)


def pressure(r, P0: float = 0.0) -> np.ndarray:
    """P(r) balancing the rotation: dP/dr = rho v_phi^2 / r with rho = 1 (pressure units)."""
    r = np.asarray(r, dtype=float)
    with np.errstate(divide="ignore"):        # log(0) is only reached in the unselected branch
        middle = 9.0 + 12.5 * r ** 2 - 20.0 * r + 4.0 * np.log(np.where(r > 0, r, 1.0) / R_PEAK)
    return P0 + np.select([r < R_PEAK, r < R_OUT], [5.0 + 12.5 * r ** 2, middle],
                          3.0 + 4.0 * np.log(2.0))


def _cylindrical(x: np.ndarray):
    """Offsets (dx, dy) from the axis and cylindrical radius r of positions x (N, 3)."""
    dx = np.asarray(x, dtype=float)[:, 0] - CENTRE[0]
    dy = np.asarray(x, dtype=float)[:, 1] - CENTRE[1]
    return dx, dy, np.hypot(dx, dy)


def velocity(x) -> np.ndarray:
    """Cartesian velocity (N, 3) of the vortex at positions x (N, 3): v_phi(r) (-dy, dx)/r, 0 on
    the axis and along z."""
    dx, dy, r = _cylindrical(np.atleast_2d(x))
    safe = np.where(r > 0, r, 1.0)
    v_phi = np.where(r > 0, azimuthal_velocity(r), 0.0)
    v = np.zeros((len(r), 3))
    v[:, 0] = -v_phi * dy / safe
    v[:, 1] = v_phi * dx / safe
    return v


def generate(dim: int, gamma: float = 5.0 / 3.0, eta: float = 1.2348, **params) -> InitialConditions:
    """Particles of the Gresho-Chan vortex in ``dim`` = 2 or 3 dimensions (see PARAMETERS).

    Equal masses m = rho V / N on a lattice or glass of the periodic unit box; v from :func:`velocity`;
    u = P(r)/((gamma-1) rho); initial h = eta (m/rho)^(1/dim); ids 1..N.
    """
    p = resolve_parameters(_THIS, dim, params)
    n, layout = p["resolution"], p["layout"]
    if dim == 2 and layout == "bcc":
        raise ProblemParameterError(
            f"InitialConditions: generator {NAME!r}, key 'layout': 'bcc' exists in 3D only; "
            f"use 'cubic' or 'glass' in 2D")
    if layout == "bcc" and n % 2:
        raise ProblemParameterError(
            f"InitialConditions: generator {NAME!r}, key 'resolution': a bcc lattice needs an even "
            f"number of points per side, got {n}")
    x = lattice(layout, (n,) * dim, np.zeros(dim), np.ones(dim), eta=eta)
    N = len(x)
    m = RHO0 / N
    _, _, r = _cylindrical(x)
    ic = InitialConditions(
        x=x, v=velocity(x), m=np.full(N, m), u=pressure(r, p["P0"]) / ((gamma - 1.0) * RHO0),
        h=np.full(N, eta * (m / RHO0) ** (1.0 / dim)), ids=np.arange(1, N + 1, dtype=np.int64),
        box_size=np.ones(3), periodic=np.arange(3) < dim, dim=dim,
        source=f"{NAME} generator ({dim}D, {layout}, resolution {n})")
    ic.validate()
    return ic


def exact_solution(r, t: float = 0.0, gamma: float = 5.0 / 3.0, P0: float = 0.0) -> dict:
    """The steady solution at cylindrical radii r (array) and any time t: arrays rho (= 1), P,
    v_phi and u = P/((gamma-1) rho)."""
    r = np.asarray(r, dtype=float)
    P = pressure(r, P0)
    rho = np.full(r.shape, RHO0)
    return dict(rho=rho, P=P, v_phi=azimuthal_velocity(r), u=P / ((gamma - 1.0) * rho))


def _measured_vphi(fields: dict):
    """Cylindrical radius and v_phi,i = (-dy v_x + dx v_y)/r of each particle (0 on the axis)."""
    dx, dy, r = _cylindrical(fields["x"])
    v = np.asarray(fields["v"], dtype=float)
    v_phi = np.where(r > 0, (-dy * v[:, 0] + dx * v[:, 1]) / np.where(r > 0, r, 1.0), 0.0)
    return r, v_phi


def _binned_mean(r: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Mean of ``values`` in the radial bins of BIN_WIDTH over BIN_RANGE (NaN for empty bins)."""
    edges = np.arange(BIN_RANGE[0], BIN_RANGE[1] + 0.5 * BIN_WIDTH, BIN_WIDTH)
    idx = np.digitize(r, edges) - 1
    inside = (idx >= 0) & (idx < len(edges) - 1)
    count = np.bincount(idx[inside], minlength=len(edges) - 1)
    total = np.bincount(idx[inside], values[inside], minlength=len(edges) - 1)
    with np.errstate(invalid="ignore"):
        return np.where(count > 0, total / np.maximum(count, 1), np.nan)


def error_metrics(fields: dict, time: float, gamma: float = 5.0 / 3.0, *, dim: int,
                  **params) -> dict:
    """Errors of a Gresho-Chan snapshot against the steady solution (spec metrics 1-3).

    fields: arrays x (N,3), v (N,3), rho, P, u, h (N,). Returns
      L1_vphi          spec metric 1: (1/N_sel) sum |v_phi,i - v_phi(r_i)| over the particles with
                       0.02 < r_i < 0.6 (velocity units);
      L1_vphi_binned   spec metric 2: mean over the non-empty bins (width 0.02, 0 < r < 0.5) of
                       |mean v_phi(bin) - mean v_phi,exact(bin)|, the exact value averaged over the
                       same particles (so that the exact solution scores 0 and a lattice's uneven
                       filling of a bin near the kinks adds nothing);
      peak_vphi        spec metric 3: largest binned v_phi (the exact peak is 1);
      peak_retention   peak_vphi / the largest binned exact v_phi of the same particles (1 = kept);
      L1_P, L1_rho     per-particle mean |P - P(r)|, |rho - 1| over 0.02 < r < 0.6.
    ``params`` (resolution, layout, P0) are checked; P0 enters the exact pressure.
    """
    p = resolve_parameters(_THIS, dim, params)
    r, v_phi = _measured_vphi(fields)
    exact = exact_solution(r, time, gamma, p["P0"])
    sel = (r > METRIC_RANGE[0]) & (r < METRIC_RANGE[1])

    def l1(measured, reference):
        return float(np.mean(np.abs(measured - reference)[sel])) if sel.any() else float("nan")

    binned = _binned_mean(r, v_phi)
    binned_exact = _binned_mean(r, exact["v_phi"])
    filled = np.isfinite(binned)
    peak = float(np.max(binned[filled])) if filled.any() else float("nan")
    peak_exact = float(np.max(binned_exact[filled])) if filled.any() else float("nan")
    return dict(
        L1_vphi=l1(v_phi, exact["v_phi"]),
        L1_vphi_binned=float(np.mean(np.abs(binned - binned_exact)[filled])) if filled.any()
        else float("nan"),
        peak_vphi=peak, peak_retention=peak / peak_exact,
        L1_P=l1(np.asarray(fields["P"]), exact["P"]), L1_rho=l1(np.asarray(fields["rho"]), exact["rho"]))


def profiles(fields: dict, time: float, gamma: float = 5.0 / 3.0, *, dim: int, **params) -> dict:
    """The radial profiles behind :func:`plot`, for overlaying several runs (``sph compare``):
    coordinate (axis label), range, x (each particle's r), measured {q: per-particle values},
    line (radii of the exact curve), exact {q: values on line}, labels {q: axis label}
    for q = v_phi, P, rho, u."""
    p = resolve_parameters(_THIS, dim, params)
    r, v_phi = _measured_vphi(fields)
    line = np.linspace(0.0, 0.7, 1401)
    return dict(coordinate="$r$", range=(0.0, 0.7), x=r,
                measured=dict(v_phi=v_phi, P=np.asarray(fields["P"]), rho=np.asarray(fields["rho"]),
                              u=np.asarray(fields["u"])),
                line=line, exact=exact_solution(line, time, gamma, p["P0"]),
                labels=dict(v_phi=r"azimuthal velocity $v_\phi$", P="pressure $P$",
                            rho=r"density $\rho$", u="internal energy $u$"))


def plot(fields: dict, time: float, path, gamma: float = 5.0 / 3.0, *, dim: int,
         title: str | None = None, **params) -> None:
    """Write a 2x2 PNG of v_phi, P, rho and u against the cylindrical radius r: particles as dots,
    the steady solution as lines (0 < r < 0.7, the box's corners reach 0.707)."""
    from matplotlib.figure import Figure   # here, so that generating ICs does not load matplotlib

    prof = profiles(fields, time, gamma, dim=dim, **params)
    fig = Figure(figsize=(9, 7), layout="constrained")
    for ax, q in zip(fig.subplots(2, 2).ravel(), prof["labels"]):
        ax.plot(prof["x"], prof["measured"][q], ".", ms=1.0, color="C0", alpha=0.5, label="particles")
        ax.plot(prof["line"], prof["exact"][q], "-", lw=1, color="C3", label="exact")
        ax.set(xlim=prof["range"], xlabel=prof["coordinate"], ylabel=prof["labels"][q])
    fig.axes[0].legend(loc="upper right", fontsize="small")
    fig.suptitle(f"Gresho-Chan vortex {dim}D, t = {time:.3f}" + (f", {title}" if title else ""))
    fig.savefig(path, dpi=150)

