"""`sph plot`: a snapshot's profiles against its problem's exact solution, as a PNG."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from drivers.compare import problem_params, run_options, snapshot_fields
from sphcore.problems import get_problem
from sphcore.snapshot import SnapshotError, read_snapshot


def _scalar(value):
    return np.ravel(value)[0]


def plot_command(args) -> int:
    snap = read_snapshot(args.snapshot)
    parameters = snap["parameters"]
    name = args.problem or parameters.get("InitialConditions:generator")
    if isinstance(name, bytes):
        name = name.decode()
    if not name or name == "None":
        raise FileNotFoundError(f"{args.snapshot}: the snapshot does not record a problem generator "
                                f"(it was run from an IC file); pass --problem NAME (e.g. sod_shock)")
    problem = get_problem(name)
    hydro = snap["hydro_scheme"]
    try:
        fields = snapshot_fields(snap)
        time = float(_scalar(snap["header"]["Time"]))
        dim = int(_scalar(hydro["Dimension"]))
        gamma = float(_scalar(hydro["Adiabatic index"]))
    except KeyError as exc:
        raise SnapshotError(f"snapshot {args.snapshot}: {exc} is missing; it is not a snapshot of a "
                            f"hydro run") from None
    # the generator options the run used (layout, n_inject, ...), unless --problem names another one
    params = problem_params(problem, parameters) \
        if parameters.get("InitialConditions:generator") == name else {}
    scheme = hydro.get("Scheme", b"")
    scheme = scheme.decode() if isinstance(scheme, bytes) else str(scheme)
    out = Path(args.output) if args.output else Path(args.snapshot).with_suffix(".png")
    problem.plot(fields, time, out, gamma, dim=dim, title=scheme, **params,
                 **run_options(problem.plot, hydro))
    metrics = problem.error_metrics(fields, time, gamma, dim=dim, **params,
                                    **run_options(problem.error_metrics, hydro))
    shown = ", ".join(f"{k} {v:.4g}" for k, v in metrics.items() if k.count("_") <= 1)
    print(f"sph: wrote {out} ({shown})")
    return 0
