"""Feedback event (SWIFT's examples/Cooling/FeedbackEvent_3D): one
particle heated to 10^7.5 K in a uniform medium of 0.1 m_H cm^-3 at 3187.5 K. Generator, energy
bookkeeping and leakage diagnostics, plot.

Physical set-up in SWIFT's internal units (:data:`UNITS`: 1e10 M_sun, 1 Mpc, 1 km/s, so the time
unit is 977.8 Gyr); the scene's ``InternalUnitSystem`` must be the same (the generator does not
see the scene). Equal masses of 1e6 M_sun on a BCC lattice (SWIFT uses a 32^3 glass) with
``resolution`` points per side, N = 2 (resolution/2)^3, in a periodic cube of side
L = (N m/rho)^(1/3) (14.9 kpc for the default 32, 8192 particles; SWIFT's 32^3 glass gives 23.7 kpc).
Temperatures convert with mu = 0.5 (u = k_B T/((gamma-1) mu m_p), astropy constants), so
u_bg = 7.894e11 erg/g and u(10^7.5 K) = 7.831e15 erg/g; the injected energy is
(u_hot - u_bg) m = 1.557e55 erg. A scene reproduces mu = 0.5 with SPH:H_mass_fraction = 1 and
SPH:H_ionization_temperature below 3187.5 K (fully ionised hydrogen), which makes its Cooling floor
at 3187.5 K equal to u_bg exactly; n_H = rho/m_p is then 0.1 cm^-3.

The particle nearest the box centre sits exactly at the centre and has id 1 (:data:`HOT_ID`) at
every resolution, so a scene's ``Feedback: {particle_ids: "1", time_first: 0}`` heats it; with
``heat_in_ics: true`` the generator heats it instead (for scenes without a Feedback section).
"""
from __future__ import annotations

import sys
from functools import lru_cache

import numpy as np

from . import ProblemParameter, ProblemParameterError, resolve_parameters
from .lattices import bcc, lattice_count
from ..initial_conditions import InitialConditions
from ..units import UnitSystem

NAME = "feedback_event"
DIMENSIONS = (3,)
PARAMETERS = (
    ProblemParameter(
        "resolution", int, 32,
        "BCC lattice points per side (even): N = 2 (n/2)^3 particles of 1e6 M_sun (box side "
        "grows as N^(1/3))", minimum=4),
    ProblemParameter(
        "heat_in_ics", bool, False,
        "true: the generator sets particle 1 (at the centre) to 10^7.5 K; false: the scene's "
        "Feedback section heats it (the wake-up/synchronisation path)"),
)

#: SWIFT's internal units of this example (cosmo_units): 1e10 M_sun, 1 Mpc, 1 km/s.
UNIT_MASS_CGS, UNIT_LENGTH_CGS, UNIT_VELOCITY_CGS = 1.98841586e43, 3.08567758e24, 1e5
UNITS = UnitSystem(mass=UNIT_MASS_CGS, length=UNIT_LENGTH_CGS,
                   time=UNIT_LENGTH_CGS / UNIT_VELOCITY_CGS)
MU = 0.5                           # mean molecular weight of the T <-> u conversion
DENSITY_NH = 0.1                   # rho / m_p [cm^-3]
T_BACKGROUND = 2550.0 * 5.0 / 4.0  # 3187.5 K
T_HEAT = 10.0 ** 7.5               # temperature of the heated particle [K]
PARTICLE_MASS_MSUN = 1e6
END_TIME = 1e-4                    # 97.8 Myr in internal units
HOT_ID = 1
#: Leakage diagnostic window (spec metric 3) [K].
LEAK_T = (1e5, 10.0 ** 6.5)
#: The metrics `sph compare` plots by default.
PRIMARY_METRICS = ("radiated_fraction", "energy_budget_error", "leak_mass")

_THIS = sys.modules[__name__]


@lru_cache(maxsize=None)
def constants(gamma: float = 5.0 / 3.0) -> dict:
    """The set-up's scalars in internal units: m (particle mass), rho, u_bg, u_hot, delta_u,
    E_inj = m delta_u, u_per_K (u of 1 K with mu = 0.5), myr (1 Myr), erg (1 erg), kpc."""
    import astropy.constants as const
    import astropy.units as au

    u_per_K = float(UNITS.temperature_to_internal_energy(1.0, MU, gamma))
    m = float(UNITS.to_internal(PARTICLE_MASS_MSUN * const.M_sun))
    rho = float(UNITS.to_internal(DENSITY_NH * const.m_p / au.cm ** 3))
    u_bg = float(UNITS.temperature_to_internal_energy(T_BACKGROUND, MU, gamma))
    u_hot = float(UNITS.temperature_to_internal_energy(T_HEAT, MU, gamma))
    return dict(m=m, rho=rho, u_bg=u_bg, u_hot=u_hot, delta_u=u_hot - u_bg, E_inj=m * (u_hot - u_bg),
                u_per_K=u_per_K, myr=float(UNITS.to_internal(1.0 * au.Myr)),
                erg=float(UNITS.to_internal(1.0 * au.erg)), kpc=float(UNITS.to_internal(1.0 * au.kpc)))


