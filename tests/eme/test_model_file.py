"""Model file: round trip and every malformed-file error path."""

import copy
import json

import numpy as np
import pytest

from eme_cosim.data.paths import normalised_path
from eme_cosim.data.scaling import Normalisation
from eme_cosim.data.table import Table
from eme_cosim.eme.model import EMEModel
from eme_cosim.eme.model_file import model_from_dict, model_to_dict
from eme_cosim.errors import ModelFileError
from tests.eme.conftest import nlc_an_model


def test_round_trip_is_exact(tmp_path, any_model):
    path = tmp_path / "m.json"
    any_model.save(path)
    again = EMEModel.load(path)
    assert model_to_dict(again) == model_to_dict(any_model)
    t, wf, an = normalised_path("path1", dt_s=0.1)
    table = Table(time=t, W_f=wf, A_n=an)
    a, b = any_model.simulate(table), again.simulate(table)
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])


def test_round_trip_with_scaling(tmp_path):
    base = model_to_dict(nlc_an_model())
    base["scaling"] = {"n_HC": [9000, 12000], "n_LC": [7000, 10000], "W_f": [1.5, 2.4],
                       "A_n": [0.25, 0.32], "EPR": [1.5, 3.0]}
    base["units"].update({"W_f": "kg/s", "A_n": "m2", "n_HC": "rpm", "n_LC": "rpm"})
    model = model_from_dict(base)
    assert isinstance(model.scaling, Normalisation)
    path = tmp_path / "s.json"
    model.save(path)
    assert EMEModel.load(path).scaling.ranges == model.scaling.ranges


def _good():
    return model_to_dict(nlc_an_model())


def _mutations():
    def drop(field):
        def f(d):
            del d[field]
        return f

    def setv(field, value):
        def f(d):
            d[field] = value
        return f

    def em(var, name, value):
        def f(d):
            d["em_coefficients"][var][name] = value
        return f

    def rm_dyn(name):
        def f(d):
            del d["dynamic_coefficients"][name]
        return f

    return [
        ("format", setv("format", "other"), "format is 'other'"),
        ("version", setv("format_version", 9), "format_version is 9"),
        ("states", drop("states"), "states is None"),
        ("em_order", setv("em_order", -1), "em_order is -1"),
        ("alpha outside", setv("alpha", ["EPR", "A_n"]), "alpha name(s) EPR are neither"),
        ("alpha count", setv("alpha", ["n_LC"]), "alpha has 1 name"),
        ("nan coefficient", em("W_f", "k_f10", float("nan")), "em_coefficients.W_f.k_f10 is nan"),
        ("string coefficient", em("W_f", "k_f10", "x"), "em_coefficients.W_f.k_f10 is 'x'"),
        ("extra coefficient", em("W_f", "k_f99", 1.0), "unexpected k_f99"),
        ("missing dynamic", rm_dyn("k_a12"), "dynamic_coefficients lacks k_a12"),
        ("domain", setv("domain", {"n_LC": [1, 0], "A_n": [0, 1]}), "domain.n_LC is [1, 0]"),
        ("scaling range", setv("scaling", {"W_f": [1, 1]}), "scaling range of W_f"),
        ("scaling missing", drop("scaling"), "scaling is missing"),
        ("units", setv("units", {"W_f": "kg/s"}), "units lacks"),
        ("steady_alpha", setv("steady_alpha", [[0.1, 0.2, 0.3]]), "steady_alpha has shape"),
        ("duplicate", setv("states", ["n_HC", "n_HC"]), "states repeats n_HC"),
        ("degree missing", drop("dynamic_degree"), "dynamic_degree is None"),
        ("degree 4", setv("dynamic_degree", 4), "dynamic_degree is 4; expected an integer 1..3"),
        ("degree bool", setv("dynamic_degree", True), "dynamic_degree is True"),
        ("degree in version 1", setv("format_version", 1),
         "dynamic_degree is given in a format_version 1 file"),
        ("degree 2 coefficients", setv("dynamic_degree", 2), "dynamic_coefficients lacks k_a1_x02"),
    ]


