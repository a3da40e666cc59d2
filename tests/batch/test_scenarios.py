"""Scenario kinds flight-profile and closed-loop: validation, and one tiny case of each
against the harness / the closed-loop master run directly."""

import json
import pathlib
import textwrap

import numpy as np
import pytest

from eme_cosim.batch import case as case_module
from eme_cosim.batch.runner import make_job
from eme_cosim.batch.scenarios import FlightProfileScenario
from eme_cosim.batch.study import load_study
from eme_cosim.errors import ValidationError

ROOT = pathlib.Path(__file__).resolve().parents[2]
CONTROL_MODEL = ROOT / "models" / "control" / "ncl_wf_an_t4.json"


def _write(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_flight_profile_table_holds_and_interpolates_the_breakpoints():
    params = FlightProfileScenario.spec_params(
        {"path": "path3", "dt": 0.5, "stop": 4.0, "H": [[1.0, 0.0], [3.0, 1000.0]],
         "Ma": 0.4}, ROOT)
    table = FlightProfileScenario.table(params)
    assert list(table) == ["time", "W_f", "A_n", "H", "Ma", "dT_ISA"]
    assert table["time"].tolist() == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0]
    assert table["H"].tolist() == [0.0, 0.0, 0.0, 250.0, 500.0, 750.0, 1000.0, 1000.0, 1000.0]
    assert table["Ma"].tolist() == [0.4] * 9 and table["dT_ISA"].tolist() == [0.0] * 9
    # noise and scaling act on W_f, A_n only; the flight columns pass through
    noisy = case_module.case_inputs(table, 0.01, 3, {"W_f": 1.01})
    assert noisy["H"].tolist() == table["H"].tolist()
    assert not np.array_equal(noisy["W_f"], table["W_f"])


def test_every_scenario_problem_is_listed(native_fmus, tmp_path):
    (tmp_path / "bad.fmu").write_bytes(b"not a zip")
    path = _write(tmp_path, f"""
        [fmus.ref]
        fmu = "{native_fmus['ref']}"
        [scenarios.a]
        kind = "flight-profile"
        path = "path3"
        file = "x.csv"
        [scenarios.b]
        kind = "flight-profile"
        path = "path3"
        H = [[0.0, 0.0], [0.0, 100.0]]
        Ma = "fast"
        [scenarios.c]
        kind = "closed-loop"
        scenario = "sprint"
        controller = "missing.json"
        [scenarios.d]
        kind = "closed-loop"
        scenario = "burst"
        controller = "bad.fmu"
        [axes.noise]
        target = "input.noise"
        values = [0.0, 0.01]
        """)
    with pytest.raises(ValidationError) as info:
        load_study(path)
    text = str(info.value)
    for part in ("[scenarios.a]: expected exactly one of path, file; found path, file",
                 "[scenarios.b].H breakpoint times [0.0, 0.0] are not increasing",
                 "[scenarios.b].Ma is 'fast'; expected a number or a list of [time s, value]",
                 "[scenarios.c].scenario is 'sprint'; expected one of burst",
                 "[scenarios.c].controller 'missing.json' does not exist",
                 "[scenarios.d].controller: controller FMU bad.fmu: no readable "
                 "resources/controller.json",
                 "[axes.noise].target 'input.noise' acts on input tables; the closed-loop "
                 "scenario(s) c, d have none"):
        assert part in text, part


def test_scenarios_needing_variables_the_fmus_lack_are_refused(native_fmus, tmp_path):
    """The identified EME FMU has no flight inputs and no T_t4: refused before any case."""
    (tmp_path / "c.json").write_text("{}")
    path = _write(tmp_path, f"""
        [fmus.ref]
        fmu = "{native_fmus['ref']}"
        [scenarios.f]
        kind = "flight-profile"
        path = "path3"
        H = 1000.0
        """)
    study = load_study(path)
    with pytest.raises(ValidationError) as info:
        make_job(study, {"ref": native_fmus["ref"]})
    for name in ("H", "Ma", "dT_ISA"):
        assert f"[fmus.ref]: no input '{name}', which flight-profile scenario f needs" \
            in str(info.value)


