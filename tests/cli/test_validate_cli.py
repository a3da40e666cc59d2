"""``eme-cosim validate``: reference and candidates side by side from the command line."""

import json
import pathlib
import sys

import numpy as np
import pytest

from eme_cosim.cli import main
from eme_cosim.data.paths import standard_path
from eme_cosim.data.table import Table, write_table

# the session FMU fixtures live with the FMU tests
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "fmu"))
from fmu_fixtures import (fmu_dir, ncl_fmu, preset_fmus, synthetic_fmu,  # noqa: E402,F401
                          synthetic_model_path)


@pytest.fixture()
def short_input(tmp_path):
    """path12's first 12 s as an input CSV."""
    table = standard_path("path12", 0.01)
    keep = table["time"] <= 12.0 + 1e-9
    path = tmp_path / "input.csv"
    write_table(path, Table((k, np.asarray(v)[keep]) for k, v in table.items()))
    return path


@pytest.mark.slow
def test_validate_writes_the_report(tmp_path, short_input, ncl_fmu, preset_fmus, capsys):
    out = tmp_path / "report"
    args = ["validate", "--reference", str(ncl_fmu.path), "--input", str(short_input),
            "--out", str(out), "--quiet"]
    for result in preset_fmus.values():
        args += ["--candidate", str(result.path)]
    assert main(args) == 0
    for name in ("timeseries.csv", "metrics.json", "metrics.csv", "index.html"):
        assert (out / name).is_file()
    metrics = json.loads((out / "metrics.json").read_text())
    assert set(metrics["candidates"]) == set(preset_fmus)
    assert metrics["settings"]["samples"] == 1201
    text = capsys.readouterr().out
    assert "paper_wf_an: max |error|" in text and "index.html" in text


