"""Noh implosion: generator, exact solution (Noh 1987), error metrics, plot.

Dimensionless units. Periodic box [0, 2]^dim of cold gas (rho0 = 1, P0 = 1e-6) moving at v0 = 1
towards the centre c = (1, 1, 1) (first ``dim`` components): v = -v0 (x - c)/|x - c|, v = 0 for a
particle exactly at c. An infinitely strong shock forms at c and moves out at v_sh = (gamma-1) v0/2,
so r_sh = t/3 for gamma = 5/3. Inside it the gas is at rest with rho = rho0 ((gamma+1)/(gamma-1))^dim
(4, 16, 64 in 1D, 2D, 3D) and u = v0^2/2; outside it the cold flow is compressed geometrically,
rho = rho0 (1 + v0 t/r)^(dim-1).

The gas found at radius r at time t started at r + v0 t, so only r < 1 - v0 t (0.4 at t = 0.6) is free
of the box edges, where the periodic flows diverge; every metric uses only that sphere.
Equal-mass particles on a lattice or a glass (SWIFT's choice).
"""
from __future__ import annotations

import sys

import numpy as np

from . import ProblemParameter, ProblemParameterError, resolve_parameters
from .lattices import lattice
from ..initial_conditions import InitialConditions

NAME = "noh"
DIMENSIONS = (1, 2, 3)
PARAMETERS = (
    ProblemParameter(
        "resolution", int, {1: 1001, 2: 128, 3: 64},
        "points per side of the [0, 2] box: N = n (1D), n^2 (2D), n^3 (3D cubic or glass) or "
        "2 (n/2)^3 (3D bcc, n even)", minimum=2),
    ProblemParameter(
        "layout", str, {1: "cubic", 2: "cubic", 3: "bcc"},
        "particle layout: bcc (3D only) or cubic (square/uniform) lattice, or a relaxed glass "
        "(SWIFT's 2D and 3D set-ups)",
        choices=("bcc", "cubic", "glass")),
)

RHO0, P0, V0 = 1.0, 1.0e-6, 1.0   # pre-shock density, pressure and infall speed
SIDE = 2.0                         # box side along every used axis
CENTRE = 1.0                       # implosion centre along every used axis
END_TIME = 0.6
#: Regions in units of the exact shock radius r_sh(t) (0.2 at t = 0.6): the centre whose wall heating
#: is reported, and the post-shock plateau the primary L1 uses (0.05 < r < 0.15 at t = 0.6).
CORE_RADIUS = 0.25
PLATEAU = (0.25, 0.75)
PRESHOCK_GAP = 0.05               # pre-shock heating region starts this far outside r_sh
QUANTITIES = ("rho", "P", "v", "u")
#: The metrics `sph compare` plots by default.
PRIMARY_METRICS = ("L1_rho_plateau", "L1rel_rho", "wall_heating_rho")

_THIS = sys.modules[__name__]


def shock_speed(gamma: float = 5.0 / 3.0, v0: float = V0) -> float:
    """v_sh = (gamma - 1) v0 / 2 (velocity units)."""
    if not gamma > 1.0:
        raise ValueError(f"noh: gamma must exceed 1, got {gamma}")
    return 0.5 * (gamma - 1.0) * v0


def shock_radius(t: float, gamma: float = 5.0 / 3.0, v0: float = V0) -> float:
    """r_sh(t) = v_sh t (length units)."""
    return shock_speed(gamma, v0) * t


def post_shock_state(dim: int, gamma: float = 5.0 / 3.0, rho0: float = RHO0, v0: float = V0) -> dict:
    """The shocked gas at rest: rho = rho0 ((gamma+1)/(gamma-1))^dim, u = v0^2/2, P = (gamma-1) rho u,
    A = P/rho^gamma."""
    rho = rho0 * ((gamma + 1.0) / (gamma - 1.0)) ** dim
    u = 0.5 * v0 ** 2
    P = (gamma - 1.0) * rho * u
    return dict(rho=rho, u=u, P=P, v=0.0, A=P / rho ** gamma)


