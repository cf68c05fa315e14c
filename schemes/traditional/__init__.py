"""Traditional SPH: SWIFT's `Minimal` scheme (density-energy, fixed alpha with a Balsara switch)."""
from sphcore.config import ParamSpec
from sphcore.fields import DIMENSIONLESS, FieldSpec, INVERSE_TIME, MASS, SPECIFIC_ENERGY, SPECIFIC_ENERGY_RATE
from sphcore.scheme import Scheme

SCHEME = Scheme(
    name="traditional",
    package=__name__,
    default=True,
    description="density-energy SPH with fixed viscosity and a Balsara switch (SWIFT Minimal)",
    loops=("density", "force"),
    energy_tolerance=3e-5,  # measured 1.7e-5 (Sod of tests/schemes/test_contract.py)
    feedback_sets=(),
    parameters=(
        ParamSpec("viscosity_alpha", float, 0.8, doc="fixed artificial viscosity alpha", minimum=0.0,
                  c_name="alpha"),
    ),
    fields=(
        FieldSpec("u_full", units=SPECIFIC_ENERGY, description="Internal energy at the last kick"),
        FieldSpec("du_dt", units=SPECIFIC_ENERGY_RATE, snapshot_name="InternalEnergyRates",
                  description="Rates of change of the internal energies"),
        FieldSpec("div_v", units=INVERSE_TIME, snapshot_name="VelocityDivergences",
                  description="Local velocity divergences"),
        FieldSpec("curl_v", components=3, units=INVERSE_TIME, description="Local velocity curls"),
        FieldSpec("F", units=MASS, description="Grad-h term F_i"),
        FieldSpec("B", units=DIMENSIONLESS, description="Viscosity alpha times the Balsara factor"),
        FieldSpec("P_rho2", units={"M": -1, "L": 5, "t": -2}, description="P / rho^2 for the force loop"),
    ),
)
