"""SPHENIX (Borrow, Schaller, Bower & Schaye 2022) as in SWIFT's `src/hydro/SPHENIX`.

Density-energy SPH with a Cullen & Dehnen-type viscosity switch (explicit time derivative of
div v, Balsara limiter), energy diffusion (conduction) driven by the Laplacian of u, the
pressure-weighted pair diffusion coefficient and the viscosity-based ("shock") diffusion limiter.
Equations: docs/schemes/sphenix.md; the compiled hooks are in ``hydro.pxi``.
"""
import warnings

from sphcore.config import ParamSpec
from sphcore.fields import (DIMENSIONLESS, FieldSpec, INVERSE_TIME, INVERSE_TIME2, MASS,
                            SPECIFIC_ENERGY, SPECIFIC_ENERGY_RATE)
from sphcore.scheme import Scheme

#: alpha_V given to a particle heated by feedback (hydro.pxi ALPHA_V_FEEDBACK_RESET).
ALPHA_V_FEEDBACK_RESET = 2.0


def check_parameters(params: dict) -> None:
    """Warn when the diffusion limiter would make alpha_D negative next to heated particles."""
    if params["diffusion_limiter"] and ALPHA_V_FEEDBACK_RESET > params["viscosity_alpha_max"]:
        warnings.warn(
            f"sphenix: the feedback reset alpha_V = {ALPHA_V_FEEDBACK_RESET} exceeds "
            f"SPH:viscosity_alpha_max = {params['viscosity_alpha_max']}; the diffusion limiter gives "
            "a negative alpha_D next to particles heated by feedback (as SWIFT does)", RuntimeWarning,
            stacklevel=3)


SCHEME = Scheme(
    name="sphenix",
    package=__name__,
    description="density-energy SPH with viscosity and conduction switches (SWIFT SPHENIX)",
    loops=("density", "gradient", "force"),
    energy_tolerance=3e-5,  # measured 1.6e-5 (Sod of tests/schemes/test_contract.py)
    feedback_sets=(("alpha_V", ALPHA_V_FEEDBACK_RESET), ("alpha_D", 0.0)),
    check_parameters=check_parameters,
    parameters=(
        ParamSpec("viscosity_alpha", float, 0.1, doc="initial artificial viscosity alpha_V",
                  minimum=0.0, c_name="alpha_V_init"),
        ParamSpec("viscosity_alpha_max", float, 2.0, doc="largest alpha_V the switch can reach",
                  minimum=0.0, exclusive_minimum=True, c_name="alpha_V_max"),
        ParamSpec("viscosity_alpha_min", float, 0.0, doc="floor of alpha_V", minimum=0.0, c_name="alpha_V_min"),
        ParamSpec("viscosity_length", float, 0.05,
                  doc="ell_V: alpha_V decays at the rate ell_V c / H (implicit update)",
                  minimum=0.0, c_name="ell_V"),
        ParamSpec("diffusion_alpha", float, 0.0, doc="initial conduction coefficient alpha_D",
                  minimum=0.0, c_name="alpha_D_init"),
        ParamSpec("diffusion_beta", float, 1.0,
                  doc="beta_D: growth rate of alpha_D from H lap(u) / sqrt(u)", minimum=0.0, c_name="beta_D"),
        ParamSpec("diffusion_alpha_max", float, 1.0,
                  doc="largest alpha_D (the shock limiter scales it down near viscous flows)",
                  minimum=0.0, c_name="alpha_D_max"),
        ParamSpec("diffusion_alpha_min", float, 0.0, doc="floor of alpha_D", minimum=0.0, c_name="alpha_D_min"),
        ParamSpec("diffusion_limiter", bool, True,
                  doc="debug/ablation switch, not a SWIFT key: true (SWIFT) caps alpha_D at "
                      "diffusion_alpha_max (1 - max_ngb alpha_V / viscosity_alpha_max); false "
                      "caps it at diffusion_alpha_max only", c_name="limiter"),
        ParamSpec("diffusion_pair_weight", str, "pressure",
                  doc="debug/ablation switch, not a SWIFT key: the pair conduction coefficient "
                      "alpha_D,ij; pressure (SWIFT) weights the two alpha_D by pressure, "
                      "(P_i alpha_D,i + P_j alpha_D,j)/(P_i + P_j); mean takes the arithmetic mean "
                      "(alpha_D,i + alpha_D,j)/2 of the original ANARCHY-style conduction",
                  choices=("pressure", "mean"), c_name="pair_weight"),
    ),
    fields=(
        FieldSpec("u_full", units=SPECIFIC_ENERGY, description="Internal energy at the last kick"),
        FieldSpec("du_dt", units=SPECIFIC_ENERGY_RATE, snapshot_name="InternalEnergyRates",
                  description="Rates of change of the internal energies"),
        FieldSpec("div_v", units=INVERSE_TIME, snapshot_name="VelocityDivergences",
                  description="Local velocity divergence field around the particles"),
        FieldSpec("div_v_prev", units=INVERSE_TIME,
                  description="Velocity divergence at the particle's previous active step"),
        FieldSpec("div_v_dt", units=INVERSE_TIME2, snapshot_name="VelocityDivergenceTimeDifferentials",
                  description="Time differential (over the previous step) of the velocity "
                              "divergence field around the particles"),
        FieldSpec("curl_v", components=3, units=INVERSE_TIME, description="Local velocity curls"),
        FieldSpec("alpha_V", units=DIMENSIONLESS, snapshot_name="ViscosityAlphas",
                  description="Viscosity coefficient (alpha_visc) of the particles, NOT multiplied "
                              "by the Balsara switch (ViscosityParameters is the product)"),
        FieldSpec("alpha_D", units=DIMENSIONLESS, snapshot_name="DiffusionParameters",
                  description="Diffusion coefficient (alpha_diff) of the particles"),
        FieldSpec("lap_u", units=INVERSE_TIME2, snapshot_name="LaplacianInternalEnergies",
                  description="Laplacian (del squared) of the Internal Energy per unit mass of "
                              "the particles"),
        FieldSpec("alpha_V_maxngb", units=DIMENSIONLESS,
                  description="Largest pre-update alpha_V of the particle and its gradient-loop "
                              "neighbours (diffusion limiter input)"),
        FieldSpec("F", units=MASS, description="Grad-h term F_i"),
        FieldSpec("b", units=DIMENSIONLESS, description="Balsara factor (not multiplied by alpha)"),
        FieldSpec("P_rho2", units={"M": -1, "L": 5, "t": -2}, description="P / rho^2 for the force loop"),
    ),
)
