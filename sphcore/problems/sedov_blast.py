"""Sedov-Taylor blast wave: generator, similarity solution, metrics, plot.

Dimensionless units. Periodic unit box [0, 1]^dim of gas with rho0 = 1, P0 = 1e-6 at rest; the energy
E0 = 1 is given as internal energy, in equal shares, to the ``n_inject`` particles closest to the
centre. In 1D E0 is the energy per unit area of the whole symmetric slab, in 2D per unit length.
"""
from __future__ import annotations

import sys
from functools import lru_cache

import numpy as np

from . import ProblemParameter, ProblemParameterError, resolve_parameters
from .lattices import lattice
from ..initial_conditions import InitialConditions

NAME = "sedov_blast"
DIMENSIONS = (1, 2, 3)
PARAMETERS = (
    ProblemParameter(
        "resolution", int, {1: 1001, 2: 128, 3: 32},
        "points per side of the unit box: N = n (1D), n^2 (2D), n^3 (3D cubic or glass) or "
        "2 (n/2)^3 (3D bcc, n even)", minimum=2),
    ProblemParameter(
        "layout", str, {1: "cubic", 2: "cubic", 3: "bcc"},
        "particle layout: bcc or cubic (square in 2D, uniform in 1D) lattice, or a relaxed glass "
        "(SWIFT's 2D and 3D set-ups)",
        choices=("bcc", "cubic", "glass")),
    ProblemParameter(
        "n_inject", int, {1: 3, 2: 21, 3: 15},
        "number of particles closest to the centre sharing E0 (3D bcc: 15 = 1 + 8 + 6, the centre "
        "and its two nearest shells)", minimum=1),
)

E0, RHO0, P0 = 1.0, 1.0, 1.0e-6   # blast energy, background density and pressure
CENTRE = 0.5                       # blast position along every used axis
END_TIME = 0.05
SHELL = {1: (0.08, 0.25), 2: (0.15, 0.35), 3: (0.2, 0.45)}   # L1 region at END_TIME, ~ r_s(t)
BIN_WIDTH = 0.01                   # radial bins of the measured shock radius
QUANTITIES = ("rho", "P", "v", "u")

_THIS = sys.modules[__name__]
_SURFACE = {1: 2.0, 2: 2.0 * np.pi, 3: 4.0 * np.pi}   # "area" of the unit sphere, both sides in 1D


def generate(dim: int, gamma: float = 5.0 / 3.0, eta: float = 1.2348, **params) -> InitialConditions:
    """Particles of the Sedov blast in ``dim`` dimensions (see PARAMETERS).

    Equal masses m = rho0/N on a lattice or glass of the unit box; u = P0/((gamma-1) rho0), except
    u = E0/(n_inject m) on the n_inject particles nearest the centre (ties broken by index);
    initial h = eta (m/rho0)^(1/dim); ids 1..N.
    """
    p = resolve_parameters(_THIS, dim, params)
    if p["layout"] == "bcc" and p["resolution"] % 2:
        raise ProblemParameterError(
            f"InitialConditions: generator 'sedov_blast', key 'resolution': a bcc lattice needs an "
            f"even number of points per side, got {p['resolution']}")
    x = lattice(p["layout"], (p["resolution"],) * dim, np.zeros(dim), np.ones(dim), eta=eta)
    n = len(x)
    if p["n_inject"] > n:
        raise ProblemParameterError(
            f"InitialConditions: generator 'sedov_blast', key 'n_inject': {p['n_inject']} exceeds "
            f"the {n} particles")
    m = RHO0 / n
    u = np.full(n, P0 / ((gamma - 1.0) * RHO0))
    r = np.linalg.norm(x[:, :dim] - CENTRE, axis=1)
    u[np.argsort(r, kind="stable")[:p["n_inject"]]] = E0 / (p["n_inject"] * m)
    ic = InitialConditions(
        x=x, v=np.zeros((n, 3)), m=np.full(n, m), u=u, h=np.full(n, eta * (m / RHO0) ** (1.0 / dim)),
        ids=np.arange(1, n + 1, dtype=np.int64), box_size=np.ones(3),
        periodic=np.arange(3) < dim, dim=dim,
        source=f"sedov_blast generator ({dim}D, {p['layout']}, resolution {p['resolution']})")
    ic.validate()
    return ic


# Similarity solution: Kamm & Timmes (2007) parametrisation, uniform background (w = 0), standard
# case. The parameter is s = c V - 1 in [0, s_2], V the similarity velocity; s = 0 at the centre
# and s_2 = (gamma-1)/(gamma+1) at the shock. Using s (not V) keeps full precision near the centre,
# where r/r_s ~ s^(-alpha_2) with a small exponent.

def _check_gamma(gamma: float) -> None:
    if not (1.0 < gamma < 7.0) or abs(gamma - 2.0) < 1e-6:
        raise ValueError(f"sedov_blast: the standard Sedov solution needs 1 < gamma < 7 and "
                         f"gamma != 2, got {gamma}")


