"""Running studies: every scheduler equals the serial run, failures are rows, instances are
reused, an existing scheduler gets the FMUs as bytes."""

import pyarrow.parquet as pq
import pytest

from eme_cosim.batch import case as case_module
from eme_cosim.batch.runner import make_job, run_study, run_tasks
from eme_cosim.batch.study import load_study

from .studies import SMALL

FAILING = "[1.0, 1.01, 1.5]"   # W_f x 1.5 is beyond both models' input range


def _cases(out_dir):
    return pq.read_table(out_dir / "cases.parquet")


def _without_wall(table):
    return table.drop(["wall_s"])


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory, native_fmus):
    folder = tmp_path_factory.mktemp("serial")
    path = folder / "study.toml"
    path.write_text(SMALL.format(ref=native_fmus["ref"], cand=native_fmus["cand"], stop=10.0,
                                 scales=FAILING, timeout=120))
    study = load_study(path)
    result = run_study(study, folder / "serial", scheduler="serial", quiet=True)
    return study, result, _cases(folder / "serial")


def test_serial_run_rows_metrics_and_failures(serial_run):
    study, result, table = serial_run
    out = study.path.parent / "serial"
    assert study.n_cases == 2 * 2 * 3 * 2 == table.num_rows == result.ran
    assert table.column("case").to_pylist() == [c for c, _ in study.cases()]
    rows = table.to_pylist()
    failed = [r for r in rows if r["status"] != "ok"]
    # path12's first 10 s hold the lowest W_f: x1.5 stays in range there; path3 leaves it
    assert len(failed) == result.failed == 4
    assert all(r["scale"] == 1.5 and r["scenario"] == "p3" for r in failed)
    assert all("outside the allowed range" in r["status"] for r in failed)
    assert all(r["cand.n_HC.rmse"] is None for r in failed)
    ok = [r for r in rows if r["status"] == "ok"]
    assert all(0 < r["cand.n_HC.rmse"] < 0.01 for r in ok)
    # R² of a constant reference (both scenarios' first 10 s hold, without noise) is
    # undefined: null
    assert all((r["cand.n_HC.r2"] is None) == (r["noise"] == 0) for r in ok)
    assert all(r["cand.EPR.r2"] is None or r["cand.EPR.r2"] <= 1 for r in ok)
    assert all(r["ref.n_HC.final"] > 1000 and r["cand.EPR.peak"] > 1 for r in ok)
    for name in ("case", "scenario", "dt", "scale", "noise", "status", "wall_s"):
        assert name in table.column_names
    # the kept series: one file per ok case with the asked output of both FMUs
    series = pq.read_table(out / "series" / f"{ok[0]['case']}.parquet")
    assert series.column_names == ["time", "W_f", "A_n", "ref.n_HC", "cand.n_HC"]
    assert series.column("ref.n_HC").to_pylist()[-1] == ok[0]["ref.n_HC.final"]
    html = (out / "index.html").read_text()
    assert "Failed cases" in html and failed[0]["case"] in html and "Parameter map" in html
    assert not list((out / "parts").glob("*.parquet"))


def test_local_cluster_of_two_processes_equals_serial(serial_run, tmp_path):
    study, _, serial = serial_run
    run_study(study, tmp_path / "local", scheduler="local", workers=2, quiet=True)
    assert _without_wall(_cases(tmp_path / "local")).equals(_without_wall(serial))


@pytest.mark.slow   # the benchmark checks the same identity; the LocalCluster test is fast
@pytest.mark.parametrize("scheduler", ["threads", "processes"])
def test_dask_local_schedulers_equal_serial(serial_run, tmp_path, scheduler):
    study, _, serial = serial_run
    run_study(study, tmp_path / scheduler, scheduler=scheduler, workers=2, quiet=True)
    assert _without_wall(_cases(tmp_path / scheduler)).equals(_without_wall(serial))


def test_existing_scheduler_gets_the_fmus_as_bytes(serial_run, tmp_path):
    """A scheduler address: the job carries the FMU bytes; paths the workers cannot open
    must not matter (no shared file system)."""
    import dataclasses

    from distributed import LocalCluster

    study, _, serial = serial_run
    job = make_job(study, {n: e.fmu for n, e in study.fmus.items()}).shipped()
    job = dataclasses.replace(job, fmus=tuple(dataclasses.replace(f, path="/nonexistent.fmu")
                                              for f in job.fmus))
    rows = {}
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        run_tasks(case_module.run_case, job, list(study.cases()),
                  lambda key, row, error: rows.setdefault(key, (row, error)),
                  scheduler=cluster.scheduler_address)
    expected = serial.to_pylist()
    assert sorted(rows) == [r["case"] for r in expected]
    for r in expected:
        row, error = rows[r["case"]]
        assert error is None and row["status"] == r["status"]
        for name, value in row["metrics"].items():
            assert value == r[name], name


