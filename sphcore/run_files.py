"""``statistics.txt`` and ``timesteps.txt`` in SWIFT's formats, and the conserved quantities they log.

The column layouts follow SWIFT's ``statistics.c`` (40 columns, all in internal units, with a header of
unit lines that ``swiftsimio.load_statistics`` parses) and ``engine_config.c``/``engine.c`` (timesteps).
Columns of physics this code does not simulate (dark matter, stars, black holes, MHD, ...) are written as
0 so that SWIFT's plotting scripts find every quantity at its usual column index. Two columns follow
SWIFT's 40, for the energy budget: the injected energy E_inj and the energy the floors added, E_floor.
"""
from __future__ import annotations

import os
import socket

import astropy.units as u
import numpy as np

from .particles import ParticleSet
from .units import UnitSystem

# (key, column title, header description, unit kind); one row per column, in SWIFT's order
_MASS_COLUMNS = ("gas_mass", "dm_mass", "sink_mass", "star_mass", "bh_mass")
STATISTICS_COLUMNS = (
    ("step", "Step", "Simulation step", None),
    ("time", "Time", "Time since Big Bang (cosmological run), Time since start of the simulation "
                     "(non-cosmological run).", "time"),
    ("a", "a", "Scale factor", None),
    ("z", "z", "Redshift", None),
    ("total_mass", "Total mass", "Total mass in the simulation. ", "mass"),
    ("gas_mass", "Gas mass", "Total gas mass in the simulation (Particle type 0). ", "mass"),
    ("dm_mass", "DM mass", "Total dark matter mass in the simulation (Particle type 1 & 2). ", "mass"),
    ("sink_mass", "Sink mass", "Total sink mass in the simulation (Particle type 3). ", "mass"),
    ("star_mass", "Star mass", "Total stellar mass in the simulation (Particle type 4). ", "mass"),
    ("bh_mass", "BH mass", "Total black hole mass in the simulation (Particle type 5). ", "mass"),
    ("gas_Z_mass", "Gas Z mass", "Total metal mass in the gas phase. ", "mass"),
    ("star_Z_mass", "Star Z mass", "Total metal mass locked in stars. ", "mass"),
    ("bh_Z_mass", "BH Z mass", "Total metal mass locked in black holes. ", "mass"),
    ("E_kin", "Kin. Energy", "Total kinetic energy (physical). ", "energy"),
    ("E_int", "Int. Energy", "Total internal (thermal) energy of the gas (physical). ", "energy"),
    ("E_pot", "Pot. energy", "Total potential energy (physical). ", "energy"),
    ("E_rad", "Rad. energy", "Total radiated energy of the gas (physical). ", "energy"),
    ("entropy", "Gas Entropy", "Total gas entropy (physical). ", "entropy"),
    *((f"com_{c}", f"CoM {c}", f"Comoving centre of mass of the simulation ({c} coordinate). ", "length")
      for c in "xyz"),
    *((f"mom_{c}", f"Mom. {c}", f"Comoving momentum of the simulation ({c} coordinate). ", "momentum")
      for c in "xyz"),
    *((f"ang_mom_{c}", f"Ang. mom. {c}", f"Comoving angular momentum of the simulation ({c} coordinate). ",
       "angular_momentum") for c in "xyz"),
    ("bh_accretion_rate", "BH acc. rate", "Sum of instantaneous accretion rate of all black holes in the "
                                          "simulation. ", "mass_rate"),
    ("bh_accreted_mass", "BH acc. mass", "Total mass accreted by black holes in the simulation (not including "
                                         "mass accreted by progenitors that have merged in the current BHs). ", "mass"),
    ("bh_subgrid_mass", "BH sub. mass", "Total black hole subgrid mass in the simulation. ", "mass"),
    ("gas_H_mass", "Gas H mass", "Total Hydrogen (all species) mass in the gas phase of the simulation. ", "mass"),
    ("gas_H2_mass", "Gas H2 mass", "Total Molecular Hydrogen mass in the gas phase of the simulation. ", "mass"),
    ("gas_HI_mass", "Gas HI mass", "Total Atomic Hydrogen mass in the gas phase of the simulation. ", "mass"),
    ("gas_He_mass", "Gas He mass", "Total Helium (all species) mass in the gas phase of the simulation. ", "mass"),
    ("E_mag", "Mag. Energy", "Total Magnetic Energy B2/(2*mu0) in the simulation. ", "energy"),
    ("divB_error", "DivB err", "Total DivB error in the simulation. ", None),
    ("H_cross", "Cr. Helicity", "Total Cross Helicity :: sum(V.B) in the simulation. ", "cross_helicity"),
    ("H_mag", "Mag. Helicity", "Total Magnetic Helicity :: sum(A.B) in the simulation. ", "magnetic_helicity"),
    ("bh_bolometric_luminosity", "BH bol. lum.", "Total bolometric luminosity of the BHs. ", "power"),
    ("bh_jet_power", "BH jet power", "Total jet power of the BHs. ", "power"),
    # not SWIFT's: the energy budget (sphcore.energy_budget), after SWIFT's columns
    ("E_inj", "Inj. energy", "Total energy injected into the gas by feedback (physical). ", "energy"),
    ("E_floor", "Floor energy", "Total energy the energy floors and the limits of the kicks added to "
                                "the gas (negative: removed) (physical). ", "energy"),
)
_VECTOR_KEYS = ("com", "mom", "ang_mom")

