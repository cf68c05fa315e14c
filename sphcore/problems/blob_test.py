"""Blob (cloud-crushing) test, Agertz et al. 2007: generator,
surviving-cloud diagnostics, plot. SWIFT's BlobTest_3D lattices and masses.

Dimensionless (cgs) units. Periodic box 4 x 1 x 1: a wind with v_x = 1 fills it except a sphere of
radius R = 0.1 centred on (0.5, 0.5, 0.5), which holds a cloud at rest, denser by chi ~ 10. Equal
masses m = 1/num_on_side (SWIFT's choice, so the wind density is 2 (num_on_side/2)^3 m = 256 for
num_on_side = 32) from two BCC lattices: the wind's with num_on_side points per unit length,
repeated in the four unit cubes, points with |x - c| > R kept; the cloud's with
int(num_on_side chi^(1/3)) points per unit length, points with |x - c| < R kept. The actual density
ratio is (k_c/k)^3 with k = num_on_side // 2, k_c = int(num_on_side chi^(1/3)) // 2: 9.60 for
num_on_side 32 or 64.

Canonical choices (spec [E]): the cloud in exact pressure equilibrium, u_cloud = u_wind (k/k_c)^3
(``pressure: equilibrium``; SWIFT's u_wind/chi is ``pressure: swift``), and an adiabatic wind Mach
number of 2.7, u_wind = c_s^2/(gamma (gamma-1)) with c_s = v/2.7 (``mach_definition: adiabatic``;
SWIFT's u_wind = (v/2.7)^2/(gamma-1), an isothermal Mach number 2.7 = adiabatic 2.09, is
``mach_definition: swift``).

No analytic answer: the observable is the surviving cloud fraction f(t) = M(rho > 0.64 rho_cloud and
T < 0.9 T_wind)/M_cloud(0) (Agertz et al.), against t/t_cc with t_cc = sqrt(chi) R/v.
"""
from __future__ import annotations

import math
import sys

import numpy as np

from . import ProblemParameter, ProblemParameterError, resolve_parameters
from .lattices import bcc
from ..initial_conditions import InitialConditions

NAME = "blob_test"
DIMENSIONS = (3,)
PARAMETERS = (
    ProblemParameter(
        "resolution", int, 32,
        "wind BCC points per unit length, even (SWIFT's num_on_side: default 64; 32 is the under-a-minute smoke "
        "size, 128 approximates Agertz et al.'s 10M run)", minimum=4),
    ProblemParameter(
        "density_contrast", float, 10.0,
        "nominal cloud/wind density ratio chi (the lattices realise (k_c/k)^3, 9.60 for 10)",
        minimum=1.0),
    ProblemParameter(
        "mach", float, 2.7, "Mach number of the wind", minimum=0.0),
    ProblemParameter(
        "pressure", str, "equilibrium",
        "cloud energy: 'equilibrium' u_wind (k/k_c)^3 (exact pressure balance) or 'swift' u_wind/chi",
        choices=("equilibrium", "swift")),
    ProblemParameter(
        "mach_definition", str, "adiabatic",
        "'adiabatic' c_s = v/mach with c_s^2 = gamma (gamma-1) u, or 'swift' P/rho = (v/mach)^2",
        choices=("adiabatic", "swift")),
)

BOX = (4.0, 1.0, 1.0)
CENTRE = np.array([0.5, 0.5, 0.5])   # cloud centre
RADIUS = 0.1                         # cloud radius
V_WIND = 1.0
END_TIME = 10.0                      # SWIFT's blob.yml; >= 8 t_cc (t = 2.5) is the spec's minimum
RHO_CUT, T_CUT = 0.64, 0.9           # Agertz et al. cloud criterion
#: The metrics `sph compare` plots by default.
PRIMARY_METRICS = ("cloud_fraction",)

_THIS = sys.modules[__name__]


def lattice_sizes(num_on_side: int, density_contrast: float = 10.0) -> tuple[int, int]:
    """(k, k_c): cubic cells per unit length of the wind and cloud BCC sub-lattices."""
    return num_on_side // 2, int(num_on_side * density_contrast ** (1.0 / 3.0)) // 2