def test_an_instance_is_reused_and_reset_between_cases(write_study, tmp_path):
    """Serial: one instance per FMU for all ok cases (a failed case discards it), and a
    reused instance gives the results of a fresh one."""
    study = load_study(write_study())
    job = make_job(study, {n: e.fmu for n, e in study.fmus.items()})
    case_module._THREAD.runners = {}
    before = len(case_module._RUNNERS)
    cases = list(study.cases())
    rows = [case_module.run_case(job, c, v) for c, v in cases[:4]]
    assert len(case_module._RUNNERS) - before == 2
    case_module._THREAD.runners = {}        # a fresh instance for the same case
    again = case_module.run_case(job, *cases[3])
    assert again["metrics"] == rows[3]["metrics"] and rows[3]["status"] == "ok"


def test_a_case_over_its_timeout_is_a_failed_row(write_study, tmp_path):
    # 180,000 communication points at a step of 1e-3 s (~1.5 s at best): far beyond 0.1 s
    path = write_study(stop=200.0, timeout=0.1)
    path.write_text(path.read_text().replace('name = "small"', 'name = "small"\nstep = 0.001'))
    study = load_study(path)
    job = make_job(study, {n: e.fmu for n, e in study.fmus.items()})
    cid, values = next(iter(study.cases()))
    row = case_module.run_case(job, cid, values)
    assert row["status"].startswith("CaseTimeout: case ran longer than the timeout of 0.1 s")
    assert row["metrics"] == {}


def test_a_case_equals_the_harness_run_and_a_mid_run_rejection_is_its_status(write_study):
    """The batch driver (cached instances, raw FMI calls) against the harness's own
    side-by-side run and metrics: bit for bit; and a step refused in the middle of a run."""
    from eme_cosim.cosim.compare import compare
    from eme_cosim.cosim.sidebyside import run_side_by_side

    study = load_study(write_study(stop=100.0))
    job = make_job(study, {n: e.fmu for n, e in study.fmus.items()})
    cid, values = next((c, v) for c, v in study.cases()
                       if v["scenario"] == "p3" and v["noise"] == 0.01 and v["dt"] == 0.01)
    row = case_module.run_case(job, cid, values)
    assert row["status"] == "ok"
    table = case_module.case_table(job, values)
    fmus = {f.name: f.path for f in job.fmus}
    result = run_side_by_side(fmus["ref"], [fmus["cand"]], table, step_s=study.step_s,
                              record_linear=False)
    expected = compare(result)["candidates"]["cand"]["outputs"]
    for output in ("n_HC", "n_LC", "EPR"):
        for metric in ("rmse", "r2", "max_abs"):
            assert row["metrics"][f"cand.{output}.{metric}"] == expected[output][metric]
    assert row["series"]["cand.n_HC"].tolist() == result.candidates[0].outputs["n_HC"].tolist()

    # x1.2: path3 jumps to W_f_norm 0.85 at 30 s (2.74 kg/s), beyond the models' range
    # (<= 2.48754 kg/s): refused there, in the middle of the run
    values = dict(values, scale=1.2)
    row = case_module.run_case(job, cid, values)
    assert " of ref.fmu at t=" in row["status"] and "outside the allowed range" in row["status"]
    t = float(row["status"].split(" at t=")[1].split(" s")[0])
    assert abs(t - 30.0) < 0.015


def _record_then_lose_interrupt(shared, key, args):
    """A task during which Ctrl-C arrives inside a ctypes callback: the handler records it
    but the KeyboardInterrupt is swallowed (as ctypes does), so the task returns normally."""
    from eme_cosim import interrupts
    if key == "b":
        interrupts.PENDING.set()
    return key


def test_an_interrupt_swallowed_inside_a_case_still_stops_the_serial_run():
    import pytest

    from eme_cosim import interrupts
    from eme_cosim.batch import runner
    seen = []
    try:
        with pytest.raises(KeyboardInterrupt):
            runner.run_tasks(_record_then_lose_interrupt, None,
                             [("a", 0), ("b", 0), ("c", 0), ("d", 0)],
                             lambda key, result, error: seen.append(result), "serial", 1)
    finally:
        interrupts.PENDING.clear()
    assert seen == ["a", "b"]          # the case in progress is kept, no further case starts


@pytest.mark.slow   # a CLI process; test_existing_scheduler_gets_the_fmus_as_bytes is fast
def test_cli_against_a_running_scheduler_equals_serial(serial_run, tmp_path):
    """``eme-cosim batch --scheduler tcp://127.0.0.1:PORT`` (a separate process) against a
    scheduler and a worker started here, on a local port."""
    import socket
    import subprocess
    import sys

    from distributed import LocalCluster

    study, _, serial = serial_run
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False, protocol="tcp",
                      host="127.0.0.1", scheduler_port=port, dashboard_address=None):
        proc = subprocess.run([sys.executable, "-m", "eme_cosim", "batch", str(study.path),
                               "--out", str(tmp_path / "remote"), "--scheduler",
                               f"tcp://127.0.0.1:{port}"], capture_output=True, text=True,
                              timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "24 cases: 0 already done, 24 run (4 failed)" in proc.stdout
    assert _without_wall(_cases(tmp_path / "remote")).equals(_without_wall(serial))