def exact_solution(r, t: float, dim: int, gamma: float = 5.0 / 3.0, rho0: float = RHO0,
                   P0: float = P0, v0: float = V0) -> dict:
    """Exact Noh solution at radii r (array) and time t >= 0: arrays rho, P, v (radial), u.

    Pre-shock: rho = rho0 (1 + v0 t/r)^(dim-1), v = -v0 and the adiabatically compressed
    P = P0 (rho/rho0)^gamma (the cold limit P -> 0 of Noh 1987, kept finite so that u is defined).
    Post-shock (r < r_sh): the state of :func:`post_shock_state`. r = 0 with t > 0 is post-shock.
    """
    r = np.asarray(r, dtype=float)
    with np.errstate(divide="ignore"):
        ratio = np.where(r > 0, 1.0 + v0 * t / np.where(r > 0, r, 1.0), np.inf)
    rho_pre = rho0 * ratio ** (dim - 1) if dim > 1 else np.full(r.shape, rho0)
    P_pre = P0 * (rho_pre / rho0) ** gamma
    post = post_shock_state(dim, gamma, rho0, v0)
    inside = r < shock_radius(t, gamma, v0) if t > 0 else np.zeros(r.shape, dtype=bool)
    rho = np.where(inside, post["rho"], rho_pre)
    P = np.where(inside, post["P"], P_pre)
    v = np.where(inside, 0.0, -v0)
    return dict(rho=rho, P=P, v=v, u=P / ((gamma - 1.0) * rho))


def generate(dim: int, gamma: float = 5.0 / 3.0, eta: float = 1.2348, **params) -> InitialConditions:
    """Particles of the Noh implosion in ``dim`` dimensions (see PARAMETERS).

    Equal masses m = rho0 2^dim / N on a lattice or glass of the [0, 2]^dim box; u = P0/((gamma-1) rho0);
    v = -v0 (x - c)/|x - c| (0 for a particle exactly at c: the bcc corner sub-lattice and an odd
    1D count have one); initial h = eta (m/rho0)^(1/dim); ids 1..N.
    """
    p = resolve_parameters(_THIS, dim, params)
    layout, n_side = p["layout"], p["resolution"]
    if dim < 3 and layout == "bcc":
        raise ProblemParameterError(
            f"InitialConditions: generator 'noh', key 'layout': 'bcc' exists in 3D only; "
            f"use 'cubic' or 'glass' in {dim}D")
    if layout == "bcc" and n_side % 2:
        raise ProblemParameterError(
            f"InitialConditions: generator 'noh', key 'resolution': a bcc lattice needs an even "
            f"number of points per side, got {n_side}")
    x = lattice(layout, (n_side,) * dim, np.zeros(dim), np.full(dim, SIDE), eta=eta)
    n = len(x)
    m = RHO0 * SIDE ** dim / n
    dx = x[:, :dim] - CENTRE
    r = np.linalg.norm(dx, axis=1)
    v = np.zeros((n, 3))
    moving = r > 1e-12 * SIDE
    v[moving, :dim] = -V0 * dx[moving] / r[moving, None]
    ic = InitialConditions(
        x=x, v=v, m=np.full(n, m), u=np.full(n, P0 / ((gamma - 1.0) * RHO0)),
        h=np.full(n, eta * (m / RHO0) ** (1.0 / dim)), ids=np.arange(1, n + 1, dtype=np.int64),
        box_size=np.r_[np.full(dim, SIDE), np.ones(3 - dim)], periodic=np.arange(3) < dim, dim=dim,
        source=f"noh generator ({dim}D, {layout}, resolution {n_side})")
    ic.validate()
    return ic


def _radial(fields: dict, dim: int):
    """Radius from the centre and radial velocity of each particle."""
    dx = np.asarray(fields["x"])[:, :dim] - CENTRE
    r = np.linalg.norm(dx, axis=1)
    v_r = np.sum(dx * np.asarray(fields["v"])[:, :dim], axis=1) / np.where(r > 0, r, 1.0)
    return r, v_r


