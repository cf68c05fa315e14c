"""Kelvin-Helmholtz growth-rate test (SWIFT's
KelvinHelmholtzGrowthRate_2D/3D): generator, linear theory, mode-amplitude diagnostics, plot.

Dimensionless units. Periodic unit box (unit cube in 3D, the flow uniform along z) of uniform gas,
rho = 1, P = 2.5, gamma = 5/3, with two shear layers: v_x = -0.5 for y < 1/4 - d, a linear ramp to
+0.5 across 1/4 - d < y < 1/4 + d, +0.5 in the middle band, a ramp back across 3/4 +- d and -0.5
above, d = 0.0317. Seed v_y = B sin(4 pi x) [exp(-(y - 1/4)^2/(32 d^2)) + exp(-(y - 3/4)^2/(32 d^2))],
B = 5e-4. Because the density is uniform there is no contact discontinuity (no surface tension):
the test isolates numerical viscosity and noise.

Linear theory (Rayleigh 1880, piecewise-linear shear layer of half-width d and velocity jump 2 U0):
sigma = (U0/(2 d)) sqrt(exp(-4 k d) - (1 - 2 k d)^2) = 3.17 for U0 = 0.5, k = 4 pi, so the kinetic
energy in y, E_y = sum m v_y^2 / 2, grows as exp(2 sigma t) and the mode amplitude M as exp(sigma t).
Diagnostics: E_y (SWIFT's plotSolution), and the McNally, Lyra & Passy (2012) mode amplitude M(t)
of the k = 4 pi mode (spec variant A's estimator), whose t = 0 value for this seed is
:func:`initial_mode_amplitude`. :func:`growth_rate` fits either time series.
"""
from __future__ import annotations

import sys

import numpy as np

from . import ProblemParameter, ProblemParameterError, resolve_parameters
from .lattices import lattice
from ..initial_conditions import InitialConditions

NAME = "kelvin_helmholtz"
DIMENSIONS = (2, 3)
PARAMETERS = (
    ProblemParameter(
        "resolution", int, {2: 128, 3: 64},
        "points per side of the unit box: N = n^2 (2D), n^3 (3D cubic or glass) or 2 (n/2)^3 "
        "(3D bcc, n even)", minimum=4),
    ProblemParameter(
        "layout", str, {2: "cubic", 3: "bcc"},
        "particle layout: square lattice in 2D; bcc or cubic lattice in 3D; or a relaxed glass "
        "(SWIFT offers a 128^2 and a 64^3 glass)",
        choices=("bcc", "cubic", "glass")),
    ProblemParameter(
        "seed_amplitude", float, 5e-4, "amplitude B of the v_y seed (SWIFT: 5e-4)", minimum=0.0),
)

RHO0, P0 = 1.0, 2.5               # uniform density and pressure
U0 = 0.5                           # |v_x| of each stream
D = 0.0317                         # half-width of the linear shear ramps
K = 4.0 * np.pi                    # wavenumber of the seeded mode (two wavelengths in the box)
LAYERS = (0.25, 0.75)              # shear-layer positions in y
END_TIME = 4.0
#: The metrics `sph compare` plots by default.
PRIMARY_METRICS = ("mode_amplitude", "E_y")

_THIS = sys.modules[__name__]


def linear_growth_rate(U0: float = U0, d: float = D, k: float = K) -> float:
    """Incompressible growth rate of the piecewise-linear shear layer (inverse time units):
    sigma = (U0/(2 d)) sqrt(exp(-4 k d) - (1 - 2 k d)^2); U0 k in the vortex-sheet limit d -> 0,
    0 for 2 k d beyond the stability boundary (about 1.28)."""
    if d <= 0:
        return float(U0 * k)
    arg = np.exp(-4.0 * k * d) - (1.0 - 2.0 * k * d) ** 2
    return float(U0 / (2.0 * d) * np.sqrt(arg)) if arg > 0 else 0.0


