"""Pressure-energy SPH: SWIFT's `PressureEnergy` scheme (Hopkins 2013 section 2.2.2).

The pressure in the equation of motion is the smoothed pressure Pbar_i = (gamma-1) sum_j m_j u_j W_ij
instead of (gamma-1) rho_i u_i, which removes the spurious surface tension of density-energy SPH at
contacts. The thermodynamic variable is u; the viscosity is a fixed alpha times a Balsara switch,
with no conduction. The compiled hooks, with their equations, are in ``hydro.pxi``.

The core's ``P`` field holds Pbar (written as ``Pressures``). An inactive particle cannot re-sum
Pbar, so its drift rescales it by its own energy ratio (the weighted-pressure approximation): a
neighbour's cooling or heating is not seen until the particle is active again.
"""
from sphcore.fields import FieldSpec
from sphcore.scheme import Scheme

from ..traditional import SCHEME as DENSITY_ENERGY

#: What this scheme shares with traditional SPH: the fixed viscosity alpha (SWIFT's key and
#: default), the evolved u and its rate, div v, curl v and the alpha-times-Balsara factor.
_SHARED = {spec.name: spec for spec in DENSITY_ENERGY.fields}

SCHEME = Scheme(
    name="pressure-energy",
    package=__name__,
    description="pressure-energy SPH (Hopkins 2013) with fixed viscosity and a Balsara switch "
                "(SWIFT PressureEnergy)",
    loops=("density", "force"),
    energy_tolerance=3e-5,  # measured 1.5e-5 (Sod of tests/schemes/test_contract.py)
    feedback_sets=(),
    parameters=DENSITY_ENERGY.parameters,
    fields=tuple(_SHARED[name] for name in ("u_full", "du_dt", "div_v", "curl_v", "B")) + (
        FieldSpec("dP_dh", units={"M": 1, "L": -2, "t": -2},
                  description="h-derivative of the smoothed pressure (3D units)"),
        FieldSpec("F", units={"M": 1, "L": 2, "t": -2},
                  description="Grad-h term F_i, pressure-energy form (units of m u)"),
        FieldSpec("K", units={"M": -1, "L": 3},
                  description="(gamma-1)^2 u / Pbar for the force loop"),
    ),
)
