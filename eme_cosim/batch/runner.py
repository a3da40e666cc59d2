"""Running many tasks at once on Dask: the schedulers, and the study loop.

Schedulers (``--scheduler``):

- ``local`` (default): a ``dask.distributed.LocalCluster`` on this machine, ``--workers``
  worker processes with one thread each (no set-up; the FMUs are read from their files).
- ``processes``: dask's local multiprocessing scheduler (no distributed scheduler, no
  nannies), a pool of ``--workers`` spawned processes.
- ``threads``: dask's local threaded scheduler, ``--workers`` threads in this process (each
  thread has its own FMU instances; a Python FMU holds the GIL, so this helps native FMUs).
- ``serial``: no Dask; every task in this process, in order (the baseline of the targets).
- ``tcp://host:8786`` (any other value): an existing Dask scheduler; the job, with the FMU
  files' bytes inside, is scattered to every worker once (no shared file system assumed).

Every scheduler calls ``on_result`` in this process as tasks finish (in any order); a task
that raises on the worker side (a killed worker) is reported with its exception.
:func:`run_study` is the ``eme-cosim batch`` loop: finished cases are written as part files
as they come (see :mod:`.results`), Ctrl-C stops cleanly keeping them, and ``resume``
skips the cases already in the output folder.
"""

import contextlib
import dataclasses
import hashlib
import json
import logging
import pathlib
import shutil
import tempfile
import time

from .. import interrupts
from ..data.atomic import OUTPUT_MARKER, OutputRefused, check_output_dir, write_json, write_text
from ..errors import InputDataError, ValidationError
from . import results
from .case import STOP, FmuSource, Job, run_cases
from .study import _headed

LOG = logging.getLogger(__name__)

LOCAL_SCHEDULERS = ("local", "processes", "threads", "serial")
#: Finished rows are written as a part file at least this often [s] (and every
#: :data:`FLUSH_ROWS` rows), so an interrupted run loses at most this much work.
FLUSH_S = 1.0
FLUSH_ROWS = 500
KIND = "batch"
#: Cases per task: enough tasks per worker to balance the load, few enough that the
#: scheduler's cost per task (milliseconds) stays small against short cases.
TASKS_PER_WORKER = 16
MAX_CHUNK = 32


class Interrupted(Exception):
    """The study was stopped (Ctrl-C); finished cases are kept.

    Parameters
    ----------
    done : int
        Cases finished (in the output folder).
    total : int
        Cases of the study.

    Attributes
    ----------
    done, total : int
        Cases finished (in the output folder) and cases of the study.
    """

    def __init__(self, done, total):
        self.done, self.total = done, total
        super().__init__(f"interrupted: {done} of {total} cases finished and kept; "
                         f"--resume completes the study")


# --------------------------------------------------------------------------- schedulers
def _ignore_sigint():
    """Pool initializer: Ctrl-C goes to the client, which stops the pool (no worker traces)."""
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_tasks(func, shared, items, on_result, scheduler="local", workers=2):
    """Run ``func(shared, key, args)`` for every ``(key, args)`` of *items* on *scheduler*.

    Parameters
    ----------
    func : callable
        A module-level function (picklable), run on the workers.
    shared : object
        Its first argument, the same for every task (shipped once per worker where the
        scheduler allows it).
    items : list of (str, object)
        Task keys (unique) and arguments.
    on_result : callable
        ``on_result(key, result, error)`` in this process as each task finishes; *error* is
        the exception of a task that failed outside *func* (a killed worker), else ``None``.
    scheduler : str
        ``local``, ``processes``, ``threads``, ``serial`` or a scheduler address.
    workers : int
        Worker processes (``local``, ``processes``) or threads (``threads``).
    """
    if not items:
        return
    if scheduler == "serial":
        for key, args in items:
            # Ctrl-C swallowed by a ctypes callback of the last case (eme_cosim.interrupts)
            interrupts.raise_pending()
            on_result(key, func(shared, key, args), None)
    elif scheduler in ("threads", "processes"):
        _run_dask_local(func, shared, items, on_result, scheduler, workers)
    else:
        _run_distributed(func, shared, items, on_result, scheduler, workers)


