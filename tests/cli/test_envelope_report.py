"""``eme-cosim envelope --out DIR``: the report folder end to end, the climb through the FMUs
(slow: NCL steady maps, three FMU builds and a 20-s climb), and its argument errors."""

import json
import math

import numpy as np
import pytest

from eme_cosim.cli import main
from eme_cosim.data.locations import models_dir
from eme_cosim.data.table import read_table
from eme_cosim.engine import load_turbofan
from eme_cosim.study.family import OUTPUTS, rmse_normalised

CLIMB_S = 20.0
ROW_S = 0.05          # climb_profile's row interval, the harness's communication step
#: The family's climb RMSE target (docs/envelope.md: 0.005 normalised, corrected units);
#: measured on the 20-s climb: n_HC 0.0024, n_LC 0.0019, EPR 0.0015 (0.0046, 0.0045, 0.0028
#: with alpha = W_f, A_n).
FAMILY_RMSE_MAX = 0.005
#: Correction alone is ~10x worse on the climb (measured 0.053, 0.029, 0.012).
CORRECTED_RMSE_MIN = 0.01
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _run(capsys, *argv):
    status = main(["envelope", *map(str, argv)])
    out, err = capsys.readouterr()
    return status, out, err


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """The command run twice on the same short grid and climb: through the FMUs (the
    default) and with --climb-in-process."""
    runs = {}
    for label, extra in (("fmus", []), ("in_process", ["--climb-in-process"])):
        out = tmp_path_factory.mktemp("envelope") / "rep"
        status = main(["envelope", "--out", str(out), "--h-levels", "2", "--ma-levels", "2",
                       "--levels", "3", "--climb", str(CLIMB_S), *extra])
        assert status == 0
        runs[label] = out
    return runs


@pytest.mark.slow
def test_envelope_report_folder_is_complete(report):
    out = report["fmus"]
    names = {p.name for p in out.iterdir()}
    assert names == {"envelope.png", "error_maps.png", "climb.png", "climb.csv",
                     "envelope_eme.json", ".eme-cosim-output"}
    for png in ("envelope.png", "error_maps.png", "climb.png"):
        data = (out / png).read_bytes()
        assert data[:8] == PNG_MAGIC and len(data) > 20000, png
    doc = json.loads((out / "envelope_eme.json").read_text())
    assert doc["grid"] == {"h_levels": 2, "ma_levels": 2, "input_levels": 3}
    assert len(doc["conditions"]) == 4 and doc["seconds"] > 0
    for key in ("corrected_sls", "family"):
        assert doc["worst_steady"][key] == max(r[key]["max"] for r in doc["conditions"])
    # the family beats correction alone at every condition away from SLS
    for row in doc["conditions"]:
        if row["flight_condition"]["H"] > 0:
            assert row["family"]["max"] < row["corrected_sls"]["max"]
    # climb.csv: every row of the climb, the inputs and each model's outputs, all finite
    climb = read_table(out / "climb.csv")
    assert climb.n_rows == round(CLIMB_S / ROW_S) + 1
    assert climb["time"][-1] == pytest.approx(CLIMB_S)
    want = ["time", "W_f", "A_n", "H", "Ma", "dT_ISA"] + [
        f"{n}_{m}" for n in OUTPUTS for m in ("ncl", "family", "corrected_sls")]
    assert list(climb) == want
    assert all(np.all(np.isfinite(climb[c])) for c in climb)
    assert climb["H"][-1] == pytest.approx(10000.0) and climb["Ma"][-1] == pytest.approx(0.8)


@pytest.mark.slow
def test_envelope_report_climb_metrics(report):
    """The numbers docs/envelope.md promises: the harness, its step and each FMU's wall time
    and real-time factor; the climb RMSE per output, within the stated bounds and equal to
    the RMSE recomputed from climb.csv; the in-process climb gives the same RMSEs."""
    doc = json.loads((report["fmus"] / "envelope_eme.json").read_text())
    climb = doc["climb"]
    assert climb["duration_s"] == CLIMB_S
    fmus = climb["fmus"]
    assert fmus["harness"] == "eme_cosim.cosim.api.validate" and fmus["step_s"] == ROW_S
    assert fmus["reference"] == "NCL" and fmus["candidates"] == ["family", "corrected"]
    assert set(fmus["runs"]) == {"NCL", "family", "corrected"}
    for name, run in fmus["runs"].items():
        assert run["wall_s"] > 0 and math.isfinite(run["realtime_factor"]), name
        assert run["realtime_factor"] == pytest.approx(CLIMB_S / run["wall_s"], rel=1e-9)
    rmse = climb["rmse"]
    for n in OUTPUTS:
        assert rmse["family"][n] < FAMILY_RMSE_MAX, n
        assert rmse["corrected_sls"][n] > CORRECTED_RMSE_MIN, n
    for model in ("family", "corrected_sls"):
        assert rmse[model]["max"] == max(rmse[model][n] for n in OUTPUTS)
    table = read_table(report["fmus"] / "climb.csv")
    ncl = {n: table[f"{n}_ncl"] for n in OUTPUTS}
    for model in ("family", "corrected_sls"):
        again = rmse_normalised(load_turbofan(), table,
                                {n: table[f"{n}_{model}"] for n in OUTPUTS}, ncl)
        for n in OUTPUTS:
            assert again[n] == pytest.approx(rmse[model][n], rel=1e-9), (model, n)
    # in process: no FMU record, the same RMSEs (the NCL FMU reads the flight condition as
    # ncl_climb does, issue 11; the EME FMUs equal their models' simulate to 1e-12)
    other = json.loads((report["in_process"] / "envelope_eme.json").read_text())["climb"]
    assert other["fmus"] is None
    for model in ("family", "corrected_sls"):
        for n in OUTPUTS:
            assert other["rmse"][model][n] == pytest.approx(rmse[model][n], rel=1e-9)


def test_envelope_report_refuses_a_physical_model_as_corrected(tmp_path, capsys):
    status, _, err = _run(capsys, "--out", tmp_path / "r", "--corrected",
                          models_dir() / "identified" / "ncl_wf_an.json")
    assert status == 2 and "expected a model in corrected variables" in err
    assert err.count("\n") == 1 and not (tmp_path / "r").exists()


@pytest.mark.parametrize("argv, words", [
    (["--climb", "5"], ["--climb", "'5'", "10..3600 s"]),
    (["--climb", "nan"], ["--climb", "'nan'"]),
    (["--levels", "0"], ["--levels", "'0'", "2..100"]),
    (["--h-levels", "99"], ["--h-levels", "'99'", "2..20"]),
    (["--family", str(models_dir() / "envelope" / "ncl_nhc_an_corrected.json")], ["--family",
                                                                 "envelope family file"]),
    (["--corrected", "no_such_model.json"], ["no_such_model.json"]),
    (["--bogus", "1"], ["unrecognized arguments: --bogus"]),
])
def test_envelope_bad_arguments_exit_2_with_one_line(tmp_path, capsys, argv, words):
    out = tmp_path / "r"
    status, stdout, err = _run(capsys, "--out", out, *argv)
    assert status == 2 and stdout == "" and err.count("\n") == 1, err
    assert all(w in err for w in words), err
    assert not out.exists()


def test_envelope_refuses_a_foreign_out_folder(tmp_path, capsys):
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    status, _, err = _run(capsys, "--out", foreign, "--quiet")
    assert status == 2 and err.count("\n") == 1 and "not written by eme-cosim" in err
    assert [p.name for p in foreign.iterdir()] == ["notes.txt"]
