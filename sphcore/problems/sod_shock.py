"""Sod shock tube: generator, exact Riemann solution, error metrics, plot.

Dimensionless units. Box [0, 2] along x (2 x 0.5 in 2D, 2 x 0.5 x 0.5 in 3D), periodic on every used
axis. Left state (x < 1) rho = 1, P = 1; right state rho = 1/8 (9/64 in 2D, as SWIFT), P = 0.1; gas at
rest. Equal-mass particles: the density contrast comes from two lattices (or glasses) of different spacing.
Because of periodicity a mirrored Riemann problem starts at x = 0 = 2; the metrics use only
0.3 < x < 1.6, which it does not reach by t = 0.2.
"""
from __future__ import annotations

import sys

import numpy as np

from . import ProblemParameter, ProblemParameterError, resolve_parameters
from .lattices import lattice, lattice_count
from ..initial_conditions import InitialConditions

NAME = "sod_shock"
DIMENSIONS = (1, 2, 3)
PARAMETERS = (
    ProblemParameter(
        "resolution", int, {1: 800, 2: 64, 3: 32},
        "1D: particles in the left half (N_R = N_L/8, multiple of 8); 2D: left lattice points per "
        "unit length (right 3/8 of it, multiple of 16); 3D: left lattice points per side of a "
        "0.5-side tile (right half of it; multiple of 4 for bcc, 2 for cubic and glass)", minimum=2),
    ProblemParameter(
        "layout", str, {1: "cubic", 2: "cubic", 3: "bcc"},
        "particle layout: bcc (3D only) or cubic (square/uniform) lattices, or glass (SWIFT's: "
        "a relaxed glass per density, scaled to tiles of side 0.5 and repeated along x)",
        choices=("bcc", "cubic", "glass")),
)

RHO_L, P_L, P_R = 1.0, 1.0, 0.1   # left density and pressure, right pressure
X0 = 1.0                           # interface position
END_TIME = 0.2
VALID_RANGE = (0.3, 1.6)           # the only x the metrics may use (periodic image outside)
GLOBAL_RANGE = (0.6, 1.5)          # global L1 region
WINDOW = 0.05                      # half-width of the windows around each wave
QUANTITIES = ("rho", "P", "v", "u", "A")

_THIS = sys.modules[__name__]


def right_density(dim: int) -> float:
    """rho_R: 1/8, except 9/64 in 2D where the lattice spacing ratio is 8/3 (SWIFT's choice)."""
    return 9.0 / 64.0 if dim == 2 else 0.125


