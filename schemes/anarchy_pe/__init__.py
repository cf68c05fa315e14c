"""ANARCHY-PE: EAGLE's pressure-entropy SPH with ANARCHY's viscosity and conduction switches.

The pressure-entropy core of SWIFT's `PressureEntropy` scheme (Hopkins 2013 section 2.2.3, eqs. 19,
21, 22: smoothed pressure Pbar = Y^gamma from the weights A^(1/gamma)) with exactly the switches and
dissipation terms of SWIFT's `AnarchyPU` (Cullen & Dehnen-like viscosity switch with exponential
decay, Laplacian-driven conduction), the heating converted to an entropy rate. The thermodynamic
variable is the entropic function A. Equations: docs/schemes/anarchy_pe.md; the compiled hooks are
in ``hydro.pxi``.

The core's ``u`` field always holds the derived u = A rhobar^(gamma-1)/(gamma-1) and ``P`` the
smoothed pressure Pbar = A rhobar^gamma, so statistics and snapshots need no special case.
"""
from sphcore.config import ParamSpec
from sphcore.fields import (DENSITY, DIMENSIONLESS, FieldSpec, INVERSE_TIME, INVERSE_TIME2)
from sphcore.scheme import Scheme

#: Units of the entropic function A = P / rho^gamma for gamma = 5/3 (SWIFT's convention for its
#: entropy unit conversion; the exponents of other gammas differ, the stored values do not).
ENTROPY = {"M": -2.0 / 3.0, "L": 4, "t": -2}
ENTROPY_RATE = {"M": -2.0 / 3.0, "L": 4, "t": -3}
#: A^(1/gamma) for gamma = 5/3.
ENTROPY_WEIGHT = {"M": -0.4, "L": 2.4, "t": -1.2}

SCHEME = Scheme(
    name="anarchy-pe",
    package=__name__,
    description="pressure-entropy SPH with ANARCHY viscosity and conduction switches (EAGLE-like)",
    loops=("density", "gradient", "force"),
    thermodynamic_variable="A",
    extra_init_density=True,
    energy_tolerance=2e-4,  # measured 1.1e-4 (Sod of tests/schemes/test_contract.py)
    feedback_sets=(("alpha_V", 2.0), ("alpha_D", 0.0)),
    parameters=(
        ParamSpec("viscosity_alpha", float, 0.1, doc="initial artificial viscosity alpha_V",
                  minimum=0.0, c_name="alpha_V_init"),
        ParamSpec("viscosity_alpha_min", float, 0.0, doc="floor of alpha_V", minimum=0.0, c_name="alpha_V_min"),
        ParamSpec("viscosity_alpha_max", float, 2.0, doc="largest alpha_V the switch can reach",
                  minimum=0.0, c_name="alpha_V_max"),
        ParamSpec("viscosity_length", float, 0.25,
                  doc="ell_V: alpha_V decays as exp(-ell_V c dt / H) towards its local value",
                  minimum=0.0, c_name="ell_V"),
        ParamSpec("diffusion_alpha", float, 0.0, doc="initial conduction coefficient alpha_D",
                  minimum=0.0, c_name="alpha_D_init"),
        ParamSpec("diffusion_beta", float, 0.01,
                  doc="beta_D: growth rate of alpha_D from H lap(u) / sqrt(u)", minimum=0.0, c_name="beta_D"),
        ParamSpec("diffusion_alpha_min", float, 0.0, doc="floor of alpha_D", minimum=0.0, c_name="alpha_D_min"),
        ParamSpec("diffusion_alpha_max", float, 1.0, doc="largest alpha_D", minimum=0.0, c_name="alpha_D_max"),
    ),
    fields=(
        FieldSpec("A_full", units=ENTROPY, description="Entropic function A at the last kick"),
        FieldSpec("A", units=ENTROPY, snapshot_name="Entropies",
                  description="Co-moving entropies (A = P / rho^gamma) of the particles (predicted)"),
        FieldSpec("dA_dt", units=ENTROPY_RATE,
                  description="Rates of change of the entropies (dissipative heating only)"),
        # 3.4 step 1: provisional weights At = u^(1/gamma), taken from `u` by the density pass
        # while At < 0; convert_quantities sets the true weights
        FieldSpec("At", units=ENTROPY_WEIGHT, initial=-1.0,
                  description="Pressure-entropy weight A^(1/gamma) (negative: not yet converted)"),
        FieldSpec("Y", units={"M": 0.6, "L": -0.6, "t": -1.2},
                  description="Weighted sum Y = sum_j m_j A_j^(1/gamma) W_ij (3D units)"),
        FieldSpec("dY_dh", units={"M": 0.6, "L": -1.6, "t": -1.2},
                  description="h-derivative of Y"),
        FieldSpec("rhobar", units=DENSITY, snapshot_name="WeightedDensity",
                  description="Co-moving pressure-weighted densities rhobar = Y / A^(1/gamma)"),
        FieldSpec("div_v", units=INVERSE_TIME, snapshot_name="VelocityDivergences",
                  description="Local velocity divergence field around the particles"),
        FieldSpec("div_v_prev", units=INVERSE_TIME,
                  description="Velocity divergence at the particle's previous active step"),
        FieldSpec("curl_v", components=3, units=INVERSE_TIME, description="Local velocity curls"),
        FieldSpec("alpha_V", units=DIMENSIONLESS, snapshot_name="ViscosityParameters",
                  description="Viscosity coefficient (alpha_visc) of the particles, NOT multiplied "
                              "by the Balsara switch"),
        FieldSpec("alpha_D", units=DIMENSIONLESS, snapshot_name="DiffusionParameters",
                  description="Diffusion coefficient (alpha_diff) of the particles"),
        FieldSpec("lap_u", units=INVERSE_TIME2, snapshot_name="LaplacianInternalEnergies",
                  description="Laplacian (del squared) of the Internal Energy per unit mass of "
                              "the particles"),
        FieldSpec("F", units={"M": 0.6, "L": 2.4, "t": -1.2},
                  description="Grad-h term F_i, pressure-entropy form (units of m A^(1/gamma))"),
        FieldSpec("b", units=DIMENSIONLESS, description="Balsara factor (not multiplied by alpha)"),
        FieldSpec("K", units={"M": -0.6, "L": 2.6, "t": -0.8},
                  description="Pbar / (A^(1/gamma) rhobar^2) for the force loop"),
    ),
)