def _mean(a: np.ndarray) -> float:
    return float(np.mean(a)) if a.size else float("nan")


def _shock_position(r: np.ndarray, rho: np.ndarray, r_valid: float, dim: int, gamma: float,
                    n: int) -> float:
    """Radius where the binned density, going outwards from its maximum, first falls below half-way
    between that maximum and the exact pre-shock value just outside the shock,
    rho0 ((gamma+1)/(gamma-1))^(dim-1) (NaN if it never does). For the exact solution the maximum
    is the post-shock value (spec metric 3); using the realised maximum keeps the measure defined
    when an under-resolved run never reaches it. Bins are one pre-shock lattice spacing
    (2^dim/N)^(1/dim) wide; linear interpolation between the bin centres around the crossing."""
    width = (SIDE ** dim / n) ** (1.0 / dim)
    edges = np.arange(0.0, r_valid + width, width)
    idx = np.digitize(r, edges) - 1
    ok = (idx >= 0) & (idx < len(edges) - 1)
    count = np.bincount(idx[ok], minlength=len(edges) - 1)
    total = np.bincount(idx[ok], rho[ok], minlength=len(edges) - 1)
    centre = 0.5 * (edges[1:] + edges[:-1])
    has = count > 0
    if not has.any():
        return float("nan")
    centre, binned = centre[has], total[has] / count[has]
    peak = int(np.argmax(binned))
    half = 0.5 * (binned[peak] + RHO0 * ((gamma + 1.0) / (gamma - 1.0)) ** (dim - 1))
    for k in range(peak + 1, len(binned)):
        if binned[k] < half:
            f = (binned[k - 1] - half) / (binned[k - 1] - binned[k])
            return float(centre[k - 1] + f * (centre[k] - centre[k - 1]))
    return float("nan")


def error_metrics(fields: dict, time: float, gamma: float = 5.0 / 3.0, *, dim: int,
                  **params) -> dict:
    """Errors of a Noh snapshot against the exact solution (spec metrics 1-4).

    fields: arrays x (N,3), v (N,3), rho, P, u, h (N,). Radii from the centre; only r < 1 - v0 t
    counts (gas that never felt the box edges). With r_sh = t/3 (gamma 5/3):
      L1_rho_plateau   per-particle mean |rho - rho_post| in the plateau 0.25 r_sh < r < 0.75 r_sh
                       (0.05 < r < 0.15 at t = 0.6): the post-shock region away from the wall-heated
                       centre (primary metric); plateau_density_ratio = mean rho there / rho_post;
      L1_q             per-particle mean |q - q_exact| over 0 < r < r_valid for q = rho, P, v (radial
                       velocity v_r), u; L1_q_post (r < r_sh) and L1_q_pre (r_sh < r < r_valid);
      L1rel_q          sum |q - q_exact| / sum |q_exact| over 0 < r < r_valid;
      wall_heating_rho mean rho of particles with r < 0.25 r_sh (0.05 at t = 0.6) / rho_post, and
      wall_heating_A   the same for the entropy A = P/rho^gamma / A_post (a report, not a pass/fail);
      r_shock          where the binned density falls below half-way between its maximum and the
                       pre-shock value (:func:`_shock_position`); r_shock_exact = r_sh; h_post (mean
                       h in the plateau); shock_offset_h = (r_shock - r_sh)/h_post (spec: |.| < 2);
      preshock_heating mean u over r_sh + 0.05 < r < r_valid divided by v0^2/2 (spec: < 0.05 for
                       SPHENIX).
    NaN where a region is empty (the post-shock ones at t = 0, all of them for t >= 1/v0).
    """
    resolve_parameters(_THIS, dim, params)
    r, v_r = _radial(fields, dim)
    rho, P, u = (np.asarray(fields[k], dtype=float) for k in ("rho", "P", "u"))
    n = len(rho)
    r_sh = shock_radius(time, gamma)
    r_valid = SIDE / 2 - V0 * time
    exact = exact_solution(r, time, dim, gamma)
    measured = dict(rho=rho, P=P, v=v_r, u=u)
    err = {q: np.abs(measured[q] - exact[q]) for q in QUANTITIES}
    valid = r < r_valid
    post_zone, pre_zone = valid & (r < r_sh), valid & (r >= r_sh)
    post = post_shock_state(dim, gamma)

    plateau = valid & (r > PLATEAU[0] * r_sh) & (r < PLATEAU[1] * r_sh)
    out = {"L1_rho_plateau": _mean(np.abs(rho[plateau] - post["rho"])),
           "plateau_density_ratio": _mean(rho[plateau]) / post["rho"]}
    for q in QUANTITIES:
        out[f"L1_{q}"] = _mean(err[q][valid])
        out[f"L1_{q}_post"] = _mean(err[q][post_zone])
        out[f"L1_{q}_pre"] = _mean(err[q][pre_zone])
        denominator = np.abs(exact[q][valid]).sum()
        out[f"L1rel_{q}"] = float(err[q][valid].sum() / denominator) if valid.any() else float("nan")
    core = valid & (r < CORE_RADIUS * r_sh)
    out["wall_heating_rho"] = _mean(rho[core]) / post["rho"]
    out["wall_heating_A"] = _mean(P[core] / rho[core] ** gamma) / post["A"]
    out["r_shock_exact"] = r_sh
    out["r_shock"] = _shock_position(r, rho, r_valid, dim, gamma, n) if r_sh > 0 else float("nan")
    out["h_post"] = _mean(np.asarray(fields["h"])[plateau])
    out["shock_offset_h"] = (out["r_shock"] - r_sh) / out["h_post"]
    preshock = valid & (r > r_sh + PRESHOCK_GAP)
    out["preshock_heating"] = _mean(u[preshock]) / (0.5 * V0 ** 2)
    return out


