"""Toy scheme: pressure-only density-energy SPH (no artificial viscosity, no grad-h terms).

Registered with sphpkg through the ``sphpkg.schemes`` entry point ``toy``; its hooks are in
``hydro.pxi``, and the build generates the module that instantiates the core's loops with them.
"""
from sphcore.fields import FieldSpec, SPECIFIC_ENERGY, SPECIFIC_ENERGY_RATE
from sphcore.scheme import Scheme

SCHEME = Scheme(
    name="toy",
    package=__name__,
    description="toy plugin: pressure-only SPH, no viscosity (tests/toy_scheme)",
    loops=("density", "force"),
    energy_tolerance=6e-5,  # measured 3.1e-5 (Sod of tests/schemes/test_contract.py)
    feedback_sets=(),
    parameters=(),
    fields=(
        FieldSpec("u_full", units=SPECIFIC_ENERGY, description="Internal energy at the last kick"),
        FieldSpec("du_dt", units=SPECIFIC_ENERGY_RATE, snapshot_name="InternalEnergyRates",
                  description="Rates of change of the internal energies"),
        FieldSpec("P_rho2", units={"M": -1, "L": 5, "t": -2}, description="P / rho^2 for the force loop"),
    ),
)
