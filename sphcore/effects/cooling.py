"""`Cooling`: analytic radiative cooling of the gas with a temperature floor.

Models (specific energy u per time, internal units):
    constant    du/dt = -cooling_rate
    power_law   du/dt = -cooling_rate (T / T_ref)^beta
    lambda      du/dt = -n_H^2 Lambda / rho, n_H = X rho / m_H, Lambda = lambda_cgs [erg cm^3 s^-1]
                (SWIFT's LambdaCooling form)
The floor is minimal_temperature, or minimal_energy when that is given. Temperatures are converted
with astropy's constants in the scene's units (mean molecular weight of
neutral or ionised primordial gas, as for SPH:minimal_temperature). The floor is also the run's
minimal energy (the kicks and drifts clamp at it), and a particle's rate is limited so that the
half-kick ending its step lands on the floor rather than below; the time-step limit is
timestep_factor * u / |du/dt| (SWIFT's constant-cooling criterion). Radiated energy (statistics
column E_rad) is what the kicks' cooling rates remove, less what the floor gave back of it in the
same kick (sphcore.energy_budget: the floor's excess up to the kick's cooling), referred to the
statistics line's time (the kicks that start steps radiate half a step ahead).
"""
from __future__ import annotations

import numpy as np

from ..config import ParamSpec
from ..fields import FieldSpec, SPECIFIC_ENERGY_RATE
from ..timeline import dti_of_bin
from ..units import mean_molecular_weight
from . import Effect


class Cooling(Effect):
    section = "Cooling"
    description = "cooling"
    parameters = (
        ParamSpec("model", str, "constant", "cooling function", choices=("constant", "power_law", "lambda")),
        ParamSpec("cooling_rate", float, 0.0, "cooling rate [internal energy per unit mass per time]",
                  minimum=0.0),
        ParamSpec("lambda_cgs", float, 0.0, "Lambda / n_H^2 of the lambda model [erg cm^3 s^-1]", minimum=0.0),
        ParamSpec("T_ref", float, 1e4, "reference temperature of the power law [K]", minimum=0.0,
                  exclusive_minimum=True),
        ParamSpec("beta", float, 0.5, "power-law index of the temperature dependence"),
        ParamSpec("minimal_temperature", float, 1e4, "cooling floor [K]", minimum=0.0),
        ParamSpec("minimal_energy", float, 0.0, "cooling floor as a specific energy [internal units]; "
                  "replaces minimal_temperature when > 0 (SWIFT's ConstCooling:min_energy)", minimum=0.0),
        ParamSpec("timestep_factor", float, 0.1, "time-step limit factor", minimum=0.0, exclusive_minimum=True),
    )
    fields = (FieldSpec("du_dt_cool", units=SPECIFIC_ENERGY_RATE, snapshot_name="CoolingRates",
                        description="Radiative cooling rates of the internal energy"),
              FieldSpec("du_dt_rad", units=SPECIFIC_ENERGY_RATE,
                        description="Energy radiated per unit mass and time by the last forward kick"))

    def __init__(self, params: dict, sim):
        super().__init__(params, sim)
        sph = sim.scene.sections["SPH"]
        self.X, self.T_ion = sph["H_mass_fraction"], sph["H_ionization_temperature"]
        self.units, self.gamma = sim.units, sim.gamma
        T = params["minimal_temperature"]
        self.u_floor = params["minimal_energy"] or float(self.units.temperature_to_internal_energy(
            T, mean_molecular_weight(T, self.X, self.T_ion), self.gamma))
        self.radiated = 0.0
        if params["model"] != "lambda" and params["cooling_rate"] <= 0:
            raise ValueError(f"Cooling:cooling_rate must be > 0 for the {params['model']!r} model")
        if params["model"] == "lambda":
            if params["lambda_cgs"] <= 0:
                raise ValueError("Cooling:lambda_cgs must be > 0 for the 'lambda' model")
            import astropy.units as au
            from astropy.constants import m_p
            # du/dt = -(X rho / m_H)^2 Lambda / rho = -rho X^2 Lambda / m_H^2 = -rho * self.lambda_coeff
            coeff = (self.X ** 2 * params["lambda_cgs"] * au.erg * au.cm ** 3 / au.s / m_p ** 2)
            self.lambda_coeff = float(self.units.to_internal(coeff.to(au.cm ** 5 / au.g / au.s ** 3)))

    def temperature(self, u):
        """T [K] of specific energy u, neutral below T_ion and ionised above."""
        T_neutral = self.units.internal_energy_to_temperature(u, mean_molecular_weight(0.0, self.X, self.T_ion),
                                                              self.gamma)
        T_ionised = self.units.internal_energy_to_temperature(u, mean_molecular_weight(np.inf, self.X, self.T_ion),
                                                              self.gamma)
        return np.where(T_neutral <= self.T_ion, T_neutral, T_ionised)

    def rate(self, u, rho):
        """du/dt of the cooling function alone (<= 0) [internal units]."""
        model = self.params["model"]
        if model == "constant":
            return np.full_like(u, -self.params["cooling_rate"])
        if model == "lambda":
            return -self.lambda_coeff * rho
        return -self.params["cooling_rate"] * (self.temperature(u) / self.params["T_ref"]) ** self.params["beta"]

    def after_force(self, sim, active):
        self.calls += 1
        p = sim.particles
        u_full = sim.hydro.full_energy(active)        # at mid-step, before kick2
        # gas within round-off of the floor (a derived u, as in pressure-entropy schemes) is at the floor
        du = np.where(u_full > self.u_floor * (1 + 1e-9), self.rate(p.u[active], p.rho[active]), 0.0)
        half = 0.5 * dti_of_bin(p.time_bin[active]) * sim.timeline.time_base
        du_hydro = sim.hydro.energy_rate(active)
        with np.errstate(divide="ignore", invalid="ignore"):
            limit = np.where(half > 0, (self.u_floor - u_full) / half - du_hydro, -np.inf)
        du = np.where(du < limit, np.minimum(limit, 0.0), du)
        p.du_dt_cool[active] = du
        sim.hydro.add_energy_rate(active, du)

    def on_kick(self, sim, idx, dt, limited):
        """After each kick: the energy its cooling rate removed, -du_cool dt, less the part of the
        limits' excess `limited` that undid it (the floor); returns that part."""
        self.calls += 1
        removed = -sim.particles.du_dt_cool[idx] * dt
        undone = np.clip(limited, np.minimum(removed, 0.0), np.maximum(removed, 0.0))
        self.radiated += float(np.sum(sim.particles.m[idx] * (removed - undone)))
        forward = dt > 0
        sim.particles.du_dt_rad[idx[forward]] = (removed - undone)[forward] / dt[forward]
        return undone

    def timestep(self, sim, active):
        self.calls += 1
        p = sim.particles
        du = np.abs(p.du_dt_cool[active])
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(du > 0, self.params["timestep_factor"] * p.u[active] / du, np.inf)

    def statistics(self, sim) -> dict:
        """E_rad at the current time: less what the kicks radiated ahead of it."""
        p = sim.particles
        return {"E_rad": self.radiated - float(np.sum(p.m * p.du_dt_rad * sim.ledger.ahead(sim)))}

    def get_state(self) -> dict:
        return {"radiated": self.radiated}

    def set_state(self, state: dict):
        self.radiated = state.get("radiated", 0.0)