def _profiles(s: np.ndarray, dim: int, gamma: float):
    """lambda = r/r_s and f = v/v_2, g = rho/rho_2, h = P/P_2 (post-shock values _2) at s."""
    j, gm = dim, gamma
    a, b, c = (j + 2) * (gm + 1) / 4, (gm + 1) / (gm - 1), (j + 2) * gm / 2
    d = (j + 2) * (gm + 1) / ((j + 2) * (gm + 1) - 2 * (2 + j * (gm - 1)))
    e = (2 + j * (gm - 1)) / 2
    alpha0 = 2 / (j + 2)
    alpha2 = -(gm - 1) / (2 * (gm - 1) + j)
    alpha1 = (j + 2) * gm / (2 + j * (gm - 1)) * (2 * j * (2 - gm) / (gm * (j + 2) ** 2) - alpha2)
    alpha3 = j / (2 * (gm - 1) + j)
    alpha4 = (j + 2) * alpha1 / (2 - gm)
    alpha5 = -2 / (2 - gm)
    V = (1 + s) / c
    x1, x2, x3, x4 = a * V, b * s, d * (1 - e * V), b * (1 - c * V / gm)
    lam = x1 ** -alpha0 * x2 ** -alpha2 * x3 ** -alpha1
    f = x1 * lam
    g = x2 ** alpha3 * x3 ** alpha4 * x4 ** alpha5
    h = x1 ** (alpha0 * j) * x3 ** (alpha4 - 2 * alpha1) * x4 ** (1 + alpha5)
    return lam, f, g, h


def _s_of_lambda(lam: np.ndarray, dim: int, gamma: float) -> np.ndarray:
    """Invert lambda(s) (increasing) by bisection in log s, vectorised."""
    log_lo = np.full(lam.shape, np.log(1e-300))
    log_hi = np.full(lam.shape, np.log((gamma - 1) / (gamma + 1)))
    for _ in range(64):
        mid = 0.5 * (log_lo + log_hi)
        below = _profiles(np.exp(mid), dim, gamma)[0] < lam
        log_lo, log_hi = np.where(below, mid, log_lo), np.where(below, log_hi, mid)
    return np.exp(0.5 * (log_lo + log_hi))


@lru_cache(maxsize=None)
def xi0(dim: int, gamma: float = 5.0 / 3.0) -> float:
    """Dimensionless shock-radius constant: r_s = xi0 (E0 t^2/rho0)^(1/(dim+2)).

    From E0 = int (rho v^2/2 + P/(gamma-1)) dV over the blast, which in the similarity variables is
    E0 = alpha rho0 r_s^(dim+2)/t^2 with alpha = 8 S_dim I / ((gamma^2-1)(dim+2)^2),
    I = int_0^1 (g f^2 + h) lambda^(dim-1) dlambda and S_dim the unit sphere's surface (2 in 1D).
    """
    _check_gamma(gamma)
    nodes, weights = np.polynomial.legendre.leggauss(256)
    lam = 0.5 * (nodes + 1.0)
    _, f, g, h = _profiles(_s_of_lambda(lam, dim, gamma), dim, gamma)
    integral = 0.5 * np.sum(weights * (g * f ** 2 + h) * lam ** (dim - 1))
    alpha = 8.0 * _SURFACE[dim] * integral / ((gamma ** 2 - 1.0) * (dim + 2) ** 2)
    return float(alpha ** (-1.0 / (dim + 2)))


def shock_radius(t: float, dim: int, gamma: float = 5.0 / 3.0, E0: float = E0,
                 rho0: float = RHO0) -> float:
    """r_s(t) = xi0 (E0 t^2/rho0)^(1/(dim+2)) (length units)."""
    return xi0(dim, gamma) * (E0 * t ** 2 / rho0) ** (1.0 / (dim + 2))


def exact_solution(r, t: float, dim: int, gamma: float = 5.0 / 3.0, E0: float = E0,
                   rho0: float = RHO0, P0: float = 0.0) -> dict:
    """Sedov-Taylor solution at radii r (array) and time t: arrays rho, P, v (radial), u.

    Inside the shock the similarity solution (which assumes P0 = 0); outside rho0, P0, v = 0.
    At r = 0, rho -> 0 and u -> infinity (u is huge but finite there).
    """
    r = np.asarray(r, dtype=float)
    rho, P, v = np.full(r.shape, rho0), np.full(r.shape, P0), np.zeros(r.shape)
    if t > 0:
        r_s = shock_radius(t, dim, gamma, E0, rho0)
        v_s = 2.0 * r_s / ((dim + 2) * t)
        inside = r < r_s
        _, f, g, h = _profiles(_s_of_lambda(r[inside] / r_s, dim, gamma), dim, gamma)
        rho[inside] = rho0 * (gamma + 1) / (gamma - 1) * g
        v[inside] = 2.0 * v_s / (gamma + 1) * f
        P[inside] = 2.0 * rho0 * v_s ** 2 / (gamma + 1) * h
    return dict(rho=rho, P=P, v=v, u=P / ((gamma - 1.0) * rho))


