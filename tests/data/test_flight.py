"""The data-layer flight rules: ICAO atmosphere, similarity parameters, the atmosphere check."""

import math

import pytest

from eme_cosim.data.flight import atmosphere_problem, isa, similarity
from eme_cosim.engine import load_turbofan
from eme_cosim.engine.ambient import FlightCondition


def test_similarity_is_one_at_sls_exactly():
    assert similarity(0.0, 0.0, 0.0) == (1.0, 1.0)


def test_similarity_against_hand_calculation():
    # 11 km, standard day, static: the ICAO table values
    theta, delta = similarity(11000.0, 0.0)
    assert theta == pytest.approx(216.65 / 288.15, rel=1e-14)
    # the troposphere formula reaches 22632.04 Pa at 11 km (ICAO tabulates 22632: 1.8e-6)
    assert delta == pytest.approx(22632.0 / 101325.0, rel=2e-6)
    # sea level, Ma 0.8, ISA+10 K: Tt/Ts = 1 + 0.2 * 0.64 = 1.128, Pt/ps = 1.128^3.5
    theta, delta = similarity(0.0, 0.8, 10.0)
    assert theta == pytest.approx(298.15 / 288.15 * 1.128, rel=1e-14)
    assert delta == pytest.approx(1.128 ** 3.5, rel=1e-14)
    assert 1.128 ** 3.5 == pytest.approx(1.5243, abs=1e-4)


@pytest.mark.parametrize("h, ma", [(0.0, 0.6), (6000.0, 0.8), (12000.0, 0.8), (12000.0, 0.4)])
def test_engine_uses_the_one_rule_and_it_is_near_the_real_gas_inlet(h, ma):
    engine = load_turbofan()
    fc = FlightCondition(h, ma, 0.0, envelope=False)
    engine.set_flight_condition(fc)
    assert engine._correction == similarity(h, ma, 0.0)
    theta, delta = similarity(h, ma, 0.0)
    # the engine's real-gas face totals over the SLS ones (Tt = 288.15 K, Pt = 101325 Pa x
    # the inlet's own recovery, which cancels)
    face = engine.st2_ref
    recovery = engine.inlet.recovery
    assert face.Tt / 288.15 == pytest.approx(theta, rel=3.5e-4)
    assert face.Pt / (101325.0 * recovery) == pytest.approx(delta, rel=3.5e-4)
    assert engine.corrected_fuel_factor() == delta * math.sqrt(theta)


@pytest.mark.parametrize("cond, words", [
    ((float("nan"), 0.0, 0.0), "H is nan"),
    ((0.0, -0.1, 0.0), "Ma is -0.1; expected 0..1"),
    ((25000.0, 0.5, 0.0), "H is 25000.0 m; expected 0..20000 m"),
    ((0.0, 0.5, -300.0), "positive static temperature"),
    ((0.0, True, 0.0), "Ma is True"),
])
def test_atmosphere_problem_names_value_and_range(cond, words):
    assert words in atmosphere_problem(*cond)


def test_atmosphere_problem_none_inside():
    assert atmosphere_problem(19999.0, 1.0, 30.0) is None
    assert isa(20000.0)[0] == pytest.approx(216.65, abs=1e-12)
