"""The scheme protocol and the registry of hydro scheme plugins.

A scheme is a :class:`Scheme` declaration (name, fields, parameters, loops) in its package's
``__init__.py`` plus its compiled hooks (``hydro.pxi``); the build generates the module that
instantiates the core's loops with them (:mod:`sphcore.plugin_build`). Schemes are found through
the ``sphpkg.schemes`` entry-point group, the built-in ones and those of other packages alike: an
entry point names a Scheme or a tuple of them.
"""
from __future__ import annotations

import difflib
import importlib
from dataclasses import dataclass
from importlib.metadata import entry_points

from .config import ParamSpec
from .fields import FieldSpec

ENTRY_POINT_GROUP = "sphpkg.schemes"
#: The package of the built-in schemes: its entry point is read first, so that another package
#: registering a scheme of the same name cannot replace a built-in one.
BUILTIN_PACKAGE = "schemes"
#: The neighbour loops a scheme may run, in this order: density, optionally gradient, then either
#: the one-sided force loop of SPH or the pair-exchange loop of conservative schemes.
LOOPS = ("density", "gradient", "force", "exchange")


class UnknownSchemeError(KeyError):
    def __str__(self):
        return self.args[0]


@dataclass(frozen=True)
class Scheme:
    """What a scheme plugin declares.

    name         registry name (``sphenix``, ``anarchy-pe``, ``traditional``)
    package      its package (``__name__`` of the declaring ``__init__.py``): hooks in hydro.pxi
    fields       the scheme's own particle fields (core fields are always there); the build makes
                 the C struct of the hooks' ``x.s`` from them
    parameters   its ``SPH:`` parameters, SWIFT names and defaults; ``x.sp`` of the hooks (C names:
                 ParamSpec.c_name)
    loops        which neighbour loops it runs, in order, from LOOPS
    description  one line for ``sph schemes``
    thermodynamic_variable  "u" (energy) or "A" (entropy), for output metadata
    extra_init_density      rerun the density loop once after convert_quantities at start-up
                            (pressure-entropy: the weights A^(1/gamma) are only known then)
    energy_tolerance        bound on max |E(t) - E(0)| / E(0) of the total energy on a small Sod
                            shock tube with global time-steps (the contract suite holds it)
    feedback_sets           (field, value) pairs that feedback_reset sets besides the energy
    pending_momentum        pair-exchange loop: the declared 3-component field [M L / t] holding
                            the momentum a particle's pairs gave it since its last kick (the total
                            momentum is sum m v_full plus this)
    default                 the scheme of a scene that names none (one registered scheme says so)
    check_parameters        optional f(params) called at binding for checks across parameters
                            (warnings); each parameter alone is validated by its ParamSpec
    """

    name: str
    package: str
    fields: tuple[FieldSpec, ...]
    parameters: tuple[ParamSpec, ...]
    loops: tuple[str, ...] = ("density", "force")
    description: str = ""
    thermodynamic_variable: str = "u"
    extra_init_density: bool = False
    energy_tolerance: float = 1e-3
    feedback_sets: tuple[tuple[str, float], ...] = ()
    default: bool = False
    check_parameters: object = None
    pending_momentum: str = ""

    def __post_init__(self):
        if tuple(self.loops) not in {("density", *middle, last) for middle in ((), ("gradient",))
                                     for last in ("force", "exchange")}:
            raise ValueError(f"scheme {self.name!r}: loops must run density, [gradient,] then force "
                             f"or exchange; got {self.loops}")
        if self.exchanges_pairs:
            declared = {f.name: f for f in self.fields}
            spec = declared.get(self.pending_momentum)
            if spec is None or spec.components != 3:
                raise ValueError(f"scheme {self.name!r}: the pair-exchange loop needs pending_momentum, "
                                 f"the name of a declared 3-component field; got {self.pending_momentum!r}")
        elif self.pending_momentum:
            raise ValueError(f"scheme {self.name!r}: pending_momentum is for the pair-exchange loop only")

    @property
    def exchanges_pairs(self) -> bool:
        """True for a conservative scheme on the pair-exchange loop (which conserves momentum
        with individual time-steps too)."""
        return self.loops[-1] == "exchange"

    @property
    def module(self) -> str:
        """Dotted path of the generated compiled module."""
        return f"{self.package}._loops"

    def compiled(self):
        return importlib.import_module(self.module)

    def bind(self, particles, kernel, core_params: dict, params: dict, gamma: float) -> "BoundScheme":
        """Declare the scheme's fields on the particle set and build its compiled state; `params`
        are the validated SPH values (the scene's validation fills the defaults)."""
        missing = [p.name for p in self.parameters if p.name not in params]
        if missing:
            raise KeyError(f"scheme {self.name!r}: no value for SPH:{', SPH:'.join(missing)}")
        for spec in self.fields:
            particles.declare(spec)
        full = {p.name: params[p.name] for p in self.parameters}
        if self.check_parameters is not None:
            self.check_parameters(full)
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
        return self._mod.run_density(self._state, tree, active, h_seen)

    def gradient(self, tree, active, prepare: bool = True):
        """Gradient loop, then prepare_force unless `prepare` is false (see prepare_force)."""
        if "gradient" in self.scheme.loops:
            self._mod.run_gradient(self._state, tree, active, prepare)

    def prepare_force(self, active):
        """prepare_force of the active particles, after gradient(..., prepare=False) calls on
        parts of them."""
        if "gradient" in self.scheme.loops:
            self._mod.run_prepare_force(self._state, active)

    def force(self, tree, active, own=None):
        """Force loop (or pair-exchange loop) of the active particles. `own` = (first, last), for
        the pair-exchange loop under MPI: only particles first..last-1 sum their pairs, and
        `active` includes the active copies of other ranks' particles."""
        if own is None:
            self._mod.run_force(self._state, tree, active)
        else:
            self._mod.run_force(self._state, tree, active, *own)

    def drift(self, dt: float, first: int = 0, last: int = -1) -> float:
        """Drift every particle by dt; returns the largest |v_full|^2 [internal units] of
        particles first..last-1 (last = -1: to the end)."""
        return self._mod.run_drift(self._state, dt, first, last)

    def kick(self, active, dt: float):
        self._mod.run_kick(self._state, active, dt)

    def reset_predicted(self, active):
        self._mod.run_reset_predicted(self._state, active)

    def timesteps(self, active):
        return self._mod.run_timesteps(self._state, active)

    def convert_quantities(self):
        self._mod.run_convert_quantities(self._state)

    def energy_rate(self, idx):
        """du/dt of particles idx from the last force loop and the effects [energy per mass per time]."""
        return self._mod.run_energy_rate(self._state, idx)

    def full_energy(self, idx):
        """Specific internal energy of particles idx at their last kick."""
        return self._mod.run_full_energy(self._state, idx)

    def add_energy_rate(self, idx, du_dt):
        """Add an effect's du/dt (cooling) to particles idx, in the scheme's own variable."""
        self._mod.run_add_energy_rate(self._state, idx, du_dt)

    def feedback_reset(self, indices, u_new):
        """Inject energy: set the specific internal energy of particles `indices` to `u_new` with the
        scheme's feedback reset (switches, pressure, signal velocity)."""
        self._mod.run_feedback_reset(self._state, indices, u_new)

    def refit(self, tree):
        self._mod.refit(self._state, tree)


