"""The pythonfmu EME FMUs: validation, equality with the in-process model, state, tuning."""

import json
import zipfile

import numpy as np
import pytest

from fmu_fixtures import PRESETS
from drive import run_fmpy
from eme_cosim.cosim.runner import FmuRunner, StepRejected
from eme_cosim.data.paths import normalised_path, standard_path
from eme_cosim.data.table import Table
from eme_cosim.eme.model import EMEModel
from eme_cosim.fmu.pythonfmu_build import (SERIALIZED_HEADER_BYTES, SERIALIZED_STATE_MAGIC,
                                           build_eme_fmu, validate)

#: FMU vs in-process simulation of the same model on the same path (issue 4).
EQUAL_TOL = 1e-9
DURATION_S = 20.0
STEP_S = 0.01


def _short(table, duration_s=DURATION_S):
    keep = table["time"] <= duration_s + 1e-9
    return Table((k, np.asarray(v)[keep]) for k, v in table.items())


def _preset_table():
    t, wf, an = normalised_path("path12", STEP_S)
    return _short(Table(time=t, W_f=wf, A_n=an))


def test_every_fmu_passes_fmpy_validate(preset_fmus, synthetic_fmu):
    for result in [*preset_fmus.values(), synthetic_fmu]:
        assert validate(result.path) == []


def test_fmu_carries_model_and_unique_names(preset_fmus, synthetic_fmu):
    results = [*preset_fmus.values(), synthetic_fmu]
    assert len({r.module_name for r in results}) == len(results)
    assert len({r.package_name for r in results}) == len(results)
    assert len({r.interface.model_identifier for r in results}) == len(results)
    with zipfile.ZipFile(synthetic_fmu.path) as zf:
        names = zf.namelist()
        assert "resources/model.json" in names
        assert f"resources/{synthetic_fmu.module_name}.py" in names
        assert f"resources/{synthetic_fmu.package_name}/eme/model.py" in names
        assert zf.read("resources/slavemodule.txt").decode().strip() == synthetic_fmu.module_name


def test_rebuild_gives_same_guid(tmp_path, synthetic_model_path, synthetic_fmu):
    again = build_eme_fmu(synthetic_model_path, tmp_path / "again.fmu")
    assert again.guid == synthetic_fmu.guid
    assert again.path.read_bytes() == synthetic_fmu.path.read_bytes()


@pytest.mark.parametrize("name", ["paper_nhc_an", "paper_wf_an"])
def test_preset_fmu_equals_in_process_simulation(preset_fmus, name):
    result = preset_fmus[name]
    model = EMEModel.load(PRESETS / f"{name}.json")
    table = _preset_table()
    expected = model.simulate(table, dt_max_s=STEP_S)
    outputs = [f"{o}_norm" for o in model.outputs]
    got = run_fmpy(result.path, {"W_f_norm": table["W_f"], "A_n_norm": table["A_n"]},
                   outputs, STEP_S)
    for j, o in enumerate(model.outputs):
        assert np.max(np.abs(got[:, j] - expected[o])) <= EQUAL_TOL, o


def test_physical_fmu_equals_in_process_simulation(synthetic_fmu, synthetic_model_path):
    model = EMEModel.load(synthetic_model_path)
    table = _short(standard_path("path12", STEP_S))
    expected = model.simulate(table, dt_max_s=STEP_S)
    outputs = list(model.outputs) + [f"{o}_norm" for o in model.outputs]
    got = run_fmpy(synthetic_fmu.path, {"W_f": table["W_f"], "A_n": table["A_n"]}, outputs,
                   STEP_S)
    for j, o in enumerate(model.outputs):
        span = model.scaling.span(o)
        assert np.max(np.abs(got[:, j] - expected[o])) <= EQUAL_TOL * span, o
        norm = model.scaling.to_norm(o, expected[o])
        assert np.max(np.abs(got[:, len(model.outputs) + j] - norm)) <= EQUAL_TOL, o