@pytest.fixture(scope="module")
def controller_file(tmp_path_factory):
    from eme_cosim.control.design import design
    from eme_cosim.eme.model import EMEModel

    path = tmp_path_factory.mktemp("control") / "controller.json"
    design(EMEModel.load(CONTROL_MODEL), method="pi", schedule="fixed").save(path)
    return path


@pytest.mark.slow
def test_a_closed_loop_case_equals_the_master_run_directly(controller_file, tmp_path):
    from eme_cosim.control.controller_file import Controller
    from eme_cosim.control.scenarios import Scenario
    from eme_cosim.cosim.closed_loop import (FmuPlant, LawController, run_closed_loop,
                                             scenario_metrics)
    from eme_cosim.fmu.native_build import build_native_fmu

    plant = build_native_fmu(CONTROL_MODEL, tmp_path / "plant.fmu",
                             linear_outputs=False).path
    path = _write(tmp_path, f"""
        [study]
        step = 0.01
        [fmus.plant]
        fmu = "{plant}"
        [scenarios.burst]
        kind = "closed-loop"
        scenario = "burst"
        controller = "{controller_file}"
        [axes.dt]
        target = "plant.dt_max"
        values = [0.01, 0.005]
        [metrics]
        final = ["n_LC", "W_f"]
        peak = ["T_t4"]
        [outputs]
        series = ["n_LC"]
        """)
    study = load_study(path)
    job = make_job(study, {"plant": plant})
    cases = list(study.cases())
    row = case_module.run_case(job, *cases[1])
    assert row["status"] == "ok", row["status"]

    controller = Controller.load(controller_file)
    scenario = Scenario("burst")
    direct = FmuPlant(plant)
    try:
        direct.runner.set({"dt_max": 0.005})
        result = run_closed_loop(direct, LawController(controller, 0.01), scenario, 0.01)
    finally:
        direct.close()
    expected = scenario_metrics(result, scenario, controller)
    metrics = row["metrics"]
    for name, value in expected["outputs"]["n_LC"].items():
        assert metrics[f"plant.outputs.n_LC.{name}"] == value, name
    assert metrics["plant.limits.T_t4.seconds_over"] == expected["limits"]["T_t4"]["seconds_over"]
    assert metrics["plant.n_LC.final"] == float(result["table"]["n_LC"][-1])
    assert metrics["plant.T_t4.peak"] == float(np.max(result["table"]["T_t4"]))
    assert row["series"]["plant.n_LC"].tolist() == result["table"]["n_LC"].tolist()
    assert not any(k.startswith("plant.timing") for k in metrics)
    json.dumps(metrics)


@pytest.mark.slow
def test_a_flight_profile_case_equals_the_harness(tmp_path):
    from eme_cosim.cosim.sidebyside import run_side_by_side
    from eme_cosim.fmu.pythonfmu_build import build_ncl_fmu

    ncl = build_ncl_fmu(tmp_path / "ncl_flight.fmu", dt_s=0.01, flight_inputs=True).path
    path = _write(tmp_path, f"""
        [study]
        step = 0.01
        [fmus.ncl]
        fmu = "{ncl}"
        [scenarios.climb]
        kind = "flight-profile"
        path = "path3"
        stop = 1.0
        H = [[0.0, 0.0], [1.0, 300.0]]
        Ma = [[0.0, 0.0], [1.0, 0.1]]
        [metrics]
        final = ["n_HC", "F_n"]
        [outputs]
        series = ["n_HC"]
        """)
    study = load_study(path)
    job = make_job(study, {"ncl": ncl})
    cid, values = next(iter(study.cases()))
    row = case_module.run_case(job, cid, values)
    assert row["status"] == "ok", row["status"]
    table = case_module.case_table(job, values)
    assert table["H"][-1] == 300.0
    result = run_side_by_side(ncl, [], table, step_s=0.01, record_linear=False)
    assert row["series"]["ncl.n_HC"].tolist() == result.reference.outputs["n_HC"].tolist()
    assert row["series"]["H"].tolist() == result.inputs["H"].tolist()
    assert row["metrics"]["ncl.F_n.final"] == float(result.reference.outputs["F_n"][-1])