def _declared(entry, value) -> tuple:
    """The Schemes an entry point names (one, or a tuple of them)."""
    found = value if isinstance(value, (tuple, list)) else (value,)
    for scheme in found:
        if not isinstance(scheme, Scheme):
            raise TypeError(f"entry point {entry.name!r} of {ENTRY_POINT_GROUP} names {scheme!r}, "
                            "not a sphcore.scheme.Scheme")
    return tuple(found)


def registry() -> dict:
    """All schemes by name, from the entry points of ENTRY_POINT_GROUP (the package's own built-in
    schemes first)."""
    found = {}
    builtin_first = lambda ep: ep.value.split(":")[0] != BUILTIN_PACKAGE   # noqa: E731
    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=builtin_first):
        for scheme in _declared(ep, ep.load()):
            found.setdefault(scheme.name, scheme)
    return found


def default_scheme() -> str:
    """The name of the registered scheme declared as the default."""
    defaults = sorted(name for name, s in registry().items() if s.default)
    if len(defaults) != 1:
        raise RuntimeError(f"exactly one registered scheme must be the default, found {defaults or 'none'}")
    return defaults[0]


def get_scheme(name: str | None) -> Scheme:
    """The registered scheme `name` (None: the default scheme); UnknownSchemeError otherwise."""
    if name is None:
        name = default_scheme()
    schemes = registry()
    if name in schemes:
        return schemes[name]
    close = difflib.get_close_matches(name, list(schemes), n=1)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise UnknownSchemeError(f"unknown scheme {name!r}{hint}; registered: {', '.join(sorted(schemes))}")
