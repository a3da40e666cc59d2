"""CLI commands identify, simulate, linearize, metrics, show, and their error paths."""

import json
import pathlib

import numpy as np
import pytest

from eme_cosim.cli import main
from eme_cosim.data.paths import normalised_path
from eme_cosim.data.table import Table, read_table, write_table
from eme_cosim.eme.model import EMEModel
from eme_cosim.fmu import native_sim

PRESETS = pathlib.Path(__file__).resolve().parents[2] / "models" / "presets"
NHC = str(PRESETS / "paper_nhc_an.json")
WF = str(PRESETS / "paper_wf_an.json")


def _path_csv(tmp_path, name="path1", dt=0.05):
    t, wf, an = normalised_path(name, dt_s=dt)
    path = tmp_path / f"{name}.csv"
    write_table(path, Table(time=t, W_f=wf, A_n=an))
    return path


def _run(capsys, *argv):
    status = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.fixture(scope="module")
def plant_files(tmp_path_factory):
    """Steady and dynamic CSVs of the alpha = W_f, A_n preset (an extra column included)."""
    tmp = tmp_path_factory.mktemp("plant")
    plant = EMEModel.load(WF)
    alphas = [[i / 9, j / 9] for i in range(10) for j in range(10)]
    steady = Table((v, np.array([plant.equilibrium(a)[v] for a in alphas]))
                   for v in plant.variables)
    steady["extra"] = np.zeros(len(alphas))
    write_table(tmp / "steady.csv", steady)
    t, wf, an = normalised_path("path12", dt_s=0.02)
    write_table(tmp / "dyn.csv", plant.simulate(Table(time=t, W_f=wf, A_n=an), dt_max_s=0.005))
    return plant, tmp / "steady.csv", tmp / "dyn.csv"


def test_identify_writes_a_model_with_provenance(tmp_path, capsys, plant_files):
    plant, steady, dyn = plant_files
    out = tmp_path / "m.json"
    status, text, _ = _run(capsys, "identify", "--steady", steady, "--dynamic", dyn,
                           "--alpha", "W_f,A_n", "--scaling", "none", "--out", out)
    assert status == 0
    assert "identified m" in text and "stable" in text
    model = EMEModel.load(out)
    assert model.alpha == ("W_f", "A_n")
    for name, value in plant.dynamic_coefficients.items():
        assert abs(model.dynamic_coefficients[name] - value) < 1e-3
    prov = model.provenance
    assert len(prov["steady"]["sha256"]) == 64 and prov["dynamic"][0]["file"] == str(dyn)
    assert prov["tool"].startswith("eme-cosim ")


def test_identify_error_paths_are_one_line(tmp_path, capsys, plant_files):
    _, steady, dyn = plant_files
    out = tmp_path / "m.json"
    status, _, err = _run(capsys, "identify", "--steady", steady, "--dynamic", dyn,
                          "--alpha", "EPR,A_n", "--out", out)
    assert status == 2 and "EPR are neither states nor inputs" in err
    assert err.count("\n") == 1
    bad = tmp_path / "bad.csv"
    write_table(bad, Table(W_f=np.zeros(3), A_n=np.zeros(3)))
    status, _, err = _run(capsys, "identify", "--steady", bad, "--dynamic", dyn,
                          "--alpha", "W_f,A_n", "--out", out)
    assert status == 2 and "missing column(s) n_HC, n_LC, EPR" in err
    assert not out.exists()


def test_simulate_writes_the_contract_columns(tmp_path, capsys):
    inp = _path_csv(tmp_path)
    out = tmp_path / "r.csv"
    status, _, _ = _run(capsys, "simulate", "--model", NHC, "--input", inp, "--out", out)
    assert status == 0
    result = read_table(out)
    assert list(result) == ["time", "W_f", "A_n", "n_HC", "n_LC", "EPR"]
    assert result.n_rows == read_table(inp).n_rows
    direct = native_sim.simulate(EMEModel.load(NHC), read_table(inp))   # the CLI default: auto
    np.testing.assert_array_equal(result["EPR"], direct["EPR"])


def test_simulate_bad_model_file(tmp_path, capsys):
    bad = tmp_path / "m.json"
    bad.write_text(json.dumps({"format": "eme-cosim-model"}))
    status, _, err = _run(capsys, "simulate", "--model", bad, "--input",
                          _path_csv(tmp_path), "--out", tmp_path / "r.csv")
    assert status == 2 and "format_version" in err


def test_linearize_default_grid_and_points(tmp_path, capsys):
    out = tmp_path / "l.json"
    assert _run(capsys, "linearize", "--model", WF, "--out", out)[0] == 0
    data = json.loads(out.read_text())
    assert data["units"] == "normalised" and len(data["points"]) == 100
    point = data["points"][0]
    assert np.array(point["A"]).shape == (2, 2) and np.array(point["C"]).shape == (3, 2)
    assert all(re < 0 for re, _ in point["eigenvalues"])
    at = tmp_path / "at.csv"
    write_table(at, Table(W_f=np.array([0.3, 0.6]), A_n=np.array([0.2, 0.9])))
    assert _run(capsys, "linearize", "--model", NHC, "--at", at, "--out", out)[0] == 0
    points = json.loads(out.read_text())["points"]
    model = EMEModel.load(NHC)
    assert points[1]["alpha"][1] == 0.9
    assert abs(model.equilibrium(points[1]["alpha"])["W_f"] - 0.6) < 1e-10


