"""Cooling under multiple time-steps: generator, the static
kernel reference of part 1, energy-budget diagnostics of part 2, plot.

Dimensionless units. Periodic unit box, BCC lattice (default 2 x 16^3 = 8192 particles), equal
masses m = 1/N, rho = 1, gas at rest, gamma = 5/3. Variants:

* ``static`` (part 1, Borrow, Schaller & Bower 2021's cooling-drift figure): u_bg = 10 and the
  particle nearest the centre at u_hot = 1000. The question is what an *inactive* neighbour j of the
  hot particle uses as its pressure once the hot particle has cooled back to u_bg within one of its
  (10x shorter) steps. Density-based SPH (SPHENIX, traditional): P_j = (gamma-1) rho_j u_j contains
  no neighbour energy, so it is exact. Pressure-energy, Pbar_j = (gamma-1) sum_k m_k u_k W_jk, and
  pressure-entropy, Pbar_j = [sum_k m_k A_k^(1/gamma) W_jk]^gamma, contain the hot particle's energy
  with weight f = W_j,hot / sum_k W_jk, so before/after the cooling they differ by
  1 - f + f r and [1 - f + f r^(1/gamma)]^gamma (r = u_hot/u_bg = 100 at equal density): 7.09 and
  2.95 for the cubic spline at eta = 1.2348 (f = 0.062). :func:`static_reference` computes them
  for any kernel, :func:`drift_history` the three drift rules of the spec.
* ``single`` / ``many`` (part 2): u_bg = 1, the central particle (or a random 1 per cent, seed 42,
  no two closer than three mean spacings, i.e. never neighbours) heated to u = 100, with a scene's
  constant-rate Cooling (Lambda_u = 9.9e4 above the floor u = 1) removing it again in ~1e-3. Each
  heated particle radiates 99 m.

The heated particle(s) come first: ids 1..N_hot.
"""
from __future__ import annotations

import sys

import numpy as np

from . import ProblemParameter, ProblemParameterError, resolve_parameters
from .lattices import bcc, lattice_count
from ..initial_conditions import InitialConditions

NAME = "cooling_multidt"
DIMENSIONS = (3,)
PARAMETERS = (
    ProblemParameter(
        "variant", str, "single",
        "'static' (part 1: u_bg 10, hot 1000), 'single' (part 2: u_bg 1, the central particle at "
        "100) or 'many' (part 2: a random 1 per cent at 100)", choices=("static", "single", "many")),
    ProblemParameter(
        "resolution", int, 32, "BCC lattice points per side (even): N = 2 (n/2)^3", minimum=4),
    ProblemParameter("seed", int, 42, "random seed of the 'many' variant's heated particles", minimum=0),
)

#: (u_bg, u_hot) per variant.
ENERGIES = {"static": (10.0, 1000.0), "single": (1.0, 100.0), "many": (1.0, 100.0)}
HEATED_FRACTION = 0.01             # 'many': fraction of particles heated
EXCLUSION = 3.0                    # 'many': smallest separation of heated particles, mean spacings
COOLING_RATE = 9.9e4               # part 2's Lambda_u: 99 per unit u_bg in ~1e-3
END_TIME = 0.1
STATIC_STEPS = 10                  # hot steps the neighbour stays inactive (dt_cold/dt_hot)
#: The metrics `sph compare` plots by default.
PRIMARY_METRICS = ("accounting_error", "kinetic_fraction")

_THIS = sys.modules[__name__]


