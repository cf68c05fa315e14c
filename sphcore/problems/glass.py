"""Glasses: equal-mass particles relaxed to uniform density without a lattice's order, cached on disk.

SWIFT's test problems start from glass files that this package cannot download, so it relaxes its
own (layout conventions): ``n^dim`` particles at random positions in the
periodic unit box [0, 1)^dim (in 1D: one at a random place in each of n equal cells) are evolved
with this code's own SPH (the traditional scheme, global time-steps) at uniform internal energy,
with strong velocity damping after every step, until the density noise std(rho)/mean(rho) of the
code's own density loop is below ``tolerance`` (:data:`TARGET_NOISE`, half the spec's 1 per
cent). After each step the velocities are multiplied by ``DAMPING`` and the internal energy is
reset to its uniform start value, so the pressure forces (P = (gamma-1) rho u) push the particles
towards uniform density and the viscous heating never builds pressure differences that would hold
density differences in equilibrium.

Why a random start in 2D and 3D: a start with one particle anywhere in each lattice cell relaxes
faster (2D 64^2: 77 steps instead of 407; 3D 16^3: 46 instead of 63), but the lattice grows back: the structure
factor S(G) = |sum_j exp(i G.x_j)|^2 / N at the first reciprocal-lattice vector G = 2 pi n e_x
reached 540 (of N = 4096, a perfect lattice's value) in 2D and 160 (of 4096) in 3D 16^3, while the
glass relaxed from random positions has S(G) ~ 1 there (0.4-2.7 measured), as an orderless
distribution must. In 1D every relaxed arrangement of equal masses is the uniform lattice, so the
faster start is used: a 1D random start of 800 particles was still at 6 per cent noise after 4000
steps, the one-per-cell start reaches 0.5 per cent in 72.

The result is cached in :func:`cache_dir` (``$SPH_GLASS_CACHE``, else ``~/.cache/sphpkg/glasses``)
as an ``.npz`` file whose name holds the dimension, ``n``, the kernel, eta and :data:`FORMAT_VERSION`;
it is written to a temporary file and renamed, so that a reader never sees half a file. A cache file
that cannot be read, fails its checksum, or whose contents do not match its name is reported in a
:class:`GlassCacheWarning` and replaced by a fresh relaxation.

:func:`tiled` places copies of a glass, scaled to a cubic tile, over a region, as SWIFT's makeIC
scripts do for the two densities of the Sod tube.
"""
from __future__ import annotations

import contextlib
import hashlib
import os
import sys
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import ProblemParameterError
from ..run_errors import RunError

#: Version of the cache files' contents and of the relaxation recipe; part of every file name, so
#: that a change of either never reuses an old glass.
FORMAT_VERSION = 1
#: Kernel of the relaxation when the caller names none (the default of ``SPH:kernel``).
DEFAULT_KERNEL = "quartic_spline"
#: Velocities are multiplied by this after every step (strong damping: an e-folding every ~10 steps,
#: about two sound crossings of a particle spacing). Relaxing 2D 16^2 to 0.2 per cent took 213 steps
#: with 0.9, 416 with 0.8 and 1232 with 0.5.
DAMPING = 0.9
#: Courant factor of the relaxation (larger than a production run's: accuracy of the path to the
#: glass does not matter, only where it ends).
CFL = 0.2
#: Sound speed of the relaxation gas: u = c^2/(gamma (gamma - 1)) with gamma = 5/3.
GAMMA = 5.0 / 3.0
U_RELAX = 1.0 / (GAMMA * (GAMMA - 1.0))
#: Density noise a new glass is relaxed to: half the spec's 1 per cent acceptance, so that every
#: glass in use meets it with room to spare. Measured on one core of the shared 2-core machine:
#: 2D 64^2 407 steps (9 s), 2D 128^2 906 steps (95 s), 3D 16^3 63 steps (7 s), 3D 32^3 107 steps
#: (89-119 s, under load); once, then cached.
TARGET_NOISE = 0.005
#: Steps allowed before the relaxation gives up (GlassError).
MAX_STEPS = 4000

