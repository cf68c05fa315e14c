"""The feedback-event conduction study: SPHENIX, its conduction ablations and every registered
scheme on the resolution-16 feedback box, to 10 Myr.

Each variant is one run of configs/feedback_event_3d.yml (1 024 particles, box 7.5 kpc) with
snapshots and statistics lines every ``sample`` Myr. A run gives, against time, the heated
particle's entropy-equivalent energy A/A0 (A = u rho^(1 - gamma): adiabatic expansion keeps it,
conduction and cooling lower it), the radiated fraction 1 - (E_kin + E_th - E_th,bg) / E_inj (the
energy no longer in the gas), the Cooling effect's E_rad / E_inj and the energy-budget residual
of every statistics line; and the temperature against the distance from the heated particle at
the end. ``sph feedback-study`` writes the figure and the tables of these numbers.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from sphcore.config import load_scene
from sphcore.problems import feedback_event as fe, get_problem
from sphcore.run_files import energy_budget_residual, read_statistics
from sphcore.scheme import get_scheme, registry
from sphcore.simulation import Simulation
from sphcore.snapshot import read_snapshot

SCENE = Path(__file__).resolve().parent.parent / "configs" / "feedback_event_3d.yml"
RESOLUTION = 16
T_END_MYR = 10.0
SAMPLE_MYR = 0.5
T_HOT_MYR = 3.0       # before the heated particle's own cooling (t_cool = 41.5 Myr) takes 10 per cent
T_ALPHA_MYR = 1.0     # about one sound crossing of the heated particle's kernel (H/c_hot ~ 1.2 Myr)

#: SPHENIX and its conduction ablations: label -> SPH: overrides.
SPHENIX_VARIANTS = {
    "sphenix": (),
    "no conduction": ("SPH:diffusion_alpha_max=0",),
    "limiter off": ("SPH:diffusion_limiter=0",),
    "mean coefficient": ("SPH:diffusion_pair_weight=mean",),
    "original": ("SPH:diffusion_limiter=0", "SPH:diffusion_pair_weight=mean"),
}


def variants() -> dict:
    """label -> (scheme, overrides): the SPHENIX variants, then every other registered scheme
    with its defaults."""
    out = {label: ("sphenix", over) for label, over in SPHENIX_VARIANTS.items()}
    out.update({name: (name, ()) for name in registry() if name != "sphenix"})
    return out


def run_variant(scheme: str, overrides, folder, *, t_end_myr: float = T_END_MYR,
                sample_myr: float = SAMPLE_MYR, resolution: int = RESOLUTION) -> dict:
    """One run of the feedback box into `folder`; returns the time series (see the module) as
    arrays: time_myr and A_hot of the snapshots, stats_time_myr, radiated, E_rad and residual of
    the statistics lines (energies in units of E_inj), and r_kpc, T of the last snapshot, plus the
    largest alpha_D of the heated particle's neighbours (r < 2 h) at T_ALPHA_MYR (NaN for a scheme
    without alpha_D)."""
    c = fe.constants()
    t_end, dt = t_end_myr * c["myr"], sample_myr * c["myr"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scene = load_scene(SCENE, [f"InitialConditions:resolution={resolution}",
                                   f"TimeIntegration:time_end={t_end}", f"Snapshots:delta_time={dt}",
                                   f"Statistics:delta_time={dt}", *overrides],
                           scheme=scheme, scheme_lookup=get_scheme, problem_lookup=get_problem)
        sim = Simulation(scene, folder, overwrite=True, progress=False)
        sim.run()
    gamma = sim.gamma
    times, A_hot, alpha_D_ngb = [], [], float("nan")
    for path in sim.snapshots:
        snap = read_snapshot(path)
        f = snap["fields"]
        i = int(np.flatnonzero(f["ParticleIDs"] == fe.HOT_ID)[0])
        t = float(snap["header"]["Time"]) / c["myr"]
        times.append(t)
        A_hot.append(f["InternalEnergies"][i] * f["Densities"][i] ** (1.0 - gamma))
        if np.isnan(alpha_D_ngb) and t >= T_ALPHA_MYR - 1e-9 and "DiffusionParameters" in f:
            d = _separation(f["Coordinates"], f["Coordinates"][i], sim.particles.box_size)
            near = (d < 2 * f["SmoothingLengths"][i]) & (np.arange(len(d)) != i)
            alpha_D_ngb = float(f["DiffusionParameters"][near].max())
    A_hot = np.array(A_hot) / A_hot[0]
    stats = read_statistics(Path(folder) / "statistics.txt")
    E_bg = stats["gas_mass"][0] * c["u_bg"]
    last = read_snapshot(sim.snapshots[-1])["fields"]
    i = int(np.flatnonzero(last["ParticleIDs"] == fe.HOT_ID)[0])
    r = _separation(last["Coordinates"], last["Coordinates"][i], sim.particles.box_size) / c["kpc"]
    return {"time_myr": np.array(times), "A_hot": A_hot,
            "stats_time_myr": stats["time"] / c["myr"],
            "radiated": 1.0 - (stats["E_kin"] + stats["E_int"] - E_bg) / c["E_inj"],
            "E_rad": stats["E_rad"] / c["E_inj"],
            "residual": energy_budget_residual(stats) / c["E_inj"],
            "r_kpc": r, "T": fe.temperature(last["InternalEnergies"], gamma),
            "alpha_D_ngb": alpha_D_ngb}


def at_time(run: dict, t_myr: float) -> float:
    """The heated particle's A/A0 at the snapshot nearest t_myr."""
    return float(run["A_hot"][int(np.argmin(np.abs(run["time_myr"] - t_myr)))])


def summary(run: dict) -> dict:
    """The numbers of the tables: A/A0 at T_HOT_MYR and at the end, the radiated fraction and
    E_rad / E_inj at the end, the largest |budget residual| over the statistics lines."""
    return {"A_hot_3": at_time(run, T_HOT_MYR), "A_hot_end": float(run["A_hot"][-1]),
            "radiated": float(run["radiated"][-1]), "E_rad": float(run["E_rad"][-1]),
            "max_residual": float(np.max(np.abs(run["residual"]))), "alpha_D_ngb": run["alpha_D_ngb"]}


def _separation(x, centre, box) -> np.ndarray:
    """Periodic distances of positions x (N, 3) from centre [internal units]."""
    d = np.asarray(x) - np.asarray(centre)
    d -= box * np.round(d / box)
    return np.linalg.norm(d, axis=1)