@pytest.mark.parametrize("label, mutate, message", _mutations(), ids=[m[0] for m in _mutations()])
def test_each_malformed_field_is_named(tmp_path, label, mutate, message):
    data = copy.deepcopy(_good())
    mutate(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ModelFileError) as info:
        EMEModel.load(path)
    assert message in str(info.value)
    assert str(path) in str(info.value)


def test_all_problems_are_collected_at_once(tmp_path):
    data = _good()
    data["em_coefficients"]["W_f"]["k_f10"] = None
    del data["dynamic_coefficients"]["k_b11"]
    data["domain"]["A_n"] = "x"
    with pytest.raises(ModelFileError) as info:
        model_from_dict(data)
    assert len(info.value.problems) == 3


def test_not_json_and_not_an_object(tmp_path):
    path = tmp_path / "x.json"
    path.write_text("{not json")
    with pytest.raises(ModelFileError, match="not valid JSON"):
        EMEModel.load(path)
    path.write_text("[1, 2]")
    with pytest.raises(ModelFileError, match="top level is list"):
        EMEModel.load(path)


def test_nan_fit_numbers_are_written_as_null(tmp_path):
    model = nlc_an_model()
    model.fit = {"rmse": float("nan"), "ok": 1.0}
    path = tmp_path / "m.json"
    model.save(path)
    assert json.loads(path.read_text())["fit"] == {"rmse": None, "ok": 1.0}


def test_version_1_files_are_read_as_affine(tmp_path):
    """Files written before dynamic_degree existed (format 1) load as degree 1 and are
    rewritten as format 2 with the same coefficients."""
    data = _good()
    assert data["format_version"] == 2 and data["dynamic_degree"] == 1
    del data["dynamic_degree"]
    data["format_version"] = 1
    model = model_from_dict(data)
    assert model.dynamic_degree == 1
    assert model.dynamic_coefficients == nlc_an_model().dynamic_coefficients
    again = model_to_dict(model)
    assert again["format_version"] == 2 and again["dynamic_degree"] == 1


def test_degree_names_are_distinct_and_paper_style_first():
    from eme_cosim.eme.structure import Structure
    s = Structure(["n_HC", "n_LC"], ["W_f", "A_n"], ["n_HC", "n_LC", "EPR"], ["n_HC", "A_n"], 3)
    names = s.dynamic_names()
    assert len(names) == len(set(names)) == 6 * 10
    g_names, _ = s.dynamic_names_grid()
    # a12 (free n_LC in row 1): the paper's three terms, then degree 2 and 3 by exponents
    assert g_names[0][0] == ["k_a21", "k_a22", "k_a23", "k_a2_x02", "k_a2_x03", "k_a2_x11",
                             "k_a2_x12", "k_a2_x20", "k_a2_x21", "k_a2_x30"]
    affine = Structure(["n_HC", "n_LC"], ["W_f", "A_n"], ["n_HC", "n_LC", "EPR"],
                       ["n_HC", "A_n"]).dynamic_names()
    assert [n for n in names if "_x" not in n] == affine


# ------------------------------------------------------------------ untrusted files (issue 15)
def _good_text():
    return json.dumps(_good())


@pytest.mark.parametrize("label,data,fragment", [
    ("utf-16", _good_text().encode("utf-16"), "not UTF-8 text (byte 0xff at offset 0)"),
    ("latin-1", (_good_text()[:-1] + ', "x": "\u00e9"}').encode("latin-1"),
     "not UTF-8 text (byte 0xe9"),
    ("binary", bytes(range(256)) * 8, "not UTF-8 text"),
    ("deep nesting", b"[" * 100000 + b"]" * 100000, "not a usable JSON document"),
    ("huge integer", b'{"em_order": ' + b"9" * 5000 + b"}", "not a usable JSON document"),
])
def test_undecodable_model_files_are_one_line_errors(tmp_path, label, data, fragment):
    path = tmp_path / "m.json"
    path.write_bytes(data)
    with pytest.raises(ModelFileError) as info:
        EMEModel.load(path)
    message = str(info.value)
    assert fragment in message and "\n" not in message and len(message) < 400


