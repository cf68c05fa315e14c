"""Square test (Saitoh & Makino 2013; Hopkins 2013): generator, the
static reference solution, error metrics and a plot.

Dimensionless units. 2D periodic unit box, gamma = 5/3 by default, gas at rest; a central square
0.25 < x, y < 0.75 of density 4 in a background of density 1, in pressure equilibrium at P = 2.5.
The correct answer is that nothing happens; spurious surface tension rounds the square.

Metrics (spec "Error metrics"): the pressure noise over the particles; the density interpolated onto
a 256^2 pixel grid with the SPH kernel, rho_grid(x) = sum_j m_j W(|x - x_j|, h_j), compared with the
same interpolation of the initial particles (L1_shape) and thresholded at 2.5 in the four corner
zones (corner fill); the kinetic energy relative to the thermal energy. The interpolation is
analysis, not the hot path: numpy and scipy's cKDTree.
"""
from __future__ import annotations

import sys

import numpy as np

from . import ProblemParameter, ProblemParameterError, resolve_parameters
from .lattices import lattice, lattice_count
from ..initial_conditions import InitialConditions

NAME = "square_test"
DIMENSIONS = (2,)
PARAMETERS = (
    ProblemParameter(
        "resolution", int, 64,
        "L: outer lattice points per unit length (multiple of 4); equal masses: L^2 - (L/2)^2 "
        "outer + L^2 inner particles (spacing 1/(2L)); unequal masses: one 2L x 2L lattice",
        minimum=4),
    ProblemParameter(
        "masses", str, "equal",
        "equal: two lattices of equal-mass particles (SWIFT makeIC.py); unequal: one lattice, "
        "4x heavier particles inside the square (makeICDifferentMasses.py)",
        choices=("equal", "unequal")),
    ProblemParameter(
        "layout", str, "cubic",
        "cubic: square lattices (SWIFT makeIC.py); glass: relaxed glasses with the same number "
        "densities, the outer one cut to the outside of the square, the inner one scaled into it",
        choices=("cubic", "glass")),
)

RHO_IN, RHO_OUT, PRESSURE = 4.0, 1.0, 2.5
SQUARE = (0.25, 0.75)             # the square along x and y
END_TIME = 4.0
GRID = 256                        # pixels per side of the interpolation grid
CORNER = 0.05                     # side of each corner zone, just inside the square
CORNER_THRESHOLD = 2.5            # a corner pixel is "filled" when rho_grid > this
JUMP = RHO_IN - RHO_OUT           # the density jump that normalises L1_shape
#: The metrics `sph compare` plots by default (lower is better for both; corner_fill, where higher
#: is better, is in its tables).
PRIMARY_METRICS = ("L1_shape", "P_noise_mean")

_THIS = sys.modules[__name__]


def _check_resolution(L: int) -> None:
    if L % 4:
        raise ProblemParameterError(
            f"InitialConditions: generator 'square_test', key 'resolution': the square's edges lie "
            f"between lattice points only for a multiple of 4, got {L}")


def _inside(x: np.ndarray) -> np.ndarray:
    lo, hi = SQUARE
    return (x[:, 0] > lo) & (x[:, 0] < hi) & (x[:, 1] > lo) & (x[:, 1] < hi)


def particle_count(dim: int = 2, **params) -> int:
    """The particles of :func:`generate` before the outer lattice is cut (2 L^2; unequal masses
    4 L^2), without making them."""
    p = resolve_parameters(_THIS, dim, params)
    L, layout = p["resolution"], p["layout"]
    if p["masses"] == "equal":
        return 2 * lattice_count(layout, [L, L])
    return lattice_count(layout, [2 * L, 2 * L])


def generate(dim: int = 2, gamma: float = 5.0 / 3.0, eta: float = 1.2348, **params) -> InitialConditions:
    """Particles of the square test (see PARAMETERS for ``resolution`` L and ``masses``).

    equal: outer points ((i + 1/2)/L, (j + 1/2)/L) outside the square and inner points
    (0.25 + (i + 1/2)/(2L), 0.25 + (j + 1/2)/(2L)), i, j = 0..L-1, all of mass 1/L^2;
    unequal: a 2L x 2L lattice, mass 1/(4 L^2) outside and 1/L^2 inside. With layout glass the
    lattices are replaced by glasses of the same number of points per side (the outer one cut,
    so the outer count is only close to 3 L^2/4).
    u = 2.5/((gamma-1) rho) (3.75 and 0.9375 for gamma = 5/3); h_0 = eta/L for every particle
    (SWIFT's choice: the outer spacing); ids 1..N, outer particles first.
    """
    p = resolve_parameters(_THIS, dim, params)
    L, layout = p["resolution"], p["layout"]
    _check_resolution(L)
    lo, hi = SQUARE
    if p["masses"] == "equal":
        outer = lattice(layout, [L, L], [0.0, 0.0], [1.0, 1.0], eta=eta)
        outer = outer[~_inside(outer)]
        inner = lattice(layout, [L, L], [lo, lo], [hi, hi], eta=eta)
        x = np.concatenate([outer, inner])
        m = np.full(len(x), 1.0 / L ** 2)
    else:
        x = lattice(layout, [2 * L, 2 * L], [0.0, 0.0], [1.0, 1.0], eta=eta)
        order = np.argsort(_inside(x), kind="stable")       # outer particles first
        x = x[order]
        m = np.where(_inside(x), 1.0 / L ** 2, 0.25 / L ** 2)
    rho = np.where(_inside(x), RHO_IN, RHO_OUT)
    n = len(x)
    ic = InitialConditions(
        x=x, v=np.zeros((n, 3)), m=m, u=PRESSURE / ((gamma - 1.0) * rho), h=np.full(n, eta / L),
        ids=np.arange(1, n + 1, dtype=np.int64), box_size=np.ones(3),
        periodic=np.array([True, True, False]), dim=2,
        source=f"square_test generator (L = {L}, {p['masses']} masses, {layout})")
    ic.validate()
    return ic


