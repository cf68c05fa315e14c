"""Field declarations: what a particle array is, its units and how it is written to snapshots.

The core, each scheme and each physics effect declare the fields they need as :class:`FieldSpec`
objects; :class:`sphcore.particles.ParticleSet` allocates only declared fields.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Base-unit symbols, in the order SWIFT writes them ("U_M", "U_L", "U_t", "U_I", "U_T").
UNIT_SYMBOLS = ("M", "L", "t", "I", "T")


@dataclass(frozen=True)
class FieldSpec:
    """One per-particle array.

    name           attribute name on the particle set (symbol as in the spec: ``rho``, ``alpha_V``)
    dtype          numpy dtype string
    components     1 for a scalar per particle, 3 for a vector (always 3 components, zero-padded in 1D/2D)
    units          exponents of the internal base units, e.g. ``{"L": 1, "t": -1}`` for a velocity
    snapshot_name  SWIFT dataset name under ``PartType0`` (``None``: never written)
    description    one line, written as the dataset's ``Description`` attribute
    initial        the value every particle starts with when the field is allocated
    """

    name: str
    dtype: str = "f8"
    components: int = 1
    units: dict = field(default_factory=dict)
    snapshot_name: str | None = None
    description: str = ""
    initial: float = 0.0

    def shape(self, n: int) -> tuple:
        return (n,) if self.components == 1 else (n, self.components)

    def unit_exponent(self, symbol: str) -> float:
        return float(self.units.get(symbol, 0))

    def __post_init__(self):
        if self.components not in (1, 3):
            raise ValueError(f"field {self.name!r}: components must be 1 or 3, got {self.components}")
        unknown = set(self.units) - set(UNIT_SYMBOLS)
        if unknown:
            raise ValueError(f"field {self.name!r}: unknown unit symbols {sorted(unknown)}")
        np.dtype(self.dtype)


LENGTH = {"L": 1}
MASS = {"M": 1}
VELOCITY = {"L": 1, "t": -1}
ACCELERATION = {"L": 1, "t": -2}
SPECIFIC_ENERGY = {"L": 2, "t": -2}
SPECIFIC_ENERGY_RATE = {"L": 2, "t": -3}
DENSITY = {"M": 1, "L": -3}
PRESSURE = {"M": 1, "L": -1, "t": -2}
INVERSE_TIME = {"t": -1}
INVERSE_TIME2 = {"t": -2}
DIMENSIONLESS: dict = {}

# Fields every run has (hydro is always on). Names follow the spec's symbols; snapshot names SWIFT's.
CORE_FIELDS = (
    FieldSpec("x", components=3, units=LENGTH, snapshot_name="Coordinates",
              description="Co-moving positions of the particles"),
    FieldSpec("v", components=3, units=VELOCITY, snapshot_name="Velocities",
              description="Peculiar velocities of the particles (predicted to the output time)"),
    FieldSpec("v_full", components=3, units=VELOCITY,
              description="Half-step-kicked velocities of the leapfrog"),
    FieldSpec("a_hydro", components=3, units=ACCELERATION,
              description="Hydrodynamic accelerations"),
    FieldSpec("m", units=MASS, snapshot_name="Masses", description="Masses of the particles"),
    FieldSpec("h", units=LENGTH, snapshot_name="SmoothingLengths",
              description="Co-moving smoothing lengths (FWHM of the kernel) of the particles"),
    FieldSpec("u", units=SPECIFIC_ENERGY, snapshot_name="InternalEnergies",
              description="Co-moving thermal energies per unit mass of the particles"),
    FieldSpec("rho", units=DENSITY, snapshot_name="Densities",
              description="Co-moving mass densities of the particles"),
    FieldSpec("P", units=PRESSURE, snapshot_name="Pressures",
              description="Co-moving pressures of the particles"),
    FieldSpec("c", units=VELOCITY, description="Sound speeds of the particles"),
    FieldSpec("vsig", units=VELOCITY, description="Maximal signal velocities of the particles"),
    FieldSpec("dh_dt", units=VELOCITY, description="Rate of change of the smoothing lengths"),
    FieldSpec("n", units={"L": -3}, description="Kernel-weighted number densities (SWIFT wcount)"),
    FieldSpec("dn_dh", units={"L": -4}, description="h-derivatives of the number densities"),
    FieldSpec("drho_dh", units={"M": 1, "L": -4}, description="h-derivatives of the mass densities"),
    FieldSpec("ids", dtype="i8", snapshot_name="ParticleIDs",
              description="Unique IDs of the particles"),
    FieldSpec("time_bin", dtype="i1", snapshot_name="TimeBins", description="Time-step bins of the particles"),
    FieldSpec("min_ngb_bin", dtype="i1", description="Smallest time-bin among the force-loop neighbours"),
)
