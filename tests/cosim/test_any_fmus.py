"""The harness on FMUs that are not ours: other names (name maps), other units (converted or
refused), ranges from the run or a file, and the Python API (issue 17)."""

import json
import math

import numpy as np
import pytest

from eme_cosim.cosim import Band, validate
from eme_cosim.cosim.units import UnitMismatch
from eme_cosim.errors import InputDataError
from toy_fmus import INPUTS, STEADY, TO_NCL, expected_outputs

STEP_S = 0.05
TO_RAD_S = 2 * math.pi / 60


def _inputs(duration_s=4.0):
    t = np.arange(0.0, duration_s + 1e-9, 0.5)
    return {"time": t, "W_f": np.where(t < 1.0, 1.8, 2.1), "A_n": np.where(t < 2.5, 0.28, 0.3)}


def _maps(*names, mapping=INPUTS):
    return {n: dict(mapping) for n in names}


def test_two_toys_in_rad_s_and_rpm_agree_after_conversion(toy_fmus):
    v = validate(toy_fmus["toy_a"], toy_fmus["toy_rpm"], _inputs(), step_s=STEP_S,
                 maps=_maps("toy_a", "toy_rpm"))
    outputs = v.output_metrics()
    assert list(outputs) == ["N1", "N2", "EPR"]
    for name in ("N1", "N2"):
        unit = outputs[name]["unit"]
        assert unit["reference"] == "rad/s" and unit["candidate"] == "rpm"
        assert unit["converted"] and unit["factor"] == pytest.approx(TO_RAD_S, rel=1e-15)
        # the same dynamics: only round-off of the rpm scaling and back
        assert outputs[name]["max_abs"] < 1e-13
        assert outputs[name]["band"]["samples_outside"] == 0
        assert outputs[name]["normalisation"]["source"] == "reference run min..max"
    assert outputs["EPR"]["unit"]["converted"] is False and outputs["EPR"]["max_abs"] == 0.0


def test_recorded_outputs_are_the_toys_own_values_under_common_names(toy_fmus):
    inputs = _inputs()
    v = validate(toy_fmus["toy_a"], toy_fmus["toy_krpm"], inputs, step_s=STEP_S,
                 maps=_maps("toy_a", "toy_krpm"))
    grid = v.result.time_s
    held = np.searchsorted(inputs["time"], grid + 1e-9, side="right") - 1
    wf, a8 = inputs["W_f"][held], inputs["A_n"][held]
    for run, tau, scale in ((v.result.reference, 0.5, 1.0),
                            (v.result.candidates[0], 0.8, 1 / (1000 * TO_RAD_S))):
        expected = expected_outputs(grid, wf, a8, tau)
        for name in STEADY:
            factor = scale if name != "EPR" else 1.0
            np.testing.assert_allclose(run.outputs[name], np.array(expected[name]) * factor,
                                       rtol=1e-12, atol=0)
    assert v.result.candidates[0].variables == {"W_f": "Wf", "A_n": "A8"}


def test_candidate_inputs_are_converted_to_its_units(toy_fmus):
    v = validate(toy_fmus["toy_a"], toy_fmus["toy_lbs"], _inputs(), step_s=STEP_S,
                 maps=_maps("toy_a", "toy_lbs"))
    # toy_lbs is toy_a reading Wf in lb/s: equal outputs only if 2.1 kg/s arrives as 4.63 lb/s
    for name, m in v.output_metrics().items():
        assert m["max_abs"] < 1e-12, name
    assert v.result.input_units == {"W_f": "kg/s", "A_n": "m2"}