def test_large_communication_step_is_sub_stepped(synthetic_fmu, synthetic_model_path):
    """A 0.5-s communication step runs 50 RK4 steps of dt_max = 0.01 s, as simulate does."""
    model = EMEModel.load(synthetic_model_path)
    table = standard_path("path1", dt_s=0.5)
    table = _short(table)
    expected = model.simulate(table, dt_max_s=STEP_S)
    got = run_fmpy(synthetic_fmu.path, {"W_f": table["W_f"], "A_n": table["A_n"]},
                   ["n_HC", "EPR"], 0.5)
    assert np.max(np.abs(got[:, 0] - expected["n_HC"])) <= 1e-6
    assert np.max(np.abs(got[:, 1] - expected["EPR"])) <= 1e-9
    one_step = model.simulate(table, dt_max_s=0.5)  # one RK4 step of 0.5 s differs measurably
    assert np.max(np.abs(one_step["n_HC"] - expected["n_HC"])) > 1e-3


def test_constant_inputs_stay_exactly_constant(preset_fmus):
    for result in preset_fmus.values():
        n = 300
        got = run_fmpy(result.path, {"W_f_norm": np.full(n, 0.37), "A_n_norm": np.full(n, 0.62)},
                       ["n_HC_norm", "n_LC_norm", "EPR_norm"], STEP_S)
        assert np.all(got == got[0]), result.path.name


def test_initialisation_uses_inputs_set_in_initialization_mode(synthetic_fmu,
                                                                synthetic_model_path):
    model = EMEModel.load(synthetic_model_path)
    u = {"W_f": 2.1, "A_n": 0.30}
    x = model.steady_state([model.to_norm(k, v) for k, v in u.items()])
    with FmuRunner(synthetic_fmu.path) as runner:
        runner.initialize(u)
        got = runner.get(["n_HC_norm", "n_LC_norm"])
    assert np.max(np.abs(np.array(got) - x)) <= EQUAL_TOL


def test_rolled_back_run_repeats_exactly(synthetic_fmu):
    table = _short(standard_path("path12", STEP_S), 15.0)
    with FmuRunner(synthetic_fmu.path) as runner:
        runner.initialize({"W_f": table["W_f"][0], "A_n": table["A_n"][0]})
        for k in range(500):
            runner.set({"W_f": table["W_f"][k], "A_n": table["A_n"][k]})
            runner.step(k * STEP_S, STEP_S)
        state = runner.get_state()
        runs = []
        for _ in range(2):
            runner.set_state(state)
            rows = []
            for k in range(500, 1400):
                runner.set({"W_f": table["W_f"][k], "A_n": table["A_n"][k]})
                runner.step(k * STEP_S, STEP_S)
                rows.append(runner.get(["n_HC", "n_LC", "EPR", "A_1_1"]))
            runs.append(np.array(rows))
        runner.free_state(state)
    assert np.array_equal(runs[0], runs[1])
    assert np.ptp(runs[0][:, 0]) > 100.0  # the rolled-back segment is a real transient


def test_coefficients_are_parameters_and_tunable(synthetic_fmu, synthetic_model_path):
    data = json.loads(synthetic_model_path.read_text())
    model = EMEModel.load(synthetic_model_path)
    with FmuRunner(synthetic_fmu.path) as runner:
        assert runner.get(["k_l00", "k_b13"]) == [model.em_coefficients["n_LC"]["k_l00"],
                                                   model.dynamic_coefficients["k_b13"]]
    data["em_coefficients"]["n_LC"]["k_l00"] += 0.02
    from eme_cosim.eme.model_file import model_from_dict
    tuned = model_from_dict(data)
    u_n = [0.4, 0.6]
    u = {"W_f": float(model.to_phys("W_f", u_n[0])), "A_n": float(model.to_phys("A_n", u_n[1]))}
    with FmuRunner(synthetic_fmu.path) as runner:
        runner.fmu.setupExperiment(startTime=0.0)
        runner.fmu.enterInitializationMode()
        runner.set({"k_l00": data["em_coefficients"]["n_LC"]["k_l00"], **u})
        runner.fmu.exitInitializationMode()
        got = runner.get(["n_LC_norm"])[0]
    assert abs(got - tuned.steady_state(u_n)[1]) <= EQUAL_TOL
    assert abs(got - model.steady_state(u_n)[1]) > 0.01


