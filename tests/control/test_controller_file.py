"""Controller files: round trip, and every bad file refused with all its problems listed."""

import json

import numpy as np
import pytest

from eme_cosim.control.controller_file import Controller, closed_loop_eigenvalues
from eme_cosim.errors import ControllerFileError


def _load(tmp_path, data, text=None):
    path = tmp_path / "c.json"
    path.write_text(text if text is not None else json.dumps(data))
    return Controller.load(path)


def test_round_trip(tmp_path, designed):
    path = tmp_path / "c.json"
    designed.save(path)
    again = Controller.load(path)
    assert again.to_dict() == json.loads(path.read_text())
    assert again.to_dict() == json.loads(json.dumps(designed.to_dict()))


def test_design_is_stable_with_damping_on_every_local_model(designed):
    rep = designed.report
    assert rep["all_stable_on_eme"]
    assert len(rep["points"]) == len(designed.gains["K"]) == 11
    for point, model, K in zip(rep["points"], designed.design_models, designed.gains["K"]):
        eig = closed_loop_eigenvalues(model, K, [0.05, 0.15])
        assert np.max(eig.real) == pytest.approx(point["on_eme"]["max_real"], rel=1e-9)
        assert point["on_eme"]["min_damping"] >= rep["min_damping"] > 0.5


def test_design_on_given_linear_models(control_model, designed):
    """linear_models replaces the design models (attribution studies): the EME's own give the
    EME design's gains exactly; one entry changed moves the gains and is what is stored."""
    from eme_cosim.control.design import design, eme_linear

    same = design(control_model, linear_models=lambda u: eme_linear(control_model, u))
    assert same.gains["K"] == designed.gains["K"]
    assert "design_models" in same.provenance and "design_models" not in designed.provenance

    def scaled(u):
        lin = eme_linear(control_model, u)
        lin["B"] = lin["B"].copy()
        lin["B"][1, 1] *= 1.1
        return lin

    other = design(control_model, linear_models=scaled)
    b = [m["B"][1][1] / d["B"][1][1] for m, d in zip(other.design_models,
                                                      designed.design_models)]
    np.testing.assert_allclose(b, 1.1, rtol=1e-12)
    assert np.max(np.abs(np.array(other.gains["K"]) - np.array(designed.gains["K"]))) > 1e-3
    assert "on_design_model" in other.report["points"][0]


def test_not_json_and_non_finite_refused(tmp_path, controller_dict):
    with pytest.raises(ControllerFileError, match="not JSON"):
        _load(tmp_path, None, text="{")
    text = json.dumps(controller_dict).replace('"anti_windup_tau_s": 0.1',
                                               '"anti_windup_tau_s": NaN')
    with pytest.raises(ControllerFileError, match="NaN is not a standard JSON number"):
        _load(tmp_path, None, text=text)


def test_every_problem_listed(tmp_path, controller_dict):
    controller_dict["setpoints"]["PLA"][3] = controller_dict["setpoints"]["PLA"][2]
    controller_dict["actuators"]["A_n"]["tau_s"] = -0.15
    controller_dict["method"] = "magic"
    with pytest.raises(ControllerFileError) as info:
        _load(tmp_path, controller_dict)
    problems = info.value.problems
    assert len(problems) == 3, problems
    assert any("setpoints.PLA" in p and "strictly increasing" in p for p in problems)
    assert any("actuators.A_n.tau_s is -0.15" in p for p in problems)
    assert any("method is 'magic'" in p for p in problems)


def test_missing_fields_named(tmp_path, controller_dict):
    del controller_dict["limits"], controller_dict["gains"]
    with pytest.raises(ControllerFileError, match="missing field.*gains, limits"):
        _load(tmp_path, controller_dict)


def test_destabilising_gains_refused(tmp_path, controller_dict):
    controller_dict["gains"]["K"][4] = (-np.asarray(controller_dict["gains"]["K"][4])).tolist()
    with pytest.raises(ControllerFileError, match=r"gains.K\[4\] \(n_LC = .*destabilise"):
        _load(tmp_path, controller_dict)


def test_limits_outside_the_domain_refused(tmp_path, controller_dict):
    lo, hi = controller_dict["scaling"]["W_f"]
    controller_dict["limits"]["W_f"] = [lo, hi + 0.1]
    t_lo, t_hi = controller_dict["scaling"]["T_t4"]
    controller_dict["limits"]["T_t4_max"] = t_hi + 0.2 * (t_hi - t_lo)
    with pytest.raises(ControllerFileError) as info:
        _load(tmp_path, controller_dict)
    text = str(info.value)
    assert "limits.W_f" in text and "inside the model's domain" in text
    assert "limits.T_t4_max" in text and "widened by 0.1" in text


def test_setpoints_outside_the_limits_refused(tmp_path, controller_dict):
    lo, hi = controller_dict["scaling"]["A_n"]
    controller_dict["limits"]["A_n"] = [lo + 0.5 * (hi - lo), hi]
    with pytest.raises(ControllerFileError, match="setpoints.A_n has .* outside limits.A_n"):
        _load(tmp_path, controller_dict)


def test_version_1_file_refused_with_the_advice(tmp_path, controller_dict):
    controller_dict["format_version"] = 1
    with pytest.raises(ControllerFileError, match="format_version is 1 .*design it again"):
        _load(tmp_path, controller_dict)


def test_bad_limit_bands_and_sensor_lags_listed(tmp_path, controller_dict):
    controller_dict["limit_bands"]["T_t4"] = 0.0
    del controller_dict["limit_bands"]["n_HC"]
    controller_dict["sensor_tau_s"]["T_t4"] = -0.1
    controller_dict["sensor_tau_s"]["N_xx"] = 0.1
    with pytest.raises(ControllerFileError) as info:
        _load(tmp_path, controller_dict)
    problems = info.value.problems
    assert len(problems) == 4, problems
    assert any("limit_bands.T_t4 is 0.0; expected a positive number" in p for p in problems)
    assert any("limit_bands.n_HC is missing" in p or "limit_bands.n_HC is None" in p
               for p in problems), problems
    assert any("sensor_tau_s.T_t4 is -0.1; expected a number of seconds >= 0" in p
               for p in problems)
    assert any("sensor_tau_s has unknown name(s) N_xx" in p for p in problems)
