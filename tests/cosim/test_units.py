"""Unit conversion between FMUs: the table, FMU-declared base units, refusals."""

import math

import pytest

from eme_cosim.cosim.units import UNITS, UnitMismatch, conversion


@pytest.mark.parametrize("src, dst, value, expected", [
    ("rpm", "rad/s", 60.0, 2 * math.pi),
    ("rad/s", "rpm", 2 * math.pi, 60.0),
    ("degC", "K", 15.0, 288.15),
    ("K", "degC", 273.15, 0.0),
    ("degF", "degC", 212.0, 100.0),
    ("kPa", "Pa", 101.325, 101325.0),
    ("bar", "kPa", 1.0, 100.0),
    ("psi", "Pa", 1.0, 6894.757293168361),
    ("lb/s", "kg/s", 1.0, 0.45359237),
    ("lbf", "N", 1.0, 4.4482216152605),
    ("in2", "m2", 1.0, 0.00064516),
    ("%", "1", 50.0, 0.5),
])
def test_table_conversions(src, dst, value, expected):
    a, b = conversion(src, dst)
    assert a * value + b == pytest.approx(expected, rel=1e-12, abs=1e-12)


def test_equal_or_undeclared_units_compare_directly():
    assert conversion("rpm", "rpm") is None
    assert conversion("m2", "m^2") is None          # two spellings of one unit
    assert conversion("", "rpm") is None and conversion("rpm", "") is None
    assert conversion("myunit", "myunit") is None   # unknown, but the same name


def test_fmu_declared_base_unit_wins_over_the_table():
    krpm = {"krpm": ((0, 0, -1, 0, 0, 0, 0, 1), 1000 * 2 * math.pi / 60, 0.0)}
    a, b = conversion("krpm", "rpm", krpm, {})
    assert a == pytest.approx(1000.0, rel=1e-15) and b == 0.0
    # an FMU defining "rpm" its own (odd) way is taken at its word
    odd = {"rpm": ((0, 0, -1, 0, 0, 0, 0, 1), 1.0, 0.0)}
    a, _ = conversion("rpm", "rpm", odd, {})
    assert a == pytest.approx(60 / (2 * math.pi), rel=1e-15)


def test_incompatible_and_unknown_units_are_refused():
    with pytest.raises(UnitMismatch, match="'K' .K. cannot be converted to 'rad/s' .s\\^-1\\*rad."):
        conversion("K", "rad/s", what="output N1")
    with pytest.raises(UnitMismatch, match="output N1: unit 'furlong' is not declared"):
        conversion("furlong", "m", what="output N1")


def test_every_table_entry_is_a_finite_nonzero_factor():
    for name, (dims, factor, offset) in UNITS.items():
        assert len(dims) == 8 and factor > 0 and math.isfinite(offset), name
