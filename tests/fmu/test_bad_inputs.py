"""Bad inputs inside the FMUs, probed in a subprocess (a crash there cannot take pytest down)."""

import json
import pathlib
import subprocess
import sys

import pytest

PROBE = pathlib.Path(__file__).with_name("probe_bad_inputs.py")
PROBE_TIMEOUT_S = 240  # "never hangs": the whole probe must finish well within this


def _probe(fmu_path, kind, tmp_path):
    out = tmp_path / f"{kind}.json"
    proc = subprocess.run([sys.executable, str(PROBE), str(fmu_path), kind, str(out)],
                          capture_output=True, text=True, timeout=PROBE_TIMEOUT_S)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(out.read_text())


def _check_rejections(results, rejected, variable_of):
    by_case = {c["case"]: c for c in results["cases"]}
    for name in rejected:
        case = by_case[name]
        assert case["status"] == "Error", case  # docs/fmu.md "FMU error policy"
        text = " ".join(case["messages"])
        assert variable_of[name] in text, case
        assert "expected" in text or "allowed" in text, case
        assert "[" in text and "]" in text, case  # the allowed range is named
        assert case["outputs_finite"] and case["outputs_unchanged"], case
        assert case["recovered"], case
    ok = by_case["slightly_outside"]
    assert ok["status"] == "OK", ok
    assert any("outside the" in m and "extrapolating" in m for m in ok["messages"]), ok
    assert 1 in ok["message_status"]  # logged as fmi2Warning
    assert results["companion_equal"]
    init = results["init_with_nan"]
    assert init["init_status"] == "Error" and any("nan" in m for m in init["init_messages"])
    assert init["step_status"] == "Error" and init["outputs_finite"]


def test_bad_inputs_physical_eme_fmu(synthetic_fmu, tmp_path):
    results = _probe(synthetic_fmu.path, "physical", tmp_path)
    names = {"nan": "W_f", "inf": "W_f", "minus_inf": "A_n", "negative_fuel": "W_f",
             "negative_area": "A_n", "far_outside": "W_f"}
    _check_rejections(results, names, names)
    by_case = {c["case"]: c for c in results["cases"]}
    assert "is negative" in by_case["negative_fuel"]["messages"][0]
    assert "kg/s" in by_case["negative_fuel"]["messages"][0]
    alpha = results["alpha_leaves_domain"]
    assert alpha["status"] == "Error", alpha
    assert "n_HC" in alpha["messages"][0] and "domain" in alpha["messages"][0]
    assert alpha["alpha"] <= 1.1 + 1e-12  # the rejected state was not taken


def test_bad_inputs_normalised_eme_fmu(preset_fmus, tmp_path):
    results = _probe(preset_fmus["paper_wf_an"].path, "normalised", tmp_path)
    names = {"nan": "W_f_norm", "inf": "A_n_norm", "far_outside": "W_f_norm",
             "far_below": "A_n_norm"}
    _check_rejections(results, names, names)


@pytest.mark.slow
def test_bad_inputs_ncl_fmu(ncl_fmu, tmp_path):
    results = _probe(ncl_fmu.path, "ncl", tmp_path)
    names = {"nan": "W_f", "inf": "A_n", "negative_fuel": "W_f", "far_outside": "W_f"}
    _check_rejections(results, names, names)
    failure = results["solver_failure"]
    assert failure["status"] == "Error", failure
    assert "solver failed" in failure["messages"][0] and "W_f = 2.4" in failure["messages"][0]
    assert failure["outputs_finite"] and failure["recovered"]