def profiles(fields: dict, time: float, gamma: float = 5.0 / 3.0, *, dim: int, **params) -> dict:
    """The radial profiles behind :func:`plot`, for overlaying several runs (``sph compare``):
    coordinate, range, x (each particle's r), measured {q: values}, line, exact {q: values on line},
    labels {q: axis label} for q = rho, P, v (radial velocity), u."""
    resolve_parameters(_THIS, dim, params)
    r, v_r = _radial(fields, dim)
    hi = max(SIDE / 2 - V0 * time, 0.1)
    line = np.linspace(1e-4, hi, 2000)
    return dict(coordinate="$r$", range=(0.0, hi), x=r,
                measured=dict(rho=np.asarray(fields["rho"]), P=np.asarray(fields["P"]), v=v_r,
                              u=np.asarray(fields["u"])),
                line=line, exact=exact_solution(line, time, dim, gamma),
                labels=dict(rho=r"density $\rho$", P="pressure $P$", v="radial velocity $v_r$",
                            u="internal energy $u$"))


def plot(fields: dict, time: float, path, gamma: float = 5.0 / 3.0, *, dim: int,
         title: str | None = None, **params) -> None:
    """Write a 2x2 PNG of rho, P, v_r and u against r (r < 1 - v0 t, the region free of the box
    edges): particles as dots, exact solution as lines. fields: arrays x, v (N,3), rho, P, u."""
    from matplotlib.figure import Figure   # here, so that generating ICs does not load matplotlib

    prof = profiles(fields, time, gamma, dim=dim, **params)
    fig = Figure(figsize=(9, 7), layout="constrained")
    for ax, q in zip(fig.subplots(2, 2).ravel(), prof["labels"]):
        ax.plot(prof["x"], prof["measured"][q], ".", ms=1.5, color="C0", label="particles")
        ax.plot(prof["line"], prof["exact"][q], "-", lw=1, color="C3", label="exact")
        ax.set(xlim=prof["range"], xlabel="$r$", ylabel=prof["labels"][q])
    fig.axes[0].legend(loc="upper right", fontsize="small")
    fig.suptitle(f"Noh implosion {dim}D, t = {time:.3f}" + (f", {title}" if title else ""))
    fig.savefig(path, dpi=150)
