"""Benchmark: batch studies on Dask (issue 12 targets).

``python benchmarks/batch_speed.py [--quick]`` measures, on this machine (``--quick``: fewer
cases, about 2 minutes on an idle 2-core machine):

1. **Identity**: a small NCL + native EME study run with ``--scheduler serial``, ``threads``,
   ``processes`` and ``local``; the case tables (every column but ``wall_s``) must be equal
   bit for bit.
2. **Cost per communication step** of a native EME FMU on path12: the C model alone (the C
   driver of ``benchmarks/native_speed.py``: the floor), the batch driver's direct fmi2 calls
   (:mod:`eme_cosim.cosim.direct`), and fmpy's wrappers (the harness's calls), in CPU time.
3. **Scaling on NCL cases**: the same NCL study serially and on a 2-worker ``LocalCluster``,
   both started by the study (including the cluster's start-up) and already running with the
   FMU loaded (excluding it); throughput ratios (target >= 1.8x) and CPU time.
4. **Dask overhead per case**: no-op tasks through a ``LocalCluster`` (the same
   :func:`eme_cosim.batch.runner.run_tasks` path as the cases), per task, against the wall
   time of one NCL path12 case (target < 5 %; ``--quick`` estimates the case from the
   per-step cost of section 3).
5. **1000 native EME FMU cases on path12** on a 2-worker ``LocalCluster`` (target < 60 s), at
   the communication step given by ``--eme-step`` (default 0.01 s, the FMU's own step).
6. **Extrapolation to a 100-node cluster** from the measured per-case costs and the
   scheduler's measured task rate (printed with its assumptions).

The machine may be shared: the numbers printed are what was measured, with the load
average beside them, and CPU times (``time.process_time``, summed over the workers) where
wall time is distorted by other jobs.
"""

import argparse
import contextlib
import os
import pathlib
import sys
import tempfile
import time

import pyarrow.parquet as pq

from eme_cosim.batch.runner import run_study, run_tasks
from eme_cosim.batch.study import load_study
from eme_cosim.data.locations import models_dir

MODEL = models_dir() / "identified" / "ncl_wf_an.json"


def _noop(shared, key, args):
    return None


def _write(folder, name, text):
    path = pathlib.Path(folder) / name
    path.write_text(text)
    return path


def _study_text(fmus, scenario, axes, metrics, step=0.01):
    return f"""
[study]
step = {step}
{fmus}
[scenarios.s]
kind = "path"
{scenario}
{axes}
[metrics]
{metrics}
"""


def _run(study_path, out, scheduler, workers=2):
    """``(wall s, client CPU s, case table)`` of one study run."""
    study = load_study(study_path)
    start, cpu = time.perf_counter(), time.process_time()
    run_study(study, out, scheduler=scheduler, workers=workers, quiet=True)
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    table = pq.read_table(pathlib.Path(out) / "cases.parquet")
    return elapsed, cpu, table


def _prebuilt(folder):
    from eme_cosim.fmu.native_build import build_native_fmu
    from eme_cosim.fmu.pythonfmu_build import build_ncl_fmu

    ncl = pathlib.Path(folder) / "ncl.fmu"
    eme = pathlib.Path(folder) / "eme.fmu"
    build_ncl_fmu(ncl)
    built = build_native_fmu(MODEL, eme, linear_outputs=False)
    return ncl, built


@contextlib.contextmanager
def _cluster(workers=2):
    """A running LocalCluster as ``run_study`` starts one (processes, one thread each)."""
    import logging

    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=":0", silence_logs=logging.CRITICAL) as cluster, \
            Client(cluster) as client:
        yield cluster.scheduler_address, client


def _worker_cpu(client):
    return sum(client.run(time.process_time).values())


def identity(folder, ncl, eme):
    text = _study_text(
        f'reference = "ncl"\n[fmus.ncl]\nfmu = "{ncl}"\n[fmus.eme]\nfmu = "{eme}"',
        'path = "path3"\nstop = 10.0',
        '[axes.noise]\ntarget = "input.noise"\nvalues = [0.0, 0.01]\n'
        '[axes.scale]\ntarget = "input.scale.W_f"\nvalues = [0.99, 1.0]',
        'compare = ["rmse", "r2", "max_abs"]\nfinal = ["n_HC"]\npeak = ["T_t4"]')
    path = _write(folder, "identity.toml", text)
    tables = {}
    for scheduler in ("serial", "threads", "processes", "local"):
        elapsed, _, table = _run(path, pathlib.Path(folder) / f"id_{scheduler}", scheduler)
        tables[scheduler] = table.drop(["wall_s"])
        print(f"  {scheduler:9s} {table.num_rows} cases in {elapsed:6.2f} s")
    for scheduler, table in tables.items():
        same = table.equals(tables["serial"])
        print(f"  {scheduler:9s} equal to serial bit for bit: {same}")


