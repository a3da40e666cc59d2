"""FMU interface lists and the modelDescription writer (no FMU build needed)."""

import zipfile
from xml.etree import ElementTree as ET

import pytest
from fmpy.validation import validate_fmu

from eme_cosim.data.scaling import Normalisation
from eme_cosim.errors import FMUBuildError
from eme_cosim.fmu.interface import (FmuInterface, FmuVariable, check_variables, eme_interface,
                                     ncl_interface)
from eme_cosim.fmu.model_description import UNIT_DEFINITIONS, model_description_xml

NCL_OUTPUTS = ("n_HC", "n_LC", "EPR", "PR_C", "T_t4", "F_n", "SM_fan", "SM_HPC")
UNITS = {"W_f": "kg/s", "A_n": "m2", "n_HC": "rpm", "n_LC": "rpm", "EPR": "1", "PR_C": "1",
         "T_t4": "K", "F_n": "N", "SM_fan": "%", "SM_HPC": "%"}
SCALING = Normalisation({name: (1.0 + k, 3.0 + 2 * k) for k, name in enumerate(UNITS)})


def _eme(scaling=SCALING, **kwargs):
    return eme_interface(["W_f", "A_n"], ["n_HC", "n_LC", "EPR"], ["n_HC", "A_n"], UNITS,
                         scaling, {"k_l00": 0.5, "k_a21": -1.5}, "EME_test", n_states=2,
                         **kwargs)


def _validate_xml(tmp_path, text):
    path = tmp_path / "md_only.fmu"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("modelDescription.xml", text)
    return validate_fmu(str(path))


def test_value_references_are_positions_and_deterministic():
    a, b = _eme(), _eme()
    assert [v.value_reference for v in a.variables] == list(range(len(a.variables)))
    assert a == b


def test_eme_interface_physical_has_units_norm_alpha_and_ranges():
    itf = _eme()
    assert itf.input_names == ["W_f", "A_n"]
    assert itf.by_name("W_f").unit == "kg/s" and itf.by_name("A_n").unit == "m2"
    assert itf.by_name("n_HC").unit == "rpm" and itf.by_name("n_HC_norm").unit == "1"
    assert itf.by_name("alpha_n_HC_norm").role == "alpha"
    assert itf.by_name("k_a21").causality == "parameter"
    assert itf.by_name("k_a21").variability == "tunable"
    assert itf.by_name("A_2_1").unit == "1/s" and itf.by_name("D_3_2").unit == "1"
    assert itf.normalisation_ranges()["n_HC"] == SCALING.ranges["n_HC"]
    assert itf.by_name("W_f").start == SCALING.ranges["W_f"][0]


def test_eme_interface_normalised_only_for_unscaled_models():
    itf = _eme(scaling=None)
    assert itf.normalised_only
    assert itf.input_names == ["W_f_norm", "A_n_norm"]
    names = [v.name for v in itf.variables]
    assert "n_HC" not in names and "n_HC_norm" in names
    assert itf.normalisation_ranges() == {}


def test_ncl_interface_lists_every_output_twice_and_dt_max():
    itf = ncl_interface(NCL_OUTPUTS, UNITS, SCALING, 0.02, "NCL_test")
    assert itf.output_names == [*NCL_OUTPUTS, *(o + "_norm" for o in NCL_OUTPUTS)]
    assert itf.by_name("dt_max").start == 0.02 and itf.by_name("dt_max").unit == "s"
    assert itf.by_name("SM_fan").unit == "%"
    assert set(itf.normalisation_ranges()) == {"W_f", "A_n", *NCL_OUTPUTS}


def test_interface_json_round_trip():
    itf = _eme()
    assert FmuInterface.from_dict(__import__("json").loads(itf.to_json())) == itf


def test_check_variables_lists_every_problem():
    bad = [FmuVariable("x", 1, "input", "continuous", None, "furlong", "", None, "input", "x"),
           FmuVariable("x", 1, "sideways", "continuous", None, "1", "d", 1.0, "input", "x")]
    with pytest.raises(FMUBuildError) as info:
        check_variables(bad)
    text = str(info.value)
    for part in ("value_reference 1; expected 0", "duplicate name", "furlong",
                 "empty description", "start None", "causality 'sideways'"):
        assert part in text


def test_bad_dt_max_is_refused():
    with pytest.raises(FMUBuildError, match="dt_max_s is 0"):
        ncl_interface(NCL_OUTPUTS, UNITS, SCALING, 0, "NCL_test")


@pytest.mark.parametrize("make", [lambda: _eme(), lambda: _eme(scaling=None),
                                  lambda: ncl_interface(NCL_OUTPUTS, UNITS, SCALING, 0.01, "N")])
def test_model_description_passes_fmpy_validation(tmp_path, make):
    itf = make()
    text = model_description_xml(itf)
    assert _validate_xml(tmp_path, text) == []
    root = ET.fromstring(text.split("\n", 1)[1])
    units = {u.get("name") for u in root.iter("Unit")}
    for sv in root.iter("ScalarVariable"):
        assert sv.get("description"), sv.get("name")
        assert sv.find("Real").get("unit") in units
    outputs = [u.get("index") for u in root.find("ModelStructure/Outputs")]
    initial = [u.get("index") for u in root.find("ModelStructure/InitialUnknowns")]
    assert outputs == initial and len(outputs) == len(itf.output_names)
    assert root.find("DefaultExperiment").get("stepSize") == "0.01"
    assert root.find("CoSimulation").get("canGetAndSetFMUstate") == "true"


def test_unit_definitions_have_si_base_units():
    rpm = UNIT_DEFINITIONS["rpm"]
    assert rpm["rad"] == "1" and rpm["s"] == "-1"
    assert float(rpm["factor"]) == pytest.approx(2 * 3.141592653589793 / 60)
    assert UNIT_DEFINITIONS["N"] == {"kg": "1", "m": "1", "s": "-2"}
    assert float(UNIT_DEFINITIONS["%"]["factor"]) == 0.01


def test_guid_is_derived_from_content():
    first = model_description_xml(_eme())
    assert model_description_xml(_eme()) == first
    changed = eme_interface(["W_f", "A_n"], ["n_HC", "n_LC", "EPR"], ["n_HC", "A_n"], UNITS,
                            SCALING, {"k_l00": 0.5000001, "k_a21": -1.5}, "EME_test",
                            n_states=2)
    guid = ET.fromstring(first.split("\n", 1)[1]).get("guid")
    other = ET.fromstring(model_description_xml(changed).split("\n", 1)[1]).get("guid")
    assert guid != other
    resources_changed = model_description_xml(_eme(), content_digest="abc")
    assert ET.fromstring(resources_changed.split("\n", 1)[1]).get("guid") != guid