_SCENE = """\
Scheme:
  name: {scheme}
InternalUnitSystem:
  UnitMass_in_cgs: 1
  UnitLength_in_cgs: 1
  UnitVelocity_in_cgs: 1
  UnitCurrent_in_cgs: 1
  UnitTemp_in_cgs: 1
TimeIntegration:
  time_begin: 0.
  time_end: 1.e6
  dt_min: 1.e-9
  dt_max: 1.
  global_timestep: 1
Snapshots:
  basename: glass
  delta_time: 1.e6
Statistics:
  delta_time: 1.e6
SPH:
  resolution_eta: {eta!r}
  CFL_condition: {cfl!r}
  kernel: {kernel}
  adiabatic_index: {gamma!r}
InitialConditions:
  file_name: relaxed_by_sphcore_problems_glass.hdf5   # placeholder: the particles are passed directly
  periodic: 1
"""


class GlassError(RunError):
    """A glass that could not be relaxed to the requested density noise (a RunError, so that `sph`
    reports it in one line)."""


class GlassCacheWarning(UserWarning):
    """A cache file that could not be used (corrupt, truncated, or not the glass its name says)."""


@dataclass
class Glass:
    """A relaxed glass of the periodic unit box.

    x          (n^dim, 3) positions in [0, 1)^dim, zeros along unused axes (length units of the box)
    dim, n     dimension and particles per side
    kernel, eta  the kernel and resolution_eta of the density loop that relaxed and measured it
    noise      std(rho)/mean(rho) of that density loop on these positions
    steps      relaxation steps it took
    from_cache True when read from the cache (no relaxation ran in this call)
    path       the cache file (None when caching was off)
    """

    x: np.ndarray
    dim: int
    n: int
    kernel: str
    eta: float
    noise: float
    steps: int
    from_cache: bool
    path: Path | None


def cache_dir() -> Path:
    """Folder of the cached glasses: ``$SPH_GLASS_CACHE`` if set, else ``~/.cache/sphpkg/glasses``."""
    env = os.environ.get("SPH_GLASS_CACHE")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "sphpkg" / "glasses"


def cache_path(dim: int, n: int, kernel: str = DEFAULT_KERNEL, eta: float = 1.2348,
               folder: Path | None = None) -> Path:
    """The cache file of a glass: its name holds every setting the glass depends on."""
    folder = cache_dir() if folder is None else Path(folder)
    return folder / f"glass_{dim}d_n{n}_{kernel}_eta{eta:.6g}_v{FORMAT_VERSION}.npz"


def density_noise(rho) -> float:
    """std(rho)/mean(rho) (dimensionless)."""
    rho = np.asarray(rho, dtype=float)
    return float(np.std(rho) / np.mean(rho))


def _digest(x: np.ndarray) -> str:
    return hashlib.sha256(np.ascontiguousarray(x, dtype=np.float64).tobytes()).hexdigest()


def _check_request(dim: int, n: int) -> None:
    if dim not in (1, 2, 3):
        raise ValueError(f"glass: dimension must be 1, 2 or 3, got {dim!r}")
    if not (isinstance(n, (int, np.integer)) and n >= 2):
        raise ValueError(f"glass: particles per side must be an integer >= 2, got {n!r}")


def _check_support(dim: int, n: int, kernel: str, eta: float) -> None:
    """The kernel support of ``n`` per side must fit in half the periodic unit box."""
    from ..kernels import KernelFunction

    support = KernelFunction(kernel, dim, eta).gamma * eta / n      # H of the start, box units
    if not support < 0.5:
        raise ProblemParameterError(
            f"glass: {n} particles per side are too few for a periodic glass with {kernel} and eta "
            f"{eta:g} (kernel support {support:.3g} of the unit box, must be below 1/2): use at least "
            f"{int(np.floor(2.0 * support * n)) + 1} per side")