def step_cost(folder, built):
    """CPU time per path12 communication step (0.01 s) of the native EME FMU: C driver,
    direct fmi2 calls, fmpy wrappers; returns the direct driver's [s]."""
    import numpy as np

    import native_speed
    from eme_cosim.cosim.direct import run_grid
    from eme_cosim.cosim.runner import FmuRunner
    from eme_cosim.cosim.sidebyside import DrivenFmu, communication_grid
    from eme_cosim.data.paths import INPUT_NAMES, standard_path

    driver = native_speed.build_driver(pathlib.Path(folder))
    work = pathlib.Path(folder) / "c_driver"
    work.mkdir()
    c_ns = (native_speed.time_c_driver(driver, built, MODEL, work, repeats=20)
            if driver else None)
    grid, inputs = communication_grid(standard_path("path12", dt_s=0.01), 0.01)
    costs = {}
    for label in ("direct", "fmpy", "harness"):
        # the harness logs FMI debug messages; the batch runs with logging off
        runner = None if label == "harness" else FmuRunner(built.path, logging_on=False)
        d = DrivenFmu(built.path, INPUT_NAMES, record_linear=False, runner=runner)
        try:
            d.initialize(inputs, grid[0], grid[-1])
            cpu = time.process_time()
            if label == "direct":
                run_grid([d], inputs, grid, 0.01)
            else:
                for k in range(len(grid)):
                    d.advance(inputs, k, grid[k], 0.01 if k + 1 < len(grid) else None)
            costs[label] = (time.process_time() - cpu) / len(grid)
            outputs = np.asarray(d.records, dtype=float)
            costs[label + "_out"] = outputs
        finally:
            d.runner.close()
    same = (costs["direct_out"].tolist() == costs["fmpy_out"].tolist()
            == costs["harness_out"].tolist())
    n_out = costs["direct_out"].shape[1]
    print(f"  path12, {len(grid)} points: set 2 inputs, get {n_out} outputs, fmi2DoStep")
    print("  C model alone (C driver, 3 outputs): "
          + (f"{c_ns / 1e3:.2f} us per step (the floor)" if c_ns else "no C compiler"))
    print(f"  direct fmi2 calls (batch driver):   {costs['direct'] * 1e6:.2f} us CPU per step "
          f"({costs['direct'] * len(grid) * 1e3:.1f} ms per case)")
    print(f"  fmpy wrappers, logging off:          {costs['fmpy'] * 1e6:.2f} us CPU per step "
          f"({costs['fmpy'] * len(grid) * 1e3:.1f} ms per case)")
    print(f"  the harness (fmpy, debug logging):   {costs['harness'] * 1e6:.2f} us CPU per step "
          f"({costs['harness'] * len(grid) * 1e3:.1f} ms per case); outputs of all three "
          f"equal bit for bit: {same}")
    return costs["direct"]


def scaling(folder, ncl, n_cases, stop_s=20.0):
    """Serial against 2 workers, with and without the cluster start-up; returns the NCL
    cost per communication point [s] (serial).

    Parameters
    ----------
    folder : path-like
        Scratch folder.
    ncl : path-like
        The NCL FMU.
    n_cases : int
        Cases per run.
    stop_s : float
        Length of each case's path3 [s] (longer cases show the scaling without the fixed
        cost of a study).
    """
    text = _study_text(f'[fmus.ncl]\nfmu = "{ncl}"', f'path = "path3"\nstop = {stop_s!r}',
                       f'[axes.scale]\ntarget = "input.scale.W_f"\n'
                       f'range = {{start = 0.98, stop = 1.0, num = {n_cases}}}',
                       'final = ["n_HC"]\npeak = ["T_t4"]')
    path = _write(folder, "scaling.toml", text)
    warm = _write(folder, "warm.toml", text.replace(f"stop = {stop_s!r}", "stop = 1.0")
                  .replace(f"num = {n_cases}", "num = 4"))
    serial, serial_cpu, table = _run(path, pathlib.Path(folder) / "sc_serial", "serial")
    cold, _, _ = _run(path, pathlib.Path(folder) / "sc_local", "local", 2)
    with _cluster(2) as (address, client):
        _run(warm, pathlib.Path(folder) / "sc_warmup", address, 2)   # loads the FMU per worker
        before = _worker_cpu(client)
        running, client_cpu, table2 = _run(path, pathlib.Path(folder) / "sc_running", address, 2)
        workers_cpu = _worker_cpu(client) - before
    busy = sum(table2.column("wall_s").to_pylist()) / 2
    rate = 3600 * n_cases
    print(f"  serial: {n_cases} NCL cases (path3, {stop_s:g} s) in {serial:.2f} s "
          f"({rate / serial:.0f} cases/h), CPU {serial_cpu:.2f} s")
    print(f"  2 workers, cluster started by the study: {cold:.2f} s ({rate / cold:.0f} cases/h); "
          f"{serial / cold:.2f}x serial")
    print(f"  2 workers, cluster already running: {running:.2f} s ({rate / running:.0f} "
          f"cases/h); {serial / running:.2f}x serial (target >= 1.8x); CPU {workers_cpu:.2f} s "
          f"in the workers + {client_cpu:.2f} s in the client; {serial / busy:.2f}x on the "
          f"cases' own wall time")
    points = int(round(stop_s / 0.01)) + 1
    return serial / n_cases / points