#: SWIFT's step-property bits (the "Props" column of timesteps.txt).
STEP_PROPERTIES = {"Rebuild": 1, "Redistribute": 2, "Repartition": 4, "Statistics": 8, "Snapshot": 16,
                   "Restarts": 32, "STF": 64, "FOF": 128, "mesh": 256}


def compute_statistics(particles: ParticleSet, *, gamma: float | None = None, comm=None) -> dict:
    """Conserved quantities of the gas, in internal units, from the predicted v and u.

    total_mass = gas_mass = sum m; E_kin = sum m |v|^2 / 2; E_int = sum m u;
    entropy = sum m A with A = (gamma - 1) u rho^(1 - gamma) (only when ``gamma`` is given; needs rho);
    mom = sum m v (3,); ang_mom = sum m x cross v about the origin (3,); com = sum m x / sum m (3,).
    ``comm`` (an mpi4py communicator) sums the per-rank totals before the centre of mass is formed.
    """
    m, x, v = particles.m, particles.x, particles.v
    if gamma is None:
        entropy = 0.0
    else:
        if np.any(particles.rho <= 0):
            raise ValueError("the entropy statistic needs positive densities: compute it after the density loop")
        entropy = np.sum(m * (gamma - 1.0) * particles.u * particles.rho ** (1.0 - gamma))
    sums = np.concatenate([
        [m.sum(), 0.5 * np.sum(m * np.einsum("ij,ij->i", v, v)), np.sum(m * particles.u), entropy],
        m @ x, m @ v, m @ np.cross(x, v)])
    if comm is not None:
        sums = comm.allreduce(sums)
    mass = sums[0]
    stats = {"total_mass": mass, "gas_mass": mass, "E_kin": sums[1], "E_int": sums[2],
             "com": sums[4:7] / mass, "mom": sums[7:10], "ang_mom": sums[10:13]}
    if gamma is not None:
        stats["entropy"] = sums[3]
    return stats


def read_statistics(path) -> dict:
    """Columns of a statistics.txt written by :class:`StatisticsFile` by key (``E_kin``, ``mom_x``,
    ...), as arrays."""
    data = np.loadtxt(path, comments="#", ndmin=2)
    if data.shape[1] != len(STATISTICS_COLUMNS):
        raise ValueError(f"{path}: {data.shape[1]} columns, expected {len(STATISTICS_COLUMNS)}")
    return {key: data[:, i] for i, (key, _, _, _) in enumerate(STATISTICS_COLUMNS)}


def energy_budget_residual(stats: dict) -> np.ndarray:
    """Per statistics line: E(t) - E(0) - (E_inj - E_rad + E_floor)(t) + (E_inj - E_rad + E_floor)(0)
    with E = E_kin + E_int + E_pot [energy]: what the budget does not explain (0 for a time
    integration that conserves energy); ``stats`` as from :func:`read_statistics`."""
    E = stats["E_kin"] + stats["E_int"] + stats["E_pot"]
    sources = stats["E_inj"] - stats["E_rad"] + stats["E_floor"]
    return (E - E[0]) - (sources - sources[0])


