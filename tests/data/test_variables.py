"""The variable registry is the one source of units and descriptions."""

from xml.etree import ElementTree as ET

from eme_cosim.data import variables
from eme_cosim.data.scaling import Normalisation
from eme_cosim.data.variables import (ENGINE_INPUTS, ENGINE_OUTPUTS, UNIT_DEFINITIONS,
                                      VARIABLES, units_of)
from eme_cosim.fmu.interface import ncl_interface
from eme_cosim.fmu.model_description import model_description_xml


def test_every_registered_unit_has_a_definition():
    for v in VARIABLES.values():
        assert v.unit in UNIT_DEFINITIONS, v
        assert v.description and v.symbol, v
    assert set(ENGINE_INPUTS + ENGINE_OUTPUTS) <= set(VARIABLES)


def test_engine_units_are_the_registry():
    from eme_cosim.engine import turbofan
    assert turbofan.UNITS == units_of(ENGINE_INPUTS + ENGINE_OUTPUTS)
    assert list(turbofan.UNITS) == [*ENGINE_INPUTS, *ENGINE_OUTPUTS]
    assert turbofan.OUTPUTS == ENGINE_OUTPUTS and turbofan.INPUTS == ENGINE_INPUTS


def test_fmu_interface_and_model_description_take_the_registry(monkeypatch):
    scaling = Normalisation({n: (1.0, 2.0) for n in ENGINE_INPUTS + ENGINE_OUTPUTS})
    # a changed description and unit definition reach the FMU interface and its XML
    monkeypatch.setitem(variables.DESCRIPTIONS, "F_n", "thrust, from the registry")
    monkeypatch.setitem(variables.UNIT_DEFINITIONS, "N", {"kg": "1", "m": "1", "s": "-2",
                                                          "factor": "1000"})
    itf = ncl_interface(ENGINE_OUTPUTS, variables.ENGINE_UNITS, scaling, 0.01, "NCL_reg")
    assert itf.by_name("F_n").description == "thrust, from the registry"
    assert itf.by_name("W_f").unit == VARIABLES["W_f"].unit
    root = ET.fromstring(model_description_xml(itf).encode())
    newton = [u for u in root.iter("Unit") if u.get("name") == "N"]
    assert newton[0].find("BaseUnit").get("factor") == "1000"


def test_flight_variables_come_from_the_registry(monkeypatch):
    """H, Ma, dT_ISA are registered (unit, description, station 0) and the NCL FMU's flight
    parameters and inputs, and the EME FMU's flight inputs, take them from there."""
    from eme_cosim.data.flight import FLIGHT_COLUMNS
    from eme_cosim.fmu.interface import eme_interface

    assert FLIGHT_COLUMNS == variables.FLIGHT_COLUMNS == ("H", "Ma", "dT_ISA")
    assert units_of(FLIGHT_COLUMNS) == {"H": "m", "Ma": "1", "dT_ISA": "K"}
    assert {VARIABLES[n].station for n in FLIGHT_COLUMNS} == {"0"}
    monkeypatch.setitem(VARIABLES, "Ma", variables.Variable("Ma", "1", "Mach, from the "
                                                            "registry", "Ma", "0"))
    limits = {"H": (0.0, 12000.0), "Ma": (0.0, 0.8), "dT_ISA": (-30.0, 30.0)}
    scaling = Normalisation({n: (1.0, 2.0) for n in ENGINE_INPUTS + ENGINE_OUTPUTS})
    for itf in (ncl_interface(ENGINE_OUTPUTS, variables.ENGINE_UNITS, scaling, 0.01, "NCL_f",
                              flight_limits=limits),
                ncl_interface(ENGINE_OUTPUTS, variables.ENGINE_UNITS, scaling, 0.01, "NCL_g",
                              flight_limits=limits, flight_inputs=True),
                eme_interface(ENGINE_INPUTS, ["n_HC"], ["n_HC"], variables.ENGINE_UNITS,
                              scaling, {}, "EME_f", n_states=1, linear_outputs=False,
                              flight_limits=limits)):
        for name in FLIGHT_COLUMNS:
            assert itf.by_name(name).unit == VARIABLES[name].unit, (itf.kind, name)
        assert itf.by_name("Ma").description.startswith("Mach, from the registry")