def _run_dask_local(func, shared, items, on_result, scheduler, workers):
    import concurrent.futures
    import multiprocessing

    import dask
    from dask.callbacks import Callback

    prefix = "eme-cosim-task-"
    graph = {"eme-cosim-shared": shared}
    keys = []
    for key, args in items:
        graph[prefix + key] = (func, "eme-cosim-shared", key, (_quote, args))
        keys.append(prefix + key)

    class Report(Callback):
        def _posttask(self, key, result, dsk, state, worker_id):
            if isinstance(key, str) and key.startswith(prefix):
                on_result(key[len(prefix):], result, None)

    if scheduler == "threads":
        pool = concurrent.futures.ThreadPoolExecutor(workers)
        get = dask.threaded.get
        extra = {}
    else:
        pool = concurrent.futures.ProcessPoolExecutor(
            workers, mp_context=multiprocessing.get_context("spawn"), initializer=_ignore_sigint)
        get = dask.multiprocessing.get
        extra = {"chunksize": 1}
    try:
        with Report():
            get(graph, keys, num_workers=workers, pool=pool, **extra)
    except KeyboardInterrupt:
        # stop now rather than after the running chunks: threads finish their current case
        # (STOP), worker processes are ended (their cases are not recorded, so rerun later)
        STOP.set()
        for process in list((getattr(pool, "_processes", None) or {}).values()):
            process.terminate()
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)
        STOP.clear()


def _quote(args):
    """Identity: keeps the task's arguments from being read as part of the graph."""
    return args


def _run_distributed(func, shared, items, on_result, scheduler, workers):
    import contextlib

    import distributed  # noqa: F401 - creates its loggers, so they can be quietened first

    # distributed logs every worker start and stop at INFO, and connection resets while a
    # cluster shuts down as errors; a failed case is reported in its row instead
    quiet = not logging.getLogger().isEnabledFor(logging.DEBUG)
    loggers = {name: logging.getLogger(name) for name in list(logging.root.manager.loggerDict)
               if name.split(".")[0] in ("distributed", "tornado", "asyncio")}
    levels = {name: lg.level for name, lg in loggers.items()}
    try:
        if quiet:
            for lg in loggers.values():
                lg.setLevel(logging.CRITICAL)
        with contextlib.ExitStack() as stack:
            _distributed(func, shared, items, on_result, scheduler, workers, stack)
    finally:
        for name, level in levels.items():
            loggers[name].setLevel(level)


def _distributed(func, shared, items, on_result, scheduler, workers, stack):
    from distributed import Client, LocalCluster, as_completed

    if scheduler == "local":
        cluster = stack.enter_context(LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
            silence_logs=logging.CRITICAL))
        client = stack.enter_context(Client(cluster))
    else:
        try:
            client = stack.enter_context(Client(scheduler, timeout=30))
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputDataError(f"--scheduler {scheduler!r}: cannot connect to a Dask "
                                 f"scheduler there ({exc}); expected local, processes, "
                                 f"threads, serial or the address of a running scheduler "
                                 f"(tcp://host:8786)") from None
        if hasattr(shared, "shipped"):
            shared = shared.shipped()
    futures = {}
    try:
        [shared_future] = client.scatter([shared], broadcast=True, hash=False)
        token = hashlib.sha256(str(time.time_ns()).encode()).hexdigest()[:8]
        for key, args in items:
            future = client.submit(func, shared_future, key, args, key=f"{key}-{token}",
                                   pure=False)
            futures[future.key] = (key, future)
        for future in as_completed([f for _, f in futures.values()]):
            key = futures[future.key][0]
            try:
                result, error = future.result(), None
            except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: the cases' status
                result, error = None, exc
            on_result(key, result, error)
            future.release()
    finally:
        if futures:
            client.cancel([f for _, f in futures.values()])


# --------------------------------------------------------------------------- preparing a job
def _digest(path):
    return hashlib.sha256(pathlib.Path(path).read_bytes()).hexdigest()