class StatisticsFile:
    """SWIFT's ``statistics.txt``: a header of column descriptions and units, then one line per call.

    units  the run's internal units (the header states each column's unit in cgs and astro units)
    gamma  adiabatic index (the entropy column's unit depends on it)
    """

    def __init__(self, path, units: UnitSystem, *, gamma: float = 5.0 / 3.0, overwrite: bool = False,
                 resume_step: int | None = None):
        if resume_step is not None:
            self._file = _resume(path, resume_step)
            return
        unit_lines = _unit_lines(units, gamma)
        self._file = _open_new(path, overwrite)
        lines = ["# Global statistics file",
                 "######################################################",
                 "# The quantities are all given in internal units!",
                 "#"]
        for i, (_, _, description, kind) in enumerate(STATISTICS_COLUMNS):
            lines.append(f"# ({i}){' ' * (2 if i < 10 else 1)}{description}")
            lines.extend(f"#      Unit = {unit}" for unit in unit_lines.get(kind, ["dimensionless"]))
        lines.append("#")
        lines.append("#" + " ".join(f"{f'({i})':>14}" for i in range(len(STATISTICS_COLUMNS))))
        lines.append("#" + " ".join(f"{title:>14}" for _, title, _, _ in STATISTICS_COLUMNS))
        self._file.write("\n".join(lines) + "\n")
        self._file.flush()

    def write(self, step: int, time: float, stats: dict) -> None:
        """One line: ``stats`` keys are column keys (``E_kin``, ``gas_mass``, ...) or the 3-vectors
        ``com``, ``mom``, ``ang_mom``; missing columns are 0 (a = 1), a missing total mass is the sum
        of the per-type masses."""
        values = {"a": 1.0}
        for key, value in stats.items():
            if key in _VECTOR_KEYS:
                values.update({f"{key}_{c}": float(value[k]) for k, c in enumerate("xyz")})
            else:
                values[key] = float(value)
        known = {key for key, _, _, _ in STATISTICS_COLUMNS}
        unknown = sorted(set(values) - known)
        if unknown:
            raise KeyError(f"unknown statistics {unknown}; known: {sorted(known - {'step', 'time'})} "
                           f"and the vectors {list(_VECTOR_KEYS)}")
        values.setdefault("total_mass", sum(values.get(k, 0.0) for k in _MASS_COLUMNS))
        values.update(step=step, time=time)
        cols = [values.get(key, 0.0) for key, _, _, _ in STATISTICS_COLUMNS]
        line = f" {int(cols[0]):14d} {cols[1]:14e} {cols[2]:14.7f} {cols[3]:14.7f} " + \
               " ".join(f"{c:14e}" for c in cols[4:])
        self._file.write(line + "\n")
        self._file.flush()

    def close(self) -> None:
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class TimestepsFile:
    """SWIFT's ``timesteps.txt``: run description, step-property legend, column titles, one line per step.

    info  extra header lines as ``{label: value}``, e.g. {"Hydrodynamic scheme": "sphenix",
          "Hydrodynamic kernel": "Quartic spline (M5)", "Number of threads": 4}
    """

    def __init__(self, path, *, info: dict | None = None, overwrite: bool = False,
                 resume_step: int | None = None):
        if resume_step is not None:
            self._file = _resume(path, resume_step)
            return
        self._file = _open_new(path, overwrite)
        lines = [f"# Host: {socket.gethostname()}"]
        lines += [f"# {label}: {value}" for label, value in (info or {}).items()]
        lines.append("# Step Properties: " + ", ".join(f"{k}={v}" for k, v in STEP_PROPERTIES.items()))
        lines.append(f"# {'Step':>6} {'Time':>14} {'Scale-factor':>12} {'Redshift':>12} {'Time-step':>14} "
                     f"{'Time-bins':>9} {'Updates':>12} {'g-Updates':>12} {'s-Updates':>12} "
                     f"{'Sink-Updates':>12} {'b-Updates':>12} {'Wall-clock time':>16} [ms] "
                     f"{'Props':>6} {'Dead time':>12} [ms]")
        self._file.write("\n".join(lines) + "\n")
        self._file.flush()

    def write(self, step: int, time: float, dt: float, min_bin: int, max_bin: int, updates: int,
              wallclock_ms: float, *, props: int = 0, dead_time_ms: float = 0.0) -> None:
        """One step: time and dt in internal units, active time-bin range, number of gas particles
        updated, wall-clock time of the step [ms], ``props`` a sum of :data:`STEP_PROPERTIES` bits."""
        self._file.write(f"  {step:6d} {time:14e} {1.0:12.7f} {0.0:12.7f} {dt:14e} {min_bin:4d} {max_bin:4d} "
                         f"{updates:12d} {0:12d} {0:12d} {0:12d} {0:12d} {wallclock_ms:21.3f} "
                         f"{props:6d} {dead_time_ms:17.3f}\n")
        self._file.flush()

    def close(self) -> None:
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _resume(path, step: int):
    """Reopen a text output for appending after a restart at `step`: lines of later steps (written
    before the run was killed) are dropped, so the file continues exactly as without the kill."""
    with open(path, encoding="utf-8") as f:
        lines = f.readlines()
    kept = [line for line in lines if line.startswith("#") or not line.strip() or int(line.split()[0]) <= step]
    write_text_atomic(path, "".join(kept))
    return open(path, "a", buffering=1, encoding="utf-8")


