"""The native controller FMU: fmpy-valid, equal to the Python reference law, state get/set."""

import json
import math
import shutil
import subprocess
import zipfile

import numpy as np
import pytest

from eme_cosim.data.locations import models_dir
from fmu_fixtures import fmpy_compile_sources_only  # tests/fmu is on sys.path (conftest)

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


@pytest.fixture(scope="module")
def built_with_sensors(built):
    """The same design with first-order sensor lags (typical values, design.SENSOR_TAU_S)."""
    from eme_cosim.control.controller_file import Controller
    from eme_cosim.fmu.controller_build import build_controller_fmu

    folder, controller = built
    data = controller.to_dict()
    data["sensor_tau_s"] = {"n_HC": 0.02, "n_LC": 0.02, "EPR": 0.02, "T_t4": 0.2}
    with_lags = Controller(data)
    with_lags.save(folder / "C_sensors.json")
    build_controller_fmu(folder / "C_sensors.json", folder / "CTRL_sensors.fmu")
    return folder, with_lags


def test_fmu_is_valid_and_carries_its_sources(built):
    from eme_cosim.fmu.pythonfmu_build import validate

    folder, _ = built
    assert validate(folder / "CTRL.fmu") == []
    names = zipfile.ZipFile(folder / "CTRL.fmu").namelist()
    for name in ("sources/controller.c", "sources/fmi2_cosim.c", "sources/eme_model.h",
                 "resources/controller.json"):
        assert name in names


def _law_and_fmu_tables(folder, controller, fmu_name, scenario):
    """The closed loop on the EME plant with the reference law, then with the FMU."""
    from eme_cosim.control.scenarios import Scenario
    from eme_cosim.cosim.closed_loop import (FmuController, FmuPlant, LawController,
                                             run_closed_loop)

    sc = Scenario(scenario)
    plant = FmuPlant(folder / "EME.fmu")
    ref = run_closed_loop(plant, LawController(controller, 0.01), sc)["table"]
    plant.close()
    plant, fmu = FmuPlant(folder / "EME.fmu"), FmuController(folder / fmu_name)
    got = run_closed_loop(plant, fmu, sc)["table"]
    plant.close()
    fmu.close()
    for name in ("W_f", "A_n", "n_LC_ref", "EPR_ref", "n_LC", "EPR", "T_t4"):
        scale = np.max(np.abs(ref[name]))
        assert np.max(np.abs(got[name] - ref[name])) <= 1e-12 * scale, name
    np.testing.assert_array_equal(got["W_f_loop"], ref["W_f_loop"])
    return ref


@pytest.mark.parametrize("scenario", ["burst", "limit", "epr-step"])
def test_fmu_equals_the_reference_law_in_closed_loop(built, scenario):
    ref = _law_and_fmu_tables(*built, "CTRL.fmu", scenario)
    if scenario == "limit":     # a limit regulator takes over W_f in this scenario
        assert np.any(ref["W_f_loop"] > 0)


def test_fmu_with_sensor_lags_equals_the_reference_law(built_with_sensors):
    _law_and_fmu_tables(*built_with_sensors, "CTRL_sensors.fmu", "burst")


def test_fmu_equals_the_law_with_non_uniform_steps(built_with_sensors):
    """An importer whose communication steps vary (here by up to +-40 %, and by round-off of
    t_k + h) gets from the FMU what the law gives with the same steps (each call's h, one
    rule): every lag coefficient and the rate limit follow the step of the call."""
    from eme_cosim.control.law import ControlLaw
    from eme_cosim.cosim.runner import FmuRunner

    folder, controller = built_with_sensors
    sp = {n: controller.phys(n, controller.setpoints[n][4]) for n in ("n_HC", "n_LC", "EPR")}
    start = {"PLA": 0.2, "EPR_offset": 0.0, "T_t4": 1500.0, **sp}
    law = ControlLaw(controller, 0.01)
    law.initialise(start, 1.8, 0.29)
    rng = np.random.default_rng(7)
    # steps around 0.01 s: random ones, and the round-off an importer's t_k + h - t_k gives
    steps = list(0.01 * (1.0 + 0.4 * rng.uniform(-1.0, 1.0, 60)))
    t = 0.0
    for _ in range(40):
        steps.append((t + 0.01) - t)
        t += 0.01
    t = 0.0
    got, ref = [], []
    with FmuRunner(folder / "CTRL_sensors.fmu") as runner:
        runner.initialize({**start, "W_f_start": 1.8, "A_n_start": 0.29})
        for k, h in enumerate(steps):
            inputs = {**start, "PLA": 0.2 + 0.7 * min(1.0, k / 30.0),
                      "n_LC": sp["n_LC"] * (1.0 + 0.01 * math.sin(0.3 * k)),
                      "T_t4": 1500.0 + 20.0 * math.cos(0.2 * k)}
            runner.set(inputs)
            runner.step(t, h)
            t += h
            got.append(runner.get(["W_f", "A_n"]))
            out = law.step(inputs, h)
            ref.append([out["W_f"], out["A_n"]])
    got, ref = np.array(got), np.array(ref)
    assert np.ptp(ref[:, 0]) > 0.1 and np.ptp(ref[:, 1]) > 1e-3     # the commands move
    np.testing.assert_allclose(got, ref, rtol=0.0, atol=1e-12 * np.max(np.abs(ref)))


