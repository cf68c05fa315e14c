"""The scheme protocol and the registry of hydro scheme plugins.

A scheme is a :class:`Scheme` descriptor (name, fields, parameters, loops) plus a compiled module
that instantiates the core's loop templates (``sphcore/templates/loops.pxi``) with its own inline
hooks and pair interactions. Built-in schemes are the sub-packages of ``schemes/`` exposing
``SCHEME``; third-party packages register theirs in the ``sphpkg.schemes`` entry-point group.
"""
from __future__ import annotations

import difflib
import importlib
import pkgutil
from dataclasses import dataclass
from importlib.metadata import entry_points

from .config import ParamSpec
from .fields import FieldSpec

ENTRY_POINT_GROUP = "sphpkg.schemes"
LOOPS = ("density", "gradient", "force")


class UnknownSchemeError(KeyError):
    def __str__(self):
        return self.args[0]


@dataclass(frozen=True)
class Scheme:
    """What a scheme plugin declares.

    name         registry name (``sphenix``, ``anarchy-pe``, ``traditional``)
    module       dotted path of its compiled module (instantiates sphcore/templates/loops.pxi)
    fields       the scheme's own particle fields (core fields are always there)
    parameters   its ``SPH:`` parameters, SWIFT names and defaults
    loops        which neighbour loops it runs, in order, from LOOPS
    description  one line for ``sph schemes``
    thermodynamic_variable  "u" (energy) or "A" (entropy), for output metadata
    extra_init_density      rerun the density loop once after convert_quantities at start-up
                            (pressure-entropy: the weights A^(1/gamma) are only known then)
    energy_tolerance        bound on max |E(t) - E(0)| / E(0) of the total energy on a small Sod
                            shock tube with global time-steps (the contract suite holds it)
    feedback_sets           (field, value) pairs that feedback_reset sets besides the energy
    """

    name: str
    module: str
    fields: tuple[FieldSpec, ...]
    parameters: tuple[ParamSpec, ...]
    loops: tuple[str, ...] = ("density", "force")
    description: str = ""
    thermodynamic_variable: str = "u"
    extra_init_density: bool = False
    energy_tolerance: float = 1e-3
    feedback_sets: tuple[tuple[str, float], ...] = ()

    def __post_init__(self):
        bad = [l for l in self.loops if l not in LOOPS]
        if bad or self.loops[0] != "density" or self.loops[-1] != "force":
            raise ValueError(f"scheme {self.name!r}: loops must run density, [gradient,] force; got {self.loops}")

    def compiled(self):
        return importlib.import_module(self.module)

    def bind(self, particles, kernel, core_params: dict, params: dict, gamma: float) -> "BoundScheme":
        """Declare the scheme's fields on the particle set and build its compiled state."""
        for spec in self.fields:
            particles.declare(spec)
        full = {p.name: params.get(p.name, p.default) for p in self.parameters}
        return BoundScheme(self, particles, kernel, core_params, full, gamma)


class BoundScheme:
    """A scheme attached to one particle set: the integrator's only handle on the hydro physics."""

    def __init__(self, scheme: Scheme, particles, kernel, core_params, params, gamma):
        self.scheme = scheme
        self.params = params
        self.gamma = gamma
        self.kernel = kernel
        self._mod = scheme.compiled()
        self._particles = particles
        self._state = self._mod.SchemeState(particles, kernel, core_params, params, gamma)

    @property
    def name(self):
        return self.scheme.name

    def set_time_base(self, time_base: float):
        self._state.set_time_base(time_base)

    def density(self, tree, active, h_seen=None):
        """Density loop with the h iteration; returns the number of iterations. `h_seen`: see the
        loop template (sphcore/templates/loops.pxi)."""
        return self._mod.density(self._state, tree, active, h_seen)

    def gradient(self, tree, active, prepare: bool = True):
        """Gradient loop, then prepare_force unless `prepare` is false (see prepare_force)."""
        if "gradient" in self.scheme.loops:
            self._mod.gradient(self._state, tree, active, prepare)

    def prepare_force(self, active):
        """prepare_force of the active particles, after gradient(..., prepare=False) calls on
        parts of them."""
        if "gradient" in self.scheme.loops:
            self._mod.prepare_force(self._state, active)

    def force(self, tree, active):
        self._mod.force(self._state, tree, active)

    def drift(self, dt: float, first: int = 0, last: int = -1) -> float:
        """Drift every particle by dt; returns the largest |v_full|^2 [internal units] of
        particles first..last-1 (last = -1: to the end)."""
        return self._mod.drift(self._state, dt, first, last)

    def kick(self, active, dt: float):
        self._mod.kick(self._state, active, dt)

    def reset_predicted(self, active):
        self._mod.reset_predicted(self._state, active)

    def timesteps(self, active):
        return self._mod.timesteps(self._state, active)

    def convert_quantities(self):
        self._mod.convert_quantities(self._state)

    def energy_rate(self, idx):
        """du/dt of particles idx from the last force loop [energy per mass per time]."""
        rate = getattr(self._mod, "energy_rate", None)
        return rate(self._state, idx) if rate is not None else self._particles["du_dt"][idx]

    def full_energy(self, idx):
        """Specific internal energy at the last kick (u_full) of particles idx."""
        full = getattr(self._mod, "full_energy", None)
        if full is not None:
            return full(self._state, idx)
        return self._particles["u_full" if self._particles.has("u_full") else "u"][idx]

    def add_energy_rate(self, idx, du_dt):
        """Add an effect's du/dt (cooling) to particles idx, in the scheme's own variable."""
        add = getattr(self._mod, "add_energy_rate", None)
        if add is not None:
            add(self._state, idx, du_dt)
        else:
            self._particles["du_dt"][idx] += du_dt

    def feedback_reset(self, indices, u_new):
        """Inject energy: set the specific internal energy of particles `indices` to `u_new` with the
        scheme's feedback reset (switches, pressure, signal velocity)."""
        reset = getattr(self._mod, "feedback_reset", None)
        if reset is None:
            raise NotImplementedError(f"scheme {self.name!r} has no feedback_reset")
        for i, u in zip(indices, u_new):
            reset(self._state, int(i), float(u))

    def refit(self, tree):
        self._mod.refit(self._state, tree)


def _builtin_schemes() -> dict:
    import schemes

    found = {}
    for info in pkgutil.iter_modules(schemes.__path__):
        if info.ispkg:
            mod = importlib.import_module(f"schemes.{info.name}")
            scheme = getattr(mod, "SCHEME", None)
            if isinstance(scheme, Scheme):
                found[scheme.name] = scheme
    return found


def registry() -> dict:
    """All schemes by name: built-ins, then entry points of ENTRY_POINT_GROUP."""
    found = _builtin_schemes()
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        scheme = ep.load()
        if not isinstance(scheme, Scheme):
            raise TypeError(f"entry point {ep.name!r} of {ENTRY_POINT_GROUP} is not a sphcore.scheme.Scheme")
        found.setdefault(scheme.name, scheme)
    return found


def get_scheme(name: str) -> Scheme:
    schemes = registry()
    if name in schemes:
        return schemes[name]
    close = difflib.get_close_matches(name, list(schemes), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise UnknownSchemeError(f"unknown scheme {name!r}{hint}; registered: {', '.join(sorted(schemes))}")