def write_text_atomic(path, text: str) -> None:
    """Write ``text`` to a temporary name beside ``path``, fsync it and rename it to ``path``, so
    no half-written file ever carries the name."""
    tmp = f"{os.fspath(path)}.tmp"
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _open_new(path, overwrite: bool):
    """Open a text file line-buffered; never replace an existing one unless ``overwrite``."""
    try:
        return open(path, "w" if overwrite else "x", buffering=1, encoding="utf-8")
    except FileExistsError:
        raise FileExistsError(f"{path} already exists; remove it or run with --overwrite to replace it") from None


def _unit_lines(us: UnitSystem, gamma: float) -> dict:
    """Unit lines per column kind, as SWIFT prints them (cgs, then astronomical units)."""
    energy = us.cgs_factor({"M": 1, "L": 2, "t": -2})
    msun, pc = 1.0 / us.constant("M_sun"), 1.0 / us.constant("pc")  # internal units in Msun, pc
    yr = 1.0 / us.to_internal(1.0 * u.yr)  # internal time unit in years
    return {
        "time": [f"{us.time:e} s", f"{yr:e} yr", f"{yr / 1e6:e} Myr"],
        "mass": [f"{us.mass:e} gram", f"{msun:e} Msun"],
        "energy": [f"{energy:e} erg"],
        "entropy": [f"{us.cgs_factor({'M': 2 - gamma, 'L': 3 * gamma - 1, 't': -2}):e} "
                    f"gram**({2 - gamma:.3f}) * cm**({3 * gamma - 1:.3f}) * s**({-2:.3f})"],
        "length": [f"{us.length:e} cm", f"{pc:e} pc", f"{pc / 1e6:e} Mpc"],
        "momentum": [f"{us.cgs_factor({'M': 1, 'L': 1, 't': -1}):e} gram * cm * s**-1"],
        "angular_momentum": [f"{us.cgs_factor({'M': 1, 'L': 2, 't': -1}):e} gram * cm**2 * s**-1"],
        "mass_rate": [f"{us.cgs_factor({'M': 1, 't': -1}):e} gram * s**-1", f"{msun / yr:e} Msun/yr"],
        "cross_helicity": [f"{us.cgs_factor({'M': 1, 'L': 1, 't': -3, 'I': -1}):e} gram * cm * s**-3 * A**-1"],
        "magnetic_helicity": [f"{us.cgs_factor({'M': 2, 'L': 1, 't': -4, 'I': -2}):e} "
                              f"gram**2 * cm * s**-4 * A**-2"],
        "power": [f"{us.cgs_factor({'M': 1, 'L': 2, 't': -3}):e} erg * s**-1"],
    }