def overhead(folder, ncl, n_tasks, ncl_point_s, quick):
    with _cluster(2) as (address, _):
        run_tasks(_noop, None, [("w", None)], lambda *a: None, scheduler=address)
        start = time.perf_counter()
        run_tasks(_noop, None, [(f"t{k}", None) for k in range(n_tasks)],
                  lambda key, result, error: None, scheduler=address)
        elapsed = time.perf_counter() - start
        start = time.perf_counter()
        run_tasks(_noop, None, [("t", None)], lambda *a: None, scheduler=address)
        fixed = time.perf_counter() - start      # one round trip (the job's scatter ...)
    per_task = max(elapsed - fixed, 0.0) / n_tasks * 2   # worker-seconds per task
    if quick:
        case_s, how = ncl_point_s * 18001, "estimated from section 3's cost per point"
    else:
        # one NCL path12 case, serial (instance already warm: the batch steady state)
        text = _study_text(f'[fmus.ncl]\nfmu = "{ncl}"', 'path = "path12"',
                           '[axes.scale]\ntarget = "input.scale.W_f"\nvalues = [1.0, 0.999]',
                           'final = ["n_HC"]')
        path = _write(folder, "p12.toml", text)
        _, _, table = _run(path, pathlib.Path(folder) / "p12", "serial")
        case_s, how = table.column("wall_s").to_pylist()[-1], "measured"
    print(f"  {n_tasks} no-op tasks on a running 2-worker LocalCluster: {elapsed:.2f} s "
          f"(a one-task round trip {fixed:.2f} s); {per_task * 1e3:.2f} ms of worker time per "
          f"task ({n_tasks / max(elapsed - fixed, 1e-9):.0f} tasks/s)")
    print(f"  one NCL path12 case ({how}): {case_s:.2f} s; Dask overhead per case "
          f"{100 * per_task / case_s:.3f} % (target < 5 %)")
    return per_task, n_tasks / max(elapsed - fixed, 1e-9), case_s


def eme_thousand(folder, eme, n_cases, step):
    """The EME study on a 2-worker LocalCluster: returns the workers' CPU per case [s]."""
    text = _study_text(f'[fmus.eme]\nfmu = "{eme}"', 'path = "path12"',
                       f'[axes.scale]\ntarget = "input.scale.W_f"\n'
                       f'range = {{start = 0.98, stop = 1.01, num = {n_cases}}}',
                       'final = ["n_HC", "EPR"]\npeak = ["n_HC"]', step=step)
    path = _write(folder, "eme.toml", text)
    start = time.perf_counter()
    with _cluster(2) as (address, client):
        startup = time.perf_counter() - start
        before = _worker_cpu(client)
        elapsed, client_cpu, table = _run(path, pathlib.Path(folder) / "eme1000", address, 2)
        workers_cpu = _worker_cpu(client) - before
    ok = table.column("status").to_pylist().count("ok")
    per = sum(table.column("wall_s").to_pylist()) / table.num_rows
    print(f"  {n_cases} native EME FMU cases (path12, 180 s, communication step {step} s, "
          f"{ok} ok): {elapsed:.1f} s on a 2-worker LocalCluster + {startup:.1f} s its "
          f"start-up = {elapsed + startup:.1f} s (target: 1000 cases < 60 s)")
    print(f"  CPU: {workers_cpu:.1f} s in the workers ({workers_cpu / n_cases * 1e3:.1f} ms per "
          f"case), {client_cpu:.1f} s in the client; wall per case in a worker "
          f"{per * 1e3:.1f} ms; CPU-bound estimate on 2 idle cores: "
          f"{max(workers_cpu / 2, client_cpu) + startup:.1f} s")
    return workers_cpu / n_cases