def build_fmus(study, folder):
    """The FMU file of every entry of *study*: ready FMUs as they are, models and builtins
    built into *folder* (``<name>.fmu``) unless already there.

    Parameters
    ----------
    study : eme_cosim.batch.study.Study
        The study.
    folder : path-like
        Where built FMUs go.

    Returns
    -------
    dict
        ``name -> path``.
    """
    folder = pathlib.Path(folder)
    paths = {}
    for name, entry in study.fmus.items():
        if entry.fmu is not None:
            paths[name] = entry.fmu
            continue
        out = folder / f"{name}.fmu"
        if not out.is_file():
            folder.mkdir(parents=True, exist_ok=True)
            if entry.builtin == "ncl":
                from ..fmu.pythonfmu_build import build_ncl_fmu
                build_ncl_fmu(out, dt_s=entry.dt)
            elif entry.native:
                from ..fmu.native_build import build_native_fmu
                build_native_fmu(entry.model, out, dt_max_s=entry.dt,
                                 linear_outputs=entry.linear_outputs)
            else:
                from ..fmu.pythonfmu_build import build_eme_fmu
                build_eme_fmu(entry.model, out, dt_max_s=entry.dt,
                              linear_outputs=entry.linear_outputs)
        paths[name] = out
    return paths


def make_job(study, fmu_paths):
    """The :class:`~eme_cosim.batch.case.Job` of *study* with its FMUs at *fmu_paths*,
    checking the axis targets and metric outputs against the FMUs' interfaces.

    Parameters
    ----------
    study : eme_cosim.batch.study.Study
        The study.
    fmu_paths : dict
        ``name -> FMU file``.

    Returns
    -------
    Job

    Raises
    ------
    eme_cosim.errors.ValidationError
        Listing every target or output name the FMUs do not have.
    """
    from fmpy import read_model_description

    problems, sources, outputs = [], {}, set()
    needs = _scenario_needs(study)
    for name, path in fmu_paths.items():
        try:
            md = read_model_description(str(path))
        except Exception as exc:  # noqa: BLE001 - fmpy raises many types for a bad file
            problems.append(f"[fmus.{name}]: {str(path)!r} is not a readable FMU ({exc})")
            continue
        params = tuple(v.name for v in md.modelVariables
                       if v.causality == "parameter" and v.type == "Real")
        have = {v.name: v.causality for v in md.modelVariables}
        outputs |= {v.name for v in md.modelVariables if v.causality == "output"}
        for variable, (causality, why) in needs.items():
            if have.get(variable) != causality:
                problems.append(f"[fmus.{name}]: no {causality} {variable!r}, which {why} "
                                f"needs")
        sources[name] = FmuSource(name, _digest(path), str(path), None, params)
    if any(spec.drives == "closed-loop" for spec in study.scenarios.values()):
        # the closed-loop table's own columns (the master's and the controller's)
        from ..cosim.closed_loop import LEADING, FmuController
        outputs |= (set(LEADING) | set(FmuController.OUTPUTS) | {"EPR_offset"}) - {"time"}
    targets = {}
    for axis in study.axes:
        targets[axis.name] = axis.target
        if not axis.target.startswith("input."):
            fmu, _, variable = axis.target.partition(".")
            if fmu in sources and variable not in sources[fmu].parameters:
                problems.append(f"[axes.{axis.name}].target {axis.target!r}: {fmu} has no Real "
                                f"parameter {variable!r} (parameters: "
                                f"{', '.join(sources[fmu].parameters[:12]) or 'none'})")
    m = study.metrics
    for key in ("outputs", "final", "peak"):
        for output in m[key] or ():
            if output not in outputs:
                problems.append(f"[metrics].{key}: no FMU has the output {output!r}")
    for output in study.series:
        if output != "*" and output not in outputs:
            problems.append(f"[outputs].series: no FMU has the output {output!r}")
    if problems:
        raise ValidationError(_headed(study.path, problems))
    order = list(sources)
    if study.reference is not None:
        order.remove(study.reference)
        order.insert(0, study.reference)
    return Job(fmus=tuple(sources[n] for n in order), reference=study.reference,
               scenarios=dict(study.scenarios), targets=targets, step_s=study.step_s,
               timeout_s=study.timeout_s, hard_timeout=study.hard_timeout,
               compare=tuple(m["compare"]) if study.reference is not None else (),
               outputs=None if m["outputs"] is None else tuple(m["outputs"]),
               final=tuple(m["final"]), peak=tuple(m["peak"]), series=tuple(study.series))


