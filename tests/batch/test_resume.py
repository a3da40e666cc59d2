"""Ctrl-C keeps finished cases; --resume completes the study without recomputing them and
without duplicate rows; the output folder is never overwritten."""

import signal
import subprocess
import sys
import time

import pyarrow.parquet as pq

from eme_cosim.cli import main

MANY = "[1.0, 1.002, 1.004, 1.006, 1.008, 1.01, 1.012, 1.014, 1.016, 1.018]"


def test_interrupt_then_resume(write_study, tmp_path, capsys):
    study = write_study(scales=MANY, stop=10.0)            # 2 x 2 x 10 x 2 = 80 cases
    out = tmp_path / "out"
    child = subprocess.Popen([sys.executable, "-m", "eme_cosim", "batch", str(study),
                              "--out", str(out), "--scheduler", "serial", "--quiet"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list((out / "parts").glob("part-*.parquet")) and time.monotonic() < deadline:
        assert child.poll() is None, child.communicate()
        time.sleep(0.05)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=120)
    assert child.returncode == 130, err
    assert "interrupted: " in err and "--resume completes the study" in err
    first = pq.read_table(out / "cases.parquet").to_pylist()
    assert 0 < len(first) < 80, err
    assert f"interrupted: {len(first)} of 80 cases" in err

    # without --resume the folder is refused, untouched
    assert main(["batch", str(study), "--out", str(out), "--scheduler", "serial"]) == 2
    assert "use --resume" in capsys.readouterr().err
    assert pq.read_table(out / "cases.parquet").to_pylist() == first

    assert main(["batch", str(study), "--out", str(out), "--scheduler", "serial",
                 "--resume"]) == 0
    assert f"80 cases: {len(first)} already done, {80 - len(first)} run" \
        in capsys.readouterr().out
    rows = pq.read_table(out / "cases.parquet").to_pylist()
    ids = [r["case"] for r in rows]
    assert len(ids) == len(set(ids)) == 80 and ids == sorted(ids)
    # the cases finished before the interrupt are the same rows, wall_s included: not rerun
    by_id = {r["case"]: r for r in rows}
    assert all(by_id[r["case"]] == r for r in first)
    assert all(r["status"] == "ok" for r in rows)

    # resuming a complete study runs nothing
    assert main(["batch", str(study), "--out", str(out), "--scheduler", "serial",
                 "--resume"]) == 0
    assert "80 cases: 80 already done, 0 run" in capsys.readouterr().out

    # a changed study file is not resumed into this folder
    study.write_text(study.read_text().replace('name = "small"', 'name = "changed"'))
    assert main(["batch", str(study), "--out", str(out), "--scheduler", "serial",
                 "--resume"]) == 2
    assert "different study file" in capsys.readouterr().err


def test_output_folder_of_another_kind_is_refused(write_study, tmp_path, capsys):
    out = tmp_path / "foreign"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    assert main(["batch", str(write_study()), "--out", str(out), "--scheduler", "serial"]) == 2
    assert "not written by eme-cosim" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["keep.txt"]