def shear_velocity(y) -> np.ndarray:
    """v_x(y) of the initial state: -U0 outside, +U0 in the middle band, linear ramps of half-width
    D around y = 1/4 and 3/4 (continuous, as SWIFT's makeIC.py)."""
    y = np.asarray(y, dtype=float)
    rise = np.clip((y - (LAYERS[0] - D)) / (2.0 * D), 0.0, 1.0)
    fall = np.clip((y - (LAYERS[1] - D)) / (2.0 * D), 0.0, 1.0)
    return -U0 + 2.0 * U0 * (rise - fall)


def seed_envelope(y) -> np.ndarray:
    """g(y) = exp(-(y - 1/4)^2/(32 d^2)) + exp(-(y - 3/4)^2/(32 d^2)) of the v_y seed."""
    y = np.asarray(y, dtype=float)
    return sum(np.exp(-(y - c) ** 2 / (32.0 * D ** 2)) for c in LAYERS)


def seed_velocity(x, y, amplitude: float = 5e-4) -> np.ndarray:
    """v_y = B sin(4 pi x) g(y) of the seed."""
    return amplitude * np.sin(K * np.asarray(x, dtype=float)) * seed_envelope(y)


def generate(dim: int, gamma: float = 5.0 / 3.0, eta: float = 1.2348, **params) -> InitialConditions:
    """Particles of the growth-rate test in ``dim`` dimensions (see PARAMETERS).

    Equal masses m = rho0/N on a lattice or glass of the unit box; u = P0/((gamma-1) rho0); v_x from
    :func:`shear_velocity`, v_y from :func:`seed_velocity`; initial h = eta (m/rho0)^(1/dim);
    ids 1..N.
    """
    p = resolve_parameters(_THIS, dim, params)
    layout, n_side = p["layout"], p["resolution"]
    if dim == 2 and layout == "bcc":
        raise ProblemParameterError(
            "InitialConditions: generator 'kelvin_helmholtz', key 'layout': 'bcc' exists in 3D "
            "only; use 'cubic' or 'glass' in 2D")
    if layout == "bcc" and n_side % 2:
        raise ProblemParameterError(
            f"InitialConditions: generator 'kelvin_helmholtz', key 'resolution': a bcc lattice needs "
            f"an even number of points per side, got {n_side}")
    x = lattice(layout, (n_side,) * dim, np.zeros(dim), np.ones(dim), eta=eta)
    n = len(x)
    m = RHO0 / n
    v = np.zeros((n, 3))
    v[:, 0] = shear_velocity(x[:, 1])
    v[:, 1] = seed_velocity(x[:, 0], x[:, 1], p["seed_amplitude"])
    ic = InitialConditions(
        x=x, v=v, m=np.full(n, m), u=np.full(n, P0 / ((gamma - 1.0) * RHO0)),
        h=np.full(n, eta * (m / RHO0) ** (1.0 / dim)), ids=np.arange(1, n + 1, dtype=np.int64),
        box_size=np.ones(3), periodic=np.arange(3) < dim, dim=dim,
        source=f"kelvin_helmholtz generator ({dim}D, {layout}, resolution {n_side})")
    ic.validate()
    return ic


def _mode_weight(y) -> np.ndarray:
    """McNally et al. (2012) weight e(y): exp(-4 pi |y - 1/4|) for y < 1/2, else
    exp(-4 pi |(1 - y) - 1/4|)."""
    y = np.asarray(y, dtype=float)
    return np.where(y < 0.5, np.exp(-K * np.abs(y - 0.25)), np.exp(-K * np.abs((1.0 - y) - 0.25)))