def _scenario_needs(study):
    """``variable -> (causality, which scenario needs it)`` beyond the W_f, A_n inputs every
    input-driven scenario needs (those the harness checks when a case starts)."""
    from ..cosim.closed_loop import PLANT_INPUTS, PLANT_OUTPUTS
    from .scenarios import FLIGHT_COLUMNS

    needs = {}
    for name, spec in study.scenarios.items():
        if spec.kind == "flight-profile":
            needs.update({v: ("input", f"flight-profile scenario {name}")
                          for v in FLIGHT_COLUMNS})
        elif spec.drives == "closed-loop":
            needs.update({v: ("input", f"closed-loop scenario {name} (the plant)")
                          for v in PLANT_INPUTS})
            needs.update({v: ("output", f"closed-loop scenario {name} (the plant)")
                          for v in PLANT_OUTPUTS})
    return needs


def axis_types(study):
    """``[(column, arrow type name)]`` of the axis columns, ``scenario`` first."""
    out = [("scenario", "string")]
    for axis in study.axes:
        ints = all(isinstance(v, int) for v in axis.values)
        out.append((axis.name, "int64" if ints else "float64"))
    return out


# --------------------------------------------------------------------------- the output folder
def _marker_kind(out_dir):
    try:
        return json.loads((out_dir / OUTPUT_MARKER).read_text()).get("kind")
    except (OSError, ValueError, AttributeError):
        return None


def open_output(study, out_dir, resume):
    """Check *out_dir* for *study* before anything runs; returns whether it holds a run.

    A new or empty folder is accepted. A folder of a previous batch run of the same study is
    accepted with *resume* only (nothing in it is deleted); anything else is refused.

    Parameters
    ----------
    study : eme_cosim.batch.study.Study
        The study.
    out_dir : pathlib.Path
        The output folder.
    resume : bool
        ``--resume``.

    Returns
    -------
    bool
        True if *out_dir* holds a previous run of this study (to be resumed).
    """
    check_output_dir(out_dir, "--out")
    if not out_dir.is_dir() or not any(out_dir.iterdir()):
        return False
    if _marker_kind(out_dir) != KIND:
        raise OutputRefused(f"--out {str(out_dir)!r} was written by another eme-cosim command, "
                            f"not by batch; expected a new or empty folder")
    if not resume:
        raise OutputRefused(f"--out {str(out_dir)!r} holds a previous batch run; use --resume "
                            f"to complete it, or a new folder (nothing is overwritten)")
    try:
        info = json.loads((out_dir / "study.json").read_text())
    except (OSError, ValueError):
        info = {}
    if info.get("digest") != study.digest:
        raise OutputRefused(f"--out {str(out_dir)!r} holds a run of a different study file "
                            f"(its study.json digest differs from {study.path.name}); "
                            f"--resume continues the same study only")
    return True


def _install(study, out_dir, built):
    """Create *out_dir* with its marker, the study and the built FMUs."""
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text(out_dir / OUTPUT_MARKER,
               json.dumps({"written_by": "eme-cosim", "kind": KIND}) + "\n")
    write_text(out_dir / "study.toml", study.text)
    write_json(out_dir / "study.json", {"name": study.name, "file": str(study.path),
                                        "digest": study.digest, "cases": study.n_cases})
    if built.is_dir():
        (out_dir / "fmus").mkdir(exist_ok=True)
        for fmu in built.glob("*.fmu"):
            shutil.move(str(fmu), str(out_dir / "fmus" / fmu.name))


# --------------------------------------------------------------------------- the study loop
@dataclasses.dataclass
class StudyResult:
    """What :func:`run_study` did.

    Attributes
    ----------
    out_dir : pathlib.Path
        The study's output folder.
    total : int
        Cases of the study.
    skipped : int
        Cases already in the folder (``--resume``), not run again.
    ran : int
        Cases run by this call.
    failed : int
        Of those, the cases that failed (their status is the error message).
    wall_s : float
        Wall time of the call [s].
    """

    out_dir: pathlib.Path
    total: int
    skipped: int
    ran: int
    failed: int
    wall_s: float


