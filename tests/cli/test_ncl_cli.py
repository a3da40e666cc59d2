"""``eme-cosim ncl steady|simulate|linearize``: outputs and error paths (exit 2, one line)."""

import json
import subprocess
import sys

import numpy as np
import pytest

from eme_cosim.cli import main
from eme_cosim.data.table import read_table, write_table


def _run(argv, capsys):
    status = main(argv)
    out = capsys.readouterr()
    return status, out.out, out.err


def test_steady_grid(tmp_path, capsys):
    out = tmp_path / "s.csv"
    status, _, err = _run(["ncl", "steady", "--out", str(out), "--wf-levels", "3",
                           "--an-levels", "2"], capsys)
    assert status == 0 and err == ""
    t = read_table(out)
    assert list(t) == ["W_f", "A_n", "n_HC", "n_LC", "EPR", "PR_C", "T_t4", "F_n", "SM_fan",
                       "SM_HPC", "H", "Ma", "dT_ISA"]
    assert t.n_rows == 6
    assert set(t["H"]) == set(t["Ma"]) == set(t["dT_ISA"]) == {0.0}      # SLS by default
    assert np.allclose(t["W_f"], np.repeat([1.5906, 1.9983, 2.406], 2))
    assert np.allclose(t["A_n"], np.tile([0.2577, 0.3144], 3))
    assert np.all(np.diff(t["EPR"].reshape(3, 2), axis=1) < 0)


def test_simulate(tmp_path, capsys):
    inp = tmp_path / "in.csv"
    time = np.arange(0, 51) * 0.01
    write_table(inp, {"time": time, "W_f": np.where(time < 0.2, 1.8, 2.2),
                      "A_n": np.full(time.size, 0.29)})
    out = tmp_path / "r.csv"
    status, _, err = _run(["ncl", "simulate", "--input", str(inp), "--out", str(out),
                           "--quiet"], capsys)
    assert status == 0 and err == ""
    t = read_table(out)
    assert list(t) == ["time", "W_f", "A_n", "n_HC", "n_LC", "EPR", "PR_C", "T_t4", "F_n",
                       "SM_fan", "SM_HPC", "H", "Ma", "dT_ISA"]
    assert np.array_equal(t["time"], time)
    assert t["n_HC"][-1] > t["n_HC"][0]
    lin_out = tmp_path / "r2.csv"
    _run(["ncl", "simulate", "--input", str(inp), "--out", str(lin_out), "--interp", "linear",
          "--dt", "0.005", "--quiet"], capsys)
    assert read_table(lin_out).n_rows == time.size


def test_linearize(tmp_path, capsys):
    at = tmp_path / "at.csv"
    write_table(at, {"W_f": [1.8, 2.2], "A_n": [0.27, 0.30]})
    out = tmp_path / "l.json"
    status, _, err = _run(["ncl", "linearize", "--at", str(at), "--out", str(out), "--quiet"],
                          capsys)
    assert status == 0 and err == ""
    doc = json.loads(out.read_text())
    assert doc["states"] == ["n_HC", "n_LC"] and doc["inputs"] == ["W_f", "A_n"]
    assert doc["outputs"][:3] == ["EPR", "n_HC", "n_LC"] and doc["units"] == "normalised"
    assert len(doc["points"]) == 2
    assert doc["flight_condition"] == {"H": 0.0, "Ma": 0.0, "dT_ISA": 0.0}
    p = doc["points"][0]
    assert np.array(p["A"]).shape == (2, 2) and np.array(p["D"]).shape == (len(doc["outputs"]), 2)
    assert all(re < 0 for re, _ in p["eigenvalues"])


def _write(path, text):
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("content,expect", [
    ("time,W_f\n0,2.0\n0.01,2.0\n", "missing column"),
    ("time,W_f,A_n\n0,2.0,0.29\n0.01,nan,0.29\n", "not finite"),
    ("time,W_f,A_n\n0,2.0,0.29\n0.01,abc,0.29\n", "not a number"),
    ("time,W_f,A_n\n0,2.0,0.29\n0.01,-2.0,0.29\n", "negative"),
    ("time,W_f,A_n\n0,2.0,0.29\n0.02,2.0,0.29\n0.01,2.0,0.29\n", "increasing"),
    ("time,W_f,A_n\n0,9.0,0.29\n0.01,9.0,0.29\n", "W_f"),
])
def test_simulate_bad_input_files(tmp_path, capsys, content, expect):
    inp = _write(tmp_path / "bad.csv", content)
    status, _, err = _run(["ncl", "simulate", "--input", inp, "--out", str(tmp_path / "o.csv")],
                          capsys)
    assert status == 2
    assert err.count("\n") == 1 and err.startswith("eme-cosim: error:")
    assert expect in err


