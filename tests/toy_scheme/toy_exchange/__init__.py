"""Toy conservative scheme: isothermal gas whose particle pairs exchange momentum.

It tests the core's pair-exchange loop: each pair (l, r) within max(H_l, H_r) exchanges the
momentum dp = F_lr min(dt_l, dt_r), F_lr the SPH pressure force of r on l, into the pending
momentum of both particles (the inactive one included), which a particle's next kick applies.
Registered with sphpkg through the ``sphpkg.schemes`` entry point ``toy-exchange``.
"""
from sphcore.fields import FieldSpec, SPECIFIC_ENERGY, SPECIFIC_ENERGY_RATE
from sphcore.scheme import Scheme

SCHEME = Scheme(
    name="toy-exchange",
    package=__name__,
    description="toy plugin: isothermal gas, momentum exchanged pairwise (tests/toy_scheme)",
    loops=("density", "exchange"),
    parameters=(),
    energy_tolerance=float("inf"),    # no energy equation (isothermal): nothing to conserve
    pending_momentum="dp",
    fields=(
        FieldSpec("u_full", units=SPECIFIC_ENERGY, description="Internal energy at the last kick"),
        FieldSpec("du_dt", units=SPECIFIC_ENERGY_RATE, snapshot_name="InternalEnergyRates",
                  description="Rates of change of the internal energies (effects only)"),
        FieldSpec("P_rho2", units={"M": -1, "L": 5, "t": -2}, description="P / rho^2"),
        FieldSpec("dp", components=3, units={"M": 1, "L": 1, "t": -1},
                  snapshot_name="PendingMomenta",
                  description="Momentum received from pairs since the particle's last kick"),
    ),
)
