"""`sph plot`: a snapshot's profiles against its problem's exact solution, as a PNG."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from sphcore.problems import get_problem
from sphcore.snapshot import read_snapshot


def _scalar(value):
    return np.ravel(value)[0]


def plot_command(args) -> int:
    snap = read_snapshot(args.snapshot)
    params = snap["parameters"]
    name = args.problem or params.get("InitialConditions:generator")
    if isinstance(name, bytes):
        name = name.decode()
    if not name or name == "None":
        raise FileNotFoundError(f"{args.snapshot}: the snapshot does not record a problem generator "
                                f"(it was run from an IC file); pass --problem NAME (e.g. sod_shock)")
    problem = get_problem(name)
    f, hydro = snap["fields"], snap["hydro_scheme"]
    fields = {"x": f["Coordinates"], "v": f["Velocities"], "rho": f["Densities"], "P": f["Pressures"],
              "u": f["InternalEnergies"], "h": f["SmoothingLengths"]}
    time = float(_scalar(snap["header"]["Time"]))
    dim = int(_scalar(hydro["Dimension"]))
    gamma = float(_scalar(hydro["Adiabatic index"]))
    scheme = hydro.get("Scheme", b"")
    scheme = scheme.decode() if isinstance(scheme, bytes) else str(scheme)
    out = Path(args.output) if args.output else Path(args.snapshot).with_suffix(".png")
    problem.plot(fields, time, out, gamma, dim=dim, title=scheme)
    metrics = problem.error_metrics(fields, time, gamma, dim=dim)
    shown = ", ".join(f"{k} {v:.4g}" for k, v in metrics.items() if k.count("_") <= 1)
    print(f"sph: wrote {out} ({shown})")
    return 0
