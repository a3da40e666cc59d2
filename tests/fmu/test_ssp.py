"""SSP archives of the closed loop: schema-valid, read back, the same run in two importers."""

import json
import shutil
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest

from eme_cosim.data.locations import models_dir

pytest.importorskip("control")
pytest.importorskip("lxml")
if shutil.which("cc") is None and shutil.which("gcc") is None:
    pytest.skip("no C compiler", allow_module_level=True)

MODEL = models_dir() / "control" / "ncl_wf_an_t4.json"


@pytest.fixture(scope="module")
def loop(tmp_path_factory):
    from eme_cosim.cli import main

    folder = tmp_path_factory.mktemp("ssp")
    assert main(["control", "design", "--model", str(MODEL), "--out",
                 str(folder / "C.json")]) == 0
    assert main(["control", "export", "--controller", str(folder / "C.json"), "--out",
                 str(folder / "CTRL.fmu")]) == 0
    assert main(["export", "--model", str(MODEL), "--native", "--no-linear", "--out",
                 str(folder / "EME.fmu")]) == 0
    assert main(["ssp", "--plant", str(folder / "EME.fmu"), "--controller",
                 str(folder / "CTRL.fmu"), "--out", str(folder / "loop.ssp")]) == 0
    return folder


def test_ssd_validates_against_the_ssp_schema_and_a_broken_one_does_not(loop):
    from eme_cosim.fmu.ssp import validate_ssd

    text = zipfile.ZipFile(loop / "loop.ssp").read("SystemStructure.ssd").decode()
    assert validate_ssd(text) == []
    assert 'version="1.0"' in text and 'unit="rpm"' in text and "baseStepSize=\"0.01\"" in text
    broken = text.replace('kind="output"', 'kind="sideways"', 1)
    assert any("sideways" in p for p in validate_ssd(broken))
    names = zipfile.ZipFile(loop / "loop.ssp").namelist()
    assert {"resources/plant.fmu", "resources/controller.fmu"} <= set(names)


def test_read_ssp_refuses_rewired_archives(loop, tmp_path):
    from eme_cosim.errors import InputDataError
    from eme_cosim.fmu.ssp import read_ssp

    parts = read_ssp(loop / "loop.ssp", tmp_path / "ok")
    assert parts["step_s"] == 0.01 and parts["plant"].is_file()
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(loop / "loop.ssp") as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.namelist():
            data = src.read(item)
            if item == "SystemStructure.ssd":
                data = data.replace(b'startConnector="T_t4"', b'startConnector="n_HC"')
            dst.writestr(item, data)
    with pytest.raises(InputDataError, match="connections differ"):
        read_ssp(bad, tmp_path / "bad")


def test_closed_loop_from_the_ssp_equals_the_fmus(loop, tmp_path):
    from eme_cosim.cli import main

    assert main(["closed-loop", "--ssp", str(loop / "loop.ssp"), "--scenario", "epr-step",
                 "--out", str(tmp_path / "a"), "--quiet"]) == 0
    assert main(["closed-loop", "--plant", str(loop / "EME.fmu"), "--controller",
                 str(loop / "CTRL.fmu"), "--scenario", "epr-step", "--out",
                 str(tmp_path / "b"), "--quiet"]) == 0
    a = (tmp_path / "a" / "timeseries.csv").read_text()
    assert a == (tmp_path / "b" / "timeseries.csv").read_text()
    assert json.loads((tmp_path / "a" / "metrics.json").read_text())["ssp"] == "loop.ssp"


@pytest.mark.parametrize("scenario", ["burst", "limit"])
def test_libcosim_runs_the_same_ssp_as_fmpy(loop, scenario):
    """libcosim's fixed-step master is Jacobi (outputs read before the new inputs are set):
    with the same order, fmpy and libcosim agree to round-off."""
    pytest.importorskip("libcosimpy")
    from eme_cosim.control.controller_file import Controller
    from eme_cosim.control.scenarios import Scenario
    from eme_cosim.cosim.closed_loop import (FmuController, FmuPlant, run_closed_loop,
                                             run_closed_loop_libcosim)

    sc = Scenario(scenario)
    plant, ctrl = FmuPlant(loop / "EME.fmu"), FmuController(loop / "CTRL.fmu")
    ref = run_closed_loop(plant, ctrl, sc, order="jacobi")["table"]
    plant.close()
    ctrl.close()
    start = {n: ref[n][0] for n in ("W_f", "A_n", "n_HC", "n_LC", "EPR", "T_t4")}
    got = run_closed_loop_libcosim(loop / "loop.ssp", sc, start)
    c = Controller.load(loop / "C.json")
    for name in ("n_HC", "n_LC", "EPR", "T_t4", "W_f", "A_n"):
        span = c.scaling[name][1] - c.scaling[name][0]
        assert np.max(np.abs(got[name] - ref[name])) / span < 1e-12, name
    np.testing.assert_array_equal(got["W_f_loop"], ref["W_f_loop"])
    assert np.ptp(ref["n_LC"]) > 0.1 * (c.scaling["n_LC"][1] - c.scaling["n_LC"][0])


#: The NCL plant in libcosim vs fmpy (same Jacobi order): the NCL's steady initialisation is
#: solved to its solver tolerance from different call histories (fmpy's initial Newton loop
#: evaluates many inputs in initialization mode), measured 3e-9 of the ranges on burst.
NCL_IMPORTER_TOL = 1e-7


@pytest.mark.slow
def test_libcosim_runs_the_ssp_with_the_ncl_plant(loop, ncl_fmu, tmp_path):
    ncl_path = ncl_fmu.path
    """In a child process: issue 14 saw the pythonfmu NCL FMU crash some C hosts at exit."""
    pytest.importorskip("libcosimpy")
    from eme_cosim.cli import main

    ssp = tmp_path / "ncl_loop.ssp"
    assert main(["ssp", "--plant", str(ncl_path), "--controller", str(loop / "CTRL.fmu"),
                 "--out", str(ssp)]) == 0
    script = textwrap.dedent(f"""
        import json, numpy as np
        from eme_cosim.control.controller_file import Controller
        from eme_cosim.control.scenarios import Scenario
        from eme_cosim.cosim.closed_loop import (FmuController, FmuPlant, run_closed_loop,
                                                 run_closed_loop_libcosim)
        sc = Scenario("burst")
        plant, ctrl = FmuPlant({str(ncl_path)!r}), FmuController({str(loop / "CTRL.fmu")!r})
        ref = run_closed_loop(plant, ctrl, sc, order="jacobi")["table"]
        plant.close(); ctrl.close()
        start = {{n: ref[n][0] for n in ("W_f", "A_n", "n_HC", "n_LC", "EPR", "T_t4")}}
        got = run_closed_loop_libcosim({str(ssp)!r}, sc, start)
        c = Controller.load({str(loop / "C.json")!r})
        diff = {{n: float(np.max(np.abs(got[n] - ref[n])) / np.ptp(c.scaling[n]))
                 for n in ("n_HC", "n_LC", "EPR", "T_t4", "W_f", "A_n")}}
        print(json.dumps({{"diff": diff, "loops_equal": bool(np.array_equal(
            got["W_f_loop"], ref["W_f_loop"])), "moved": float(np.ptp(ref["n_LC"])
            / np.ptp(c.scaling["n_LC"]))}}))
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert max(result["diff"].values()) < NCL_IMPORTER_TOL, result
    assert result["loops_equal"] and result["moved"] > 0.1
