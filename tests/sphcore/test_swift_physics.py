"""SWIFT's physics flags on SWIFT's own example parameter files: the same effects are on as in SWIFT,
with the same physics and units, and flags for physics not simulated stop the load by name."""
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from sphcore.config import ConfigError, ConfigWarning, load_scene
from sphcore.ic_file import write_ic_file
from sphcore.initial_conditions import InitialConditions
from sphcore.problems import get_problem
from sphcore.scheme import get_scheme
from sphcore.simulation import Simulation

DATA = Path(__file__).resolve().parents[1] / "data"
FEEDBACK = DATA / "swift_examples/FeedbackEvent_3D/feedback.yml"
COOLING_BOX = DATA / "swift_examples/CoolingBox/coolingBox.yml"
ISOTHERMAL = DATA / "swift_examples/IsothermalPotential/isothermal.yml"
COOLING_HALO = DATA / "swift_examples/CoolingHalo/cooling_halo.yml"
RAYLEIGH_TAYLOR = DATA / "swift_hydrotests/Rayleigh-Taylor_2D/rayleigh_taylor.yml"
# SWIFT's proton mass (its physical constants) [g]
SWIFT_PROTON_MASS_CGS = 1.672621898e-24


def load(path, flags=(), overrides=()):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ConfigWarning)
        return load_scene(path, list(overrides), scheme_lookup=get_scheme, problem_lookup=get_problem,
                          physics_flags=flags)


def test_cooling_flag_reads_lambda_cooling():
    """FeedbackEvent_3D, run by SWIFT with --hydro --cooling --limiter: its LambdaCooling section
    becomes the Cooling effect (lambda model, the floor at SPH:minimal_temperature, the time-step
    factor), the limiter is on; without --cooling there is no cooling and LambdaCooling is
    unused, as before."""
    scene = load(FEEDBACK, ("hydro", "cooling", "limiter"))
    cooling = scene.sections["Cooling"]
    assert cooling["model"] == "lambda" and cooling["lambda_cgs"] == 1e-22
    assert cooling["timestep_factor"] == 1.0
    assert cooling["minimal_temperature"] == scene.get("SPH", "minimal_temperature")
    assert scene.get("TimeIntegration", "time_step_limiter") is True
    assert not any(section == "LambdaCooling" for section, _ in scene.unused)
    assert ("EAGLECooling", "dir_name") in scene.unused
    plain = load(FEEDBACK)
    assert "Cooling" not in plain.sections
    assert ("LambdaCooling", "lambda_nH2_cgs") in plain.unused


def test_cooling_flag_reads_const_cooling():
    """ConstCooling becomes the constant model: du/dt = -cooling_rate, the floor at min_energy
    (internal units; 0 means no floor, as in SWIFT), the time-step factor cooling_tstep_mult."""
    sod = DATA / "swift_hydrotests/SodShock_1D/sodShock.yml"
    const = ["ConstCooling:cooling_rate=2", "ConstCooling:min_energy=0", "ConstCooling:cooling_tstep_mult=0.1"]
    cooling = load(sod, ("cooling",), const).sections["Cooling"]
    assert (cooling["model"], cooling["cooling_rate"], cooling["timestep_factor"]) == ("constant", 2.0, 0.1)
    assert cooling["minimal_energy"] == 0.0 and cooling["minimal_temperature"] == 0.0


def test_cooling_rate_is_swifts(tmp_path):
    """CoolingBox with --cooling: the Cooling effect's du/dt is SWIFT's LambdaCooling rate
    du/dt = -Lambda n_H^2 / rho with n_H = X rho / m_p, computed here in cgs with SWIFT's proton mass
    and converted with the file's units (kpc, 2e33 g, km/s). Tolerance 1e-7: the proton masses of
    astropy (CODATA 2018) and SWIFT (CODATA 2014) differ by 1.7e-8 relative, 3.3e-8 once squared."""
    scene = load(COOLING_BOX, ("hydro", "cooling"))
    n = 8 ** 3
    x = np.zeros((n, 3))
    x[:] = (np.stack(np.meshgrid(*[np.arange(8) + 0.5] * 3, indexing="ij"), -1).reshape(-1, 3) / 8)
    ics = InitialConditions(x=x, v=np.zeros((n, 3)), m=np.full(n, 1.0 / n), u=np.full(n, 100.0),
                            h=np.full(n, 1.2348 / 8), ids=np.arange(1, n + 1), box_size=np.ones(3),
                            periodic=np.ones(3, bool), dim=3)
    write_ic_file(tmp_path / "ics.hdf5", ics)
    scene.sections["InitialConditions"]["file_name"] = str(tmp_path / "ics.hdf5")
    sim = Simulation(scene, tmp_path / "out", overwrite=True, progress=False)
    (effect,) = sim.effects
    rho = np.array([1e-3, 1.0, 30.0])
    units = scene.sections["InternalUnitSystem"]
    L, M, V = units["UnitLength_in_cgs"], units["UnitMass_in_cgs"], units["UnitVelocity_in_cgs"]
    t = L / V
    rho_cgs = rho * M / L ** 3
    n_H = scene.get("SPH", "H_mass_fraction") * rho_cgs / SWIFT_PROTON_MASS_CGS
    dudt_cgs = -1e-22 * n_H ** 2 / rho_cgs
    expected = dudt_cgs / (V ** 2 / t)
    np.testing.assert_allclose(effect.rate(np.full(3, 100.0), rho), expected, rtol=1e-7)


