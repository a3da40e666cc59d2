"""``eme-cosim control design|scenarios`` and ``eme-cosim closed-loop``."""

import json
import pathlib
import shutil
import sys

import pytest

from eme_cosim.cli import main
from eme_cosim.data.locations import models_dir

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "fmu"))
from fmu_fixtures import fmu_dir, ncl_fmu  # noqa: E402,F401

pytest.importorskip("control")
MODEL = models_dir() / "control" / "ncl_wf_an_t4.json"


@pytest.fixture(scope="module")
def controller_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("ctl") / "C.json"
    assert main(["control", "design", "--model", str(MODEL), "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def eme_plant(tmp_path_factory):
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        pytest.skip("no C compiler")
    out = tmp_path_factory.mktemp("plant") / "EME.fmu"
    assert main(["export", "--model", str(MODEL), "--native", "--no-linear", "--out",
                 str(out)]) == 0
    return out


def test_design_writes_a_valid_controller_and_reports_damping(controller_file, capsys):
    from eme_cosim.control.controller_file import Controller

    c = Controller.load(controller_file)
    assert c.method == "lqi" and c.schedule == "eme"
    assert c.provenance["model_file"] == str(MODEL)
    assert c.report["all_stable_on_eme"] and c.report["min_damping"] > 0.9


def test_design_baselines_and_pi(tmp_path, capsys):
    for extra in (["--schedule", "fixed"], ["--method", "pi"]):
        out = tmp_path / "c.json"
        assert main(["control", "design", "--model", str(MODEL), "--out", str(out)] + extra) == 0
        data = json.loads(out.read_text())
        assert data[extra[0][2:]] == extra[1]
    fixed = json.loads((tmp_path / "c.json").read_text())
    assert "minimum damping" in capsys.readouterr().out
    assert fixed["report"]["all_stable_on_eme"]


def test_design_line_and_sensor_lags(tmp_path, capsys):
    out = tmp_path / "c.json"
    assert main(["control", "design", "--model", str(MODEL), "--out", str(out), "--line",
                 "open-nozzle", "--sensor-tau", "n_HC=0.02, T_t4=0.2"]) == 0
    data = json.loads(out.read_text())
    assert data["provenance"]["line"] == "open-nozzle"
    assert data["sensor_tau_s"] == {"n_HC": 0.02, "n_LC": 0.0, "EPR": 0.0, "T_t4": 0.2}
    # the open-nozzle line: A_n 0.1 -> 0.9 normalised from idle to full power
    a_n = data["setpoints"]["A_n"]
    assert a_n[0] == pytest.approx(0.1, abs=1e-12) and a_n[-1] == pytest.approx(0.9, abs=1e-12)


@pytest.mark.parametrize("bad, words", [("n_XX=0.1", "'n_XX' is not a measurement"),
                                        ("T_t4=-1", "T_t4='-1' (expected seconds in 0..10)"),
                                        ("T_t4=x", "T_t4='x'"),
                                        ("EPR=0.1,EPR=0.2", "EPR given twice")])
def test_design_bad_sensor_tau_is_one_line(tmp_path, capsys, bad, words):
    assert main(["control", "design", "--model", str(MODEL), "--out", str(tmp_path / "c.json"),
                 "--sensor-tau", bad]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and words in err[0], err
    assert not (tmp_path / "c.json").exists()


def test_design_refuses_a_model_without_t4(tmp_path, capsys):
    model = models_dir() / "identified" / "ncl_wf_an.json"
    assert main(["control", "design", "--model", str(model), "--out",
                 str(tmp_path / "c.json")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "T_t4" in err[0] and "identify --outputs EPR,T_t4" in err[0]
    assert not (tmp_path / "c.json").exists()


def test_scenarios_listed(capsys):
    assert main(["control", "scenarios"]) == 0
    text = capsys.readouterr().out
    for name in ("burst", "chop", "steps", "epr-step", "limit"):
        assert f"\n{name} " in "\n" + text


def test_closed_loop_unknown_scenario_and_bad_controller(tmp_path, controller_file, eme_plant,
                                                         capsys):
    assert main(["closed-loop", "--plant", str(eme_plant), "--controller",
                 str(controller_file), "--scenario", "nope", "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scenario is 'nope'" in err[0]
    bad = tmp_path / "bad.json"
    bad.write_text("[]")
    assert main(["closed-loop", "--plant", str(eme_plant), "--controller", str(bad),
                 "--scenario", "burst", "--out", str(tmp_path / "r")]) == 2
    assert "expected a JSON object" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_closed_loop_on_the_eme_plant_writes_the_report(tmp_path, controller_file, eme_plant,
                                                        capsys):
    out = tmp_path / "rep"
    assert main(["closed-loop", "--plant", str(eme_plant), "--controller",
                 str(controller_file), "--scenario", "burst", "--out", str(out),
                 "--quiet"]) == 0
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header == ["time", "PLA", "n_LC_ref", "EPR_ref", "n_HC", "n_LC", "EPR", "T_t4",
                      "W_f", "A_n"]
    met = json.loads((out / "metrics.json").read_text())
    assert met["scenario"] == "burst"
    assert set(met["outputs"]["n_LC"]) == {"rise_time_s", "t95_s", "overshoot_percent",
                                           "settling_time_s", "steady_error_percent",
                                           "coupling_percent"}
    assert met["outputs"]["n_LC"]["t95_s"] < 2.0
    assert met["limits"]["T_t4"]["seconds_over"] == 0.0
    assert set(met["saturation_s"]) == {"W_f", "A_n"}
    html = (out / "index.html").read_text()
    assert "data:image/png;base64," in html and "<img src=\"" not in html


@pytest.mark.slow
def test_closed_loop_burst_on_the_ncl_meets_the_targets(tmp_path, controller_file, ncl_fmu):
    out = tmp_path / "ncl"
    assert main(["closed-loop", "--plant", str(ncl_fmu.path), "--controller", str(controller_file),
                 "--scenario", "burst", "--out", str(out), "--quiet"]) == 0
    met = json.loads((out / "metrics.json").read_text())
    n_lc = met["outputs"]["n_LC"]
    assert n_lc["t95_s"] <= 2.0 and n_lc["overshoot_percent"] <= 2.0
    assert n_lc["settling_time_s"] <= 3.0 and n_lc["steady_error_percent"] <= 0.1
    assert met["limits"]["T_t4"]["seconds_over"] == 0.0
    assert met["limits"]["n_HC"]["seconds_over"] == 0.0


def test_closed_loop_argument_errors_are_one_line(tmp_path, controller_file, eme_plant, capsys):
    base = ["closed-loop", "--scenario", "burst", "--out", str(tmp_path / "r")]
    assert main(base + ["--plant", str(eme_plant), "--controller", str(controller_file),
                        "--step", "0.003"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--step is 0.003 s; expected a divisor" in err[0]
    assert main(base + ["--plant", str(eme_plant)]) == 2
    assert "either --ssp or both --plant and --controller" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