def test_a_unit_declared_with_its_base_unit_is_converted_by_the_fmus_factor(toy_fmus):
    v = validate(toy_fmus["toy_a"], toy_fmus["toy_krpm"], _inputs(), step_s=STEP_S,
                 maps=_maps("toy_a", "toy_krpm"))
    n2 = v.output_metrics()["N2"]
    assert n2["unit"]["candidate"] == "krpm"
    assert n2["unit"]["factor"] == pytest.approx(1000 * TO_RAD_S, rel=1e-15)
    # independent: both runs normalised with the reference run's min..max
    ref = v.result.reference.outputs["N2"]
    cand = v.result.candidates[0].outputs["N2"] * 1000 * TO_RAD_S
    lo, hi = ref.min(), ref.max()
    err = (cand - lo) / (hi - lo) - (ref - lo) / (hi - lo)
    assert n2["rmse"] == pytest.approx(math.sqrt(np.mean(err ** 2)), rel=1e-12)
    assert n2["max_abs"] == pytest.approx(np.max(np.abs(err)), rel=1e-12)
    assert n2["max_abs"] > 0.05  # tau 0.8 s against 0.5 s: a real difference


class _Counter:
    steps = 0

    def update(self):
        self.steps += 1


def test_incompatible_units_are_refused_naming_output_and_units(toy_fmus):
    progress = _Counter()
    with pytest.raises(UnitMismatch) as info:
        validate(toy_fmus["toy_a"], toy_fmus["toy_kelvin"], _inputs(), step_s=STEP_S,
                 maps=_maps("toy_a", "toy_kelvin"), progress=progress)
    assert progress.steps == 0              # refused before the first communication point
    text = str(info.value)
    assert "output N1 of toy_kelvin.fmu" in text and "'K'" in text and "'rad/s'" in text
    assert "cannot be converted" in text


def test_an_input_the_fmu_lacks_is_refused_with_the_map_hint(toy_fmus):
    with pytest.raises(InputDataError) as info:
        validate(toy_fmus["toy_a"], toy_fmus["toy_rpm"], _inputs(), step_s=STEP_S,
                 maps=_maps("toy_a"))
    text = str(info.value)
    assert "toy_rpm.fmu" in text and "no input 'W_f', 'A_n'" in text and "--map" in text
    assert "'Wf'" in text


def test_bad_name_maps_are_refused_before_a_run(toy_fmus):
    with pytest.raises(InputDataError, match="'Wfuel' is not an input or output"):
        validate(toy_fmus["toy_a"], toy_fmus["toy_rpm"], _inputs(), step_s=STEP_S,
                 maps={"toy_a": {"Wfuel": "W_f"}, "toy_rpm": INPUTS})
    with pytest.raises(InputDataError, match="would both be 'W_f'"):
        validate(toy_fmus["toy_a"], toy_fmus["toy_rpm"], _inputs(), step_s=STEP_S,
                 maps={"toy_a": {"Wf": "W_f", "A8": "W_f"}, "toy_rpm": INPUTS})
    with pytest.raises(InputDataError, match="not one of the FMUs"):
        validate(toy_fmus["toy_a"], toy_fmus["toy_rpm"], _inputs(), step_s=STEP_S,
                 maps={**_maps("toy_a", "toy_rpm"), "toy_b.fmu": INPUTS})


def test_outputs_selection_and_a_ranges_file(toy_fmus, tmp_path):
    ranges = tmp_path / "ranges.json"
    ranges.write_text(json.dumps({"N1": [900.0, 1100.0]}))
    v = validate(toy_fmus["toy_a"], toy_fmus["toy_krpm"], _inputs(), step_s=STEP_S,
                 maps=_maps("toy_a", "toy_krpm"), outputs=["N1"], ranges=ranges)
    [(name, m)] = v.output_metrics().items()
    assert name == "N1"
    assert m["normalisation"] == {"source": "ranges file", "low": 900.0, "high": 1100.0}
    ref = v.result.reference.outputs["N1"]
    cand = v.result.candidates[0].outputs["N1"] * 1000 * TO_RAD_S
    assert m["max_abs"] == pytest.approx(np.max(np.abs(cand - ref)) / 200.0, rel=1e-12)
    progress = _Counter()
    with pytest.raises(InputDataError, match="output.s. 'N3' not in both"):
        validate(toy_fmus["toy_a"], toy_fmus["toy_rpm"], _inputs(), step_s=STEP_S,
                 maps=_maps("toy_a", "toy_rpm"), outputs=["N1", "N3"], progress=progress)
    assert progress.steps == 0
    ranges.write_text(json.dumps({"N1": [1100.0, 900.0], "N2": "wide"}))
    with pytest.raises(InputDataError, match="'N1': \\[1100.0, 900.0\\]; 'N2': 'wide'"):
        validate(toy_fmus["toy_a"], toy_fmus["toy_rpm"], _inputs(), step_s=STEP_S,
                 maps=_maps("toy_a", "toy_rpm"), ranges=ranges)


