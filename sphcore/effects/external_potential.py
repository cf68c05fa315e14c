"""`ExternalPotential`: a fixed external gravitational field acting on the gas.

Types:
    point_mass   Phi = -G M / sqrt(r^2 + eps^2) about (position_x, position_y, position_z), or about
                 that offset from the box centre with useabspos: 0 (SWIFT's convention)
    constant     a = (acceleration_x, acceleration_y, acceleration_z), Phi = -a . x
    isothermal   Phi = vrot^2 ln(sqrt(r^2 + eps^2)), a = -vrot^2 r_vec / (r^2 + eps^2)
The acceleration is added to the active particles' accelerations after the force loop (so kicks and
drifts include it); the time-step limit is timestep_factor * sqrt(r / |a|) for the centred types
(SWIFT's point-mass criterion up to the constant); E_pot = sum m Phi goes to statistics.txt.
"""
from __future__ import annotations

import numpy as np

from ..config import ParamSpec
from . import Effect


class ExternalPotential(Effect):
    section = "ExternalPotential"
    description = "external potential"
    parameters = (
        ParamSpec("type", str, "point_mass", "potential", choices=("point_mass", "constant", "isothermal")),
        *(ParamSpec(f"position_{c}", float, 0.0, f"centre, {c} [length]") for c in "xyz"),
        ParamSpec("useabspos", bool, True, "the centre is absolute (1) or relative to the box centre (0)"),
        ParamSpec("mass", float, 0.0, "point mass [mass]", minimum=0.0),
        ParamSpec("softening", float, 0.0, "softening length [length]", minimum=0.0),
        *(ParamSpec(f"acceleration_{c}", float, 0.0, f"constant acceleration, {c}") for c in "xyz"),
        ParamSpec("acceleration_units", str, "internal", "units of the constant acceleration "
                  "('cgs': cm s^-2, as SWIFT's ConstantPotential:g_cgs)", choices=("internal", "cgs")),
        ParamSpec("vrot", float, 0.0, "rotation velocity of the isothermal sphere [velocity]", minimum=0.0),
        ParamSpec("timestep_factor", float, 0.03, "time-step limit factor", minimum=0.0, exclusive_minimum=True),
    )

    def __init__(self, params: dict, sim):
        super().__init__(params, sim)
        self.kind = params["type"]
        self.centre = np.array([params[f"position_{c}"] for c in "xyz"])
        if not params["useabspos"]:
            self.centre += 0.5 * np.asarray(sim.particles.box_size, dtype=float)
        self.centre[sim.particles.dim:] = 0.0
        self.a_const = np.array([params[f"acceleration_{c}"] for c in "xyz"])
        if params["acceleration_units"] == "cgs":
            self.a_const /= sim.units.cgs_factor({"L": 1, "t": -2})
        self.a_const[sim.particles.dim:] = 0.0
        self.GM = sim.units.constant("G") * params["mass"]
        self.eps2 = params["softening"] ** 2

    def _offset(self, sim, idx):
        p = sim.particles
        d = p.x[idx] - self.centre
        for k in range(p.dim):
            if p.periodic[k]:
                d[:, k] -= p.box_size[k] * np.round(d[:, k] / p.box_size[k])
        return d

    def acceleration(self, sim, idx):
        if self.kind == "constant":
            return np.broadcast_to(self.a_const, (len(idx), 3))
        d = self._offset(sim, idx)
        s2 = np.einsum("ij,ij->i", d, d) + self.eps2
        if self.kind == "point_mass":
            return -self.GM * d / s2[:, None] ** 1.5
        return -self.params["vrot"] ** 2 * d / s2[:, None]

    def potential(self, sim, idx):
        if self.kind == "constant":
            return -sim.particles.x[idx] @ self.a_const
        d = self._offset(sim, idx)
        s2 = np.einsum("ij,ij->i", d, d) + self.eps2
        if self.kind == "point_mass":
            return -self.GM / np.sqrt(s2)
        return 0.5 * self.params["vrot"] ** 2 * np.log(s2)

    def after_force(self, sim, active):
        self.calls += 1
        sim.particles.a_hydro[active] += self.acceleration(sim, active)

    def timestep(self, sim, active):
        self.calls += 1
        if self.kind == "constant":
            return None
        d = self._offset(sim, active)
        r = np.sqrt(np.einsum("ij,ij->i", d, d) + self.eps2)
        a = np.linalg.norm(self.acceleration(sim, active), axis=1)
        with np.errstate(divide="ignore"):
            return self.params["timestep_factor"] * np.sqrt(r / a)

    def statistics(self, sim) -> dict:
        p = sim.particles
        return {"E_pot": float(np.sum(p.m * self.potential(sim, np.arange(p.n))))}