def test_external_gravity_flag_reads_swift_potentials(tmp_path):
    """IsothermalPotential (useabspos 0: centred on the box centre) and ConstantPotential (g_cgs in
    cm s^-2) become ExternalPotential with --external-gravity; the constant acceleration in internal
    units is g_cgs t^2 / L, exact to round-off (1e-15)."""
    gas = ["SPH:resolution_eta=1.2348", "SPH:CFL_condition=0.1"]       # a gravity-only example
    scene = load(ISOTHERMAL, ("external-gravity",), gas)
    pot = scene.sections["ExternalPotential"]
    assert pot["type"] == "isothermal" and pot["vrot"] == 200.0 and pot["softening"] == 0.0
    assert pot["useabspos"] is False and pot["timestep_factor"] == 0.01
    text = RAYLEIGH_TAYLOR.read_text()               # without its boundary particles (refused)
    (tmp_path / "rt.yml").write_text(re.sub(r"\nBoundaryParticles:\n(  .*(\n|$))*", "\n", text))
    rt = load(tmp_path / "rt.yml", ("hydro", "external-gravity"),
              ["InternalUnitSystem:UnitLength_in_cgs=100", "InternalUnitSystem:UnitVelocity_in_cgs=10"])
    pot = rt.sections["ExternalPotential"]
    assert pot["type"] == "constant" and pot["acceleration_units"] == "cgs"
    assert (pot["acceleration_x"], pot["acceleration_y"]) == (0.0, -0.5)
    n = 16 * 16
    grid = np.stack(np.meshgrid(*[np.arange(16) + 0.5] * 2, indexing="ij"), -1).reshape(-1, 2) / 16
    x = np.zeros((n, 3))
    x[:, :2] = grid
    ics = InitialConditions(x=x, v=np.zeros((n, 3)), m=np.full(n, 1.0 / n), u=np.ones(n),
                            h=np.full(n, 1.2348 / 16), ids=np.arange(1, n + 1), box_size=np.ones(3),
                            periodic=np.array([True, True, False]), dim=2)
    write_ic_file(tmp_path / "ics.hdf5", ics)
    rt.sections["InitialConditions"]["file_name"] = str(tmp_path / "ics.hdf5")
    rt.sections["InitialConditions"]["periodic"] = True
    (effect,) = Simulation(rt, tmp_path / "out", overwrite=True, progress=False).effects
    t = 100.0 / 10.0
    np.testing.assert_allclose(effect.a_const, [0.0, -0.5 * t ** 2 / 100.0, 0.0], rtol=1e-15)


@pytest.mark.parametrize("flags, overrides, message", [
    (("self-gravity",), (), r"^--self-gravity: this package does not simulate self-gravity"),
    (("star-formation",), (), r"^--star-formation: this package does not simulate star formation"),
    (("cooling",), ("LambdaCooling:rapid_cooling=1",),
     r"LambdaCooling:rapid_cooling = 1: rapid cooling is not implemented"),
    (("cooling",), ("ConstCooling:cooling_rate=1", "ConstCooling:min_energy=0",
                    "ConstCooling:cooling_tstep_mult=1"),
     r"--cooling with both LambdaCooling and ConstCooling"),
    (("feedback",), (), r"^--feedback: SWIFT's stellar feedback needs star particles"),
    (("cooling",), ("BoundaryParticles:boundary_particle_max_id=10",),
     r"section 'BoundaryParticles': this package does not simulate boundary particles"),
])
def test_flags_for_physics_not_simulated_stop_by_name(flags, overrides, message):
    """A flag for physics this package does not simulate, or a SWIFT section it cannot simulate as
    SWIFT would, stops the load (before any step) with one message naming it."""
    with pytest.raises(ConfigError, match=message):
        load(FEEDBACK, flags, overrides)


def test_swift_sections_must_have_what_swift_requires():
    """An old SWIFT file whose IsothermalPotential lacks 'position' fails as SWIFT fails, by name;
    --cooling on a scene with no cooling section says what it looked for."""
    with pytest.raises(ConfigError, match=r"IsothermalPotential: missing required key 'position'"):
        load(COOLING_HALO, ("external-gravity",))
    with pytest.raises(ConfigError, match=r"^--cooling: the scene has none of LambdaCooling"):
        load(DATA / "swift_hydrotests/SodShock_1D/sodShock.yml", ("cooling",))