def test_linearize_bad_points_file(tmp_path, capsys):
    at = tmp_path / "at.csv"
    write_table(at, Table(EPR=np.array([0.3])))
    status, _, err = _run(capsys, "linearize", "--model", WF, "--at", at,
                          "--out", tmp_path / "l.json")
    assert status == 2 and "needs the scheduling columns W_f, A_n" in err


def test_metrics_against_the_library(tmp_path, capsys):
    inp = _path_csv(tmp_path)
    r1, r2 = tmp_path / "a.csv", tmp_path / "b.csv"
    main(["simulate", "--model", NHC, "--input", str(inp), "--out", str(r1)])
    main(["simulate", "--model", WF, "--input", str(inp), "--out", str(r2)])
    out = tmp_path / "x.json"
    assert _run(capsys, "metrics", "--reference", r1, "--candidate", r2, "--model", WF,
                "--out", out)[0] == 0
    data = json.loads(out.read_text())
    a, b = read_table(r1), read_table(r2)
    epr = data["outputs"]["EPR"]
    assert epr["sse"] == pytest.approx(float(np.sum((a["EPR"] - b["EPR"]) ** 2)), rel=1e-12)
    assert len(epr["plateau_errors"]) == 9
    assert set(data["outputs"]) == {"n_HC", "n_LC", "EPR"}


def test_metrics_without_common_time(tmp_path, capsys):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    write_table(a, Table(time=np.array([0.0, 1.0]), EPR=np.array([1.0, 2.0])))
    write_table(b, Table(time=np.array([0.5, 1.5]), EPR=np.array([1.0, 2.0])))
    status, _, err = _run(capsys, "metrics", "--reference", a, "--candidate", b,
                          "--out", tmp_path / "x.json")
    assert status == 2 and "no time in common" in err


def test_show_prints_the_paper_tables(capsys):
    status, text, _ = _run(capsys, "show", NHC)
    assert status == 0
    assert "k_l31     1.1385" in text and "k_b33     1.3592" in text
    assert "The coefficients of the EME (alpha = [n_HC, A_n]) model" in text


def test_identify_options_cv_order_and_enforce_stability(tmp_path, capsys, plant_files):
    _, steady, dyn = plant_files
    out = tmp_path / "m.json"
    status, text, _ = _run(capsys, "identify", "--steady", steady, "--dynamic", dyn,
                           "--alpha", "W_f,A_n", "--scaling", "none", "--out", out,
                           "--cv-order", "--enforce-stability", "--derivative-window", "11",
                           "--derivative-degree", "3", "--name", "opt")
    assert status == 0
    model = EMEModel.load(out)
    assert model.em_order == 4                       # the plant's true order
    assert model.name == "opt"
    assert model.provenance["settings"]["derivatives"]["window"] == 11
    assert model.fit["dynamics"]["enforce_stability"]["violations_before"] == 0


# --- issue 15: outputs never destroy inputs, never hold invalid JSON ------------------------
def _response(path, epr, time=None):
    epr = np.asarray(epr, dtype=float)
    time = np.arange(epr.size, dtype=float) if time is None else time
    write_table(path, Table(time=time, W_f=np.full(epr.size, 1.0), A_n=np.full(epr.size, 0.2),
                            EPR=epr))
    return path


@pytest.mark.parametrize("ref, cand", [
    ([3.0, 3.0, 3.0], [3.0, 3.1, 3.0]),          # constant reference: R² undefined
    ([3.0], [3.5]),                               # one row
    ([3.0, 3.0], [3.0, 3.0]),                     # two equal rows, exact match
    ([1e308, -1e308, 1e308], [3.0, 3.1, 3.0]),    # SSE beyond float64
], ids=["constant", "one-row", "two-rows", "1e308"])
def test_metrics_writes_standard_json_with_null_and_a_reason(tmp_path, capsys, ref, cand):
    from eme_cosim.eme import metrics

    a = _response(tmp_path / "a.csv", ref)
    b = _response(tmp_path / "b.csv", cand)
    out = tmp_path / "x.json"
    out.write_text('{"previous": true}\n')
    status, _, err = _run(capsys, "metrics", "--reference", a, "--candidate", b, "--out", out)
    assert status == 0, err
    # standard JSON: Python's parser with the non-standard tokens refused
    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token}")
    epr = json.loads(out.read_text(), parse_constant=refuse)["outputs"]["EPR"]
    for key in metrics.METRICS:
        assert epr[key] is None or np.isfinite(epr[key])
    assert set(epr["undefined"]) == {k for k in metrics.METRICS if epr[k] is None}
    if len(set(ref)) == 1:
        assert epr["r2"] is None and epr["undefined"]["r2"] == metrics.CONSTANT_REFERENCE
    else:
        assert epr["sse"] is None and epr["undefined"]["sse"] == metrics.OUT_OF_RANGE
        assert np.isfinite(epr["r2"])


