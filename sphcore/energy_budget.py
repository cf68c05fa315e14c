"""The thermal-energy ledger of a run: what the kicks add beyond the rates.

A kick by dt changes a particle's specific energy u (at its last kick, whatever variable the
scheme evolves) by du/dt dt, with du/dt the force loop's rate plus the effects' rates (cooling),
unless a limit of the scheme's kick steps in: the minimal energy (SPH:minimal_temperature or the
cooling floor) or the largest loss per kick (SWIFT's density-energy schemes lose at most half of
u in one kick, and set du/dt = 0 once at the floor). The ledger keeps each particle's rate of its
last force loop (field ``du_dt_budget``) and, at every kick, takes the difference

    limited = u_after - u_before - du_dt_budget dt     [specific energy]

Effects claim the part of it that undid their own change (the cooling floor stopping radiation,
the Cooling effect's E_rad is net of it); the rest, summed with the masses, is E_floor, the
energy the floors and limits added to the gas (negative where they removed energy). With the
effects' E_inj and E_rad the gas then obeys

    E_kin + E_th (+ E_pot) = [E_kin + E_th (+ E_pot)](0) + E_inj - E_rad + E_floor

up to the error of the time integration of the hydrodynamics itself. A statistics line is written
after the kicks that start new steps, whose rates already count half a step ahead of the (predicted)
energies it reports; the ledger keeps the integer time each particle's u has been kicked to (field
``ti_kicked``), so that a counter can refer to the line's time (:meth:`EnergyLedger.ahead`).
"""
from __future__ import annotations

import numpy as np

from .fields import FieldSpec, SPECIFIC_ENERGY_RATE

FIELDS = (FieldSpec("du_dt_budget", units=SPECIFIC_ENERGY_RATE,
                    description="du/dt of the last force loop with the effects' rates (the energy "
                                "budget's reference rate)"),
          FieldSpec("ti_kicked", dtype="i8", description="Integer time the particle's u has been kicked to"))


class EnergyLedger:
    """E_floor of one process's particles [energy, internal units]."""

    def __init__(self, particles):
        for spec in FIELDS:
            particles.declare(spec)
        self.floors = 0.0

    def ahead(self, sim) -> np.ndarray:
        """How far each particle's kicks run ahead of the current time [time] (negative: behind,
        in the second half of its step, where its predicted u is drifted at the same rate)."""
        return (sim.particles.ti_kicked - sim.ti_current) * sim.timeline.time_base

    def record_rates(self, sim, active) -> None:
        """After the force loop and the effects' rates: the reference du/dt of the active particles."""
        sim.particles.du_dt_budget[active] = sim.hydro.energy_rate(active)

    def kick(self, sim, idx, ticks, dt) -> None:
        """Kick particles idx by `ticks` integer ticks, i.e. dt (arrays, may be negative), book
        what the limits added, and let the effects claim their part (Effect.on_kick)."""
        p = sim.particles
        p.ti_kicked[idx] += ticks
        u_before = sim.hydro.full_energy(idx)
        sim.hydro.kick(idx, dt)
        limited = sim.hydro.full_energy(idx) - u_before - p.du_dt_budget[idx] * dt
        for effect in sim.effects:
            claimed = effect.on_kick(sim, idx, dt, limited)
            if claimed is not None:
                limited = limited - claimed
        self.floors += float(np.sum(p.m[idx] * limited))

    def get_state(self) -> dict:
        return {"floors": self.floors}

    def set_state(self, state: dict) -> None:
        self.floors = state.get("floors", 0.0)
