"""Write tests/data/interacting_blast_waves_reference.txt from a high-resolution snapshot at t = 0.038.

    sph run configs/interacting_blast_waves_1d.yml --scheme sphenix \\
        --set InitialConditions:resolution=3200 --output-dir out/ibw
    python tests/data/make_interacting_blast_waves_reference.py out/ibw/interactingBlastWaves_0001.hdf5

Both mirror halves are folded onto [0, 1] (sphcore.problems.interacting_blast_waves) and the
particles' rho, v_x and P are averaged in BINS equal bins; a bin without a particle (none at the
resolution above) would take the linear interpolation of its neighbours.
"""
import sys
from pathlib import Path

import numpy as np

from sphcore.problems import interacting_blast_waves as ibw
from sphcore.snapshot import read_snapshot

BINS = 400


def main(snapshot: str) -> None:
    snap = read_snapshot(snapshot)
    f = snap["fields"]
    fields = {"x": f["Coordinates"], "v": f["Velocities"]}
    x, v = ibw._physical(fields)
    edges = np.linspace(0.0, 1.0, BINS + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    which = np.clip(np.digitize(x, edges) - 1, 0, BINS - 1)
    count = np.bincount(which, minlength=BINS)
    columns = [centres]
    for values in (f["Densities"], v, f["Pressures"]):
        mean = np.bincount(which, weights=values, minlength=BINS) / np.maximum(count, 1)
        filled = count > 0
        columns.append(np.interp(centres, centres[filled], mean[filled]))
    time = float(np.ravel(snap["header"]["Time"])[0])
    header = (f"interacting blast waves at t = {time:.6g}: bin means of {len(x)} particles (scheme "
              f"{snap['hydro_scheme'].get('Scheme')}, kernel {snap['hydro_scheme'].get('Kernel function')}), "
              f"{BINS} bins of [0, 1]\nx rho v P")
    np.savetxt(ibw.REFERENCE_FILE, np.column_stack(columns), fmt="%.6e", header=header)
    print(f"wrote {ibw.REFERENCE_FILE} ({int((count == 0).sum())} empty bins)")


if __name__ == "__main__":
    main(sys.argv[1])