def _radial(fields: dict, dim: int):
    """Radius from the centre and radial velocity of each particle."""
    dx = fields["x"][:, :dim] - CENTRE
    r = np.linalg.norm(dx, axis=1)
    v_r = np.sum(dx * fields["v"][:, :dim], axis=1) / np.where(r > 0, r, 1.0)
    return r, v_r


def error_metrics(fields: dict, time: float, gamma: float = 5.0 / 3.0, *, dim: int,
                  **params) -> dict:
    """Errors of a Sedov snapshot against the similarity solution (spec metrics 1-3).

    fields: arrays x (N,3), v (N,3), rho, P, u, h (N,). Returns
      L1_q            per-particle mean |q - q_exact| for q = rho, P, v (radial velocity v_r), u in
                      the shell lo < r < hi, (lo, hi) = SHELL[dim] scaled by r_s(time)/r_s(0.05);
      r_shock         centre of the radial bin (width 0.01) of largest mean density;
      r_shock_exact   r_s(time);
      peak_density_ratio  that bin's mean density / (rho0 (gamma+1)/(gamma-1));
      h_shell         mean smoothing length in that bin.
    NaN for the L1 norms if the shell holds no particle.
    """
    resolve_parameters(_THIS, dim, params)
    r, v_r = _radial(fields, dim)
    exact = exact_solution(r, time, dim, gamma, E0, RHO0, P0)
    measured = dict(rho=fields["rho"], P=fields["P"], v=v_r, u=fields["u"])
    r_s = shock_radius(time, dim, gamma)
    lo, hi = np.array(SHELL[dim]) * r_s / shock_radius(END_TIME, dim, gamma)
    shell = (r > lo) & (r < hi)
    out = {f"L1_{q}": float(np.mean(np.abs(measured[q] - exact[q])[shell])) if shell.any()
           else float("nan") for q in QUANTITIES}

    bins = (r / BIN_WIDTH).astype(int)
    count = np.bincount(bins)
    with np.errstate(invalid="ignore"):
        rho_binned = np.bincount(bins, fields["rho"]) / count
    peak = int(np.nanargmax(rho_binned))
    out.update(r_shock=(peak + 0.5) * BIN_WIDTH, r_shock_exact=r_s,
               peak_density_ratio=float(rho_binned[peak] / (RHO0 * (gamma + 1) / (gamma - 1))),
               h_shell=float(np.mean(fields["h"][bins == peak])))
    return out


def plot(fields: dict, time: float, path, gamma: float = 5.0 / 3.0, *, dim: int,
         title: str | None = None, **params) -> None:
    """Write a 2x2 PNG of rho, P, v_r and u against r: particles as dots, exact solution as lines.

    fields: arrays x (N,3), v (N,3), rho, P, u. title: e.g. the scheme name, appended to the time.
    u is drawn on a log scale from a third of the background value to 30 times the exact value at
    0.1 r_s (the exact u diverges at the centre).
    """
    from matplotlib.figure import Figure   # here, so that generating ICs does not load matplotlib

    resolve_parameters(_THIS, dim, params)
    r, v_r = _radial(fields, dim)
    r_line = np.linspace(1e-4, CENTRE, 2000)
    exact = exact_solution(r_line, time, dim, gamma, E0, RHO0, P0)
    measured = dict(rho=fields["rho"], P=fields["P"], v=v_r, u=fields["u"])
    labels = dict(rho=r"density $\rho$", P="pressure $P$", v="radial velocity $v_r$",
                  u="internal energy $u$")
    fig = Figure(figsize=(9, 7), layout="constrained")
    for ax, q in zip(fig.subplots(2, 2).ravel(), labels):
        ax.plot(r, measured[q], ".", ms=1.5, color="C0", label="particles")
        ax.plot(r_line, exact[q], "-", lw=1, color="C3", label="exact")
        ax.set(xlim=(0, CENTRE), xlabel="$r$", ylabel=labels[q])
    if time > 0:   # u diverges at the centre: show up to 30 times its exact value at 0.1 r_s
        u_inner = exact_solution([0.1 * shock_radius(time, dim, gamma)], time, dim, gamma)["u"][0]
        fig.axes[3].set(yscale="log", ylim=(P0 / ((gamma - 1) * RHO0) / 3, 30 * u_inner))
    fig.axes[0].legend(loc="upper left", fontsize="small")
    fig.suptitle(f"Sedov blast {dim}D, t = {time:.3f}" + (f", {title}" if title else ""))
    fig.savefig(path, dpi=150)