def test_inputs_declare_the_range_the_law_accepts(built):
    from fmpy import read_model_description

    from eme_cosim.eme.domain import DOMAIN_MARGIN

    folder, controller = built
    md = read_model_description(str(folder / "CTRL.fmu"))
    var = {v.name: v for v in md.modelVariables if v.causality == "input"}
    assert (float(var["PLA"].min), float(var["PLA"].max)) == (0.0, 1.0)
    for name in ("n_HC", "n_LC", "EPR", "T_t4"):
        low, high = controller.scaling[name]
        pad = DOMAIN_MARGIN * (high - low)
        assert float(var[name].min) == pytest.approx(low - pad, rel=1e-15)
        assert float(var[name].max) == pytest.approx(high + pad, rel=1e-15)
        assert float(var[name].min) <= float(var[name].start) <= float(var[name].max)
    span = controller.scaling["EPR"][1] - controller.scaling["EPR"][0]
    assert float(var["EPR_offset"].min) == pytest.approx(-span, rel=1e-15)


def _host_without_libm(tmp_path):
    """A C host that links neither libm nor anything but libdl: dlopen(RTLD_NOW) of a path."""
    source = tmp_path / "host.c"
    source.write_text('#include <dlfcn.h>\n#include <stdio.h>\nint main(int c, char **v) {'
                      ' void *h = dlopen(v[1], RTLD_NOW); if (!h) { printf("%s\\n", '
                      'dlerror()); return 1; } return 0; }\n')
    cc = shutil.which("cc") or shutil.which("gcc")
    subprocess.run([cc, str(source), "-o", str(tmp_path / "host"), "-ldl"], check=True)
    return tmp_path / "host"


def _library(fmu, folder):
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(folder)
    return next((folder / "binaries" / "linux64").glob("*.so"))


def test_library_loads_in_a_host_without_libm(built, tmp_path):
    """The defect: the library called libm's exp(); fmpy compile (CMake, no -lm) then gave a
    library with an unresolved exp that such a host cannot load."""
    folder, _ = built
    host = _host_without_libm(tmp_path)
    lib = _library(folder / "CTRL.fmu", tmp_path / "x")
    proc = subprocess.run([str(host), str(lib)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stdout


@pytest.mark.slow
def test_fmpy_compile_rebuilds_a_loadable_equal_controller(built, tmp_path):
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed: fmpy compile cannot run")
    from eme_cosim.control.scenarios import Scenario
    from eme_cosim.cosim.closed_loop import FmuController, FmuPlant, run_closed_loop

    folder, _ = built
    stripped = fmpy_compile_sources_only(folder / "CTRL.fmu", tmp_path / "sources_only.fmu")
    host = _host_without_libm(tmp_path)
    lib = _library(stripped, tmp_path / "rebuilt")
    check = subprocess.run([str(host), str(lib)], capture_output=True, text=True)
    assert check.returncode == 0, check.stdout
    tables = []
    for fmu in (folder / "CTRL.fmu", stripped):
        plant, ctrl = FmuPlant(folder / "EME.fmu"), FmuController(fmu)
        tables.append(run_closed_loop(plant, ctrl, Scenario("limit"))["table"])
        plant.close()
        ctrl.close()
    for name in ("W_f", "A_n", "W_f_loop"):
        np.testing.assert_array_equal(tables[0][name], tables[1][name])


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