def test_validate_coarser_step_resamples_the_input(tmp_path, short_input, synthetic_fmu,
                                                   preset_fmus):
    out = tmp_path / "coarse"
    assert main(["validate", "--reference", str(synthetic_fmu.path), "--candidate",
                 str(preset_fmus["paper_nhc_an"].path), "--input", str(short_input),
                 "--out", str(out), "--step", "0.05", "--quiet"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["settings"]["step_s"] == 0.05 and metrics["settings"]["samples"] == 241
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert "paper_nhc_an.A_1_1" in header


def test_validate_skip_linear_drops_the_linear_model_columns(tmp_path, short_input,
                                                             synthetic_fmu, preset_fmus):
    out = tmp_path / "nolinear"
    assert main(["validate", "--reference", str(synthetic_fmu.path), "--candidate",
                 str(preset_fmus["paper_nhc_an"].path), "--input", str(short_input),
                 "--out", str(out), "--step", "0.05", "--skip-linear", "--quiet"]) == 0
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert "paper_nhc_an.A_1_1" not in header and "paper_nhc_an.alpha_A_n_norm" in header
    assert "synthetic.n_HC" in header


def test_validate_missing_candidate_is_exit_2(tmp_path, short_input, synthetic_fmu, capsys):
    assert main(["validate", "--reference", str(synthetic_fmu.path), "--candidate",
                 str(tmp_path / "missing.fmu"), "--input", str(short_input),
                 "--out", str(tmp_path / "r"), "--quiet"]) == 2
    assert "missing.fmu" in capsys.readouterr().err


def test_validate_bad_input_file_names_the_row(tmp_path, synthetic_fmu, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,W_f,A_n\n0,2.0,0.28\n0.01,nan,0.28\n")
    assert main(["validate", "--reference", str(synthetic_fmu.path), "--candidate",
                 str(synthetic_fmu.path), "--input", str(bad), "--out",
                 str(tmp_path / "r"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "W_f" in err and "row 2" in err


def test_validate_needs_exactly_one_input_source(tmp_path, synthetic_fmu, capsys):
    status = main(["validate", "--reference", str(synthetic_fmu.path), "--candidate",
                   str(synthetic_fmu.path), "--out", str(tmp_path / "r")])
    err = capsys.readouterr().err
    assert status == 2
    # one line (issue 15: argparse printed the usage and the error on two lines)
    assert err.count("\n") == 1 and "one of the arguments --input --path is required" in err


# --- issue 15: the report folder -------------------------------------------------------------
def test_a_folder_not_written_by_validate_is_refused_before_the_run(tmp_path, short_input,
                                                                     synthetic_fmu, capsys):
    out = tmp_path / "r"
    out.mkdir()
    (out / "thesis.tex").write_text("mine")
    status = main(["validate", "--reference", str(synthetic_fmu.path), "--candidate",
                   str(synthetic_fmu.path), "--input", str(short_input), "--out", str(out),
                   "--quiet"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "not written by eme-cosim" in err
    assert [p.name for p in out.iterdir()] == ["thesis.tex"]


def test_an_input_inside_the_report_folder_is_refused(tmp_path, synthetic_fmu, capsys):
    from eme_cosim.data.atomic import OUTPUT_MARKER

    out = tmp_path / "r"
    out.mkdir()
    (out / OUTPUT_MARKER).write_text("{}")
    inp = out / "input.csv"
    write_table(inp, Table(time=np.array([0.0, 1.0]), W_f=np.array([1.0, 1.0]),
                           A_n=np.array([0.2, 0.2])))
    status = main(["validate", "--reference", str(synthetic_fmu.path), "--candidate",
                   str(synthetic_fmu.path), "--input", str(inp), "--out", str(out)])
    assert status == 2 and "inside the report folder" in capsys.readouterr().err
    assert inp.is_file()


def test_a_huge_time_gap_is_refused_not_allocated(tmp_path, synthetic_fmu, capsys):
    inp = tmp_path / "gap.csv"
    write_table(inp, Table(time=np.array([0.0, 9e6]),  # |time| <= MAX_TIME_S
 W_f=np.array([1.0, 1.0]),
                           A_n=np.array([0.2, 0.2])))
    status = main(["validate", "--reference", str(synthetic_fmu.path), "--candidate",
                   str(synthetic_fmu.path), "--input", str(inp), "--out", str(tmp_path / "r"),
                   "--quiet"])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and "communication points" in err
    assert not (tmp_path / "r").exists()


# --- issue 17: any FMUs, --map, --fail-on ------------------------------------------------------
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "cosim"))
from toy_fmus import toy_fmus  # noqa: E402,F401


@pytest.fixture()
def toy_input(tmp_path):
    """W_f and A_n steps over 3 s."""
    t = np.arange(0.0, 3.0 + 1e-9, 0.5)
    path = tmp_path / "toy_input.csv"
    write_table(path, Table(time=t, W_f=np.where(t < 1.0, 1.8, 2.1), A_n=np.full(t.size, 0.28)))
    return path


def _toy_args(toy_fmus, toy_input, out, candidate="toy_rpm", *extra):
    return ["validate", "--reference", str(toy_fmus["toy_a"]), "--candidate",
            str(toy_fmus[candidate]), "--input", str(toy_input), "--out", str(out), "--step",
            "0.05", "--quiet", "--map", "toy_a.fmu:Wf=W_f,A8=A_n",
            "--map", f"{toy_fmus[candidate]}:Wf=W_f,A8=A_n", *extra]


def test_fail_on_limits_met_is_exit_0(tmp_path, toy_fmus, toy_input, capsys):
    out = tmp_path / "r"
    assert main(_toy_args(toy_fmus, toy_input, out, "toy_rpm", "--fail-on",
                          "rmse=1e-9,max_abs=1e-9,band")) == 0
    text = capsys.readouterr().out
    assert "every --fail-on limit met" in text
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["candidates"]["toy_rpm"]["outputs"]["N1"]["unit"]["converted"] is True


def test_fail_on_limit_exceeded_is_exit_1_with_the_table(tmp_path, toy_fmus, toy_input, capsys):
    out = tmp_path / "r"
    status = main(_toy_args(toy_fmus, toy_input, out, "toy_krpm", "--fail-on",
                            "rmse=0.01,band", "--band", "abs=0.01,shift=0", "--outputs", "N2"))
    captured = capsys.readouterr()
    assert status == 1 and captured.err == ""
    lines = captured.out.splitlines()
    start = lines.index("validate: 2 limit(s) exceeded (--fail-on):")
    assert lines[start + 1].split() == ["candidate", "output", "metric", "value", "limit"]
    assert lines[start + 2].split()[:3] == ["toy_krpm", "N2", "rmse"]
    assert lines[start + 3].split()[:3] == ["toy_krpm", "N2", "band"]
    assert (out / "index.html").is_file() and "exceeded" in (out / "index.html").read_text()
    assert (out / "band_N2.png").is_file() and not (out / "band_N1.png").exists()


@pytest.mark.parametrize("extra, message", [
    (["--fail-on", "rmse=x"], "--fail-on: limits 'rmse=x': 'x' for 'rmse' is not a number"),
    (["--fail-on", "rsme=0.1"], "unknown metric 'rsme'"),
    (["--band", "abs=-1"], "abs = '-1' is out of range 0..10"),
    (["--map", "Wf=W_f"], "--map 'Wf=W_f': no 'FMU:' before the pairs"),
    (["--map", "toy_c.fmu:Wf=W_f"], "name map for 'toy_c.fmu': not one of the FMUs"),
    (["--outputs", "N1,bad name"], "--outputs name"),
])
def test_bad_options_are_exit_2_one_line(tmp_path, toy_fmus, toy_input, capsys, extra, message):
    out = tmp_path / "r"
    assert main(_toy_args(toy_fmus, toy_input, out, "toy_rpm", *extra)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err
    assert not out.exists()


def test_incompatible_unit_is_exit_2_naming_it(tmp_path, toy_fmus, toy_input, capsys):
    out = tmp_path / "r"
    assert main(_toy_args(toy_fmus, toy_input, out, "toy_kelvin")) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "output N1 of toy_kelvin.fmu" in err and "'K'" in err
    assert not out.exists()


def test_an_input_csv_with_other_columns_drives_fmus_with_those_names(tmp_path, toy_fmus,
                                                                       capsys):
    inp = tmp_path / "wf.csv"
    inp.write_text("time,Wf,A8\n0,1.8,0.28\n1,2.0,0.28\n2,2.0,0.28\n")
    out = tmp_path / "r"
    assert main(["validate", "--reference", str(toy_fmus["toy_a"]), "--candidate",
                 str(toy_fmus["toy_rpm"]), "--input", str(inp), "--out", str(out), "--step",
                 "0.1", "--quiet"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["settings"]["inputs"] == ["Wf", "A8"]
    assert metrics["settings"]["input_units"] == {"Wf": "kg/s", "A8": "m2"}
    bad = tmp_path / "bad.csv"
    bad.write_text("time,Wf,A8\n0,1.8,0.28\n1,oops,0.28\n")
    assert main(["validate", "--reference", str(toy_fmus["toy_a"]), "--candidate",
                 str(toy_fmus["toy_rpm"]), "--input", str(bad), "--out", str(tmp_path / "r2"),
                 "--quiet"]) == 2
    assert "column Wf, row 2: value 'oops' is not a number" in capsys.readouterr().err


@pytest.mark.slow   # a CLI process of several seconds
def test_ctrl_c_stops_validate_promptly_with_status_130(tmp_path, synthetic_fmu, preset_fmus):
    """SIGINT to ``eme-cosim validate`` while the Python FMUs step: the process ends within
    seconds with exit status 130 and one line, writing no report. Python raises the
    KeyboardInterrupt in the first Python code after the signal, which is mostly inside an
    FMU call (the Python slave's step, turned into fmi2Fatal by pythonfmu; the FMI logger
    callback, swallowed by ctypes): the CLI's SIGINT handler records it and the harness
    raises it after the call (it used to end in `fmi2DoStep returned Fatal`, status 2)."""
    import os
    import signal
    import subprocess
    import time

    table = standard_path("path12", 0.01)
    # 20 x path12's first 90 s: minutes of stepping. Not the whole path: after its jump at
    # t = 90 s the synthetic reference leaves its domain by more than the 0.1 margin at
    # t = 92.41 s and validate ends with status 2 on its own, which on an idle machine
    # happened before the signal (8 s)
    n = int(np.searchsorted(np.asarray(table["time"]), 90.0))
    long_input = tmp_path / "long.csv"
    write_table(long_input, Table(
        [("time", np.arange(20 * n) * 0.01)]
        + [(k, np.tile(np.asarray(v)[:n], 20)) for k, v in table.items() if k != "time"]))
    out = tmp_path / "report"
    command = [sys.executable, "-m", "eme_cosim", "validate", "--reference",
               str(synthetic_fmu.path), "--candidate", str(preset_fmus["paper_nhc_an"].path),
               "--input", str(long_input), "--out", str(out), "--quiet"]
    proc = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    try:
        time.sleep(8.0)                  # imports, FMUs loaded, stepping
        assert proc.poll() is None, proc.communicate()
        sent = time.monotonic()
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=30)
        waited = time.monotonic() - sent
    finally:
        proc.kill()
    assert proc.returncode == 130, (proc.returncode, stdout, stderr[-3000:])
    assert stderr.strip().splitlines()[-1] == "eme-cosim: interrupted", stderr[-3000:]
    assert waited < 5.0, waited
    assert not (out / "metrics.json").exists()
