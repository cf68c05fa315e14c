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

import sys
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
DT_MAX = 1e-5         # the scene's TimeIntegration:dt_max (9.8 Myr), cut to shorter runs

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
                                   f"TimeIntegration:time_end={t_end}",
                                   f"TimeIntegration:dt_max={min(t_end, DT_MAX)}", f"Snapshots:delta_time={dt}",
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


# -- sph feedback-study: the figure and the tables ---------------------------------------------------

FIGURE, TABLE_CSV, TABLE_MD = "feedback_study.png", "feedback_study.csv", "feedback_study.md"
#: Columns of the tables: key, title, number format.
COLUMNS = (("variant", "variant", "{}"), ("scheme", "scheme", "{}"), ("overrides", "SPH: overrides", "{}"),
           ("A_hot_3", "A/A0 at 3 Myr", "{:.3f}"), ("A_hot_end", "A/A0 at the end", "{:.3f}"),
           ("radiated", "radiated fraction", "{:.3f}"), ("E_rad", "E_rad / E_inj", "{:.3f}"),
           ("max_residual", "max budget residual / E_inj", "{:.4f}"),
           ("max_residual_global", "same, global time-step", "{:.4f}"),
           ("alpha_D_ngb", "max neighbour alpha_D at 1 Myr", "{:.3f}"))


def feedback_study_command(args) -> int:
    """`sph feedback-study`: run every variant (and once more with a global time-step, for the
    budget) in a temporary folder, write the figure and the tables into --output-dir."""
    import tempfile

    from drivers.run import set_threads

    every = variants()
    labels = [t.strip() for t in args.variants.split(",") if t.strip()] if args.variants else list(every)
    set_threads(args.threads)
    out = Path(args.output_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs, rows, global_residual = {}, [], {}
    with tempfile.TemporaryDirectory(prefix="feedback_study_") as scratch:
        for label in labels:
            scheme, over = every[label]
            folder = Path(scratch) / label.replace(" ", "_")
            print(f"feedback-study: {label} ({' '.join((scheme,) + over)})", file=sys.stderr, flush=True)
            runs[label] = run_variant(scheme, over, folder, t_end_myr=args.t_end_myr)
            glob = run_variant(scheme, over + ("TimeIntegration:global_timestep=1",), f"{folder}_global",
                               t_end_myr=args.t_end_myr)
            global_residual[label] = summary(glob)["max_residual"]
            rows.append({"variant": label, "scheme": scheme, "overrides": " ".join(over) or "-",
                         **summary(runs[label]), "max_residual_global": global_residual[label]})
    write_tables(rows, out)
    write_figure(runs, global_residual, out / FIGURE, args.t_end_myr)
    print(f"feedback-study: wrote {out / FIGURE}, {out / TABLE_CSV}, {out / TABLE_MD}", file=sys.stderr)
    return 0


def write_tables(rows: list, out: Path) -> None:
    """The summary rows as CSV and as a Markdown table (each written whole, then renamed)."""
    from sphcore.run_files import write_text_atomic

    def cells(row):
        return [fmt.format(row[key]) for key, _, fmt in COLUMNS]
    csv = [",".join(key for key, _, _ in COLUMNS)] + [",".join(cells(row)) for row in rows]
    md = ["| " + " | ".join(title for _, title, _ in COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    md += ["| " + " | ".join(cells(row)) + " |" for row in rows]
    write_text_atomic(out / TABLE_CSV, "\n".join(csv) + "\n")
    write_text_atomic(out / TABLE_MD, "\n".join(md) + "\n")


def write_figure(runs: dict, global_residual: dict, path: Path, t_end_myr: float) -> None:
    """Four panels: A/A0 and the radiated fraction against time, the temperature against the
    distance from the heated particle at the end, the budget residual against time (in the legend
    its largest magnitude, and that of the same variant with a global time-step)."""
    import os

    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 9), layout="constrained")
    (ax_A, ax_rad), (ax_T, ax_res) = fig.subplots(2, 2)
    for k, (label, run) in enumerate(runs.items()):
        style = {"color": f"C{k}", "lw": 1.5}
        ax_A.plot(run["time_myr"], run["A_hot"], **style, label=label)
        ax_rad.plot(run["stats_time_myr"], run["radiated"], **style, label=label)
        ax_T.semilogy(run["r_kpc"], run["T"], ".", ms=2.5, color=style["color"], label=label)
        ax_res.plot(run["stats_time_myr"], run["residual"], **style,
                    label=f"{label}: max |res| {np.max(np.abs(run['residual'])):.3f} "
                          f"(global step {global_residual[label]:.3f})")
    ax_A.set(xlabel="t [Myr]", ylabel="heated particle's A / A0", yscale="log")
    ax_rad.set(xlabel="t [Myr]", ylabel="radiated fraction 1 - (E_kin + E_th - E_th,bg) / E_inj")
    ax_T.set(xlabel="distance from the heated particle [kpc]", ylabel=f"T at {t_end_myr:g} Myr [K]")
    ax_res.set(xlabel="t [Myr]", ylabel="budget residual / E_inj (individual time-steps)")
    for ax in (ax_A, ax_rad, ax_T):
        ax.legend(fontsize=8)
    ax_res.legend(fontsize=7)
    fig.suptitle(f"Feedback event, resolution {RESOLUTION} ({2 * (RESOLUTION // 2) ** 3} particles)")
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)