def exact_solution(x, t: float = 0.0, gamma: float = 5.0 / 3.0) -> dict:
    """The static solution at positions x ((N, 2) or (N, 3)) and any time t: arrays rho (4 inside
    the square, 1 outside), P = 2.5, v = 0 (N, 3) and u = P/((gamma-1) rho)."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    rho = np.where(_inside(x), RHO_IN, RHO_OUT)
    P = np.full(len(x), PRESSURE)
    return dict(rho=rho, P=P, v=np.zeros((len(x), 3)), u=P / ((gamma - 1.0) * rho))


def _infer_layout(n: int) -> tuple[int, str]:
    """(L, masses) from the particle count: 7 L^2/4 (equal masses) or 4 L^2 (unequal)."""
    for masses, per in (("equal", 7.0 / 4.0), ("unequal", 4.0)):
        L = int(round(np.sqrt(n / per)))
        if L > 0 and L % 4 == 0 and round(per * L * L) == n:
            return L, masses
    raise ProblemParameterError(f"square_test: {n} particles is neither 7 L^2/4 nor 4 L^2 for a "
                                f"resolution L that is a multiple of 4; pass resolution and masses")


def _masses(fields: dict, eta: float) -> np.ndarray:
    """Particle masses: fields["m"] if given, else rho (h/eta)^2 (exact for equal masses on a
    converged h, where n h^2 = eta^2 and n = rho/m)."""
    if "m" in fields:
        return np.asarray(fields["m"], dtype=float)
    return np.asarray(fields["rho"]) * (np.asarray(fields["h"]) / eta) ** 2


def density_grid(x, m, h, *, kernel: str = "quartic_spline", grid: int = GRID) -> np.ndarray:
    """SPH interpolation of the density onto the centres of a grid x grid pixel array of the
    periodic unit box: rho_grid[k, l] at ((k + 1/2)/grid, (l + 1/2)/grid) (k along x) is
    sum_j m_j W(|x_kl - x_j|, h_j) with the 2D kernel `kernel` and each particle's own h."""
    from scipy.spatial import cKDTree
    from ..kernels import KernelFunction

    kern = KernelFunction(kernel, 2)
    x = np.mod(np.asarray(x, dtype=float)[:, :2], 1.0)
    m, h = np.asarray(m, dtype=float), np.asarray(h, dtype=float)
    c = (np.arange(grid) + 0.5) / grid
    px = np.stack(np.meshgrid(c, c, indexing="ij"), axis=-1).reshape(-1, 2)
    tree = cKDTree(px, boxsize=1.0)
    H = kern.gamma * h
    out = np.zeros(len(px))
    for start in range(0, len(x), 4096):              # bounded memory for the pixel lists
        sl = slice(start, start + 4096)
        hits = tree.query_ball_point(x[sl], H[sl])
        counts = np.fromiter((len(l) for l in hits), dtype=np.int64, count=len(hits))
        if counts.sum() == 0:
            continue
        pix = np.concatenate([np.asarray(l, dtype=np.int64) for l in hits])
        owner = np.repeat(np.arange(len(hits)), counts) + start
        d = px[pix] - x[owner]
        d -= np.round(d)                              # minimum image in the unit box
        r = np.sqrt((d ** 2).sum(axis=1))
        w, _ = kern.evaluate(r / h[owner])
        np.add.at(out, pix, m[owner] * w / h[owner] ** 2)
    return out.reshape(grid, grid)


def corner_mask(grid: int = GRID) -> np.ndarray:
    """Pixels of the four CORNER x CORNER zones just inside the square's corners."""
    c = (np.arange(grid) + 0.5) / grid
    lo, hi = SQUARE
    near = ((c >= lo) & (c <= lo + CORNER)) | ((c >= hi - CORNER) & (c <= hi))
    return near[:, None] & near[None, :]


