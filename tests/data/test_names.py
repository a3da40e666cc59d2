"""The name, text and unit grammars of eme_cosim.data.names."""

import pytest

from eme_cosim.data import names


@pytest.mark.parametrize("good", ["W_f", "n_HC", "EPR", "T_t4", "_x", "a" * 64])
def test_paper_names_are_names(good):
    assert names.name_problem(good) is None


@pytest.mark.parametrize("bad", ["a*/b", "??/", "n_\u202eHC", "n" * 65, "", "1a", "a b",
                                 "W_f\n", "norm.W_f", "caf\u00e9", None, 3])
def test_other_names_are_refused_with_the_rule(bad):
    problem = names.name_problem(bad, "states[0]")
    assert problem.startswith(f"states[0] is {names.shown(bad)}; expected an identifier")
    assert "\n" not in problem and problem.isascii()


def test_derived_names_have_a_longer_bound():
    long = "k_" + "x" * 64 + "_00"
    assert names.name_problem(long) is not None
    assert names.name_problem(long, max_length=names.MAX_DERIVED_NAME_LENGTH) is None
    assert "1-256 characters" in names.name_problem("a" * 257, max_length=256)


@pytest.mark.parametrize("good", ["EME model", "Modèle d'essai (Lv 2021)", "x" * 200, "漢字"])
def test_printable_text(good):
    assert names.text_problem(good) is None


@pytest.mark.parametrize("bad", ["bell\x07", "line\nbreak", "tab\t", "rtl\u202e", "x" * 201,
                                 "\u2028", "\ud800", 3, None])
def test_text_with_control_format_or_too_many_characters_is_refused(bad):
    problem = names.text_problem(bad, "name")
    assert problem.startswith(f"name is {names.shown(bad)}; expected printable text")
    assert "\n" not in problem and problem.isascii()


def test_text_bound_is_in_the_message():
    assert "at most 10 characters" in names.text_problem("x" * 11, "d", max_length=10)


@pytest.mark.parametrize("good", ["kg/s", "m2", "rpm", "K", "N", "%", "1", "s", "1/s", "m^2"])
def test_units(good):
    assert names.unit_problem(good) is None


@pytest.mark.parametrize("bad", ["", "kg s", "\u00b0C", "*/", "a" * 33, "m\n", 1])
def test_bad_units_are_refused(bad):
    assert names.unit_problem(bad, "units.W_f").startswith(
        f"units.W_f is {names.shown(bad)}; expected a unit")
