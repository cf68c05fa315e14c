"""Expansion into vacuum: a uniform slab of gas at rest between two empty regions.

Dimensionless units. Box [0, 2] along x (2 x 0.5 in 2D, 2 x 0.5 x 0.5 in 3D), periodic on every used
axis. Gas (rho0 = 1, P0 = 1, at rest) fills |x - 1| < 0.25; the rest of the box is empty. Each edge
is a Riemann problem against vacuum (Toro 2009, section 4.6): a rarefaction whose head moves into
the gas at the sound speed c0 and whose front (where rho falls to 0) moves out at 2 c0/(gamma - 1),
3.87 for gamma = 5/3. The two heads meet at the centre at t = 0.25/c0 (0.19) and the fronts reach
the periodic images at t = 0.75 (gamma - 1)/(2 c0) (0.19); until then the exact solution below
holds. The end time is 0.1, as SWIFT's Vacuum examples.

A particle method is compared with the exact flow along its own particles: a fluid element that
starts a distance s inside an edge keeps the mass rho0 s (per unit cross-section) between itself
and the vacuum, so its exact position and velocity follow from the mass profile of the fan
(:func:`lagrangian_position`). The outermost layer of particles (s = half the lattice spacing)
is the gas front a particle code can resolve; the metrics compare it and every other particle with
its exact trajectory, and report the vacuum boundary 2 c0 t/(gamma - 1) beside it.
Equal-mass particles on a glass (2D and 3D; SWIFT's set-up) or a cubic lattice. On a lattice the
outermost layer of particles stays exactly planar: once the layers part by more than a kernel
support, each layer alone gives its particles their neighbour number at h ~ 2 spacings, so its SPH
density cannot fall below ~ (its mass per area) / (2 h); the layers stop pushing each other and
coast, frozen at rho ~ 0.4 rho0 (2D), and the front lags the exact one by ~10 per cent of its
distance at t = 0.1 in every scheme. Only broken symmetry lets the layers spread: a random offset
of 1e-6 spacings already halves the lag by t = 0.1 (single-precision arithmetic does that to a
lattice by itself); a glass has no such layers. In 1D the problem has no such degeneracy.
"""
from __future__ import annotations

import sys
import warnings

import numpy as np

from . import ProblemParameter, ProblemParameterError, resolve_parameters
from .glass import tiled
from .lattices import lattice
from ..initial_conditions import InitialConditions

NAME = "vacuum"
DIMENSIONS = (1, 2, 3)
PARAMETERS = (
    ProblemParameter(
        "resolution", int, {1: 800, 2: 256, 3: 64},
        "points per unit length (the slab is 0.5 wide: N = n/2 in 1D, n^2/8 in 2D, n^3/32 in 3D "
        "; a multiple of 4, of 32 for glass)", minimum=4),
    ProblemParameter(
        "layout", str, {1: "cubic", 2: "glass", 3: "glass"},
        "particle layout: a relaxed glass (2D and 3D, SWIFT's choice: tiles of 16 points per side) "
        "or a cubic (square/uniform) lattice, whose perfectly aligned layers do not expand into "
        "the vacuum in 2D and 3D (see the module docstring)", choices=("cubic", "glass")),
)

#: Points per side of the glass tile (relaxed once and cached, see sphcore.problems.glass).
GLASS_TILE = 16

RHO0, P0 = 1.0, 1.0                # density and pressure of the slab
SIDE = 2.0                         # box length along x
WIDTH = 0.5                        # box length across (2D, 3D) and slab width
CENTRE = 1.0                       # slab centre along x
EDGES = (CENTRE - 0.5 * WIDTH, CENTRE + 0.5 * WIDTH)
END_TIME = 0.1
QUANTITIES = ("rho", "v")
#: The metrics `sph compare` plots by default.
PRIMARY_METRICS = ("front_lag", "front_velocity_error", "L1_rho")