@contextlib.contextmanager
def _box_simulation(x: np.ndarray, dim: int, kernel: str, eta: float):
    """A Simulation of equal-mass particles at ``x`` (N, 3) in the periodic unit box, at rest with
    u = U_RELAX, run by the registry's default scheme with global time-steps (nothing is written to disk)."""
    from ..initial_conditions import InitialConditions
    from ..scenes import load
    from ..scheme import default_scheme
    from ..simulation import Simulation

    N = len(x)
    m = 1.0 / N
    ics = InitialConditions(
        x=np.array(x, dtype=float), v=np.zeros((N, 3)), m=np.full(N, m), u=np.full(N, U_RELAX),
        h=np.full(N, eta * m ** (1.0 / dim)), ids=np.arange(1, N + 1, dtype=np.int64),
        box_size=np.ones(3), periodic=np.arange(3) < dim, dim=dim,
        source=f"glass ({dim}D, {N} particles)")
    with tempfile.TemporaryDirectory(prefix="sph-glass-") as tmp:
        scene_file = Path(tmp) / "glass.yml"
        scene_file.write_text(_SCENE.format(scheme=default_scheme(), eta=float(eta), cfl=CFL,
                                            kernel=kernel, gamma=GAMMA))
        scene = load(scene_file)
        yield Simulation(scene, Path(tmp) / "out", progress=False, ics=ics)


def measured_noise(x, dim: int, kernel: str = DEFAULT_KERNEL, eta: float = 1.2348) -> float:
    """std(rho)/mean(rho) of equal-mass particles at ``x`` (N, 3) in the periodic unit box, from a
    fresh run's start-up density loop (the code's own h iteration and density)."""
    with _box_simulation(x, dim, kernel, eta) as sim:
        sim.initialise()
        return density_noise(sim.particles.rho)


def relax(dim: int, n: int, kernel: str = DEFAULT_KERNEL, eta: float = 1.2348, *,
          tolerance: float = TARGET_NOISE, seed: int | None = None,
          max_steps: int = MAX_STEPS) -> Glass:
    """Relax ``n^dim`` random particles of the periodic unit box into a glass (no cache).

    Steps the registry's default scheme with global time-steps, damping the velocities by
    :data:`DAMPING` and resetting u to :data:`U_RELAX` after every step, until the density noise of
    the last density loop is below ``tolerance``; raises GlassError after ``max_steps``.
    seed: of the random start (default: one derived from dim and n, so a glass is reproducible).
    """
    _check_request(dim, n)
    _check_support(dim, n, kernel, eta)
    N = n ** dim
    rng = np.random.default_rng(seed if seed is not None else 1000 * dim + n)
    x = np.zeros((N, 3))
    if dim == 1:      # one particle anywhere in each cell (see the module docstring)
        x[:, 0] = (np.arange(N) + rng.random(N)) / n
    else:             # anywhere in the box
        x[:, :dim] = rng.random((N, dim))
    with _box_simulation(x, dim, kernel, eta) as sim:
        p = sim.particles
        sim.initialise()
        noise = density_noise(p.rho)
        steps = 0
        everyone = np.arange(p.n)
        while noise >= tolerance:
            if steps >= max_steps:
                raise GlassError(f"glass ({dim}D, {n} per side, {kernel}, eta {eta:g}): density noise "
                                 f"{noise:.3g} after {steps} steps, not below {tolerance:g}")
            sim.advance()
            steps += 1
            noise = density_noise(p.rho)   # the density loop of this step, at these positions
            p.v[:] *= DAMPING
            p.v_full[:] *= DAMPING
            sim.hydro.feedback_reset(everyone, U_RELAX)
            sim.hydro.add_energy_rate(everyone, -sim.hydro.energy_rate(everyone))
        p.wrap_positions()
        x = np.array(p.x[np.argsort(p.ids)])
    return Glass(x=x, dim=dim, n=n, kernel=kernel, eta=float(eta), noise=noise, steps=steps,
                 from_cache=False, path=None)


def _load(path: Path, dim: int, n: int, kernel: str, eta: float, tolerance: float) -> Glass:
    """The glass in ``path``; ValueError (with the reason) if it is not a valid one for the request."""
    try:
        with np.load(path, allow_pickle=False) as data:
            content = {k: data[k] for k in ("x", "dim", "n", "kernel", "eta", "noise", "steps",
                                             "format", "sha256")}
    except Exception as exc:     # a truncated or overwritten file raises from zipfile/numpy
        raise ValueError(f"unreadable ({type(exc).__name__}: {exc})") from None
    x = content["x"]
    if int(content["format"]) != FORMAT_VERSION:
        raise ValueError(f"format {int(content['format'])}, expected {FORMAT_VERSION}")
    if (int(content["dim"]), int(content["n"]), str(content["kernel"])) != (dim, n, kernel) \
            or not np.isclose(float(content["eta"]), eta, rtol=1e-12, atol=0.0):
        raise ValueError("holds another glass than its name says")
    if x.shape != (n ** dim, 3) or x.dtype != np.float64:
        raise ValueError(f"positions of shape {x.shape} and type {x.dtype}, expected ({n ** dim}, 3) "
                         f"float64")
    if _digest(x) != str(content["sha256"]):
        raise ValueError("checksum mismatch")
    if not (np.all(np.isfinite(x)) and np.all((x[:, :dim] >= 0) & (x[:, :dim] < 1))
            and np.all(x[:, dim:] == 0)):
        raise ValueError("positions outside the unit box")
    noise = float(content["noise"])
    if not noise < tolerance:
        raise ValueError(f"density noise {noise:.3g} is not below the requested {tolerance:g}")
    return Glass(x=x, dim=dim, n=n, kernel=kernel, eta=eta, noise=noise,
                 steps=int(content["steps"]), from_cache=True, path=path)


