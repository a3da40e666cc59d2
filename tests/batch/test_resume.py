"""Ctrl-C keeps finished cases; --resume completes the study without recomputing them and
without duplicate rows; the output folder is never overwritten."""

import signal
import subprocess
import sys
import time

import pyarrow.parquet as pq
import pytest

from eme_cosim.cli import main

MANY = "[1.0, 1.002, 1.004, 1.006, 1.008, 1.01, 1.012, 1.014, 1.016, 1.018]"


def test_interrupt_then_resume(write_study, tmp_path, capsys):
    # 2 x 2 x 10 x 2 = 80 cases of 200 s: a few seconds even with the direct FMI driver (with
    # 10-s cases the whole study finished between two polls on an idle machine)
    study = write_study(scales=MANY, stop=200.0)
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


def test_failed_cases_count_as_done_unless_retried(write_study, tmp_path, capsys):
    study = write_study(scales="[1.0, 1.5]", stop=2.0)   # x1.5: path3 leaves the range
    out = tmp_path / "out"
    assert main(["batch", str(study), "--out", str(out), "--scheduler", "serial"]) == 0
    assert "16 cases: 0 already done, 16 run (4 failed)" in capsys.readouterr().out
    first = {r["case"]: r for r in pq.read_table(out / "cases.parquet").to_pylist()}
    failed = sorted(c for c, r in first.items() if r["status"] != "ok")
    assert len(failed) == 4

    assert main(["batch", str(study), "--out", str(out), "--retry-failed"]) == 2
    assert "--retry-failed applies to --resume" in capsys.readouterr().err

    assert main(["batch", str(study), "--out", str(out), "--scheduler", "serial",
                 "--resume"]) == 0
    assert "16 cases: 16 already done, 0 run" in capsys.readouterr().out

    assert main(["batch", str(study), "--out", str(out), "--scheduler", "serial",
                 "--resume", "--retry-failed"]) == 0
    text = capsys.readouterr().out
    assert "16 cases: 12 already done, 4 run (4 failed)" in text
    assert "--resume --retry-failed runs them again" in text
    rows = pq.read_table(out / "cases.parquet").to_pylist()
    ids = [r["case"] for r in rows]
    assert len(ids) == len(set(ids)) == 16
    for row in rows:
        if row["case"] in failed:       # run again: the same failure, a new row
            assert row["status"] == first[row["case"]]["status"]
            assert row["wall_s"] != first[row["case"]]["wall_s"]
        else:                           # ok cases are not rerun: the same row
            assert row == first[row["case"]]


@pytest.mark.slow
def test_a_killed_worker_process_loses_no_finished_case(write_study, tmp_path):
    """A LocalCluster of 2 worker processes, one killed (SIGKILL) mid-study: the nanny
    restarts it, the chunk it was running is run again elsewhere, and the study completes
    with every case once; the cases finished before the kill are not recomputed."""
    import psutil

    study = write_study(scales=MANY, stop=60.0)             # 80 cases
    out = tmp_path / "out"
    child = subprocess.Popen([sys.executable, "-m", "eme_cosim", "batch", str(study),
                              "--out", str(out), "--scheduler", "local", "--workers", "2",
                              "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    deadline = time.monotonic() + 240
    while not list((out / "parts").glob("part-*.parquet")) and time.monotonic() < deadline:
        assert child.poll() is None, child.communicate()
        time.sleep(0.05)
    before = {}
    for part in (out / "parts").glob("part-*.parquet"):
        before.update({r["case"]: r for r in pq.read_table(part).to_pylist()})
    workers = [p for p in psutil.Process(child.pid).children(recursive=True)
               if any("spawn_main" in a for a in p.cmdline())]
    assert len(workers) == 2, [p.cmdline() for p in workers]
    workers[0].send_signal(signal.SIGKILL)
    _, err = child.communicate(timeout=600)
    assert child.returncode == 0, err
    rows = pq.read_table(out / "cases.parquet").to_pylist()
    ids = [r["case"] for r in rows]
    assert len(ids) == len(set(ids)) == 80 and ids == sorted(ids)
    assert all(r["status"] == "ok" for r in rows), [r["status"] for r in rows][:3]
    assert 0 < len(before) < 80
    by_id = {r["case"]: r for r in rows}
    assert all(by_id[c] == r for c, r in before.items())