def test_band_verdict_counts_samples_outside(toy_fmus):
    loose = validate(toy_fmus["toy_a"], toy_fmus["toy_krpm"], _inputs(), step_s=STEP_S,
                     maps=_maps("toy_a", "toy_krpm"), band=Band(abs=0.5))
    tight = validate(toy_fmus["toy_a"], toy_fmus["toy_krpm"], _inputs(), step_s=STEP_S,
                     maps=_maps("toy_a", "toy_krpm"), band={"abs": 0.01, "shift_s": 0.0})
    assert all(m["band"]["passed"] for m in loose.output_metrics().values())
    n2 = tight.output_metrics()["N2"]["band"]
    assert not n2["passed"] and 0 < n2["samples_outside"] < n2["samples"] == 81
    assert n2["first_outside_s"] == pytest.approx(1.05)  # the first step after the input step


def test_unset_fmu_inputs_are_held_and_reported(toy_fmus):
    inputs = {k: v for k, v in _inputs().items() if k != "A_n"}
    v = validate(toy_fmus["toy_a"], toy_fmus["toy_rpm"], inputs, step_s=STEP_S,
                 maps=_maps("toy_a", "toy_rpm"))
    assert v.metrics["candidates"]["toy_rpm"]["unset_inputs"] == ["A8"]
    assert list(v.result.inputs) == ["W_f"]


def test_write_report_holds_band_plots_and_units(toy_fmus, tmp_path):
    v = validate(toy_fmus["toy_a"], toy_fmus["toy_krpm"], _inputs(), step_s=STEP_S,
                 maps=_maps("toy_a", "toy_krpm"))
    index = v.write_report(tmp_path / "r", limits={"rmse": 1e-6})
    names = {p.name for p in (tmp_path / "r").iterdir()}
    assert {"band_N1.png", "band_N2.png", "band_EPR.png", "plot_N1.png", "metrics.json"} <= names
    text = index.read_text()
    assert "krpm" in text and "exceeded" in text and "Tolerance band" in text
    data = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert data["candidates"]["toy_krpm"]["outputs"]["N1"]["band"]["samples"] == 81
    assert data["candidates"]["toy_krpm"]["name_map"] == {"Wf": "W_f", "A8": "A_n"}


@pytest.mark.slow
def test_a_toy_against_the_ncl_fmu_through_a_name_map(toy_fmus, ncl_fmu):
    v = validate(ncl_fmu.path, toy_fmus["toy_a"], _inputs(2.0), step_s=STEP_S,
                 maps={"toy_a": TO_NCL})
    outputs = v.output_metrics()
    assert list(outputs) == ["n_HC", "n_LC", "EPR"]
    ref_run, cand_run = v.result.reference, v.result.candidates[0]
    for name, toy in (("n_HC", "N2"), ("n_LC", "N1")):
        m = outputs[name]
        assert m["unit"]["reference"] == "rpm" and m["unit"]["candidate"] == "rad/s"
        assert m["unit"]["factor"] == pytest.approx(1 / TO_RAD_S, rel=1e-15)
        assert m["normalisation"]["source"] == "reference FMU norm.* range"
        lo, hi = ref_run.ranges[name]
        err = (cand_run.outputs[name] / TO_RAD_S - ref_run.outputs[name]) / (hi - lo)
        assert m["rmse"] == pytest.approx(math.sqrt(np.mean(err ** 2)), rel=1e-12)
        assert cand_run.variables[name] == toy
