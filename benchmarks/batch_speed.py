"""Benchmark: batch studies on Dask (issue 12 targets).

``python benchmarks/batch_speed.py [--quick]`` measures, on this machine:

1. **Identity**: a small NCL + native EME study run with ``--scheduler serial``, ``threads``,
   ``processes`` and ``local``; the case tables (every column but ``wall_s``) must be equal
   bit for bit.
2. **Scaling on NCL cases**: the same NCL study serially and on a ``LocalCluster`` of 2
   workers; throughput ratio (target >= 1.8x).
3. **Dask overhead per case**: no-op tasks through the ``local`` scheduler (the same
   :func:`eme_cosim.batch.runner.run_tasks` path as the cases), per task, against the wall
   time of one NCL path12 case (target < 5 %).
4. **1000 native EME FMU cases on path12** on a 2-worker ``LocalCluster`` (target < 60 s), at
   the communication step given by ``--eme-step`` (default 0.1 s; the FMU's internal step
   ``dt_max`` stays 0.01 s).
5. **Extrapolation to a 100-node cluster** from the measured per-case costs and the
   scheduler's measured task rate (printed with its assumptions).

The machine may be shared: the numbers printed are what was measured, with the load
average beside them.
"""

import argparse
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
    study = load_study(study_path)
    start = time.perf_counter()
    run_study(study, out, scheduler=scheduler, workers=workers, quiet=True)
    elapsed = time.perf_counter() - start
    table = pq.read_table(pathlib.Path(out) / "cases.parquet")
    return elapsed, table


def _prebuilt(folder):
    from eme_cosim.fmu.native_build import build_native_fmu
    from eme_cosim.fmu.pythonfmu_build import build_ncl_fmu

    ncl = pathlib.Path(folder) / "ncl.fmu"
    eme = pathlib.Path(folder) / "eme.fmu"
    build_ncl_fmu(ncl)
    build_native_fmu(MODEL, eme, linear_outputs=False)
    return ncl, eme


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
        elapsed, table = _run(path, pathlib.Path(folder) / f"id_{scheduler}", scheduler)
        tables[scheduler] = table.drop(["wall_s"])
        print(f"  {scheduler:9s} {table.num_rows} cases in {elapsed:6.2f} s")
    for scheduler, table in tables.items():
        same = table.equals(tables["serial"])
        print(f"  {scheduler:9s} equal to serial bit for bit: {same}")


def scaling(folder, ncl, n_cases):
    text = _study_text(f'[fmus.ncl]\nfmu = "{ncl}"', 'path = "path3"\nstop = 20.0',
                       f'[axes.scale]\ntarget = "input.scale.W_f"\n'
                       f'range = {{start = 0.98, stop = 1.0, num = {n_cases}}}',
                       'final = ["n_HC"]\npeak = ["T_t4"]')
    path = _write(folder, "scaling.toml", text)
    serial, table = _run(path, pathlib.Path(folder) / "sc_serial", "serial")
    local, table2 = _run(path, pathlib.Path(folder) / "sc_local", "local", 2)
    # the cluster's start-up (~2-4 s) is part of a study's cost but not of its throughput
    busy = sum(table2.column("wall_s").to_pylist()) / 2
    print(f"  serial: {n_cases} NCL cases (path3, 20 s) in {serial:.2f} s "
          f"({n_cases / serial * 3600:.0f} cases/h)")
    print(f"  local, 2 workers: {local:.2f} s including the cluster start-up "
          f"({n_cases / local * 3600:.0f} cases/h); throughput ratio {serial / local:.2f}x "
          f"(target >= 1.8x); ratio on the cases' own wall time {serial / busy:.2f}x")
    return serial / n_cases


