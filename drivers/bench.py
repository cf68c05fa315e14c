"""`sph bench`: particle-updates per second on the 3D Sod, the time per step by loop, and the
neighbour search against scipy's cKDTree on the same points and radii.

Figures are medians over the timed steps; every configuration runs in this one process, one
after another, so ratios (2 threads / 1 thread, ours / cKDTree) are measured side by side.
"""
from __future__ import annotations

import statistics
import time
from pathlib import Path
import tempfile


from sphcore.openmp import has_openmp, set_num_threads
from sphcore.scenes import load
from sphcore.scheme import get_scheme, registry
from sphcore.simulation import Simulation

SCENE = Path(__file__).resolve().parent.parent / "configs" / "sod_shock_3d.yml"
SEDOV = Path(__file__).resolve().parent.parent / "configs" / "sedov_3d.yml"


def _sod(scheme: str, resolution: int, out: Path) -> Simulation:
    scene = load(str(SCENE), [f"InitialConditions:resolution={resolution}"], scheme)
    return Simulation(scene, out, overwrite=True, progress=False)


def time_steps(make_sim, steps: int, threads: list) -> dict:
    """Median wall time per step and per loop, and particle-updates per second (all updates over
    all the time), at each thread count, over `steps` steps after start-up. Each thread count
    has its own copy of the run (make_sim(nt) builds it); the copies take turns step by step, so
    each count times the same steps under the same machine load."""
    sims = {}
    for nt in threads:
        set_num_threads(nt)
        sims[nt] = make_sim(nt)
        sims[nt].initialise()
    per_step = {nt: [] for nt in threads}
    updates = {nt: 0 for nt in threads}
    parts = {nt: {k: [] for k in sims[nt].timers} for nt in threads}
    for _ in range(steps):
        for nt, sim in sims.items():
            set_num_threads(nt)
            before = dict(sim.timers)
            t0 = time.perf_counter()
            _, n_active = sim.advance()
            per_step[nt].append(time.perf_counter() - t0)
            updates[nt] += n_active
            for k in parts[nt]:
                parts[nt][k].append(sim.timers[k] - before[k])
    return {nt: {"n": sims[nt].particles.n, "step": statistics.median(per_step[nt]),
                 "total": sum(per_step[nt]), "updates_per_s": updates[nt] / sum(per_step[nt]),
                 **{k: statistics.median(v) for k, v in parts[nt].items()}} for nt in threads}


def neighbour_search(sim: Simulation, repeats: int = 3) -> dict:
    """Gather neighbour lists (r < H_i) of the current particles: ours vs cKDTree, medians [s]."""
    from scipy.spatial import cKDTree

    p = sim.particles
    H = sim.kernel.gamma * p.h
    ours, theirs = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        offsets, _ = sim.tree.neighbour_lists(p.x, H, False)
        ours.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        kd = cKDTree(p.x, boxsize=p.box_size)
        lists = kd.query_ball_point(p.x, H, workers=-1, return_sorted=False)
        theirs.append(time.perf_counter() - t0)
    pairs_ours = int(offsets[-1])
    pairs_kd = sum(len(l) for l in lists) - p.n      # cKDTree includes each point itself (r = 0 < H)
    return {"ours": statistics.median(ours), "ckdtree": statistics.median(theirs),
            "pairs_ours": pairs_ours, "pairs_ckdtree": pairs_kd}


def sedov_steps(scheme: str, out: Path, resolution: int) -> list:
    """3D Sedov to t = 0.05 with individual and with global time-steps: the saving of individual steps."""
    rows = []
    for mode, over in (("individual", []), ("global", ["TimeIntegration:global_timestep=1"])):
        scene = load(str(SEDOV), [f"InitialConditions:resolution={resolution}", *over], scheme)
        sim = Simulation(scene, out / f"sedov_{scheme}_{mode}", overwrite=True, progress=False)
        s = sim.run()
        rows.append((scheme, mode, sim.particles.n, s["steps"], s["updates"], s["wall_time"],
                     s["updates_per_second"]))
    return rows


def bench_command(args) -> int:
    schemes = [s for s in args.schemes.split(",") if s] if args.schemes else sorted(registry())
    resolutions = [int(r) for r in args.resolutions.split(",") if r]
    threads = [int(t) for t in args.threads.split(",") if t] if has_openmp() else [1]
    lines = ["# sph bench", "",
             f"3D Sod (BCC lattices, {SCENE.name}, the scene's individual time-steps with the limiter), "
             f"median of {args.steps} steps after start-up; each thread count runs its own copy of the "
             f"scene, the copies taking turns step by step.", "",
             "| scheme | resolution | particles | threads | step [s] | updates/s | tree [s] | density [s] | gradient [s] | force [s] | other [s] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    print("\n".join(lines), flush=True)
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        for scheme in schemes:
            for res in resolutions:
                timed_runs = time_steps(lambda nt: _sod(scheme, res, Path(tmp) / f"threads{nt}"),
                                        args.steps, threads)
                for nt, r in timed_runs.items():
                    results[(scheme, res, nt)] = r
                    line = (f"| {scheme} | {res} | {r['n']} | {nt} | {r['step']:.3f} | {r['updates_per_s']:.3g} | "
                            f"{r['tree']:.3f} | {r['density']:.3f} | {r['gradient']:.3f} | {r['force']:.3f} | {r['other']:.3f} |")
                    lines.append(line)
                    print(line, flush=True)
        extra = ["", "Parallel speed-up (the same steps, wall time on 1 thread / on N threads):", ""]
        for (scheme, res, nt), r in results.items():
            base = results.get((scheme, res, 1))
            if nt > 1 and base:
                extra.append(f"- {scheme} resolution {res}: {nt} threads {base['total'] / r['total']:.2f}x")
        cost = {}
        for (scheme, res, nt), r in results.items():
            if nt == 1:
                cost.setdefault(scheme, []).append((r["n"], 1.0 / r["updates_per_s"]))
        extra += ["", "Cost per particle-update on one thread (relative to the smallest size):", ""]
        for scheme, rows in cost.items():
            rows.sort()
            extra.append(f"- {scheme}: " + ", ".join(f"N={n}: {c / rows[0][1]:.2f}" for n, c in rows))
        set_num_threads(max(threads))
        sim = _sod(schemes[0], max(resolutions), Path(tmp))
        sim.initialise()
        ns = neighbour_search(sim)
        extra += ["", f"Neighbour search, gather lists r < H_i, {sim.particles.n} particles, {max(threads)} thread(s), "
                      f"median of 3: ours {ns['ours']:.3f} s ({ns['pairs_ours']} pairs, tree built separately), "
                      f"cKDTree build + query_ball_point {ns['ckdtree']:.3f} s ({ns['pairs_ckdtree']} pairs): "
                      f"ours {ns['ckdtree'] / ns['ours']:.2f}x faster"]
        extra += ["", f"3D Sedov (resolution {args.sedov_resolution}) to t = 0.05, {max(threads)} thread(s):", "",
                  "| scheme | time-steps | particles | steps | particle-updates | wall [s] | updates/s |",
                  "|---|---|---|---|---|---|---|"]
        for scheme in schemes:
            for row in sedov_steps(scheme, Path(tmp), args.sedov_resolution):
                extra.append("| {} | {} | {} | {} | {} | {:.2f} | {:.3g} |".format(*row))
    print("\n".join(extra))
    if args.output:
        Path(args.output).write_text("\n".join(lines + extra) + "\n")
    return 0