def test_an_fmu_given_as_model_is_refused(tmp_path):
    import zipfile
    path = tmp_path / "m.fmu"
    with zipfile.ZipFile(path, "w") as archive:
        archive.writestr("binaries/linux64/m.so", bytes(range(256)) * 4)
    with pytest.raises(ModelFileError, match="m.fmu: not (UTF-8 text|valid JSON)"):
        EMEModel.load(path)


def test_utf8_bom_model_file_loads(tmp_path):
    path = tmp_path / "m.json"
    path.write_bytes(_good_text().encode("utf-8-sig"))
    assert EMEModel.load(path).alpha == ("n_LC", "A_n")


def test_oversized_model_file_is_refused_unread(tmp_path):
    from eme_cosim.eme.model_file import MAX_FILE_BYTES
    path = tmp_path / "m.json"
    path.write_bytes(b" " * (MAX_FILE_BYTES + 1))
    with pytest.raises(ModelFileError, match=f"larger than {MAX_FILE_BYTES} bytes"):
        EMEModel.load(path)


@pytest.mark.parametrize("order", [11, 1000, 100000, 10 ** 18])
def test_em_order_is_bounded_before_anything_is_built(order):
    """em_order 1e5 used to run out of memory after 13-27 s; now refused at once."""
    from eme_cosim.eme.model_file import MAX_EM_ORDER
    data = _good()
    data["em_order"] = order
    with pytest.raises(ModelFileError) as info:
        model_from_dict(data)
    assert info.value.problems == [f"em_order is {order}; expected at most {MAX_EM_ORDER}"]


def test_highest_em_order_is_accepted():
    from eme_cosim.eme.model_file import MAX_EM_ORDER
    from eme_cosim.eme.polynomial import coefficient_names
    data = _good()
    data["em_order"] = MAX_EM_ORDER
    for var, coefs in data["em_coefficients"].items():
        names = coefficient_names(var, 2, MAX_EM_ORDER)
        data["em_coefficients"][var] = {n: coefs.get(n, 0.0) for n in names}
    assert model_from_dict(data).em_order == MAX_EM_ORDER


def test_many_inputs_are_bounded():
    data = _good()
    data["inputs"] = [f"u{i}" for i in range(40)]
    with pytest.raises(ModelFileError, match="inputs has 40 names; expected at most 32"):
        model_from_dict(data)
    data["inputs"] = [f"u{i}" for i in range(8)]
    with pytest.raises(ModelFileError, match="em_order 2 with 8 inputs needs 45 manifold"):
        data["em_order"] = 2
        data["inputs"] = [f"u{i}" for i in range(8)]
        from eme_cosim.eme import structure
        old = structure.MAX_EM_TERMS
        structure.MAX_EM_TERMS = 44
        try:
            model_from_dict(data)
        finally:
            structure.MAX_EM_TERMS = old


@pytest.mark.parametrize("points,fragment", [
    ([[1e308, 0.5]], "steady_alpha[0] n_LC is 1e+308; expected a point of the domain"),
    ([[0.5, 0.5], [0.5, -0.2]], "steady_alpha[1] A_n is -0.2"),
])
def test_steady_alpha_must_lie_in_the_domain(points, fragment):
    data = _good()
    data["steady_alpha"] = points
    with pytest.raises(ModelFileError) as info:
        model_from_dict(data)
    assert fragment in str(info.value)


def test_steady_alpha_within_the_margin_is_accepted():
    data = _good()
    low, high = data["domain"]["n_LC"]
    data["steady_alpha"] = [[high + 0.09 * (high - low), data["domain"]["A_n"][0]]]
    assert len(model_from_dict(data).steady_alpha) == 1


@pytest.mark.parametrize("field,value,fragment", [
    ("domain", {"n_LC": [-1e308, 1e308], "A_n": [0.0, 1.0]}, "domain.n_LC is [-1e+308, 1e+308]"),
    ("scaling", {"W_f": [-1e308, 1e308]}, "scaling range of W_f is [-1e+308, 1e+308]"),
    ("scaling", {"W_f": ["1", "2"]}, "scaling range of W_f is ['1', '2']"),
    ("scaling", {"W_f": [True, 2]}, "scaling range of W_f is [True, 2]"),
    ("scaling", {"\x1b[2J": [0, 1]}, "scaling key 0 is '\\x1b[2J'"),
    ("format", "x" * 10 ** 6, "format is 'xxxx"),
])
def test_absurd_numbers_and_hostile_text_are_named_briefly(field, value, fragment):
    data = _good()
    data[field] = value
    with pytest.raises(ModelFileError) as info:
        model_from_dict(data)
    assert fragment in str(info.value) and len(str(info.value)) < 1000