def client_rows(folder, n_rows=20000):
    """Rows per second the client turns into part files and merges (the one-client limit)."""
    from eme_cosim.batch import results

    out = pathlib.Path(folder) / "rows"
    out.mkdir()
    rows = [{"case": f"c{k:07d}", "status": "ok", "wall_s": 0.05, "series": None,
             "values": {"scenario": "s", "scale": 1.0 + k * 1e-6},
             "metrics": {"eme.n_HC.final": 1.0, "eme.EPR.final": 2.0, "eme.n_HC.peak": 3.0}}
            for k in range(n_rows)]
    start = time.process_time()
    for k in range(0, n_rows, 500):       # the runner's flush size
        results.write_part(out, results.rows_table(rows[k:k + 500],
                                                   [("scenario", "string"),
                                                    ("scale", "float64")]))
    results.consolidate(out)
    rate = n_rows / (time.process_time() - start)
    print(f"  client: {rate:,.0f} rows/s of CPU into part files and cases.parquet "
          f"({n_rows} EME-shaped rows)")
    return rate


def extrapolate(ncl_case_s, eme_case_s, per_task_s, tasks_per_s, rows_per_s):
    from eme_cosim.batch.runner import MAX_CHUNK

    nodes, cores = 100, 32
    workers = nodes * cores
    # the scheduler's rate: measured here (a shared, loaded 2-core machine) and Dask's
    # documented ~1 ms of scheduler time per task (a dedicated scheduler core)
    rates = {"measured here": tasks_per_s, "Dask's ~1 ms/task": 1000.0}
    client = rows_per_s * 3600
    print(f"  assumptions: {nodes} nodes x {cores} cores, one single-threaded worker per "
          f"core ({workers} workers), per-case costs as measured here, up to {MAX_CHUNK} "
          f"cases per task; one client writing {client:,.0f} rows/h")
    for label, case_s in (("NCL path12", ncl_case_s), ("native EME path12", eme_case_s)):
        compute = workers / (case_s + per_task_s / MAX_CHUNK) * 3600
        for name, rate in rates.items():
            sched = rate * MAX_CHUNK * 3600
            limits = {"the workers (compute)": compute, "the scheduler": sched,
                      "the client": client}
            limit = min(limits, key=limits.get)
            print(f"  {label}: workers {compute:,.0f} cases/h; scheduler ({name}, "
                  f"{rate:.0f} tasks/s) {sched:,.0f} cases/h -> {limits[limit]:,.0f} "
                  f"cases/h, limited by {limit}")
    study = 20 * 6 * 100
    print(f"  envelope x scenario x Monte Carlo: 20 flight conditions x 6 scenarios x 100 "
          f"draws = {study:,} NCL path12 cases: {study / (workers / ncl_case_s) / 60:.1f} min "
          f"of compute on {workers} workers")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer cases (about 2 min)")
    parser.add_argument("--ncl-stop", type=float, default=20.0,
                        help="length of each NCL scaling case [s] (default 20)")
    parser.add_argument("--eme-step", type=float, default=0.01,
                        help="communication step of the 1000-case EME study [s]")
    parser.add_argument("--only", default="1,2,3,4,5,6",
                        help="comma-separated sections to run (default all; 4 needs 3)")
    args = parser.parse_args()
    only = {int(k) for k in args.only.split(",")}
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; python "
          f"{sys.version.split()[0]}")
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="batch-speed-") as folder:
        ncl, built = _prebuilt(folder)
        ncl_point, per_task, rate, ncl_case, eme_case = None, None, None, None, None
        if 1 in only:
            print("1. identity between schedulers (NCL + native EME, 4 cases)")
            identity(folder, ncl, built.path)
        if 2 in only:
            print("2. cost per communication step, native EME FMU")
            step_cost(folder, built)
        if 3 in only:
            print("3. scaling on NCL cases")
            ncl_point = scaling(folder, ncl, 4 if args.quick else 8, args.ncl_stop)
        if 4 in only and (ncl_point is not None or not args.quick):
            print("4. Dask overhead per case")
            per_task, rate, ncl_case = overhead(folder, ncl, 200 if args.quick else 2000,
                                                ncl_point, args.quick)
        if 5 in only:
            print("5. native EME FMU study on path12")
            eme_case = eme_thousand(folder, built.path, 200 if args.quick else 1000,
                                    args.eme_step)
        if 6 in only and None not in (per_task, eme_case):
            print("6. extrapolation to a 100-node cluster")
            extrapolate(ncl_case, eme_case, per_task, rate, client_rows(folder))
    print(f"load average {os.getloadavg()[0]:.1f}; benchmark took "
          f"{time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