def test_missing_file_and_bad_options(tmp_path, capsys):
    status, _, err = _run(["ncl", "simulate", "--input", str(tmp_path / "none.csv"), "--out",
                           str(tmp_path / "o.csv")], capsys)
    assert status == 2 and "none.csv" in err and err.count("\n") == 1
    status, _, err = _run(["ncl", "steady", "--out", str(tmp_path / "s.csv"), "--wf-levels",
                           "1"], capsys)
    assert status == 2 and "--wf-levels" in err
    inp = _write(tmp_path / "ok.csv", "time,W_f,A_n\n0,2.0,0.29\n0.01,2.0,0.29\n")
    status, _, err = _run(["ncl", "simulate", "--input", inp, "--out", str(tmp_path / "o.csv"),
                           "--dt", "0"], capsys)
    assert status == 2 and "--dt" in err
    at = _write(tmp_path / "at.csv", "W_f\n2.0\n")
    status, _, err = _run(["ncl", "linearize", "--at", at, "--out", str(tmp_path / "l.json")],
                          capsys)
    assert status == 2 and "A_n" in err


def test_help_lists_subcommands():
    res = subprocess.run([sys.executable, "-m", "eme_cosim", "ncl", "--help"],
                         capture_output=True, text=True)
    assert res.returncode == 0
    for name in ("steady", "simulate", "linearize", "envelope"):
        assert name in res.stdout


def test_flight_condition_options_and_records(tmp_path, capsys):
    from eme_cosim.engine import load_turbofan
    out = tmp_path / "s.csv"
    status, _, err = _run(["ncl", "steady", "--out", str(out), "--wf-levels", "2",
                           "--an-levels", "2", "--altitude", "9000", "--mach", "0.7",
                           "--dt-isa", "10", "--quiet"], capsys)
    assert status == 0 and err == ""
    t = read_table(out)
    assert set(t["H"]) == {9000.0} and set(t["Ma"]) == {0.7} and set(t["dT_ISA"]) == {10.0}
    eng = load_turbofan()
    op = eng.steady_state(t["W_f"][0], t["A_n"][0], flight={"H": 9000.0, "Ma": 0.7,
                                                              "dT_ISA": 10.0})
    assert t["F_n"][0] == pytest.approx(op["F_n"], rel=1e-8)
    # the scaled rectangle: corrected fuel flow from the paper's lower bound
    assert t["W_f"][0] == pytest.approx(1.5906 * eng.corrected_fuel_factor(), rel=1e-12)
    # linearize takes the file's flight columns only if they match the options
    lin = tmp_path / "l.json"
    status, _, err = _run(["ncl", "linearize", "--at", str(out), "--out", str(lin), "--quiet"],
                          capsys)
    assert status == 2 and "column H" in err and not lin.exists()
    status, _, err = _run(["ncl", "linearize", "--at", str(out), "--out", str(lin), "--quiet",
                           "--altitude", "9000", "--mach", "0.7", "--dt-isa", "10"], capsys)
    assert status == 0
    assert json.loads(lin.read_text())["flight_condition"] == {"H": 9000.0, "Ma": 0.7,
                                                               "dT_ISA": 10.0}


@pytest.mark.parametrize("argv, expect", [
    (["--mach", "nan"], "--mach"), (["--mach", "-0.1"], "--mach"),
    (["--altitude", "20001"], "--altitude"), (["--altitude", "inf"], "--altitude"),
    (["--dt-isa", "45"], "--dt-isa"),
    (["--altitude", "12000", "--mach", "0.1"], "ceiling and floor"),
    (["--altitude", "11000", "--dt-isa", "-25"], "200 K"),
])
def test_bad_flight_conditions_exit_2(tmp_path, capsys, argv, expect):
    out = tmp_path / "s.csv"
    status, _, err = _run(["ncl", "steady", "--out", str(out), "--quiet"] + argv, capsys)
    assert status == 2 and err.count("\n") == 1 and expect in err
    assert not out.exists()


def test_envelope_command(tmp_path, capsys):
    out = tmp_path / "env"
    status, _, err = _run(["ncl", "envelope", "--out", str(out), "--h-levels", "2",
                           "--ma-levels", "2", "--wf-levels", "2", "--an-levels", "2",
                           "--quiet"], capsys)
    assert status == 0 and err == ""
    doc = json.loads((out / "envelope.json").read_text())
    assert doc["points"] == 16 and doc["converged"] == 16 and doc["not_converged"] == []
    assert [c["flight_condition"]["H"] for c in doc["conditions"]] == [0, 0, 12000, 12000]
    t = read_table(out / "envelope.csv")
    assert t.n_rows == 16 and list(t)[:3] == ["H", "Ma", "dT_ISA"]
    assert (out / "envelope.png").stat().st_size > 10000
    # a folder it did not write is refused (nothing deleted)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "keep.txt").write_text("x")
    status, _, err = _run(["ncl", "envelope", "--out", str(mine), "--h-levels", "2",
                           "--ma-levels", "2", "--wf-levels", "2", "--an-levels", "2",
                           "--quiet"], capsys)
    assert status == 2 and (mine / "keep.txt").exists()