def initial_fields(gamma: float = 5.0 / 3.0, eta: float = 1.2348, **params) -> dict:
    """The generator's particles as metric input, with h = eta (m/rho)^(1/2) from the exact
    density (the converged h differs near the edges; pass the real initial fields where known)."""
    ic = generate(2, gamma, eta, **params)
    rho = exact_solution(ic.x, 0.0, gamma)["rho"]
    return dict(x=ic.x, v=ic.v, m=ic.m, rho=rho, h=eta * np.sqrt(ic.m / rho), u=ic.u,
                P=np.full(ic.n, PRESSURE))


def error_metrics(fields: dict, time: float, gamma: float = 5.0 / 3.0, *, dim: int = 2,
                  initial: dict | None = None, kernel: str = "quartic_spline", eta: float = 1.2348,
                  **params) -> dict:
    """Errors of a square-test snapshot against the static solution (spec metrics 1-4).

    fields: arrays x (N,3), v (N,3), rho, P, u, h (N,) and, if available, m (else estimated as
    rho (h/eta)^2, exact for equal masses). initial: the same arrays at t = 0 (e.g. the first
    snapshot); default: the generator's particles for ``params`` (or, if none are given, the
    resolution and mass layout inferred from N) with h from the exact density. kernel: the
    interpolation kernel (use the run's). Returns
      P_noise_mean, P_noise_max   mean and max over particles of |P/2.5 - 1|;
      L1_shape                    mean over the 256^2 pixels of |rho_grid - rho_grid(initial)| / 3;
      corner_fill                 fraction of corner-zone pixels with rho_grid > 2.5 (square: ~1,
                                  the equal-area circle: 0);
      corner_fill_initial         the same for the initial particles (the interpolation's own
                                  rounding of the corners at this resolution);
      E_kin_ratio                 sum m v^2/2 / sum m u.
    """
    if dim != 2:
        raise ProblemParameterError(f"square_test exists in 2 dimensions, not {dim}")
    if not params:
        L, masses = _infer_layout(len(fields["rho"]))
        params = dict(resolution=L, masses=masses)
    resolve_parameters(_THIS, dim, params)
    m = _masses(fields, eta)
    P = np.asarray(fields["P"])
    noise = np.abs(P / PRESSURE - 1.0)
    grid = density_grid(fields["x"], m, fields["h"], kernel=kernel)
    if initial is None:
        initial = initial_fields(gamma, eta, **params)
    grid0 = density_grid(initial["x"], _masses(initial, eta), initial["h"], kernel=kernel)
    corners = corner_mask()
    v = np.asarray(fields["v"])
    E_kin = 0.5 * np.sum(m * np.einsum("ij,ij->i", v, v))
    E_th = np.sum(m * np.asarray(fields["u"]))
    return dict(P_noise_mean=float(noise.mean()), P_noise_max=float(noise.max()),
                L1_shape=float(np.mean(np.abs(grid - grid0)) / JUMP),
                corner_fill=float(np.mean(grid[corners] > CORNER_THRESHOLD)),
                corner_fill_initial=float(np.mean(grid0[corners] > CORNER_THRESHOLD)),
                E_kin_ratio=float(E_kin / E_th))


def plot(fields: dict, time: float, path, gamma: float = 5.0 / 3.0, *, dim: int = 2,
         title: str | None = None, kernel: str = "quartic_spline", eta: float = 1.2348,
         **params) -> None:
    """Write a PNG with the interpolated density map (the square's outline drawn) and the
    particles' pressure deviation P/2.5 - 1 (the spurious-surface-tension ring shows here)."""
    from matplotlib.figure import Figure   # here, so that generating ICs does not load matplotlib

    if dim != 2:
        raise ProblemParameterError(f"square_test exists in 2 dimensions, not {dim}")
    grid = density_grid(fields["x"], _masses(fields, eta), fields["h"], kernel=kernel)
    lo, hi = SQUARE
    outline = ([lo, hi, hi, lo, lo], [lo, lo, hi, hi, lo])
    fig = Figure(figsize=(11, 5), layout="constrained")
    ax_rho, ax_P = fig.subplots(1, 2)
    im = ax_rho.imshow(grid.T, origin="lower", extent=(0, 1, 0, 1), cmap="viridis",
                       vmin=RHO_OUT * 0.9, vmax=RHO_IN * 1.05)
    ax_rho.plot(*outline, "w--", lw=0.8)
    fig.colorbar(im, ax=ax_rho, label=r"density $\rho$ (kernel-interpolated)")
    x = np.asarray(fields["x"])
    dP = np.asarray(fields["P"]) / PRESSURE - 1.0
    lim = max(float(np.abs(dP).max()), 1e-6)
    sc = ax_P.scatter(x[:, 0], x[:, 1], c=dP, s=2, cmap="RdBu_r", vmin=-lim, vmax=lim)
    ax_P.plot(*outline, "k--", lw=0.8)
    fig.colorbar(sc, ax=ax_P, label=r"$P/2.5 - 1$")
    for ax in (ax_rho, ax_P):
        ax.set(xlim=(0, 1), ylim=(0, 1), xlabel="$x$", ylabel="$y$", aspect="equal")
    fig.suptitle(f"Square test, t = {time:.3f}" + (f", {title}" if title else ""))
    fig.savefig(path, dpi=150)