def test_a_failing_metrics_run_leaves_the_existing_output(tmp_path, capsys):
    a = _response(tmp_path / "a.csv", [1.0, 2.0])
    b = _response(tmp_path / "b.csv", [1.0, 2.0], time=np.array([0.5, 1.5]))
    out = tmp_path / "x.json"
    out.write_text('{"previous": true}\n')
    assert _run(capsys, "metrics", "--reference", a, "--candidate", b, "--out", out)[0] == 2
    assert out.read_text() == '{"previous": true}\n'
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "b.csv", "x.json"]


@pytest.mark.parametrize("command", ["simulate", "identify", "metrics", "linearize"])
def test_an_output_equal_to_an_input_is_refused(tmp_path, capsys, plant_files, command):
    _, steady, dyn = plant_files
    model = tmp_path / "m.json"
    model.write_bytes(pathlib.Path(WF).read_bytes())
    inp = _path_csv(tmp_path)
    argv, victim = {
        "simulate": (["simulate", "--model", model, "--input", inp, "--out", model], model),
        "identify": (["identify", "--steady", steady, "--dynamic", dyn, "--alpha", "W_f,A_n",
                      "--out", steady], steady),
        "metrics": (["metrics", "--reference", inp, "--candidate", inp, "--out", inp], inp),
        "linearize": (["linearize", "--model", model, "--out", model], model),
    }[command]
    before = victim.read_bytes()
    status, _, err = _run(capsys, *argv)
    assert status == 2 and err.count("\n") == 1 and "is the input" in err
    assert victim.read_bytes() == before


def test_linearize_of_a_model_with_huge_coefficients_refuses_non_finite_json(tmp_path, capsys):
    data = json.loads(pathlib.Path(NHC).read_text())
    for coefficients in data["em_coefficients"].values():
        for name in coefficients:
            if name.endswith("22"):
                coefficients[name] = 1e308
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    out = tmp_path / "l.json"
    status, _, err = _run(capsys, "linearize", "--model", bad, "--out", out)
    # before issue 15: a LinAlgError traceback (or Infinity/NaN tokens in the file)
    assert status == 2 and err.count("\n") == 1 and "is not finite" in err
    assert "RuntimeWarning" not in err and not out.exists()


def test_identify_degree_must_fit_the_window_and_is_recorded_as_used(tmp_path, capsys,
                                                                     plant_files):
    _, steady, dyn = plant_files
    out = tmp_path / "m.json"
    status, _, err = _run(capsys, "identify", "--steady", steady, "--dynamic", dyn, "--alpha",
                          "W_f,A_n", "--derivative-window", "5", "--derivative-degree", "5",
                          "--out", out)
    assert status == 2 and "--derivative-degree is 5; expected at most" in err
    assert not out.exists()
    status, _, _ = _run(capsys, "identify", "--steady", steady, "--dynamic", dyn, "--alpha",
                        "W_f,A_n", "--scaling", "none", "--derivative-window", "7",
                        "--derivative-degree", "5", "--out", out)
    assert status == 0
    assert EMEModel.load(out).provenance["settings"]["derivatives"]["degree"] == 5


def test_identify_with_one_scheduling_variable_is_not_a_traceback(tmp_path, capsys,
                                                                  plant_files):
    _, steady, dyn = plant_files
    out = tmp_path / "m.json"
    status, _, err = _run(capsys, "identify", "--steady", steady, "--dynamic", dyn, "--alpha",
                          "W_f", "--inputs", "W_f", "--scaling", "none", "--out", out)
    # before issue 15: scipy's "Need at least 2-D data" from the stability survey
    assert status == 0, err
    assert EMEModel.load(out).alpha == ("W_f",)


def test_concurrent_simulations_to_one_file_never_splice(tmp_path):
    import subprocess
    import sys

    inp = _path_csv(tmp_path, "path12", dt=0.01)
    solo = {}
    for name, model in (("nhc", NHC), ("wf", WF)):
        solo[name] = tmp_path / f"{name}.csv"
        assert main(["simulate", "--model", model, "--input", str(inp), "--out",
                     str(solo[name]), "--backend", "python"]) == 0
    out = tmp_path / "shared.csv"
    for _ in range(3):
        procs = [subprocess.Popen([sys.executable, "-m", "eme_cosim", "simulate", "--model",
                                   model, "--input", str(inp), "--out", str(out),
                                   "--backend", "python"])
                 for model in (NHC, WF)]
        assert [p.wait(timeout=300) for p in procs] == [0, 0]
        assert out.read_bytes() in (solo["nhc"].read_bytes(), solo["wf"].read_bytes())
    assert not list(tmp_path.glob(".*.part"))