def overhead(folder, ncl, n_tasks):
    start = time.perf_counter()
    done = []
    run_tasks(_noop, None, [(f"t{k}", None) for k in range(n_tasks)],
              lambda key, result, error: done.append(key), scheduler="local", workers=2)
    elapsed = time.perf_counter() - start
    # one NCL path12 case, serial (instance already warm: the batch steady state)
    text = _study_text(f'[fmus.ncl]\nfmu = "{ncl}"', 'path = "path12"',
                       '[axes.scale]\ntarget = "input.scale.W_f"\nvalues = [1.0, 0.999]',
                       'final = ["n_HC"]')
    path = _write(folder, "p12.toml", text)
    _, table = _run(path, pathlib.Path(folder) / "p12", "serial")
    case_s = table.column("wall_s").to_pylist()[-1]
    # a rough split: cluster start-up is the elapsed time of a 1-task run
    start = time.perf_counter()
    run_tasks(_noop, None, [("t", None)], lambda *a: None, scheduler="local", workers=2)
    startup = time.perf_counter() - start
    per_task = max(elapsed - startup, 0.0) / n_tasks * 2   # worker-seconds per task
    print(f"  {n_tasks} no-op tasks on a 2-worker LocalCluster: {elapsed:.2f} s, of which "
          f"start-up and shut-down {startup:.2f} s; {per_task * 1e3:.2f} ms of worker time "
          f"per task ({elapsed and n_tasks / max(elapsed - startup, 1e-9):.0f} tasks/s)")
    print(f"  one NCL path12 case: {case_s:.2f} s; Dask overhead per case "
          f"{100 * per_task / case_s:.3f} % (target < 5 %)")
    return per_task, n_tasks / max(elapsed - startup, 1e-9), case_s


def eme_thousand(folder, eme, n_cases, step):
    text = _study_text(f'[fmus.eme]\nfmu = "{eme}"', 'path = "path12"',
                       f'[axes.scale]\ntarget = "input.scale.W_f"\n'
                       f'range = {{start = 0.98, stop = 1.01, num = {n_cases}}}',
                       'final = ["n_HC", "EPR"]\npeak = ["n_HC"]', step=step)
    path = _write(folder, "eme.toml", text)
    elapsed, table = _run(path, pathlib.Path(folder) / "eme1000", "local", 2)
    ok = table.column("status").to_pylist().count("ok")
    per = sum(table.column("wall_s").to_pylist()) / table.num_rows
    print(f"  {n_cases} native EME FMU cases (path12, 180 s, communication step {step} s): "
          f"{elapsed:.1f} s on 2 workers ({ok} ok), {per * 1e3:.1f} ms per case "
          f"(target: 1000 cases < 60 s)")
    return per


def extrapolate(ncl_case_s, eme_case_s, per_task_s, tasks_per_s):
    from eme_cosim.batch.runner import MAX_CHUNK

    nodes, cores = 100, 32
    workers = nodes * cores
    # the scheduler's rate: measured here (a shared, loaded 2-core machine) and Dask's
    # documented ~1 ms of scheduler time per task (a dedicated scheduler core)
    rates = {"measured here": tasks_per_s, "Dask's ~1 ms/task": 1000.0}
    print(f"  assumptions: {nodes} nodes x {cores} cores, one single-threaded worker per "
          f"core ({workers} workers), per-case costs as measured here, up to {MAX_CHUNK} "
          f"cases per task")
    for label, case_s in (("NCL path12", ncl_case_s), ("native EME path12", eme_case_s)):
        compute = workers / (case_s + per_task_s / MAX_CHUNK) * 3600
        for name, rate in rates.items():
            sched = rate * MAX_CHUNK * 3600
            limit = "the workers (compute)" if compute <= sched else "the scheduler"
            print(f"  {label}: workers {compute:,.0f} cases/h; scheduler ({name}, "
                  f"{rate:.0f} tasks/s) {sched:,.0f} cases/h -> {min(compute, sched):,.0f} "
                  f"cases/h, limited by {limit}")
    study = 20 * 6 * 100
    print(f"  envelope x scenario x Monte Carlo: 20 flight conditions x 6 scenarios x 100 "
          f"draws = {study:,} NCL path12 cases: {study / (workers / ncl_case_s) / 60:.1f} min "
          f"of compute on {workers} workers")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="fewer cases (a smoke run)")
    parser.add_argument("--eme-step", type=float, default=0.1,
                        help="communication step of the 1000-case EME study [s]")
    args = parser.parse_args()
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores; python "
          f"{sys.version.split()[0]}")
    with tempfile.TemporaryDirectory(prefix="batch-speed-") as folder:
        ncl, eme = _prebuilt(folder)
        print("1. identity between schedulers (NCL + native EME, 4 cases)")
        identity(folder, ncl, eme)
        print("2. scaling on NCL cases")
        scaling(folder, ncl, 4 if args.quick else 8)
        print("3. Dask overhead per case")
        per_task, rate, ncl_case = overhead(folder, ncl, 200 if args.quick else 2000)
        print("4. native EME FMU study on path12")
        eme_case = eme_thousand(folder, eme, 100 if args.quick else 1000, args.eme_step)
        print("5. extrapolation to a 100-node cluster")
        extrapolate(ncl_case, eme_case, per_task, rate)


if __name__ == "__main__":
    main()