def _lattice(resolution: int) -> np.ndarray:
    if resolution % 2:
        raise ProblemParameterError(
            f"InitialConditions: generator 'cooling_multidt', key 'resolution': a BCC lattice needs "
            f"an even number of points per side, got {resolution}")
    return bcc(np.array([resolution // 2] * 3), np.zeros(3), np.ones(3))


def _min_image(d: np.ndarray) -> np.ndarray:
    return d - np.round(d)


def heated_indices(x: np.ndarray, variant: str, seed: int = 42) -> np.ndarray:
    """Lattice indices of the heated particles: the one nearest the centre ('static', 'single'), or
    round(0.01 N) random ones at least EXCLUSION mean spacings apart (periodic; 'many', rejection
    sampling with ``seed``)."""
    n = len(x)
    if variant != "many":
        return np.array([int(np.argmin(np.sum(_min_image(x - 0.5) ** 2, axis=1)))])
    rng = np.random.default_rng(seed)
    wanted = int(round(HEATED_FRACTION * n))
    r_ex = EXCLUSION * n ** (-1.0 / 3.0)
    chosen: list[int] = []
    for i in rng.permutation(n):
        if chosen:
            d = _min_image(x[chosen] - x[i])
            if np.min(np.einsum("ij,ij->i", d, d)) < r_ex ** 2:
                continue
        chosen.append(int(i))
        if len(chosen) == wanted:
            return np.array(chosen)
    raise ProblemParameterError(
        f"cooling_multidt: only {len(chosen)} of {wanted} heated particles fit {EXCLUSION} "
        f"spacings apart")


def particle_count(dim: int = 3, **params) -> int:
    """N = 2 (resolution/2)^3 of :func:`generate`, without making the particles."""
    return lattice_count("bcc", (resolve_parameters(_THIS, dim, params)["resolution"],) * 3)


def generate(dim: int = 3, gamma: float = 5.0 / 3.0, eta: float = 1.2348, **params) -> InitialConditions:
    """Particles of the chosen variant (see PARAMETERS): BCC lattice of the periodic unit box, m = 1/N,
    at rest, u = u_bg except the heated ones (ids 1..N_hot, first) at u_hot; h = eta N^(-1/3)."""
    p = resolve_parameters(_THIS, dim, params)
    x = _lattice(p["resolution"])
    n = len(x)
    hot = heated_indices(x, p["variant"], p["seed"])
    order = np.r_[hot, np.setdiff1d(np.arange(n), hot)]
    x = x[order]
    u_bg, u_hot = ENERGIES[p["variant"]]
    u = np.full(n, u_bg)
    u[:len(hot)] = u_hot
    ic = InitialConditions(
        x=x, v=np.zeros((n, 3)), m=np.full(n, 1.0 / n), u=u, h=np.full(n, eta * n ** (-1.0 / 3.0)),
        ids=np.arange(1, n + 1, dtype=np.int64), box_size=np.ones(3), periodic=np.ones(3, dtype=bool),
        dim=3, source=f"cooling_multidt generator ({p['variant']}, resolution {p['resolution']}, "
                      f"{len(hot)} heated)")
    ic.validate()
    return ic


def smoothing_length(x: np.ndarray, i: int, kernel, eta: float) -> float:
    """h_i solving sum_j Wt(r_ij/h) = eta^3 (self term included) by
    bisection to round-off; ``kernel`` a sphcore.kernels.KernelFunction in 3D."""
    d = _min_image(x - x[i])
    r = np.sqrt(np.einsum("ij,ij->i", d, d))
    lo, hi = 0.1 * eta * len(x) ** (-1.0 / 3.0), 4.0 * eta * len(x) ** (-1.0 / 3.0)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        n_h = np.sum(kernel.evaluate(r / mid)[0])
        lo, hi = (mid, hi) if n_h < eta ** 3 else (lo, mid)
    return 0.5 * (lo + hi)


def static_reference(kernel: str = "cubic_spline", eta: float = 1.2348, resolution: int = 32,
                     ratio: float = 100.0, gamma: float = 5.0 / 3.0) -> dict:
    """Part 1 without a scheme: the nearest neighbour j of the central hot particle on the static
    lattice, its h_j (the h equation) and the kernel weights W_jk.

    Returns h_j, n_ngb (particles other than j inside the support gamma_K h_j), hot_weight
    f = W_j,hot / sum_k W_jk (k over every particle, j included), and the ratios of j's smoothed
    pressure with the hot particle at u_bg ratio to it at u_bg: ``pressure_energy``
    1 - f + f ratio and ``pressure_entropy`` [1 - f + f ratio^(1/gamma)]^gamma (A proportional to
    u at equal density), ``density`` 1 (density-energy SPH).
    """
    from ..kernels import KernelFunction

    k = KernelFunction(kernel, 3, eta)
    x = _lattice(resolution)
    hot = heated_indices(x, "static")[0]
    d_hot = _min_image(x - x[hot])
    r_hot = np.einsum("ij,ij->i", d_hot, d_hot)
    r_hot[hot] = np.inf
    j = int(np.argmin(r_hot))
    h = smoothing_length(x, j, k, eta)
    d = _min_image(x - x[j])
    r = np.sqrt(np.einsum("ij,ij->i", d, d))
    w = k.evaluate(r / h)[0]
    f = float(w[hot] / w.sum())
    return dict(h_j=h, n_ngb=int(np.sum(r < k.gamma * h)) - 1, hot_weight=f,
                pressure_energy=1.0 - f + f * ratio,
                pressure_entropy=(1.0 - f + f * ratio ** (1.0 / gamma)) ** gamma, density=1.0)


def drift_history(formulation: str, kernel: str = "cubic_spline", eta: float = 1.2348,
                  n_steps: int = STATIC_STEPS, resolution: int = 32, ratio: float = 100.0,
                  gamma: float = 5.0 / 3.0) -> dict:
    """The inactive neighbour's pressure over the n = 0..n_steps hot steps after the hot particle
    cooled (it cooled during the step before n = 0), divided by the truth (the pressure recomputed
    from the current energies), for the three drift rules of the spec:

      approximate  Pbar frozen apart from the particle's own terms (paper eq. 36; SWIFT's drift):
                   the before/after ratio at every n;
      smooth       Pbar(t + dt) = Pbar exp(dPbar/dt dt / Pbar) with dPbar/dt from the hot
                   particle's cooling rate, known at the neighbour's last force calculation and
                   applied for the whole inactive period (paper eq. 35): dPbar/dt dt_hot =
                   -(Pbar_before - Pbar_after) (exact for pressure-energy, where Pbar is linear in
                   u_hot; the same linearised rate for pressure-entropy), so 7.09, 3.0, 0.40, 8e-8,
                   0 for pressure-energy with the cubic spline;
      exact        recomputation (1 at every n).

    formulation: 'density' (SPHENIX, traditional: every ratio 1), 'pressure_energy' or
    'pressure_entropy'. Returns arrays n, approximate, smooth, exact.
    """
    if formulation not in ("density", "pressure_energy", "pressure_entropy"):
        raise ValueError(f"cooling_multidt.drift_history: unknown formulation {formulation!r}")
    n = np.arange(n_steps + 1)
    before = static_reference(kernel, eta, resolution, ratio, gamma)[formulation]
    smooth = np.empty(len(n))
    P, rate = before, 1.0 - before             # rate: dPbar/dt dt_hot in units of Pbar_after
    with np.errstate(under="ignore", over="ignore"):
        for k in n:
            smooth[k] = P
            P = P * np.exp(rate / P) if P > 0 else 0.0
    return dict(n=n, approximate=np.full(len(n), before), smooth=smooth, exact=np.ones(len(n)))


def energy_budget(fields: dict, E_rad: float) -> dict:
    """Part 2 energy bookkeeping: E_kin = sum m v^2/2, E_th = sum m u (m = 1/N unless fields has m)
    and the run's E_rad, to be compared with :func:`initial_energy`."""
    u = np.asarray(fields["u"], dtype=float)
    m = np.asarray(fields["m"], dtype=float) if "m" in fields else np.full(len(u), 1.0 / len(u))
    v = np.asarray(fields["v"], dtype=float)
    return dict(E_kin=0.5 * float(np.sum(m * np.einsum("ij,ij->i", v, v))),
                E_th=float(np.sum(m * u)), E_rad=float(E_rad))


def initial_energy(variant: str = "single", resolution: int = 32, seed: int = 42) -> dict:
    """E_0 (thermal, the gas is at rest), the number of heated particles and the energy they will
    radiate, (u_hot - u_bg) m per particle (99/8192 = 0.0121 each at the defaults)."""
    x = _lattice(resolution)
    n_hot = len(heated_indices(x, variant, seed))
    u_bg, u_hot = ENERGIES[variant]
    m = 1.0 / len(x)
    return dict(E_0=m * (n_hot * u_hot + (len(x) - n_hot) * u_bg), n_hot=n_hot,
                E_radiated_expected=n_hot * m * (u_hot - u_bg))


def error_metrics(fields: dict, time: float, gamma: float = 5.0 / 3.0, *, dim: int = 3,
                  E_rad: float | None = None, **params) -> dict:
    """Part 2 diagnostics of one snapshot (energies per unit total mass):
      E_kin, E_th; kinetic_fraction = E_kin / E_radiated_expected (spurious motion, spec metric 2);
      accounting_error = (E_kin + E_th + E_rad - E_0) / E_radiated_expected (spec metric 1; NaN
      without E_rad, the run's statistics()['E_rad']); u_max / u_bg. The resolution is inferred
      from N when it does not match the options (the variant cannot be: default 'single').
    """
    p = resolve_parameters(_THIS, dim, params)
    n = len(fields["u"])
    if n != 2 * (p["resolution"] // 2) ** 3:      # `sph plot` passes no options: infer it from N
        k = round((n / 2.0) ** (1.0 / 3.0))
        if 2 * k ** 3 != n:
            raise ProblemParameterError(
                f"cooling_multidt: {n} particles are not a BCC lattice 2 k^3; pass the generator options")
        p["resolution"] = 2 * k
    ref = initial_energy(p["variant"], p["resolution"], p["seed"])
    b = energy_budget(fields, 0.0 if E_rad is None else E_rad)
    out = {"E_kin": b["E_kin"], "E_th": b["E_th"],
           "kinetic_fraction": b["E_kin"] / ref["E_radiated_expected"],
           "accounting_error": float("nan"),
           "u_max": float(np.max(fields["u"])) / ENERGIES[p["variant"]][0]}
    if E_rad is not None:
        total = b["E_kin"] + b["E_th"] + E_rad
        out["accounting_error"] = (total - ref["E_0"]) / ref["E_radiated_expected"]
    return out


def plot(fields: dict, time: float, path, gamma: float = 5.0 / 3.0, *, dim: int = 3,
         title: str | None = None, **params) -> None:
    """Write a PNG of u and |v| against the distance to the nearest heated particle (the first
    N_hot particles of the ICs are not identifiable in a snapshot, so the distance is to the
    hottest particle, or to the box centre once all have cooled)."""
    from matplotlib.figure import Figure   # here, so that generating ICs does not load matplotlib

    x, u = np.asarray(fields["x"]), np.asarray(fields["u"])
    v = np.linalg.norm(np.asarray(fields["v"]), axis=1)
    centre = x[int(np.argmax(u))] if u.max() > 1.0001 * np.median(u) else np.full(3, 0.5)
    r = np.linalg.norm(_min_image(x - centre), axis=1)
    fig = Figure(figsize=(10, 4.5), layout="constrained")
    ax_u, ax_v = fig.subplots(1, 2)
    ax_u.plot(r, u, ".", ms=2)
    ax_u.set(xlabel="distance to the hottest particle", ylabel="$u$", yscale="log")
    ax_v.plot(r, v, ".", ms=2)
    ax_v.set(xlabel="distance to the hottest particle", ylabel="$|v|$")
    fig.suptitle(f"Cooling multi-dt, t = {time:.4f}" + (f", {title}" if title else ""))
    fig.savefig(path, dpi=120)
