"""Gas properties against cited reference values and internal consistency."""

import math

import pytest

from eme_cosim.engine import thermo
from eme_cosim.errors import OutOfDomainError

# Cengel & Boles, Thermodynamics (7th ed.), Table A-2(b), ideal-gas cp of air [kJ/(kg K)].
CENGEL_AIR_CP = {300.0: 1.005, 1000.0: 1.142}
# NIST-JANAF Thermochemical Tables (Chase 1998), cp [J/(mol K)] at 1500 K:
# N2 34.851, O2 36.544, Ar 20.786, CO2 58.379; combined with the dry-air mole fractions
# (0.78084, 0.20946, 0.00934, 0.00036) and M = 28.965 g/mol this gives cp(1500 K) = 1.2104.
JANAF_1500 = (0.78084 * 34.851 + 0.20946 * 36.544 + 0.00934 * 20.786 + 0.00036 * 58.379) / 28.965


@pytest.mark.parametrize("t_k,ref", sorted(CENGEL_AIR_CP.items()))
def test_cp_air_against_cengel(t_k, ref):
    assert thermo.cp(t_k, thermo.AIR) / 1000.0 == pytest.approx(ref, rel=1e-3)


def test_cp_air_1500K_against_janaf():
    assert thermo.cp(1500.0, thermo.AIR) / 1000.0 == pytest.approx(JANAF_1500, rel=1e-3)


def test_gas_constant_of_air():
    # R = 8.314462618 / 0.0289645 kg/mol
    assert thermo.AIR.R == pytest.approx(287.05, abs=0.05)


@pytest.mark.parametrize("far", [0.0, 0.02, 0.04])
def test_polynomials_continuous_at_1000K(far):
    mix = thermo.mixture(far)
    lo = thermo.Mixture(far, mix.low, mix.low, mix.R)
    hi = thermo.Mixture(far, mix.high, mix.high, mix.R)
    assert abs(thermo.cp(1000.0, lo) - thermo.cp(1000.0, hi)) < 1e-4
    assert abs(thermo.enthalpy(1000.0, lo) - thermo.enthalpy(1000.0, hi)) < 1e-2
    assert abs(thermo.entropy0(1000.0, lo) - thermo.entropy0(1000.0, hi)) < 1e-4


def test_cp_rises_with_far():
    assert thermo.cp(1500.0, thermo.mixture(0.03)) > thermo.cp(1500.0, thermo.AIR) * 1.02


def test_jet_a_heating_value():
    # LHV of Jet-A is 43.0-43.3 MJ/kg (e.g. ASTM D1655 minimum 42.8 MJ/kg)
    far = 0.02
    t = 298.15
    lhv = (thermo.enthalpy(t, thermo.AIR) + far * thermo.JET_A.h_j_kg
           - (1 + far) * thermo.enthalpy(t, thermo.mixture(far))) / far
    assert 42.8e6 < lhv < 43.4e6


def test_stoichiometric_far_of_jet_a():
    assert thermo.JET_A.far_stoich == pytest.approx(0.0682, abs=0.0005)


@pytest.mark.parametrize("t_k", [250.0, 600.0, 999.0, 1001.0, 1800.0])
def test_t_from_h_inverts_enthalpy(t_k):
    mix = thermo.mixture(0.025)
    assert thermo.t_from_h(thermo.enthalpy(t_k, mix), mix) == pytest.approx(t_k, abs=1e-8)


def test_isentropic_temperature_satisfies_entropy_balance():
    mix = thermo.AIR
    t2 = thermo.t_isentropic(300.0, 20.0, mix)
    ds = thermo.entropy0(t2, mix) - thermo.entropy0(300.0, mix) - mix.R * math.log(20.0)
    assert abs(ds) < 1e-8
    # and it lies close to the perfect-gas value with gamma of the mean temperature
    assert 650.0 < t2 < 700.0


def test_entropy_derivative_is_cp_over_t():
    mix = thermo.mixture(0.03)
    t, h = 1400.0, 1e-3
    ds = (thermo.entropy0(t + h, mix) - thermo.entropy0(t - h, mix)) / (2 * h)
    assert ds == pytest.approx(thermo.cp(t, mix) / t, rel=1e-7)
    dh = (thermo.enthalpy(t + h, mix) - thermo.enthalpy(t - h, mix)) / (2 * h)
    assert dh == pytest.approx(thermo.cp(t, mix), rel=1e-7)


def test_rich_mixture_rejected():
    with pytest.raises(OutOfDomainError, match="fuel-air ratio"):
        thermo.mixture(0.08)


def test_temperature_outside_polynomials_rejected():
    with pytest.raises(OutOfDomainError, match="temperature"):
        thermo.t_from_h(1e8, thermo.AIR)