def test_hostile_names_are_refused_before_other_checks():
    """A control character in a state name: the name grammar's message comes first and alone
    (nothing else prints or uses the name)."""
    data = _good()
    data["states"] = ["n_HC", "n_\x00LC"]
    with pytest.raises(ModelFileError) as info:
        model_from_dict(data)
    assert info.value.problems == ["states[1] is 'n_\\x00LC'; expected an identifier: ASCII "
                                   "letters, digits and '_', not starting with a digit, 1-64 "
                                   "characters"]


def test_huge_lists_of_unexpected_names_give_a_short_message():
    data = _good()
    data["dynamic_coefficients"].update({f"k_z{i}": 0.0 for i in range(100000)})
    with pytest.raises(ModelFileError) as info:
        model_from_dict(data)
    assert len(str(info.value)) < 1000 and "characters)" in str(info.value)


@pytest.mark.parametrize("field,value", [("alpha", [[]]), ("alpha", [{}, "A_n"]),
                                         ("states", [["n_HC"]]), ("units", {"W_f": []})])
def test_unhashable_names_are_named_not_a_type_error(field, value):
    """Found by tests/test_fuzz.py: alpha [[]] was a TypeError (unhashable type: 'list')."""
    data = _good()
    data[field] = value
    with pytest.raises(ModelFileError, match=field):
        model_from_dict(data)


def test_many_inputs_at_a_low_order_load_quickly():
    """32 inputs at order 1: 33 terms, but the exponent table used to filter the 2^32-tuple
    product (a hang); a model file may ask for it."""
    from eme_cosim.eme.polynomial import exponents
    table = exponents(32, 1)
    assert table.shape == (33, 32) and table.sum(axis=1).max() == 1
    assert table[0].sum() == 0 and table[-1, 0] == 1          # lexicographic: 0...0 first


@pytest.mark.parametrize("m", [1, 2, 3, 4])
def test_exponent_table_keeps_the_papers_lexicographic_order(m):
    import itertools
    from eme_cosim.eme.polynomial import exponents
    for order in range(7):
        expected = [e for e in itertools.product(range(order + 1), repeat=m) if sum(e) <= order]
        assert exponents(m, order).tolist() == [list(e) for e in expected]


def test_units_of_other_variables_are_refused_and_hostile_keys_named():
    """A model file describes its own variables only; a key that is not a valid name is named
    escaped (it would travel into generated code and reports)."""
    data = _good()
    data["units"]["T_t4"] = "K"
    data["scaling"] = None
    with pytest.raises(ModelFileError, match="units has T_t4, which are not variables"):
        model_from_dict(data)
    del data["units"]["T_t4"]
    data["units"]["T t4*/"] = "K"
    with pytest.raises(ModelFileError, match=r"units key \d+ is 'T t4\*/'"):
        model_from_dict(data)


@pytest.mark.parametrize("order", [11, 10 ** 6])
def test_em_order_is_bounded_when_built_in_python(order):
    """EMEModel(...) built directly (not from a file) used to accept em_order 1e6 and build
    its exponent table for minutes; the same size rule as the file loader refuses it at once."""
    from eme_cosim.eme.structure import MAX_EM_ORDER
    with pytest.raises(ModelFileError) as info:
        EMEModel(states=["n_HC", "n_LC"], inputs=["W_f", "A_n"], outputs=["n_HC", "n_LC"],
                 alpha=["n_LC", "A_n"], em_order=order, em_coefficients={},
                 dynamic_coefficients={}, domain={"n_LC": [0.0, 1.0], "A_n": [0.0, 1.0]})
    assert info.value.problems == [f"em_order is {order}; expected at most {MAX_EM_ORDER}"]
