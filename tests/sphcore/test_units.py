"""Internal unit system: SWIFT's InternalUnitSystem section, constants and temperature conversions."""
import astropy.units as u
import numpy as np
import pytest

from sphcore.fields import DENSITY, PRESSURE, VELOCITY
from sphcore.units import UnitSystem

KPC_MSUN_KMS = {"UnitMass_in_cgs": 1.98841e33, "UnitLength_in_cgs": 3.08567758e21,
                "UnitVelocity_in_cgs": 1e5, "UnitCurrent_in_cgs": 1, "UnitTemp_in_cgs": 1}


def test_cgs_factors_are_one():
    """In cgs (SWIFT's hydro tests) every internal unit is 1 cgs unit, whatever the dimension."""
    us = UnitSystem.cgs()
    for units in (DENSITY, PRESSURE, VELOCITY, {}):
        assert us.cgs_factor(units) == 1.0


def test_from_config_derives_time_from_length_and_velocity():
    """SWIFT gives a velocity unit, not a time unit: t = L / V; composite factors are products of powers."""
    us = UnitSystem.from_config(KPC_MSUN_KMS)
    assert us.time == pytest.approx(3.08567758e16, rel=1e-12)
    assert us.cgs_factor(DENSITY) == pytest.approx(1.98841e33 / 3.08567758e21 ** 3, rel=1e-12)
    assert us.cgs_factor(VELOCITY) == pytest.approx(1e5, rel=1e-12)


def test_from_config_accepts_yaml_strings():
    """PyYAML reads '1e5' (no dot, unsigned exponent) as a string; it must still parse as a number."""
    us = UnitSystem.from_config({**KPC_MSUN_KMS, "UnitVelocity_in_cgs": "1e5"})
    assert us.velocity == pytest.approx(1e5)


@pytest.mark.parametrize("section, words", [
    ({k: v for k, v in KPC_MSUN_KMS.items() if k != "UnitTemp_in_cgs"}, ["InternalUnitSystem:UnitTemp_in_cgs", "missing"]),
    ({**KPC_MSUN_KMS, "UnitMass_in_cgs": -1.0}, ["InternalUnitSystem:UnitMass_in_cgs", "positive"]),
    ({**KPC_MSUN_KMS, "UnitLength_in_cgs": "kpc"}, ["UnitLength_in_cgs", "'kpc'"]),
    ({**KPC_MSUN_KMS, "UnitTime_in_cgs": 1.0}, ["unknown", "UnitTime_in_cgs"]),
])
def test_from_config_errors_name_the_key(section, words):
    """A bad InternalUnitSystem section fails with a message naming the key and the problem."""
    with pytest.raises(ValueError) as err:
        UnitSystem.from_config(section)
    for word in words:
        assert word in str(err.value)


def test_gravitational_constant_in_astro_units():
    """G = 4.3009e-6 kpc (km/s)^2 / Msun, the textbook value, in the kpc/Msun/km/s system."""
    us = UnitSystem.from_config(KPC_MSUN_KMS)
    assert us.constant("G") == pytest.approx(4.3009e-6, rel=1e-4)
    assert UnitSystem.cgs().constant("G") == pytest.approx(6.6743e-8, rel=1e-4)


def test_constants_and_quantities_in_cgs():
    """k_B and m_p come out in erg/K and g; an astropy quantity converts to internal units (1 kpc -> 1)."""
    cgs = UnitSystem.cgs()
    assert cgs.constant("k_B") == pytest.approx(1.380649e-16, rel=1e-9)
    assert cgs.constant("m_p") == pytest.approx(1.67262192e-24, rel=1e-8)
    assert UnitSystem.from_config(KPC_MSUN_KMS).to_internal(2 * u.kpc) == pytest.approx(2.0, rel=1e-8)
    with pytest.raises(ValueError, match="unknown physical constant"):
        cgs.constant("k_b")


def test_temperature_internal_energy_round_trip():
    """u = k_B T / ((gamma-1) mu m_p): 1e4 K, mu = 0.59, gamma = 5/3 gives 2.10e12 erg/g = 210 (km/s)^2;
    the inverse returns T to round-off."""
    T = np.array([1e2, 1e4, 1e7])
    cgs, astro = UnitSystem.cgs(), UnitSystem.from_config(KPC_MSUN_KMS)
    u_cgs = cgs.temperature_to_internal_energy(T, mu=0.59, gamma=5 / 3)
    assert u_cgs[1] == pytest.approx(2.1e12, rel=2e-3)
    assert astro.temperature_to_internal_energy(1e4, 0.59, 5 / 3) == pytest.approx(u_cgs[1] / 1e10, rel=1e-9)
    np.testing.assert_allclose(cgs.internal_energy_to_temperature(u_cgs, 0.59, 5 / 3), T, rtol=1e-13)
    with pytest.raises(ValueError, match="adiabatic index"):
        cgs.temperature_to_internal_energy(T, 0.59, 1.0)


def test_swift_attributes_round_trip():
    """The Units group attributes (SWIFT's five names, length-1 arrays) give back the same unit system."""
    us = UnitSystem.from_config(KPC_MSUN_KMS)
    attrs = us.swift_attributes()
    assert sorted(attrs) == sorted(["Unit mass in cgs (U_M)", "Unit length in cgs (U_L)", "Unit time in cgs (U_t)",
                                    "Unit current in cgs (U_I)", "Unit temperature in cgs (U_T)"])
    assert all(v.shape == (1,) for v in attrs.values())
    assert UnitSystem.from_swift_attributes(attrs, "test") == us