def mode_amplitude(x, v, volume, layer: str | None = None) -> float:
    """McNally et al. (2012) amplitude of the k = 4 pi mode of v_y:
    M = 2 sqrt[(sum s_i / sum d_i)^2 + (sum c_i / sum d_i)^2] with s_i = v_y,i V_i sin(4 pi x_i) e_i,
    c_i = v_y,i V_i cos(4 pi x_i) e_i, d_i = V_i e_i; V_i = m_i/rho_i the particle volume (it
    replaces the cell area of the grid version). x, v: (N, 3) arrays; volume: (N,).
    layer: None sums both halves (McNally's definition: the two layers' modes add, and cancel if
    they drift out of phase); "lower" (y < 1/2) or "upper" measures one shear layer."""
    x, v, volume = np.asarray(x), np.asarray(v), np.asarray(volume, dtype=float)
    w = volume * _mode_weight(x[:, 1])
    if layer is not None:
        if layer not in ("lower", "upper"):
            raise ValueError(f"kelvin_helmholtz.mode_amplitude: layer must be 'lower' or 'upper', "
                             f"got {layer!r}")
        w = np.where((x[:, 1] < 0.5) == (layer == "lower"), w, 0.0)
    s = np.sum(v[:, 1] * np.sin(K * x[:, 0]) * w)
    c = np.sum(v[:, 1] * np.cos(K * x[:, 0]) * w)
    d = np.sum(w)
    return float(2.0 * np.hypot(s / d, c / d))


def initial_mode_amplitude(amplitude: float = 5e-4, n_quad: int = 20001) -> float:
    """M(0) of the continuous seed: the x average of sin^2 is 1/2, so
    M(0) = B int_0^1 g(y) e(y) dy / int_0^1 e(y) dy (trapezoid rule on n_quad points; the
    weight's kinks at 1/4 and 3/4 lie on the grid for n_quad = 4 j + 1)."""
    y = np.linspace(0.0, 1.0, n_quad)
    e = _mode_weight(y)
    return float(amplitude * np.trapezoid(seed_envelope(y) * e, y) / np.trapezoid(e, y))


def _masses(fields: dict) -> np.ndarray:
    """Particle masses: the snapshot's, or the generator's rho0 V / N (equal masses)."""
    if "m" in fields:
        return np.asarray(fields["m"], dtype=float)
    n = len(fields["rho"])
    return np.full(n, RHO0 / n)


def kinetic_energy_y(fields: dict) -> float:
    """E_y = sum m_i v_y,i^2 / 2 (SWIFT's growth diagnostic)."""
    return float(0.5 * np.sum(_masses(fields) * np.asarray(fields["v"])[:, 1] ** 2))


def error_metrics(fields: dict, time: float, gamma: float = 5.0 / 3.0, *, dim: int,
                  **params) -> dict:
    """Growth diagnostics of one snapshot (there is no exact non-linear solution).

    fields: arrays x (N,3), v (N,3), rho (N,) and optionally m. Returns
      E_y                  sum m v_y^2 / 2;
      mode_amplitude       McNally M(t) of the k = 4 pi mode (volumes m/rho);
      mode_amplitude_lower, mode_amplitude_upper  the same restricted to one shear layer (y < 1/2,
                           y > 1/2; each M(0) of the seed, as the layers start in phase);
      mode_amplitude_0     M(0) of the continuous seed (:func:`initial_mode_amplitude`);
      mean_growth_rate     ln(M(t)/M(0))/t, the average growth rate since t = 0 (NaN at t = 0);
      growth_rate_linear   sigma of linear theory (3.17);
      linear_prediction_ratio  M(t) / (M(0) exp(sigma t)): ~1 in the linear phase (the seed is not
                           the eigenmode, so a transient lowers it at first), < 1 once saturated.
    """
    p = resolve_parameters(_THIS, dim, params)
    m = _masses(fields)
    volume = m / np.asarray(fields["rho"], dtype=float)
    M = mode_amplitude(fields["x"], fields["v"], volume)
    M0 = initial_mode_amplitude(p["seed_amplitude"])
    sigma = linear_growth_rate()
    with np.errstate(divide="ignore", invalid="ignore"):
        mean_rate = float(np.log(M / M0) / time) if time > 0 and M0 > 0 else float("nan")
        ratio = float(M / (M0 * np.exp(sigma * time))) if M0 > 0 else float("nan")
    layers = {f"mode_amplitude_{k}": mode_amplitude(fields["x"], fields["v"], volume, k)
              for k in ("lower", "upper")}
    return {"E_y": kinetic_energy_y(fields), "mode_amplitude": M, **layers, "mode_amplitude_0": M0,
            "mean_growth_rate": mean_rate, "growth_rate_linear": sigma,
            "linear_prediction_ratio": ratio}


