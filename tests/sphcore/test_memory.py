"""The memory estimate made before any particle exists: the generators' particle counts, the
refusal of a run that cannot fit, and the estimate against the measured peak memory of real runs."""
import json
import subprocess
import sys
import warnings
from pathlib import Path

import pytest

from drivers.cli import main
from sphcore.config import ConfigWarning, load_scene
from sphcore.ic_file import write_ic_file
from sphcore.memory import (MemoryLimitError, available_memory, check_memory, planned_particles,
                            scene_memory)
from sphcore.problems import PROBLEMS, get_problem, particle_count, sod_shock
from sphcore.scheme import get_scheme

ROOT = Path(__file__).resolve().parents[2]
SOD_3D = ROOT / "configs/sod_shock_3d.yml"
#: Generators that cut a region out of their lattices (their count is the count before the cut).
CUT = {"square_test", "blob_test"}


def scene(path, *overrides):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return load_scene(path, list(overrides), scheme_lookup=get_scheme, problem_lookup=get_problem)


@pytest.mark.parametrize("name, dim", [(name, dim) for name, module in sorted(PROBLEMS.items())
                                       for dim in module.DIMENSIONS])
def test_particle_count_is_the_generators(name, dim):
    """The count found without making the particles is the generator's count exactly, or for the
    generators that cut a region out an upper bound within a factor 2 (the region is a square or
    sphere inside its lattice's box)."""
    module = PROBLEMS[name]
    params = {"resolution": 16}
    if name == "sod_shock" and dim > 1:
        params = {"resolution": {2: 32, 3: 8}[dim]}
    if name == "vacuum" and dim > 1:          # its glass tiles need a multiple of 32
        params = {"resolution": 32}
    made = module.generate(dim, **params).n
    counted = particle_count(module, dim, params)
    if name in CUT:
        assert made <= counted <= 2 * made
    else:
        assert counted == made


def test_ic_file_count_is_read_from_the_file(tmp_path):
    """A scene reading an IC file is counted from the file's gas positions, not by loading it."""
    write_ic_file(tmp_path / "ics.hdf5", sod_shock.generate(1, resolution=16))
    text = (ROOT / "configs/sod_shock_1d.yml").read_text()
    head, _, _ = text.partition("InitialConditions:")
    (tmp_path / "scene.yml").write_text(head + "InitialConditions:\n  file_name: ics.hdf5\n  periodic: 1\n")
    n, where = planned_particles(scene(tmp_path / "scene.yml"))
    assert (n, where) == (18, f"IC file {tmp_path / 'ics.hdf5'}")


def test_a_100000_resolution_sod_is_refused(tmp_path, capsys):
    """InitialConditions:resolution=100000 on the 3D Sod asks for 5.6e14 particles: refused in one
    line with the estimate and the machine's limit, before anything is allocated or written."""
    out = tmp_path / "out"
    assert main(["run", str(SOD_3D), "--set", "InitialConditions:resolution=100000", "--output-dir",
                 str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "resolution = 100000" in err and "5.625e+14 particles" in err and "PiB" in err
    assert "is available (" in err and "use fewer particles" in err
    assert not out.exists()


def test_the_limit_is_the_boundary():
    """A run fits exactly up to its estimate; one byte less is refused with both numbers."""
    estimate, where = scene_memory(scene(SOD_3D), threads=2)
    check_memory(estimate, where, available=(estimate.total, "a test limit"))
    with pytest.raises(MemoryLimitError, match=r"would need about 10\.6 MiB for 1\.843e\+04 particles .*"
                                               r"but only 10\.6 MiB is available \(a test limit\)"):
        check_memory(estimate, where, available=(estimate.total - 1, "a test limit"))
    with pytest.raises(MemoryLimitError, match=r"of it on this machine"):
        check_memory(estimate, where, share=0.5, available=(estimate.total // 4, "a test limit"))
    assert 0 < available_memory()[0]


def test_mpi_views_and_gather_are_counted():
    """Under MPI the views double the per-particle parts and rank 0's gather adds 3 copies of the
    fields."""
    one, _ = scene_memory(scene(SOD_3D))
    two, _ = scene_memory(scene(SOD_3D), ranks=2)
    assert two.parts["particle fields"] == 2 * one.parts["particle fields"]
    assert two.parts["snapshot gather on rank 0"] == 3 * one.parts["particle fields"]
    assert two.parts["initial conditions"] == one.parts["initial conditions"]


MEASURE = """
import json, sys
from pathlib import Path
import drivers.cli, h5py, schemes.traditional._loops, sphcore.simulation
from drivers.run import load
from drivers.cli import build_parser
from sphcore.memory import scene_memory

def status_kib(key):
    line = next(l for l in Path("/proc/self/status").read_text().splitlines() if l.startswith(key))
    return int(line.split()[1]) * 1024

argv = sys.argv[1:]
estimate, _ = scene_memory(load(build_parser().parse_args(argv)), threads=1)
before = status_kib("VmRSS:")
assert drivers.cli.main(argv) == 0
print(json.dumps({"estimate": estimate.total, "grown": status_kib("VmHWM:") - before}))
"""


@pytest.mark.parametrize("resolution, particles", [(32, 18432), (48, 62208)])
def test_estimate_is_within_a_factor_1_5_of_the_measured_peak(tmp_path, resolution, particles):
    """A 3D Sod run of two steps in a child process: its peak resident memory (VmHWM, the child's
    own high-water mark: getrusage's ru_maxrss would carry the forking pytest process's over the
    exec) less what the process held before the run (the interpreter and the libraries, already
    loaded) is the memory the run added. The estimate counts the arrays the run holds; the process also holds
    allocator slack, HDF5 buffers and modules imported later, and frees temporaries between the
    steps, so the two differ, but by less than a factor 1.5 either way (0.8 to 1.0 was measured at
    these sizes). At these sizes the run's arrays (10 and 35 MiB) outweigh the process's other
    growth."""
    argv = ["run", str(SOD_3D), "--set", f"InitialConditions:resolution={resolution}", "--output-dir",
            str(tmp_path), "--no-progress", "--max-steps", "2", "--threads", "1"]
    done = subprocess.run([sys.executable, "-c", MEASURE, *argv], capture_output=True, text=True,
                          cwd=ROOT, timeout=600)
    assert done.returncode == 0, done.stderr
    measured = json.loads(done.stdout.splitlines()[-1])
    assert f"{particles} gas particles" in done.stdout
    assert 1 / 1.5 < measured["grown"] / measured["estimate"] < 1.5, measured