_THIS = sys.modules[__name__]


def sound_speed(gamma: float = 5.0 / 3.0) -> float:
    """c0 = sqrt(gamma P0 / rho0) of the slab."""
    if not gamma > 1.0:
        raise ValueError(f"vacuum: gamma must exceed 1, got {gamma}")
    return float(np.sqrt(gamma * P0 / RHO0))


def front_speed(gamma: float = 5.0 / 3.0) -> float:
    """Speed 2 c0/(gamma - 1) of the vacuum boundary (velocity units)."""
    return 2.0 * sound_speed(gamma) / (gamma - 1.0)


def valid_until(gamma: float = 5.0 / 3.0) -> float:
    """Last time of the exact solution: the rarefaction heads meet at the centre, or the fronts
    meet their periodic images, whichever comes first."""
    return min(0.5 * WIDTH / sound_speed(gamma), 0.5 * (SIDE - WIDTH) / front_speed(gamma))


def particle_count(dim: int, **params) -> int:
    """(resolution/2)^dim of :func:`generate` (the glass's tiling gives as many), without making
    the particles."""
    return (resolve_parameters(_THIS, dim, params)["resolution"] // 2) ** dim


def generate(dim: int, gamma: float = 5.0 / 3.0, eta: float = 1.2348, **params) -> InitialConditions:
    """The slab in ``dim`` dimensions (see PARAMETERS). Equal masses m = rho0 V / N; u = P0/((gamma-1)
    rho0); initial h = eta (m/rho0)^(1/dim); ids 1..N in lattice order."""
    p = resolve_parameters(_THIS, dim, params)
    n, layout = p["resolution"], p["layout"]
    if dim == 1 and layout == "glass":
        raise ProblemParameterError(
            "InitialConditions: generator 'vacuum', key 'layout': 'glass' does not exist in 1D "
            "(a relaxed 1D arrangement is the lattice); use 'cubic'")
    multiple = {"cubic": 4, "glass": 2 * GLASS_TILE}[layout]
    if n % multiple:
        raise ProblemParameterError(
            f"InitialConditions: generator 'vacuum', key 'resolution': {dim}D {layout} needs a "
            f"multiple of {multiple}, got {n}")
    per_side = (n // 2,) + (n // 2,) * (dim - 1)
    lo = np.r_[EDGES[0], np.zeros(dim - 1)]
    hi = np.r_[EDGES[1], np.full(dim - 1, WIDTH)]
    if layout == "glass":
        x = tiled(GLASS_TILE, GLASS_TILE * WIDTH / per_side[0], lo, hi, eta=eta)
    else:
        if dim > 1:
            warnings.warn("vacuum: on a lattice in 2D or 3D the planar layers of the edge keep their "
                          "density and the front stalls (see sphcore.problems.vacuum); use layout glass",
                          RuntimeWarning, stacklevel=2)
        x = lattice(layout, per_side, lo, hi, eta=eta)
    volume = WIDTH ** dim
    count = len(x)
    m = RHO0 * volume / count
    ic = InitialConditions(
        x=x, v=np.zeros((count, 3)), m=np.full(count, m), u=np.full(count, P0 / ((gamma - 1.0) * RHO0)),
        h=np.full(count, eta * (m / RHO0) ** (1.0 / dim)), ids=np.arange(1, count + 1, dtype=np.int64),
        box_size=np.r_[SIDE, np.full(dim - 1, WIDTH), np.ones(3 - dim)], periodic=np.arange(3) < dim,
        dim=dim, source=f"vacuum generator ({dim}D, {layout}, resolution {n})")
    ic.validate()
    return ic


def exact_solution(x, t: float, gamma: float = 5.0 / 3.0) -> dict:
    """Exact density rho, pressure P and velocity v (along x) at positions x and time t
    (0 <= t <= valid_until). Beyond the vacuum boundaries rho = P = 0 and v is the front's."""
    x = np.asarray(x, dtype=float)
    c0 = sound_speed(gamma)
    right = x >= CENTRE
    xi = np.where(right, x - EDGES[1], EDGES[0] - x) / t if t > 0 else np.where(
        np.abs(x - CENTRE) < 0.5 * WIDTH, -np.inf, np.inf)
    xi = np.minimum(xi, front_speed(gamma))
    fan = xi > -c0
    speed = np.where(fan, 2.0 / (gamma + 1.0) * (c0 + xi), 0.0)
    c_local = np.where(fan, c0 - 0.5 * (gamma - 1.0) * speed, c0)
    rho = RHO0 * (np.maximum(c_local, 0.0) / c0) ** (2.0 / (gamma - 1.0))
    return dict(rho=rho, P=P0 * (rho / RHO0) ** gamma, v=np.where(right, speed, -speed))


def lagrangian_position(s, t: float, gamma: float = 5.0 / 3.0) -> np.ndarray:
    """Exact outward distance, beyond the initial edge, at time t of the fluid element that started a
    distance s >= 0 inside that edge (negative: still inside). In the fan the mass rho0 s outside
    the element equals rho0 c0 t eta^((gamma+1)/(gamma-1)) with eta = c/c0 its sound-speed ratio, so
    eta = (s/(c0 t))^((gamma-1)/(gamma+1)) and the element sits at xi = 2 c0 (1 - (gamma+1) eta/2)
    / (gamma - 1) (xi t from the edge); elements with s > c0 t have not moved."""
    s = np.asarray(s, dtype=float)
    c0 = sound_speed(gamma)
    if t <= 0:
        return -s
    eta = np.minimum(s / (c0 * t), 1.0) ** ((gamma - 1.0) / (gamma + 1.0))
    xi = 2.0 * c0 / (gamma - 1.0) * (1.0 - 0.5 * (gamma + 1.0) * eta)
    return np.where(s < c0 * t, xi * t, -s)


def _sides(x):
    """+1 for the right half of the box, -1 for the left."""
    return np.where(x >= CENTRE, 1.0, -1.0)


def error_metrics(fields: dict, time: float, gamma: float = 5.0 / 3.0, *, dim: int, **params) -> dict:
    """Errors of a snapshot against the exact expansion (dimensionless units of the problem).

    fields: arrays x (N,3), v (N,3), rho, h (N,) and optionally m (N,) (else equal masses).
    The particles' mass coordinates come from their order along x on each side (the planar flow
    keeps it), averaged over each cross-section's worth of particles (a lattice layer): such a
    group with outer mass M per unit cross-section (half its own included) started at s = M/rho0
    inside the edge, and its exact position is lagrangian_position(s). Returns
      front_position        mean over both sides of how far the outermost particle is beyond its
                            initial edge (the extent of the gas);
      front_position_exact  the vacuum boundary's 2 c0 t/(gamma - 1);
      front_lag             mean over both sides of (exact Lagrangian - measured) distance of the
                            outermost layer (one cross-section of particles, s = half a spacing):
                            > 0 when the front lags;
      front_velocity, front_velocity_exact, front_velocity_error  mean outward v_x of the
                            outermost layers, the exact one at their exact positions, and their
                            difference (exact - measured);
      front_speed_vacuum    2 c0/(gamma - 1);
      max_lag               the largest (exact - measured) outward distance over all particles
                            (on a glass the order along x mixes neighbouring layers, so near the
                            front, where the exact position varies fastest with s, this is a few
                            H0 even when the front is right);
      L1_rho, L1_v          per-particle mean |q - q_exact(x)| (outward v for v);
      h_max                 the largest smoothing length.
    """
    p = resolve_parameters(_THIS, dim, params)
    x, v_x = fields["x"][:, 0], fields["v"][:, 0]
    n_total = len(x)
    m = fields.get("m")
    m = np.full(n_total, RHO0 * WIDTH ** dim / n_total) if m is None else np.asarray(m, dtype=float)
    area = WIDTH ** (dim - 1)
    layer = max(1, int(round(n_total / (p["resolution"] // 2))))   # particles per cross-section
    exact = exact_solution(x, time, gamma)
    side = _sides(x)
    outward = side * (x - np.where(side > 0, EDGES[1], EDGES[0]))
    out = {"front_position_exact": front_speed(gamma) * time, "front_speed_vacuum": front_speed(gamma)}
    lags, pos, vel, vel_exact = [], [], [], []
    max_lag = -np.inf
    for s in (-1.0, 1.0):
        mine = np.flatnonzero(side == s)
        if mine.size == 0:
            continue
        order = mine[np.argsort(-outward[mine], kind="stable")]        # outermost first
        mass = np.cumsum(m[order]) - 0.5 * m[order]
        # particles of one lattice layer share their initial s: the layer's mean mass coordinate
        starts = np.arange(0, order.size, layer)
        counts = np.diff(np.r_[starts, order.size])
        layer_mass = np.repeat(np.add.reduceat(mass, starts) / counts, counts)
        target = lagrangian_position(layer_mass / (RHO0 * area), time, gamma)
        lag = target - outward[order]
        max_lag = max(max_lag, float(lag.max()))
        outer = order[:layer]
        pos.append(float(outward[order[0]]))
        lags.append(float(np.mean(lag[:layer])))
        vel.append(float(np.mean(s * v_x[outer])))
        t_pos = float(target[0])
        edge = EDGES[1] if s > 0 else EDGES[0]
        vel_exact.append(float(s * exact_solution(np.array([edge + s * t_pos]), time, gamma)["v"][0]))
    out.update(front_position=_mean(pos), front_lag=_mean(lags), front_velocity=_mean(vel),
               front_velocity_exact=_mean(vel_exact),
               front_velocity_error=_mean(vel_exact) - _mean(vel), max_lag=max_lag,
               L1_rho=float(np.mean(np.abs(fields["rho"] - exact["rho"]))),
               L1_v=float(np.mean(np.abs(v_x - exact["v"]))), h_max=float(np.max(fields["h"])))
    return out


def _mean(values) -> float:
    return float(np.mean(values)) if len(values) else float("nan")


def plot(fields: dict, time: float, path, gamma: float = 5.0 / 3.0, *, dim: int,
         title: str | None = None, **params) -> None:
    """Write a PNG of rho, v_x, P and h against x: particles as dots, the exact solution as lines."""
    from matplotlib.figure import Figure   # here, so that generating ICs does not load matplotlib

    resolve_parameters(_THIS, dim, params)
    x_line = np.linspace(0.0, SIDE, 4000)
    exact = exact_solution(x_line, time, gamma)
    front = front_speed(gamma) * time
    fig = Figure(figsize=(9, 7), layout="constrained")
    axes = fig.subplots(2, 2).ravel()
    measured = dict(rho=fields["rho"], v=fields["v"][:, 0], P=fields["P"], h=fields["h"])
    labels = dict(rho=r"density $\rho$", v="velocity $v_x$", P="pressure $P$", h="smoothing length $h$")
    lim = (EDGES[0] - 1.2 * front, EDGES[1] + 1.2 * front)
    for ax, q in zip(axes, labels):
        ax.plot(fields["x"][:, 0], measured[q], ".", ms=1.5, color="C0", label="particles")
        if q in exact:
            ax.plot(x_line, exact[q], "-", lw=1, color="C3", label="exact")
        ax.set(xlim=lim, xlabel="$x$", ylabel=labels[q])
    axes[0].legend(loc="upper right", fontsize="small")
    fig.suptitle(f"Expansion into vacuum {dim}D, t = {time:.3f}" + (f", {title}" if title else ""))
    fig.savefig(path, dpi=150)