def growth_rate(times, values, *, quantity: str = "E_y", low: float = 10.0,
                high: float = 100.0) -> dict:
    """Linear growth rate from a time series of E_y (grows as exp(2 sigma t)) or of the mode
    amplitude M (quantity="M", grows as exp(sigma t)).

    The fit window (spec metric) holds the points whose energy is ``low`` times above its t = 0
    value and ``high`` times below its maximum (saturation); for M the factors are their square
    roots; only points up to the maximum count (the decay after saturation is excluded).
    Returns sigma (slope of ln E_y over 2, or of ln M), t_start, t_end, n_points (NaN sigma when
    fewer than 3 points qualify).
    """
    t, val = np.asarray(times, dtype=float), np.asarray(values, dtype=float)
    if quantity not in ("E_y", "M"):
        raise ValueError(f"kelvin_helmholtz.growth_rate: quantity must be 'E_y' or 'M', "
                         f"got {quantity!r}")
    power = 2.0 if quantity == "E_y" else 1.0
    lo_f, hi_f = low ** (power / 2.0), high ** (power / 2.0)
    peak = int(np.argmax(val))
    window = np.zeros(t.shape, dtype=bool)
    window[:peak + 1] = (val[:peak + 1] > lo_f * val[0]) & (val[:peak + 1] < val[peak] / hi_f)
    if window.sum() < 3:
        return {"sigma": float("nan"), "t_start": float("nan"), "t_end": float("nan"),
                "n_points": int(window.sum())}
    slope = np.polyfit(t[window], np.log(val[window]), 1)[0]
    return {"sigma": float(slope / power), "t_start": float(t[window][0]),
            "t_end": float(t[window][-1]), "n_points": int(window.sum())}


def plot(fields: dict, time: float, path, gamma: float = 5.0 / 3.0, *, dim: int,
         title: str | None = None, **params) -> None:
    """Write a PNG: particles coloured by v_x and by v_y in the x-y plane (3D: the slab |z - 1/2| <
    one smoothing length), with E_y and M in the title."""
    from matplotlib.figure import Figure   # here, so that generating ICs does not load matplotlib

    metrics = error_metrics(fields, time, gamma, dim=dim, **params)
    x, v = np.asarray(fields["x"]), np.asarray(fields["v"])
    show = np.ones(len(x), dtype=bool) if dim == 2 else \
        np.abs(x[:, 2] - 0.5) < np.asarray(fields["h"])
    fig = Figure(figsize=(11, 5), layout="constrained")
    for ax, k, label in zip(fig.subplots(1, 2), (0, 1), ("$v_x$", "$v_y$")):
        lim = max(float(np.max(np.abs(v[show, k]))), 1e-30)
        sc = ax.scatter(x[show, 0], x[show, 1], c=v[show, k], s=1.0, cmap="RdBu_r", vmin=-lim,
                        vmax=lim, linewidths=0)
        ax.set(xlim=(0, 1), ylim=(0, 1), aspect="equal", xlabel="$x$", ylabel="$y$")
        fig.colorbar(sc, ax=ax, label=label)
    fig.suptitle(f"Kelvin-Helmholtz growth rate {dim}D, t = {time:.3f}: E_y = {metrics['E_y']:.3e}, "
                 f"M = {metrics['mode_amplitude']:.3e}" + (f", {title}" if title else ""))
    fig.savefig(path, dpi=120)
