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
