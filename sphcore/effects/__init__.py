"""Physics effects beyond hydrodynamics. Each exists in a run only when its YAML section is present:
no field is declared, no code runs and nothing is paid for an effect the scene does not ask for.

An effect is a class with
    section      its YAML section name
    parameters   tuple of sphcore.config.ParamSpec (the section's keys)
    fields       tuple of FieldSpec it needs (declared on the particle set only when present)
and the optional step hooks called by sphcore.simulation.Simulation in SWIFT's task order:
    after_force(sim, active)        step 5: change du/dt (cooling) or accelerations (potentials)
    timestep(sim, active) -> dt     its own limit on the active particles' time-steps, or None
    on_kick(sim, idx, dt, limited)  bookkeeping of what a kick applied (energy radiated, ...);
                                    `limited` is what the kick's limits added to each u beyond
                                    the rates (sphcore.energy_budget); returns the part of it
                                    that undid the effect's own change, or None
    feedback(sim, t_prev, t_now)    step 7: queue energy injections with sim.heat(ids, u_new)
    statistics(sim) -> dict         extra statistics.txt columns (E_pot, E_rad, E_inj)
Every effect counts its hook calls in `calls`, so tests can see that absent effects cost nothing.
"""
from __future__ import annotations


class Effect:
    section = ""
    description = ""
    parameters: tuple = ()
    fields: tuple = ()

    def __init__(self, params: dict, sim):
        self.params = params
        self.calls = 0

    def after_force(self, sim, active):
        pass

    def timestep(self, sim, active):
        return None

    def on_kick(self, sim, idx, dt, limited):
        return None

    def feedback(self, sim, t_prev: float, t_now: float):
        pass

    def statistics(self, sim) -> dict:
        return {}

    def get_state(self) -> dict:
        """What a restart file must keep (JSON-serialisable)."""
        return {}

    def set_state(self, state: dict):
        pass


def effect_classes() -> dict:
    """Section name -> effect class, for every effect this package provides."""
    from .cooling import Cooling
    from .external_potential import ExternalPotential
    from .feedback import Feedback

    return {cls.section: cls for cls in (Cooling, Feedback, ExternalPotential)}


def effect_sections() -> dict:
    """Section name -> its parameters (for the scene validator)."""
    return {name: cls.parameters for name, cls in effect_classes().items()}