def test_linear_model_outputs_equal_linearize(synthetic_fmu, synthetic_model_path):
    model = EMEModel.load(synthetic_model_path)
    u = {"W_f": 1.9, "A_n": 0.29}
    with FmuRunner(synthetic_fmu.path) as runner:
        runner.initialize(u)
        runner.set({"W_f": 2.2})
        for k in range(30):
            runner.step(k * STEP_S, STEP_S)
        alpha = runner.get(["alpha_n_HC_norm", "alpha_A_n_norm"])
        names = [f"{m}_{i}_{j}" for m, r, c in (("A", 2, 2), ("B", 2, 2), ("C", 3, 2),
                                                  ("D", 3, 2))
                 for i in range(1, r + 1) for j in range(1, c + 1)]
        got = dict(zip(names, runner.get(names)))
    lin = model.linearize(alpha)
    for name, value in got.items():
        letter, i, j = name.split("_")
        assert value == pytest.approx(getattr(lin, letter)[int(i) - 1, int(j) - 1], abs=1e-12)
    assert alpha[1] == pytest.approx(model.to_norm("A_n", 0.29), abs=1e-12)


def test_reset_returns_to_the_start_values(synthetic_fmu):
    with FmuRunner(synthetic_fmu.path) as runner:
        runner.initialize({"W_f": 1.7, "A_n": 0.27})
        first = runner.get(["n_HC", "EPR"])
        runner.set({"W_f": 2.3})
        for k in range(50):
            runner.step(k * STEP_S, STEP_S)
        assert runner.get(["n_HC"])[0] != first[0]
        runner.fmu.reset()
        assert runner.get(["W_f"]) == [synthetic_fmu.interface.by_name("W_f").start]
        runner.initialize({"W_f": 1.7, "A_n": 0.27})
        assert runner.get(["n_HC", "EPR"]) == first


def test_serialized_state_restores_exactly(synthetic_fmu):
    table = _short(standard_path("path12", STEP_S), 14.0)
    with FmuRunner(synthetic_fmu.path) as runner:
        runner.initialize({"W_f": table["W_f"][0], "A_n": table["A_n"][0]})
        for k in range(990):
            runner.set({"W_f": table["W_f"][k], "A_n": table["A_n"][k]})
            runner.step(k * STEP_S, STEP_S)
        state = runner.get_state()
        data = runner.fmu.serializeFMUstate(state)
        runner.free_state(state)
        runs = []
        for _ in range(2):
            restored = runner.fmu.deSerializeFMUstate(data)
            runner.set_state(restored)
            runner.free_state(restored)
            rows = []
            for k in range(990, 1200):
                runner.set({"W_f": table["W_f"][k], "A_n": table["A_n"][k]})
                runner.step(k * STEP_S, STEP_S)
                rows.append(runner.get(["n_HC", "EPR"]))
            runs.append(rows)
    assert runs[0] == runs[1]
    # the guard layer's header, then pythonfmu's JSON
    assert bytes(data)[:4] == SERIALIZED_STATE_MAGIC
    header = SERIALIZED_HEADER_BYTES
    assert json.loads(bytes(data)[header:])["guid"] == synthetic_fmu.interface.model_identifier


def test_state_of_another_fmu_is_refused(synthetic_fmu, preset_fmus):
    with FmuRunner(preset_fmus["paper_wf_an"].path) as other:
        other.initialize({"W_f_norm": 0.5, "A_n_norm": 0.5})
        foreign = other.fmu.serializeFMUstate(other.get_state())
    with FmuRunner(synthetic_fmu.path, logging_on=True) as runner:
        runner.initialize({"W_f": 2.0, "A_n": 0.3})
        own = runner.get_state()
        before = runner.get(["n_HC", "EPR"])
        with pytest.raises(StepRejected) as info:
            runner.set_state(runner.fmu.deSerializeFMUstate(foreign))
        assert info.value.status == 3                    # fmi2Error (docs/fmu.md "FMU error policy")
        assert runner.get(["n_HC", "EPR"]) == before
        assert any("not a state of this FMU" in m for _, m in runner.messages)
        runner.set_state(own)                            # the FMI 2.0 way on after fmi2Error
        runner.step(0.0, STEP_S)