def _save(path: Path, g: Glass) -> None:
    """Write ``g`` to ``path`` atomically (a temporary file in the same folder, then a rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, x=g.x, dim=g.dim, n=g.n, kernel=g.kernel, eta=g.eta, noise=g.noise,
                     steps=g.steps, format=FORMAT_VERSION, sha256=_digest(g.x))
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)        # mkstemp's 0600 would hide a shared cache from other users
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def glass(dim: int, n: int, kernel: str = DEFAULT_KERNEL, eta: float = 1.2348, *,
          tolerance: float = TARGET_NOISE, cache: bool = True, folder: Path | None = None) -> Glass:
    """The glass of ``n^dim`` particles in the periodic unit box, from the cache or relaxed now.

    kernel, eta: of the density loop that relaxes and measures it (the run's, ideally).
    tolerance: largest density noise std(rho)/mean(rho) accepted (default TARGET_NOISE; the spec
    asks for below 1 per cent); a cached glass noisier than this is relaxed anew.
    cache: read and write the cache (folder: default :func:`cache_dir`). A cache file that is
    unusable is reported with a GlassCacheWarning and replaced.
    """
    _check_request(dim, n)
    _check_support(dim, n, kernel, eta)
    if not cache:
        return relax(dim, n, kernel, eta, tolerance=tolerance)
    path = cache_path(dim, n, kernel, eta, folder)
    if path.exists():
        try:
            return _load(path, dim, n, kernel, float(eta), tolerance)
        except ValueError as exc:
            warnings.warn(f"glass cache file {path}: {exc}; relaxing a new glass", GlassCacheWarning,
                          stacklevel=2)
    print(f"sph: relaxing a {dim}D glass of {n}^{dim} particles ({kernel}, eta {eta:g}; cached as "
          f"{path})", file=sys.stderr)
    g = relax(dim, n, kernel, eta, tolerance=tolerance)
    _save(path, g)
    g.path = path
    return g


def tiled(n: int, tile: float, lo, hi, kernel: str = DEFAULT_KERNEL, eta: float = 1.2348) -> np.ndarray:
    """Copies of the ``n``-per-side glass scaled to a cube of side ``tile``, placed side by side over
    the region [lo, hi) (one entry per used axis; every side a whole number of tiles), as SWIFT's
    makeIC scripts tile their glass files. Returns (N, 3) positions, N = n^dim times the tile count.
    Because a glass is periodic, the copies join without a seam."""
    lo = np.atleast_1d(np.asarray(lo, dtype=float))
    hi = np.atleast_1d(np.asarray(hi, dtype=float))
    dim = len(lo)
    counts = (hi - lo) / tile
    whole = np.rint(counts).astype(int)
    if np.any(whole < 1) or not np.allclose(counts, whole, rtol=1e-12, atol=1e-12):
        raise ValueError(f"glass: the region {lo.tolist()} - {hi.tolist()} is not a whole number of "
                         f"tiles of side {tile:g}")
    unit = glass(dim, n, kernel, eta).x[:, :dim]
    offsets = np.stack(np.meshgrid(*[np.arange(c) for c in whole], indexing="ij"), axis=-1)
    offsets = offsets.reshape(-1, dim)
    x = np.zeros((len(offsets) * len(unit), 3))
    x[:, :dim] = (lo + tile * (offsets[:, None, :] + unit[None, :, :])).reshape(-1, dim)
    return x