def _points_per_side(dim: int, n: int, layout: str):
    """Lattice points along each axis of the left and right regions for resolution ``n``."""
    multiple = {1: 8, 2: 16, 3: 4 if layout == "bcc" else 2}[dim]
    if n % multiple:
        raise ProblemParameterError(
            f"InitialConditions: generator 'sod_shock', key 'resolution': {dim}D {layout} needs a "
            f"multiple of {multiple}, got {n}")
    if dim == 1:
        return (n,), (n // 8,)
    if dim == 2:
        return (n, n // 2), (3 * n // 8, 3 * n // 16)
    return (2 * n, n, n), (n, n // 2, n // 2)


def particle_count(dim: int, **params) -> int:
    """N_L + N_R of :func:`generate`, without making the particles."""
    p = resolve_parameters(_THIS, dim, params)
    return sum(lattice_count(p["layout"], pts) for pts in _points_per_side(dim, p["resolution"], p["layout"]))


def generate(dim: int, gamma: float = 5.0 / 3.0, eta: float = 1.2348, **params) -> InitialConditions:
    """Particles of the Sod tube in ``dim`` dimensions (see PARAMETERS for ``resolution``, ``layout``).

    Equal masses m = rho_L V_L / N_L; u = P/((gamma-1) rho); initial h = eta (m/rho)^(1/dim);
    ids 1..N, left-region particles first.
    """
    p = resolve_parameters(_THIS, dim, params)
    layout = p["layout"]
    if dim < 3 and layout == "bcc":
        raise ProblemParameterError(
            f"InitialConditions: generator 'sod_shock', key 'layout': 'bcc' exists in 3D only; "
            f"use 'cubic' or 'glass' in {dim}D")
    side = np.array([2.0, 0.5, 0.5])[:dim]
    pts_L, pts_R = _points_per_side(dim, p["resolution"], layout)
    x_L = lattice(layout, pts_L, np.zeros(dim), np.r_[X0, side[1:]], eta=eta)
    x_R = lattice(layout, pts_R, np.r_[X0, np.zeros(dim - 1)], side, eta=eta)
    m = RHO_L * np.prod(side) / 2.0 / len(x_L)
    rho = np.r_[np.full(len(x_L), RHO_L), np.full(len(x_R), right_density(dim))]
    P = np.r_[np.full(len(x_L), P_L), np.full(len(x_R), P_R)]
    n = len(rho)
    ic = InitialConditions(
        x=np.concatenate([x_L, x_R]), v=np.zeros((n, 3)), m=np.full(n, m),
        u=P / ((gamma - 1.0) * rho), h=eta * (m / rho) ** (1.0 / dim),
        ids=np.arange(1, n + 1, dtype=np.int64),
        box_size=np.r_[side, np.ones(3 - dim)], periodic=np.arange(3) < dim, dim=dim,
        source=f"sod_shock generator ({dim}D, {layout}, resolution {p['resolution']})")
    ic.validate()
    return ic


def star_state(gamma: float = 5.0 / 3.0, rho_L: float = RHO_L, P_L: float = P_L,
               rho_R: float = 0.125, P_R: float = P_R, t: float = END_TIME, x0: float = X0) -> dict:
    """Star region and wave positions of the Sod-type Riemann problem (gas at rest, P_L > P_R).

    Solves f_L(p*) + f_R(p*) = 0 (Toro 2009, ch. 4) by bisection to round-off, with a rarefaction
    to the left and a shock to the right. Returns p_star, v_star, rho_star_L, rho_star_R, the sound
    speeds c_L and c_star_L, the speeds head_speed (-c_L), tail_speed (v* - c*_L), contact_speed
    (v*) and shock_speed, and the positions x_head, x_tail, x_contact, x_shock at time t for an
    interface at x0.
    """
    if not gamma > 1.0:
        raise ValueError(f"sod_shock: gamma must exceed 1, got {gamma}")
    if not (P_L > P_R > 0 and rho_L > 0 and rho_R > 0):
        raise ValueError(f"sod_shock: need P_L > P_R > 0 and positive densities, got "
                         f"P_L={P_L}, P_R={P_R}, rho_L={rho_L}, rho_R={rho_R}")
    c_L, c_R = np.sqrt(gamma * P_L / rho_L), np.sqrt(gamma * P_R / rho_R)
    A_R, B_R = 2.0 / ((gamma + 1.0) * rho_R), (gamma - 1.0) / (gamma + 1.0) * P_R

    def f_L(p):  # left rarefaction
        return 2.0 * c_L / (gamma - 1.0) * ((p / P_L) ** ((gamma - 1.0) / (2.0 * gamma)) - 1.0)

    def f_R(p):  # right shock
        return (p - P_R) * np.sqrt(A_R / (p + B_R))

    lo, hi = P_R, P_L            # f_L + f_R increases with p: < 0 at P_R, > 0 at P_L; bisect
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if f_L(mid) + f_R(mid) < 0 else (lo, mid)
    p_star = 0.5 * (lo + hi)
    v_star = 0.5 * (f_R(p_star) - f_L(p_star))
    ratio = p_star / P_R
    g = (gamma - 1.0) / (gamma + 1.0)
    c_star_L = c_L * (p_star / P_L) ** ((gamma - 1.0) / (2.0 * gamma))
    speeds = dict(
        head_speed=-c_L, tail_speed=v_star - c_star_L, contact_speed=v_star,
        shock_speed=c_R * np.sqrt((gamma + 1.0) / (2.0 * gamma) * ratio
                                  + (gamma - 1.0) / (2.0 * gamma)))
    positions = {f"x_{k.removesuffix('_speed')}": x0 + s * t for k, s in speeds.items()}
    state = dict(p_star=p_star, v_star=v_star,
                 rho_star_L=rho_L * (p_star / P_L) ** (1.0 / gamma),
                 rho_star_R=rho_R * (ratio + g) / (g * ratio + 1.0),
                 c_L=c_L, c_star_L=c_star_L, **speeds, **positions)
    return {k: float(v) for k, v in state.items()}


def exact_solution(x, t: float, gamma: float = 5.0 / 3.0, rho_L: float = RHO_L, P_L: float = P_L,
                   rho_R: float = 0.125, P_R: float = P_R, x0: float = X0) -> dict:
    """Exact Sod solution at positions x (array) and time t >= 0, sampled in xi = (x - x0)/t.

    Returns arrays rho, P, v (along x), u = P/((gamma-1) rho) and A = P/rho^gamma.
    """
    x = np.asarray(x, dtype=float)
    s = star_state(gamma, rho_L, P_L, rho_R, P_R, t=0.0, x0=x0)
    if t > 0:
        xi = (x - x0) / t
    else:
        xi = np.where(x < x0, -np.inf, np.inf)
    # inside the left rarefaction fan
    c_fan = np.clip(2.0 / (gamma + 1.0) * (s["c_L"] - 0.5 * (gamma - 1.0) * xi), 0.0, None)
    rho_fan = rho_L * (c_fan / s["c_L"]) ** (2.0 / (gamma - 1.0))
    regions = [xi < s["head_speed"], xi < s["tail_speed"], xi < s["contact_speed"],
               xi < s["shock_speed"]]
    rho = np.select(regions, [rho_L, rho_fan, s["rho_star_L"], s["rho_star_R"]], rho_R)
    P = np.select(regions, [P_L, P_L * (rho_fan / rho_L) ** gamma, s["p_star"], s["p_star"]], P_R)
    v = np.select(regions, [0.0, 2.0 / (gamma + 1.0) * (s["c_L"] + xi), s["v_star"], s["v_star"]],
                  0.0)
    return dict(rho=rho, P=P, v=v, u=P / ((gamma - 1.0) * rho), A=P / rho ** gamma)


def _mean(a: np.ndarray) -> float:
    return float(np.mean(a)) if a.size else float("nan")


def error_metrics(fields: dict, time: float, gamma: float = 5.0 / 3.0, *, dim: int,
                  **params) -> dict:
    """Errors of a Sod snapshot against the exact solution (spec metrics 1, 2 and 4).

    fields: arrays x (N,3), v (N,3), rho, P, u, h (N,). Only particles with 0.3 < x < 1.6 count.
    Returns, for q in rho, P, v (v_x), u, A (= P/rho^gamma):
      L1_q            per-particle mean |q - q_exact| pooled over the four windows |x - x_w| < 0.05
                      around the rarefaction head, tail, contact and shock (absolute units of q);
      L1_q_<wave>     the same in one window (wave = head, tail, contact, shock);
      L1_global_q     per-particle mean over 0.6 < x < 1.5; L1rel_global_q = sum|err| / sum|q_exact|
                      (NaN where sum|q_exact| = 0: v at times too early for the fan to reach a particle);
    and contact_blip = max |P - p*|/p* over |x - x_contact| < 3h. NaN where a region is empty.
    """
    resolve_parameters(_THIS, dim, params)
    rho_R = right_density(dim)
    x = fields["x"][:, 0]
    star = star_state(gamma, rho_R=rho_R, t=time)
    exact = exact_solution(x, time, gamma, rho_R=rho_R)
    rho, P = fields["rho"], fields["P"]
    measured = dict(rho=rho, P=P, v=fields["v"][:, 0], u=fields["u"], A=P / rho ** gamma)
    err = {q: np.abs(measured[q] - exact[q]) for q in QUANTITIES}
    valid = (x > VALID_RANGE[0]) & (x < VALID_RANGE[1])

    out = {}
    pooled = np.zeros_like(valid)
    for wave in ("head", "tail", "contact", "shock"):
        window = valid & (np.abs(x - star[f"x_{wave}"]) < WINDOW)
        pooled |= window
        out.update({f"L1_{q}_{wave}": _mean(err[q][window]) for q in QUANTITIES})
    out.update({f"L1_{q}": _mean(err[q][pooled]) for q in QUANTITIES})
    glob = valid & (x > GLOBAL_RANGE[0]) & (x < GLOBAL_RANGE[1])
    for q in QUANTITIES:
        out[f"L1_global_{q}"] = _mean(err[q][glob])
        scale = np.abs(exact[q][glob]).sum()     # 0 for v before the fan reaches a particle
        out[f"L1rel_global_{q}"] = float(err[q][glob].sum() / scale) if scale > 0 else float("nan")
    near_contact = valid & (np.abs(x - star["x_contact"]) < 3.0 * fields["h"])
    blip = np.abs(P[near_contact] - star["p_star"]) / star["p_star"]
    out["contact_blip"] = float(blip.max()) if blip.size else float("nan")
    return out


def plot(fields: dict, time: float, path, gamma: float = 5.0 / 3.0, *, dim: int,
         title: str | None = None, **params) -> None:
    """Write a 2x2 PNG of rho, P, v_x and u against x: particles as dots, exact solution as lines.

    fields: arrays x (N,3), v (N,3), rho, P, u. title: e.g. the scheme name, appended to the time.
    Only 0.3 < x < 1.6 is shown (the exact solution ignores the periodic image outside).
    """
    from matplotlib.figure import Figure   # here, so that generating ICs does not load matplotlib

    resolve_parameters(_THIS, dim, params)
    x_line = np.linspace(*VALID_RANGE, 2000)
    exact = exact_solution(x_line, time, gamma, rho_R=right_density(dim))
    measured = dict(rho=fields["rho"], P=fields["P"], v=fields["v"][:, 0], u=fields["u"])
    labels = dict(rho=r"density $\rho$", P="pressure $P$", v="velocity $v_x$",
                  u="internal energy $u$")
    fig = Figure(figsize=(9, 7), layout="constrained")
    for ax, q in zip(fig.subplots(2, 2).ravel(), labels):
        ax.plot(fields["x"][:, 0], measured[q], ".", ms=1.5, color="C0", label="particles")
        ax.plot(x_line, exact[q], "-", lw=1, color="C3", label="exact")
        ax.set(xlim=VALID_RANGE, xlabel="$x$", ylabel=labels[q])
    fig.axes[0].legend(loc="upper right", fontsize="small")
    fig.suptitle(f"Sod shock {dim}D, t = {time:.3f}" + (f", {title}" if title else ""))
    fig.savefig(path, dpi=150)