def _positions(num_on_side: int, density_contrast: float):
    """Wind and cloud positions (N, 3) of the SWIFT construction."""
    k, k_c = lattice_sizes(num_on_side, density_contrast)
    wind = bcc(np.array([4 * k, k, k]), np.zeros(3), np.array(BOX))
    wind = wind[np.sum((wind - CENTRE) ** 2, axis=1) > RADIUS ** 2]
    cloud = bcc(np.array([k_c] * 3), np.zeros(3), np.ones(3))
    cloud = cloud[np.sum((cloud - 0.5) ** 2, axis=1) < RADIUS ** 2]
    cloud += CENTRE - 0.5                    # the cloud cube's centre onto the cloud centre (no-op)
    return wind, cloud


def state(resolution: int = 32, density_contrast: float = 10.0, mach: float = 2.7,
          pressure: str = "equilibrium", mach_definition: str = "adiabatic",
          gamma: float = 5.0 / 3.0) -> dict:
    """The set-up's scalars: m, k, k_c, rho_wind = 2 k^3 m, rho_cloud = 2 k_c^3 m, chi (actual
    ratio), u_wind, u_cloud, P_wind, P_cloud, c_wind (adiabatic sound speed), t_cc =
    sqrt(chi) R / v."""
    k, k_c = lattice_sizes(resolution, density_contrast)
    m = 1.0 / resolution
    rho_w, rho_c = 2.0 * k ** 3 * m, 2.0 * k_c ** 3 * m
    chi = rho_c / rho_w
    c_iso = V_WIND / mach
    u_w = c_iso ** 2 / (gamma - 1.0) if mach_definition == "swift" else \
        c_iso ** 2 / (gamma * (gamma - 1.0))
    u_c = u_w / density_contrast if pressure == "swift" else u_w / chi
    return dict(m=m, k=k, k_c=k_c, rho_wind=rho_w, rho_cloud=rho_c, chi=chi, u_wind=u_w,
                u_cloud=u_c, P_wind=(gamma - 1.0) * rho_w * u_w, P_cloud=(gamma - 1.0) * rho_c * u_c,
                c_wind=float(np.sqrt(gamma * (gamma - 1.0) * u_w)),
                t_cc=float(np.sqrt(chi) * RADIUS / V_WIND))


def generate(dim: int = 3, gamma: float = 5.0 / 3.0, eta: float = 1.2348, **params) -> InitialConditions:
    """Particles of the blob test (see PARAMETERS): cloud particles first (ids 1..N_cloud, as SWIFT
    writes them), then the wind. Equal masses m = 1/num_on_side; u from :func:`state`; initial
    h = eta (m/rho)^(1/3) with each region's lattice density (SWIFT: 1/num_on_side everywhere)."""
    p = resolve_parameters(_THIS, dim, params)
    if p["resolution"] % 2:
        raise ProblemParameterError(
            f"InitialConditions: generator 'blob_test', key 'resolution': a BCC lattice needs an "
            f"even number of points per side, got {p['resolution']}")
    s = state(gamma=gamma, **p)
    wind, cloud = _positions(p["resolution"], p["density_contrast"])
    n_c, n = len(cloud), len(cloud) + len(wind)
    v = np.zeros((n, 3))
    v[n_c:, 0] = V_WIND
    u = np.r_[np.full(n_c, s["u_cloud"]), np.full(len(wind), s["u_wind"])]
    rho = np.r_[np.full(n_c, s["rho_cloud"]), np.full(len(wind), s["rho_wind"])]
    ic = InitialConditions(
        x=np.concatenate([cloud, wind]), v=v, m=np.full(n, s["m"]), u=u,
        h=eta * (s["m"] / rho) ** (1.0 / 3.0), ids=np.arange(1, n + 1, dtype=np.int64),
        box_size=np.array(BOX), periodic=np.ones(3, dtype=bool), dim=3,
        source=f"blob_test generator (resolution {p['resolution']}, {n_c} cloud particles)")
    ic.validate()
    return ic


def particle_count(dim: int = 3, **params) -> int:
    """An upper bound of :func:`generate`'s particles, without making them: the whole wind lattice
    and the cloud lattice's points in the cube around the cloud's sphere."""
    p = resolve_parameters(_THIS, dim, params)
    k, k_c = lattice_sizes(p["resolution"], p["density_contrast"])
    around = min(k_c, math.ceil(2 * RADIUS * k_c) + 1)
    return 2 * 4 * k ** 3 + 2 * around ** 3


