"""`sph plot`: a snapshot's profiles against its problem's exact solution, and a map of it, as PNGs."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from drivers.compare import problem_params, run_options, snapshot_fields
from sphcore.images import surface_density
from sphcore.kernels import KernelFunction
from sphcore.problems import get_problem
from sphcore.snapshot import SnapshotError, read_snapshot


def _scalar(value):
    return np.ravel(value)[0]


def plot_command(args) -> int:
    """The profile plot (needs the snapshot's problem), and with --image the map beside it."""
    snap = read_snapshot(args.snapshot)
    out = Path(args.output) if args.output else Path(args.snapshot).with_suffix(".png")
    parameters = snap["parameters"]
    name = args.problem or parameters.get("InitialConditions:generator")
    if isinstance(name, bytes):
        name = name.decode()
    if name and name != "None":
        plot_profiles(args.snapshot, snap, get_problem(name), name, out)
    elif not args.image:
        raise FileNotFoundError(f"{args.snapshot}: the snapshot does not record a problem generator "
                                f"(it was run from an IC file); pass --problem NAME (e.g. sod_shock), "
                                f"or --image for a map alone")
    if args.image:
        image = out.with_name(out.stem + "_image.png")
        plot_map(args.snapshot, snap, image, args.pixels)
        print(f"sph: wrote {image}")
    return 0


def plot_profiles(path, snap, problem, name, out) -> None:
    """The problem's profile plot of the snapshot against its exact solution, and its errors."""
    hydro = snap["hydro_scheme"]
    try:
        fields = snapshot_fields(snap)
        time = float(_scalar(snap["header"]["Time"]))
        dim = int(_scalar(hydro["Dimension"]))
        gamma = float(_scalar(hydro["Adiabatic index"]))
    except KeyError as exc:
        raise SnapshotError(f"snapshot {path}: {exc} is missing; it is not a snapshot of a "
                            f"hydro run") from None
    # the generator options the run used (layout, n_inject, ...), unless --problem names another one
    parameters = snap["parameters"]
    params = problem_params(problem, parameters) \
        if parameters.get("InitialConditions:generator") == name else {}
    scheme = hydro.get("Scheme", b"")
    scheme = scheme.decode() if isinstance(scheme, bytes) else str(scheme)
    problem.plot(fields, time, out, gamma, dim=dim, title=scheme, **params,
                 **run_options(problem.plot, hydro))
    metrics = problem.error_metrics(fields, time, gamma, dim=dim, **params,
                                    **run_options(problem.error_metrics, hydro))
    shown = ", ".join(f"{k} {v:.4g}" for k, v in metrics.items() if k.count("_") <= 1)
    print(f"sph: wrote {out} ({shown})")


def snapshot_map(path, snap, pixels: int):
    """(map, box size, dimension) of a 2D or 3D snapshot (sphcore.images): the kernel-smoothed
    mass per area along z of a 3D one, the density of a 2D one [internal M / L^2]; `pixels`
    along x, as many of the same size along y as the box holds."""
    try:
        dim = int(_scalar(snap["hydro_scheme"]["Dimension"]))
        kernel_name = str(_scalar(snap["hydro_scheme"]["Kernel function"]))
        box = np.ravel(snap["header"]["BoxSize"]).astype(np.float64)
        periodic = np.ravel(snap["runtime"]["PeriodicAxes"]).astype(bool)
        f = snap["fields"]
        x, m, h = f["Coordinates"], f["Masses"], f["SmoothingLengths"]
    except KeyError as exc:
        raise SnapshotError(f"snapshot {path}: {exc} is missing; a map needs the particles' "
                            f"coordinates, masses and smoothing lengths, the box and the kernel") from None
    if dim not in (2, 3):
        raise SnapshotError(f"snapshot {path}: a map needs a 2D or 3D snapshot, this one is {dim}D")
    ny = max(1, int(round(pixels * box[1] / box[0])))
    image = surface_density(x, m, h, KernelFunction(kernel_name, dim), box, periodic, pixels, ny)
    return image, box, dim


def plot_map(path, snap, out, pixels: int) -> None:
    """The map of snapshot_map as a PNG: log10 of it, with a colour bar."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    image, box, dim = snapshot_map(path, snap, pixels)
    positive = image[image > 0]
    floor = positive.min() if positive.size else 1.0
    fig, ax = plt.subplots(figsize=(6.0, 5.0 * box[1] / box[0] + 0.5))
    shown = ax.imshow(np.log10(np.maximum(image, floor)), origin="lower", extent=(0, box[0], 0, box[1]),
                      cmap="viridis", interpolation="nearest")
    what = "projected density (mass per area)" if dim == 3 else "density"
    fig.colorbar(shown, ax=ax, label=f"log10 {what} [internal units]")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    scheme = str(_scalar(snap["hydro_scheme"].get("Scheme", "")))
    ax.set_title(f"{scheme}, t = {float(_scalar(snap['header']['Time'])):.4g}")
    tmp = out.with_name(out.name + ".part")
    fig.savefig(tmp, format="png", dpi=100, bbox_inches="tight")
    plt.close(fig)
    tmp.replace(out)