def box_side(resolution: int = 32, gamma: float = 5.0 / 3.0) -> float:
    """L = (N m / rho)^(1/3) in internal units, N = 2 (resolution/2)^3."""
    c = constants(gamma)
    return float((2 * (resolution // 2) ** 3 * c["m"] / c["rho"]) ** (1.0 / 3.0))


def feedback_delta_T() -> float:
    """The Feedback section's delta_T that takes the background particle to T_HEAT: 10^7.5 - 3187.5 K
    (the Feedback effect adds delta u = u(delta_T) with the ionised mu, 0.5 for X = 1)."""
    return T_HEAT - T_BACKGROUND


def temperature(u, gamma: float = 5.0 / 3.0) -> np.ndarray:
    """T [K] of specific energies u (internal units) with mu = 0.5."""
    return np.asarray(u, dtype=float) / constants(gamma)["u_per_K"]


def sedov_radius(t: float, gamma: float = 5.0 / 3.0) -> float:
    """Adiabatic Sedov-Taylor radius 1.15167 (E_inj t^2/rho)^(1/5) (internal units; spec reference
    without cooling: 0.92, 2.32, 4.42, 5.78 kpc at 1, 10, 50, 97.8 Myr)."""
    from .sedov_blast import xi0

    c = constants(gamma)
    return xi0(3, gamma) * (c["E_inj"] * t ** 2 / c["rho"]) ** 0.2


def particle_count(dim: int = 3, **params) -> int:
    """N = 2 (resolution/2)^3 of :func:`generate`, without making the particles."""
    return lattice_count("bcc", (resolve_parameters(_THIS, dim, params)["resolution"],) * 3)


def generate(dim: int = 3, gamma: float = 5.0 / 3.0, eta: float = 1.2348, **params) -> InitialConditions:
    """The uniform box at rest (see PARAMETERS): BCC lattice of the periodic cube of side
    :func:`box_side`, equal masses 1e6 M_sun, u = u_bg (3187.5 K with mu = 0.5), initial
    h = eta (m/rho)^(1/3). Particle id 1 sits exactly at the box centre (the lattice always has a
    point there); with heat_in_ics its u is u(10^7.5 K)."""
    p = resolve_parameters(_THIS, dim, params)
    n_side = p["resolution"]
    if n_side % 2:
        raise ProblemParameterError(
            f"InitialConditions: generator 'feedback_event', key 'resolution': a BCC lattice needs "
            f"an even number of points per side, got {n_side}")
    c = constants(gamma)
    L = box_side(n_side, gamma)
    x = bcc(np.array([n_side // 2] * 3), np.zeros(3), np.full(3, L))
    centre = int(np.argmin(np.sum((x - 0.5 * L) ** 2, axis=1)))
    x[[0, centre]] = x[[centre, 0]]                 # the central particle first: id 1
    n = len(x)
    u = np.full(n, c["u_bg"])
    if p["heat_in_ics"]:
        u[0] = c["u_hot"]
    ic = InitialConditions(
        x=x, v=np.zeros((n, 3)), m=np.full(n, c["m"]), u=u,
        h=np.full(n, eta * (c["m"] / c["rho"]) ** (1.0 / 3.0)), ids=np.arange(1, n + 1, dtype=np.int64),
        box_size=np.full(3, L), periodic=np.ones(3, dtype=bool), dim=3,
        source=f"feedback_event generator (bcc, resolution {n_side}, L = {L / c['kpc']:.3f} kpc)")
    ic.validate()
    return ic


def _resolution_of(n: int) -> int:
    """The resolution whose BCC lattice has n particles."""
    k = round((n / 2.0) ** (1.0 / 3.0))
    if 2 * k ** 3 != n:
        raise ProblemParameterError(f"feedback_event: {n} particles is not a BCC lattice 2 k^3")
    return 2 * k


def injection_accuracy(u_before, u_after, m, gamma: float = 5.0 / 3.0) -> float:
    """(sum m (u_after - u_before)) / E_inj: the energy actually added by an injection over the
    request (1 to round-off for density-energy schemes)."""
    gained = np.sum(np.asarray(m) * (np.asarray(u_after) - np.asarray(u_before)))
    return float(gained / constants(gamma)["E_inj"])


def error_metrics(fields: dict, time: float, gamma: float = 5.0 / 3.0, *, dim: int = 3,
                  E_rad: float | None = None, **params) -> dict:
    """Energy bookkeeping and leakage of one snapshot (spec metrics 2 and 3); energies in units of
    the injected E_inj = 1.557e55 erg.

    fields: arrays x, v (N,3), u, rho (N,) and optionally m; E_rad: the run's radiated energy
    (internal units; ``sim.statistics()['E_rad']`` or statistics.txt), if known. Returns
      E_kin             sum m v^2/2 / E_inj;
      E_th_excess       (sum m u - N m u_bg) / E_inj (the heated particle and what it shared);
      radiated_fraction E_rad / E_inj (NaN without E_rad);
      energy_budget_error  E_kin + E_th_excess + radiated_fraction - 1 (NaN without E_rad);
      hot_fraction      sum over T > 10^6.5 K of m (u - u_bg) / E_inj (energy still in hot gas);
      leak_mass, leak_number  mass [M_sun] and number of particles with 10^5 K < T < 10^6.5 K,
                        where Lambda cooling takes < ~1 Myr (the leakage diagnostic);
      T_max             largest temperature [K];
      r_sedov_kpc       adiabatic Sedov radius at this time [kpc].
    """
    resolve_parameters(_THIS, dim, params)
    c = constants(gamma)
    u = np.asarray(fields["u"], dtype=float)
    m = np.asarray(fields["m"], dtype=float) if "m" in fields else np.full(len(u), c["m"])
    v = np.asarray(fields["v"], dtype=float)
    T = temperature(u, gamma)
    E_kin = 0.5 * float(np.sum(m * np.einsum("ij,ij->i", v, v))) / c["E_inj"]
    E_th = float(np.sum(m * (u - c["u_bg"]))) / c["E_inj"]
    hot = T > LEAK_T[1]
    leak = (T > LEAK_T[0]) & (T < LEAK_T[1])
    out = {"E_kin": E_kin, "E_th_excess": E_th,
           "radiated_fraction": float("nan"), "energy_budget_error": float("nan"),
           "hot_fraction": float(np.sum(m[hot] * (u[hot] - c["u_bg"]))) / c["E_inj"],
           "leak_mass": float(np.sum(m[leak])) / c["m"] * PARTICLE_MASS_MSUN,
           "leak_number": int(leak.sum()), "T_max": float(T.max()),
           "r_sedov_kpc": sedov_radius(time, gamma) / c["kpc"] if time > 0 else 0.0}
    if E_rad is not None:
        out["radiated_fraction"] = float(E_rad) / c["E_inj"]
        out["energy_budget_error"] = E_kin + E_th + out["radiated_fraction"] - 1.0
    return out


def energy_budget(path, gamma: float = 5.0 / 3.0) -> dict:
    """Energy budget over time from a run's statistics.txt (spec metric 2): arrays time_myr,
    E_kin, E_th_excess, E_rad (units of E_inj) and budget = E_kin + E_th_excess + E_rad. The number
    of particles is N = total mass / m."""
    data = np.loadtxt(path, comments="#", ndmin=2)
    c = constants(gamma)
    n = data[0, 5] / c["m"]                      # gas mass column / particle mass
    E_kin, E_th, E_rad = (data[:, 13] / c["E_inj"], (data[:, 14] - n * c["m"] * c["u_bg"]) / c["E_inj"],
                          data[:, 16] / c["E_inj"])
    return dict(time_myr=data[:, 1] / c["myr"], E_kin=E_kin, E_th_excess=E_th, E_rad=E_rad,
                budget=E_kin + E_th + E_rad)


def plot(fields: dict, time: float, path, gamma: float = 5.0 / 3.0, *, dim: int = 3,
         title: str | None = None, **params) -> None:
    """Write a PNG of temperature and density against the distance from the box centre (kpc), with
    the leakage window and the adiabatic Sedov radius marked."""
    from matplotlib.figure import Figure   # here, so that generating ICs does not load matplotlib

    c = constants(gamma)
    x = np.asarray(fields["x"], dtype=float)
    L = box_side(_resolution_of(len(x)), gamma)
    d = x - 0.5 * L
    d -= L * np.round(d / L)
    r = np.linalg.norm(d, axis=1) / c["kpc"]
    T = temperature(fields["u"], gamma)
    rho = np.asarray(fields["rho"]) / c["rho"]
    fig = Figure(figsize=(10, 4.5), layout="constrained")
    ax_T, ax_rho = fig.subplots(1, 2)
    ax_T.semilogy(r, T, ".", ms=2, color="C0")
    for T_edge in LEAK_T:
        ax_T.axhline(T_edge, color="C3", lw=0.8, ls=":")
    ax_T.set(xlabel="r [kpc]", ylabel="T [K]")
    ax_rho.plot(r, rho, ".", ms=2, color="C0")
    ax_rho.set(xlabel="r [kpc]", ylabel=r"$\rho / \rho_0$")
    if time > 0:
        for ax in (ax_T, ax_rho):
            ax.axvline(sedov_radius(time, gamma) / c["kpc"], color="k", lw=0.8, ls="--")
    fig.suptitle(f"Feedback event, t = {time / c['myr']:.2f} Myr" + (f", {title}" if title else ""))
    fig.savefig(path, dpi=120)
