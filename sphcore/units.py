"""The internal unit system (SWIFT's ``InternalUnitSystem``) and physical constants expressed in it.

Astropy is used here only, at the edges (configuration, file headers, temperatures); the hot code
receives plain floats in internal units.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import astropy.constants as const
import astropy.units as u
import numpy as np

from .config import ConfigError
from .fields import UNIT_SYMBOLS

#: Keys of SWIFT's ``InternalUnitSystem`` section (the time unit is length / velocity).
CONFIG_KEYS = ("UnitMass_in_cgs", "UnitLength_in_cgs", "UnitVelocity_in_cgs",
               "UnitCurrent_in_cgs", "UnitTemp_in_cgs")

#: SWIFT's attribute names of the ``Units`` / ``InternalCodeUnits`` HDF5 groups, per base symbol.
SWIFT_UNIT_ATTRIBUTES = {
    "M": "Unit mass in cgs (U_M)",
    "L": "Unit length in cgs (U_L)",
    "t": "Unit time in cgs (U_t)",
    "I": "Unit current in cgs (U_I)",
    "T": "Unit temperature in cgs (U_T)",
}

_CGS_BASES = {"M": u.g, "L": u.cm, "t": u.s, "I": u.A, "T": u.K}
#: Decades of the normal double-precision range (about 2.2e-308 to 1.8e308), less a margin.
DOUBLE_DECADES = 300


@dataclass(frozen=True)
class UnitSystem:
    """Base units in cgs: mass [g], length [cm], time [s], current [A], temperature [K]."""

    mass: float = 1.0
    length: float = 1.0
    time: float = 1.0
    current: float = 1.0
    temperature: float = 1.0

    @classmethod
    def cgs(cls) -> "UnitSystem":
        """All base units 1: values are cgs numbers (SWIFT's hydro test problems)."""
        return cls()

    @classmethod
    def from_config(cls, section: dict) -> "UnitSystem":
        """Build from an ``InternalUnitSystem`` section; all five SWIFT keys are required."""
        unknown = sorted(set(section) - set(CONFIG_KEYS))
        if unknown:
            raise ValueError(f"InternalUnitSystem: unknown key(s) {unknown}; allowed: {list(CONFIG_KEYS)}")
        values = {}
        for key in CONFIG_KEYS:
            if key not in section:
                raise ValueError(f"InternalUnitSystem:{key} is missing; SWIFT needs all of {list(CONFIG_KEYS)}")
            try:
                value = float(section[key])
            except (TypeError, ValueError):
                value = math.nan
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"InternalUnitSystem:{key} must be a positive number (cgs), got {section[key]!r}")
            values[key] = value
        return cls(mass=values["UnitMass_in_cgs"], length=values["UnitLength_in_cgs"],
                   time=values["UnitLength_in_cgs"] / values["UnitVelocity_in_cgs"],
                   current=values["UnitCurrent_in_cgs"], temperature=values["UnitTemp_in_cgs"])

    @classmethod
    def from_swift_attributes(cls, attrs, source: str) -> "UnitSystem":
        """Read a SWIFT ``Units`` group's attributes; ``source`` names the file for messages."""
        values = {}
        for symbol, name in SWIFT_UNIT_ATTRIBUTES.items():
            if name not in attrs:
                raise ValueError(f"{source}: attribute 'Units/{name}' is missing; "
                                 f"a Units group needs all of {list(SWIFT_UNIT_ATTRIBUTES.values())}")
            values[symbol] = float(np.ravel(attrs[name])[0])
        return cls(*(values[s] for s in UNIT_SYMBOLS))

    @property
    def velocity(self) -> float:
        """Velocity unit in cm/s (SWIFT's UnitVelocity_in_cgs)."""
        return self.length / self.time

    def swift_attributes(self) -> dict:
        """The five ``Units`` attributes as SWIFT writes them (length-1 float64 arrays)."""
        return {name: np.array([self.base(symbol)]) for symbol, name in SWIFT_UNIT_ATTRIBUTES.items()}

    def base(self, symbol: str) -> float:
        """One base unit in cgs, by symbol (M, L, t, I, T)."""
        return {"M": self.mass, "L": self.length, "t": self.time,
                "I": self.current, "T": self.temperature}[symbol]

    def cgs_factor(self, units: dict) -> float:
        """cgs value of one internal unit of a quantity with base-unit exponents ``units``; a
        ConfigError when it lies beyond double precision (base units too far from 1)."""
        log10 = sum(float(e) * math.log10(self.base(s)) for s, e in units.items() if e)
        try:
            if abs(log10) < DOUBLE_DECADES:
                return math.prod(self.base(s) ** float(e) for s, e in units.items() if e)
        except OverflowError:
            pass
        shown = " ".join(f"{s}^{e:g}" for s, e in units.items() if e)
        raise ConfigError(f"InternalUnitSystem: the internal unit of {shown} would be 10^{log10:.0f} "
                          f"in cgs, beyond double precision (10^-{DOUBLE_DECADES} to "
                          f"10^{DOUBLE_DECADES}); choose base units nearer 1")

    def to_internal(self, quantity) -> float | np.ndarray:
        """Value of an astropy Quantity (any units made of g, cm, s, A, K) in internal units."""
        q = u.Quantity(quantity).decompose(bases=list(_CGS_BASES.values()))
        powers = dict(zip(q.unit.bases, q.unit.powers))
        exponents = {s: powers.get(base, 0) for s, base in _CGS_BASES.items()}
        return q.value * q.unit.scale / self.cgs_factor(exponents)

    def constant(self, name: str) -> float:
        """An ``astropy.constants`` value (``"k_B"``, ``"m_p"``, ``"G"``, ``"M_sun"``, ...) in internal units."""
        try:
            value = getattr(const, name)
        except AttributeError:
            raise ValueError(f"unknown physical constant {name!r} (astropy.constants has no such name)") from None
        return float(self.to_internal(value))

    def temperature_to_internal_energy(self, T, mu: float, gamma: float):
        """Specific internal energy u = k_B T / ((gamma - 1) mu m_p), ideal gas.

        T in internal temperature units (K when UnitTemp_in_cgs = 1), mu mean molecular weight,
        gamma adiabatic index; returns u in internal units (L^2 t^-2).
        """
        return np.asarray(T) * self._u_per_T(mu, gamma)

    def internal_energy_to_temperature(self, u_int, mu: float, gamma: float):
        """Inverse of :meth:`temperature_to_internal_energy`: T from u (internal units)."""
        return np.asarray(u_int) / self._u_per_T(mu, gamma)

    def _u_per_T(self, mu: float, gamma: float) -> float:
        if not gamma > 1:
            raise ValueError(f"adiabatic index must be > 1, got {gamma}")
        if not mu > 0:
            raise ValueError(f"mean molecular weight must be > 0, got {mu}")
        return self.constant("k_B") / ((gamma - 1.0) * mu * self.constant("m_p"))


def mean_molecular_weight(T, X: float, T_ion: float):
    """Mean molecular weight of primordial gas with hydrogen mass fraction X: neutral for
    T <= T_ion, fully ionised above."""
    return np.where(np.asarray(T) <= T_ion, 4.0 / (1.0 + 3.0 * X), 4.0 / (8.0 - 5.0 * (1.0 - X)))
