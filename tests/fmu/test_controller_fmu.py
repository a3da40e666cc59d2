"""The native controller FMU: fmpy-valid, equal to the Python reference law, state get/set."""

import json
import math
import shutil
import zipfile

import numpy as np
import pytest

from eme_cosim.data.locations import models_dir

pytest.importorskip("control")
if shutil.which("cc") is None and shutil.which("gcc") is None:
    pytest.skip("no C compiler", allow_module_level=True)

MODEL = models_dir() / "control" / "ncl_wf_an_t4.json"


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    from eme_cosim.control.design import design
    from eme_cosim.eme.model import EMEModel
    from eme_cosim.fmu.controller_build import build_controller_fmu
    from eme_cosim.fmu.native_build import build_native_fmu

    folder = tmp_path_factory.mktemp("ctrl_fmu")
    controller = design(EMEModel.load(MODEL))
    controller.save(folder / "C.json")
    build_controller_fmu(folder / "C.json", folder / "CTRL.fmu")
    build_native_fmu(MODEL, folder / "EME.fmu", linear_outputs=False)
    return folder, controller


def test_fmu_is_valid_and_carries_its_sources(built):
    from eme_cosim.fmu.pythonfmu_build import validate

    folder, _ = built
    assert validate(folder / "CTRL.fmu") == []
    names = zipfile.ZipFile(folder / "CTRL.fmu").namelist()
    for name in ("sources/controller.c", "sources/fmi2_cosim.c", "sources/eme_model.h",
                 "resources/controller.json"):
        assert name in names


@pytest.mark.parametrize("scenario", ["burst", "limit", "epr-step"])
def test_fmu_equals_the_reference_law_in_closed_loop(built, scenario):
    from eme_cosim.control.scenarios import Scenario
    from eme_cosim.cosim.closed_loop import (FmuController, FmuPlant, LawController,
                                             run_closed_loop)

    folder, controller = built
    sc = Scenario(scenario)
    plant = FmuPlant(folder / "EME.fmu")
    ref = run_closed_loop(plant, LawController(controller, 0.01), sc)["table"]
    plant.close()
    plant, fmu = FmuPlant(folder / "EME.fmu"), FmuController(folder / "CTRL.fmu")
    got = run_closed_loop(plant, fmu, sc)["table"]
    plant.close()
    fmu.close()
    for name in ("W_f", "A_n", "n_LC_ref", "EPR_ref", "n_LC", "EPR", "T_t4"):
        scale = np.max(np.abs(ref[name]))
        assert np.max(np.abs(got[name] - ref[name])) <= 1e-12 * scale, name
    np.testing.assert_array_equal(got["W_f_loop"], ref["W_f_loop"])
    if scenario == "limit":     # a limit regulator takes over W_f in this scenario
        assert np.any(ref["W_f_loop"] > 0)


def _drive(runner, steps, start):
    out = []
    for k in range(steps):
        runner.set({"PLA": 0.2 + 0.7 * min(1.0, (start + k) / 50.0)})
        runner.step((start + k) * 0.01, 0.01)
        out.append(runner.get(["W_f", "A_n"]))
    return out


def test_state_get_set_repeats_exactly(built):
    from eme_cosim.cosim.runner import FmuRunner

    folder, controller = built
    with FmuRunner(folder / "CTRL.fmu") as runner:
        runner.initialize({"PLA": 0.2, "W_f_start": 1.8, "A_n_start": 0.29,
                           "n_HC": controller.phys("n_HC", controller.setpoints["n_HC"][4]),
                           "n_LC": controller.phys("n_LC", controller.setpoints["n_LC"][4]),
                           "EPR": controller.phys("EPR", controller.setpoints["EPR"][4]),
                           "T_t4": 1500.0})
        _drive(runner, 20, 0)
        state = runner.get_state()
        first = _drive(runner, 30, 20)
        runner.set_state(state)
        again = _drive(runner, 30, 20)
        runner.free_state(state)
    assert first == again
    assert first[0] != first[-1]


def test_reset_returns_to_the_start_values(built):
    # fmi2Reset: the start values again, and the same run after it gives the same commands
    from eme_cosim.cosim.runner import FmuRunner

    folder, controller = built
    start = {"PLA": 0.2, "W_f_start": 1.8, "A_n_start": 0.29, "T_t4": 1500.0,
             **{n: controller.phys(n, controller.setpoints[n][4])
                for n in ("n_HC", "n_LC", "EPR")}}
    with FmuRunner(folder / "CTRL.fmu") as runner:
        defaults = runner.get(["PLA", "W_f"])
        runner.initialize(start)
        first = _drive(runner, 40, 0)
        assert first[0] != first[-1]
        runner.fmu.reset()
        assert runner.get(["PLA", "W_f"]) == defaults
        runner.initialize(start)
        assert _drive(runner, 40, 0) == first


def test_non_finite_input_refused_with_its_name(built):
    from eme_cosim.cosim.runner import FmuRunner, StepRejected

    folder, _ = built
    with FmuRunner(folder / "CTRL.fmu") as runner:
        runner.initialize({"PLA": 0.2})
        runner.set({"T_t4": math.nan})
        with pytest.raises(StepRejected) as info:
            runner.step(0.0, 0.01)
    assert any("input T_t4 = nan rejected" in m for _, m in info.value.messages)


def test_hostile_controller_name_reaches_c_inert(built, tmp_path):
    from eme_cosim.fmu.controller_build import build_controller_fmu, generate_controller_source

    _, controller = built
    data = controller.to_dict()
    data["name"] = 'x */ int evil; /* "\\\\ ??/'
    path = tmp_path / "evil.json"
    path.write_text(json.dumps(data))
    out, interface, guid = build_controller_fmu(path, tmp_path / "evil.fmu")
    from eme_cosim.control.controller_file import Controller
    source = generate_controller_source(Controller.load(path), interface, guid)
    assert "Controller x */" not in source
    assert "Controller x * / int evil; / *" in source   # kept inside the comment
    assert out.is_file()