def particle_counts(num_on_side: int, density_contrast: float = 10.0) -> tuple[int, int]:
    """(N_cloud, N_wind) of the generator."""
    wind, cloud = _positions(num_on_side, density_contrast)
    return len(cloud), len(wind)


def _setup_for(n_total: int, p: dict) -> dict:
    """The generator options that produced ``n_total`` particles: ``p`` if its resolution does,
    else the even resolution nearest (n_total/8)^(1/3) * 2 that does (``sph plot`` passes no
    options). ProblemParameterError if none does."""
    if sum(particle_counts(p["resolution"], p["density_contrast"])) == n_total:
        return p
    guess = 2 * round((n_total / 8.0) ** (1.0 / 3.0))
    for n in sorted({max(4, guess + d) for d in (0, -2, 2, -4, 4)}):
        if sum(particle_counts(n, p["density_contrast"])) == n_total:
            return dict(p, resolution=n)
    raise ProblemParameterError(
        f"blob_test: {n_total} particles match no resolution for density_contrast "
        f"{p['density_contrast']}; pass the generator options")


def error_metrics(fields: dict, time: float, gamma: float = 5.0 / 3.0, *, dim: int = 3,
                  **params) -> dict:
    """Cloud diagnostics of one snapshot (no exact solution).

    fields: arrays x, v (N,3), rho, u (N,). Returns
      cloud_fraction   f = M(rho > 0.64 rho_cloud and u < 0.9 u_wind)/M_cloud(0) (T is proportional
                       to u: one mean molecular weight everywhere);
      cloud_velocity   mean v_x of those particles (units of the wind speed; 0 at t = 0);
      cloud_centre_x   their mean x;
      t_over_tcc       time / t_cc, t_cc = sqrt(chi) R / v (0.31 for chi = 9.6);
      chi              the lattices' actual density contrast.
    """
    p = _setup_for(len(fields["rho"]), resolve_parameters(_THIS, dim, params))
    s = state(gamma=gamma, **p)
    n_cloud, _ = particle_counts(p["resolution"], p["density_contrast"])
    rho, u = np.asarray(fields["rho"]), np.asarray(fields["u"])
    cloud = (rho > RHO_CUT * s["rho_cloud"]) & (u < T_CUT * s["u_wind"])
    x, v = np.asarray(fields["x"]), np.asarray(fields["v"])
    mean = (lambda a: float(np.mean(a))) if cloud.any() else (lambda a: float("nan"))
    return {"cloud_fraction": float(cloud.sum() / n_cloud), "cloud_velocity": mean(v[cloud, 0]),
            "cloud_centre_x": mean(x[cloud, 0]), "t_over_tcc": time / s["t_cc"], "chi": s["chi"]}


def plot(fields: dict, time: float, path, gamma: float = 5.0 / 3.0, *, dim: int = 3,
         title: str | None = None, **params) -> None:
    """Write a PNG of the slab |z - 1/2| < 0.05: particles coloured by log density over 0 < x < 2,
    with the surviving fraction in the title."""
    from matplotlib.figure import Figure   # here, so that generating ICs does not load matplotlib

    metrics = error_metrics(fields, time, gamma, dim=dim, **params)
    x, rho = np.asarray(fields["x"]), np.asarray(fields["rho"])
    slab = np.abs(x[:, 2] - 0.5) < 0.05
    fig = Figure(figsize=(11, 4), layout="constrained")
    ax = fig.subplots()
    sc = ax.scatter(x[slab, 0], x[slab, 1], c=np.log10(rho[slab]), s=2.0, cmap="viridis",
                    linewidths=0)
    ax.set(xlim=(0, 2), ylim=(0, 1), aspect="equal", xlabel="$x$", ylabel="$y$")
    fig.colorbar(sc, ax=ax, label=r"$\log_{10} \rho$")
    fig.suptitle(f"Blob test, t = {time:.3f} = {metrics['t_over_tcc']:.2f} t_cc: surviving fraction "
                 f"{metrics['cloud_fraction']:.3f}" + (f", {title}" if title else ""))
    fig.savefig(path, dpi=120)
