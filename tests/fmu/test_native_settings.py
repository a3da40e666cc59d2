"""The steady-state Newton settings have one copy (eme/newton.py): the Python model reads them
and the generator fills them into the native FMU's C."""

import pathlib
import re

import pytest

from eme_cosim.eme import newton
from eme_cosim.eme.model import EMEModel
from eme_cosim.errors import OutOfDomainError
from eme_cosim.fmu import native_codegen
from eme_cosim.fmu.interface import model_interface

ROOT = pathlib.Path(__file__).resolve().parents[2]
MODEL = ROOT / "models" / "presets" / "paper_nhc_an.json"   # alpha = n_HC, A_n: a Newton search
GUID = "{11111111-2222-3333-4444-555555555555}"
SETTINGS = ("STEADY_TOL", "STEADY_ACCEPT", "STEADY_MAX_ITER", "STEADY_STARTS_1D",
            "STEADY_STARTS_PER_DIM", "STEADY_INSIDE_SLACK", "ROOT_ATOL", "ROOT_RTOL",
            "STEP_FLOOR")


def _defines(source):
    return {name: float(value) for name, value in
            re.findall(r"^#define ([A-Z][A-Z0-9_]*) ([-+0-9.e]+)(?:\s*/\*.*\*/)?\s*$", source,
                       re.M)}


def _source(model):
    return native_codegen.generate_model_source(model, model_interface(model, "EME_s"), GUID)


def test_generated_c_has_the_python_settings():
    defines = _defines(_source(EMEModel.load(MODEL)))
    for name in SETTINGS:
        assert defines[name] == getattr(newton, name), name
    assert defines["STEADY_MAX_ROOTS"] == newton.n_starts(1) == newton.STEADY_STARTS_1D


def test_template_holds_no_copy_of_a_setting():
    template = (native_codegen.NATIVE_SOURCE_DIR / native_codegen.TEMPLATE_NAME).read_text()
    for name in SETTINGS:
        assert f"#define {name} {{{{{name}}}}}" in template, name


def test_a_changed_setting_reaches_both_runtimes(monkeypatch):
    model = EMEModel.load(MODEL)
    u = [0.5, 0.5]
    model.steady_state(u)  # has a root with the shipped settings
    monkeypatch.setattr(newton, "STEADY_MAX_ITER", 0)
    with pytest.raises(OutOfDomainError, match="no equilibrium"):
        model.steady_state(u)
    monkeypatch.setattr(newton, "STEADY_STARTS_1D", 7)
    assert _defines(_source(model))["STEADY_MAX_ITER"] == 0
    assert _defines(_source(model))["STEADY_MAX_ROOTS"] == 7


def test_start_counts():
    assert [newton.n_starts(k) for k in range(4)] == [1, newton.STEADY_STARTS_1D,
                                                      newton.STEADY_STARTS_PER_DIM ** 2,
                                                      newton.STEADY_STARTS_PER_DIM ** 3]