def test_rejections_reach_the_importer_with_or_without_debug_logging(synthetic_fmu):
    """pythonfmu 0.7 alone forwards log messages only with debug logging on; the guard layer
    takes them from it always and forwards errors and warnings whatever the setting, as the
    native FMU does. A rejected step is fmi2Error with its one error message either way."""
    def rejected_step(logging_on, switch_on_later=False):
        with FmuRunner(synthetic_fmu.path, logging_on=logging_on) as runner:
            runner.initialize({"W_f": 2.0, "A_n": 0.28})
            if switch_on_later:
                runner.fmu.setDebugLogging(True, [])
            runner.set({"W_f": float("nan")})
            with pytest.raises(StepRejected) as info:
                runner.step(0.0, STEP_S)
            return info.value

    for rejection in (rejected_step(False), rejected_step(True),
                      rejected_step(False, switch_on_later=True)):
        assert rejection.status == 3
        assert [status for status, _ in rejection.messages] == [3]    # one fmi2Error
        assert "input W_f = nan kg/s is not finite" in rejection.messages[0][1]


def test_held_inputs_of_a_model_scheduled_on_inputs(preset_fmus):
    """paper_wf_an (alpha = W_f, A_n) steps held inputs with its linear-in-x constants
    (``x + Q (x - x_e)``): sub-stepped 0.5-s communication steps equal the in-process
    simulation with 0.01-s RK4 steps, and a rolled-back run through an input change repeats
    bit for bit."""
    model = EMEModel.load(PRESETS / "paper_wf_an.json")
    t, wf, an = normalised_path("path1", 0.5)
    table = _short(Table(time=t, W_f=wf, A_n=an), 40.0)
    expected = model.simulate(table, dt_max_s=STEP_S)
    outputs = [f"{o}_norm" for o in model.outputs]
    got = run_fmpy(preset_fmus["paper_wf_an"].path,
                   {"W_f_norm": table["W_f"], "A_n_norm": table["A_n"]}, outputs, 0.5)
    for j, o in enumerate(model.outputs):
        assert np.max(np.abs(got[:, j] - expected[o])) <= EQUAL_TOL, o
    assert np.ptp(got[:, 0]) > 0.1  # a real transient, not a plateau

    path = _preset_table()
    with FmuRunner(preset_fmus["paper_wf_an"].path) as runner:
        runner.initialize({"W_f_norm": path["W_f"][0], "A_n_norm": path["A_n"][0]})
        for k in range(900):
            runner.set({"W_f_norm": path["W_f"][k], "A_n_norm": path["A_n"][k]})
            runner.step(k * STEP_S, STEP_S)
        state = runner.get_state()
        runs = []
        for _ in range(2):
            runner.set_state(state)
            rows = []
            for k in range(900, 1300):   # the inputs change at k = 1000
                runner.set({"W_f_norm": path["W_f"][k], "A_n_norm": path["A_n"][k]})
                rows.append(runner.get(outputs + ["A_1_1"]))
                runner.step(k * STEP_S, STEP_S)
            runs.append(np.array(rows))
        runner.free_state(state)
    assert np.array_equal(runs[0], runs[1])
    assert np.ptp(runs[0][:, 0]) > 0.01


def test_float_api_is_the_array_api(synthetic_model_path):
    """``EMEModel.step_floats`` / ``output_floats`` (the slaves' per-step path) are ``step``
    (bit for bit) and ``output`` (to rounding) on plain floats."""
    for path in (synthetic_model_path, PRESETS / "paper_wf_an.json"):
        model = EMEModel.load(path)
        u = [0.42, 0.57]
        x = (model.steady_state([0.3, 0.6]) + 0.01).tolist()
        stepped = model.step_floats(x, u, 0.004, 3)
        reference = np.asarray(x)
        for _ in range(3):
            reference = model.step(reference, u, 0.004)
        assert stepped == reference.tolist()
        assert np.max(np.abs(np.array(model.output_floats(stepped, u))
                             - model.output(reference, u))) <= 1e-14


def test_export_refuses_a_dt_max_too_small_for_the_default_step(synthetic_model_path, tmp_path):
    """``export --dt 1e-300`` (issue 14): every step of such an FMU would be refused."""
    from eme_cosim.errors import FMUBuildError

    with pytest.raises(FMUBuildError, match=r"dt_max 1e-300 s.*needs more than 100000"):
        build_eme_fmu(synthetic_model_path, tmp_path / "tiny.fmu", dt_max_s=1e-300)
    assert not (tmp_path / "tiny.fmu").exists()
    build_eme_fmu(synthetic_model_path, tmp_path / "small.fmu", dt_max_s=1e-7)  # 1e5 steps