class _Sink:
    """Finished rows to part files (every :data:`FLUSH_S` s) and series files."""

    def __init__(self, out_dir, axes, values):
        self.out_dir, self.axes, self.values = out_dir, axes, values
        self.pending, self.last = [], time.perf_counter()
        self.count = self.failed = 0

    def add(self, key, row, error):
        if row is None:   # the task failed outside run_case (a killed worker)
            from ..errors import one_line
            row = {"case": key, "status": one_line(f"{type(error).__name__}: {error}"),
                   "wall_s": 0.0, "metrics": {}, "series": None}
        row["values"] = self.values[key]
        if row["series"] is not None:
            results.write_series(self.out_dir, key, row["series"])
        self.pending.append(row)
        self.count += 1
        self.failed += row["status"] != "ok"
        if len(self.pending) >= FLUSH_ROWS or time.perf_counter() - self.last >= FLUSH_S:
            self.flush()

    def flush(self):
        if self.pending:
            results.write_part(self.out_dir, results.rows_table(self.pending, self.axes))
            self.pending = []
        self.last = time.perf_counter()


def run_study(study, out_dir, scheduler="local", workers=2, resume=False, quiet=False,
              retry_failed=False):
    """Run every case of *study* (those not yet in *out_dir* with *resume*).

    Parameters
    ----------
    study : eme_cosim.batch.study.Study
        A loaded study.
    out_dir : path-like
        The output folder (see :func:`open_output`).
    scheduler : str
        See the module docstring.
    workers : int
        Workers (processes or threads).
    resume : bool
        Continue the run in *out_dir*, skipping finished cases.
    quiet : bool
        No progress bar.
    retry_failed : bool
        With *resume*: also run again the cases that failed (their rows are replaced);
        without it a failed case counts as done, like an ok one.

    Returns
    -------
    StudyResult

    Raises
    ------
    Interrupted
        On Ctrl-C, after writing the finished cases and the summary.
    """
    from .summary import write_summary

    out_dir = pathlib.Path(out_dir)
    existing = open_output(study, out_dir, resume)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="eme-cosim-batch-build-") as tmp:
        built = out_dir / "fmus" if existing else pathlib.Path(tmp) / "fmus"
        paths = build_fmus(study, built)
        job = make_job(study, paths)         # every check done: now the folder is written
        if not existing:
            _install(study, out_dir, built)
            paths = {n: (out_dir / "fmus" / p.name if p.parent == built else p)
                     for n, p in paths.items()}
            job = make_job(study, paths)
    done = results.finished(out_dir) if existing else None
    if done is not None and retry_failed:
        done = results.drop_failed(out_dir)
    done_ids = set(done.column("case").to_pylist()) if done is not None else set()
    cases = [(cid, values) for cid, values in study.cases() if cid not in done_ids]
    # serial: one case per task (no scheduler cost to amortise; Ctrl-C loses no finished case)
    chunks = chunked(cases, workers) if scheduler != "serial" else [(c, [(c, v)]) for c, v in cases]
    sink = _Sink(out_dir, axis_types(study), dict(cases))
    bar = _bar(len(done_ids), study.n_cases, quiet)
    interrupted = False
    members = dict(chunks)

    def on_result(key, rows, error):
        chunk = members[key] if rows is None else members[key][:len(rows)]
        for k, (cid, _) in enumerate(chunk):
            sink.add(cid, None if rows is None else rows[k], error)
        bar.update(len(chunk))

    try:
        with interrupts.recorded():
            run_tasks(run_cases, job, chunks, on_result, scheduler, workers)
            interrupts.raise_pending()      # swallowed by a ctypes callback in the last case
    except KeyboardInterrupt:
        interrupted = True
    finally:
        bar.close()
        sink.flush()
        table = results.consolidate(out_dir)
        if table is not None:
            write_summary(out_dir, study, table)
    result = StudyResult(out_dir, study.n_cases, len(done_ids), sink.count, sink.failed,
                         time.perf_counter() - start)
    if interrupted:
        raise Interrupted(0 if table is None else table.num_rows, study.n_cases)
    return result


def chunked(cases, workers):
    """*cases* in task-sized chunks ``[(key, [(case id, values), ...]), ...]``.

    Parameters
    ----------
    cases : list of (str, dict)
        The cases to run.
    workers : int
        Workers sharing them.

    Returns
    -------
    list of (str, list)
    """
    import math

    size = max(1, min(MAX_CHUNK, math.ceil(len(cases) / (TASKS_PER_WORKER * workers))))
    return [(cases[k][0], cases[k:k + size]) for k in range(0, len(cases), size)]


def _bar(initial, total, quiet):
    from ..progress import Progress
    return Progress(total, "batch", quiet=quiet, initial=initial, unit="case")
