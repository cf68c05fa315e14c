"""`Feedback`: EAGLE-style thermal feedback: chosen gas particles are heated by a temperature jump
delta_T at chosen times (Dalla Vecchia & Schaye 2012 stochastic heating, here deterministic).

Targets: `particle_ids` (comma-separated) or the `number_of_particles` nearest to
(position_x, position_y, position_z). Events at time_first + k delta_time, k < number_of_events.
Each event raises u by Delta u = k_B delta_T / ((gamma - 1) mu m_p) with the ionised mean molecular
weight, through the scheme's feedback reset (switches, signal velocity) and the time-step
synchronisation of the heated particles (their neighbours are then woken by the limiter).
"""
from __future__ import annotations

import numpy as np

from ..config import ParamSpec
from ..units import mean_molecular_weight
from . import Effect


class Feedback(Effect):
    section = "Feedback"
    description = "thermal feedback"
    parameters = (
        ParamSpec("delta_T", float, 10 ** 7.5, "temperature jump of a heated particle [K]", minimum=0.0,
                  exclusive_minimum=True),
        ParamSpec("time_first", float, 0.0, "time of the first event [time]"),
        ParamSpec("delta_time", float, 0.0, "time between events [time]", minimum=0.0),
        ParamSpec("number_of_events", int, 1, "number of events", minimum=1, maximum=10 ** 6),
        ParamSpec("particle_ids", str, "", "comma-separated ids to heat (else the nearest to position)"),
        *(ParamSpec(f"position_{c}", float, 0.0, f"event position, {c} [length]") for c in "xyz"),
        ParamSpec("number_of_particles", int, 1, "particles heated per event (nearest to the position)",
                  minimum=1),
    )

    def __init__(self, params: dict, sim):
        super().__init__(params, sim)
        sph = sim.scene.sections["SPH"]
        mu = mean_molecular_weight(np.inf, sph["H_mass_fraction"], sph["H_ionization_temperature"])
        self.delta_u = float(sim.units.temperature_to_internal_energy(params["delta_T"], mu, sim.gamma))
        n, dt = params["number_of_events"], params["delta_time"]
        self.times = [params["time_first"] + k * dt for k in range(n)] if dt > 0 else [params["time_first"]]
        ids = params["particle_ids"].replace(" ", "")
        try:
            self.ids = np.array([int(t) for t in ids.split(",") if t], dtype=np.int64)
        except ValueError:
            raise ValueError(f"Feedback:particle_ids = {params['particle_ids']!r}: expected comma-separated "
                             "integers") from None
        self.position = np.array([params[f"position_{c}"] for c in "xyz"])
        self.injected = 0.0
        self.events = []

    def targets(self, sim):
        """Ids of the particles heated by one event."""
        if self.ids.size:
            return self.ids
        return sim.domain.nearest_ids(sim.particles, self.position, self.params["number_of_particles"])

    def feedback(self, sim, t_prev: float, t_now: float):
        self.calls += 1
        due = [t for t in self.times if t_prev < t <= t_now or (t == t_now == sim.timeline.time_begin)]
        for t in due:
            ids = self.targets(sim)
            p = sim.particles
            idx = np.flatnonzero(np.isin(p.ids, ids))
            u_new = p.u[idx] + self.delta_u
            energy = float(np.sum(p.m[idx] * self.delta_u))
            sim.heat(p.ids[idx], u_new)
            self.injected += energy
            self.events.append({"time": t_now, "ids": p.ids[idx].tolist(), "energy": energy})
            self.times.remove(t)

    def statistics(self, sim) -> dict:
        return {"E_inj": self.injected}

    def get_state(self) -> dict:
        return {"injected": self.injected, "times": self.times, "events": self.events}

    def set_state(self, state: dict):
        self.injected = state.get("injected", 0.0)
        self.times = list(state.get("times", self.times))
        self.events = list(state.get("events", []))
