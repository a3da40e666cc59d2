"""One case of a batch study, as a worker runs it.

The :class:`Job` (FMUs, scenarios, metrics: everything but the case's axis values) is
shipped to the workers once; :func:`run_case` runs one case and returns its row. A worker
extracts and instantiates each FMU once per thread (a ``threading.local`` cache: an FMU
instance is never shared between threads) and calls ``fmi2Reset`` between cases, so the
cost of loading an FMU (0.8 s for the NCL FMU) is paid once per worker, not per case.
A case on a reset instance gives bit-identical results to one on a fresh instance (tests).
The FMUs are driven by :func:`eme_cosim.cosim.direct.run_grid` (the harness's input mapping,
direct fmi2 calls on preallocated arrays: the harness's results bit for bit, at about a
tenth of fmpy's per-call cost); ``closed-loop`` scenarios run
:func:`eme_cosim.cosim.closed_loop.run_closed_loop` with each FMU as the plant.

FMUs travel as bytes when the job says so (a scheduler on another machine: no shared file
system); each worker process writes them once to its own temporary folder. A case that
fails (a rejected step, a solver failure, an FMU error, the per-case timeout) returns its
message as ``status``; its instances are discarded (the next case instantiates afresh).
"""

import atexit
import dataclasses
import os
import pathlib
import shutil
import tempfile
import threading
import time

import numpy as np

from ..cosim.compare import compare
from ..cosim.direct import run_grid
from ..cosim.runner import FmuRunner
from ..cosim.sidebyside import DrivenFmu, SideBySide, communication_grid, input_names
from ..errors import EmeCosimError
from .scenarios import case_inputs

#: Status of a case that ran to the end.
OK = "ok"
#: Set by the client on Ctrl-C under the threaded scheduler: a chunk stops after its
#: current case (its rows are not recorded; the cases run again with --resume).
STOP = threading.Event()


class CaseTimeout(EmeCosimError, RuntimeError):
    """A case ran longer than the study's per-case ``timeout``."""


@dataclasses.dataclass(frozen=True)
class FmuSource:
    """An FMU as the workers get it: by path (same machine) or as bytes (anywhere).

    Attributes
    ----------
    name : str
        The FMU's name in the study.
    digest : str
        SHA-256 of the file (the workers' cache key).
    path : str
        The file on the client's machine.
    data : bytes or None
        The file content, when shipped.
    parameters : tuple of str
        Names of the FMU's Real parameters (settable per case).
    """

    name: str
    digest: str
    path: str
    data: bytes = None
    parameters: tuple = ()


@dataclasses.dataclass(frozen=True)
class Job:
    """Everything the workers need besides the case's axis values.

    Attributes
    ----------
    fmus : tuple of FmuSource
        Reference first (when there is one).
    reference : str or None
        Name of the reference FMU.
    scenarios : dict
        ``name -> ScenarioSpec``.
    targets : dict
        ``axis name -> target`` (``input.noise`` ... or ``FMU.PARAMETER``).
    step_s, timeout_s : float
        Communication step and per-case wall-time limit [s].
    compare : tuple of str
        Metrics vs the reference (``rmse`` ...) per candidate and output.
    outputs : tuple of str or None
        Outputs the metrics cover (``None``: all shared with the reference).
    final, peak : tuple of str
        Outputs whose final and peak (maximum) values are kept, per FMU that has them.
    series : tuple of str
        Outputs kept as time series (``("*",)``: every output).
    hard_timeout : bool
        Run each case in a case host process killed when the case overruns its timeout
        (:mod:`eme_cosim.batch.host`).
    """

    fmus: tuple
    reference: str
    scenarios: dict
    targets: dict
    step_s: float
    timeout_s: float
    compare: tuple
    outputs: tuple
    final: tuple
    peak: tuple
    series: tuple
    hard_timeout: bool = False

    def shipped(self):
        """This job with every FMU's bytes inside (for workers without the client's files)."""
        fmus = tuple(f if f.data is not None
                     else dataclasses.replace(f, data=pathlib.Path(f.path).read_bytes())
                     for f in self.fmus)
        return dataclasses.replace(self, fmus=fmus)


# --------------------------------------------------------------------------- worker caches
_THREAD = threading.local()
_LOCK = threading.Lock()
_FILES = {}        # digest -> FMU file in this process (shipped bytes written once)
_RUNNERS = []      # every cached runner of this process, closed at exit
_TEMP = {}


def _fmu_file(source):
    """A file holding *source* on this worker (written once per process when shipped)."""
    if source.data is None:
        return source.path
    with _LOCK:
        path = _FILES.get(source.digest)
        if path is None:
            if "dir" not in _TEMP:
                _TEMP["dir"] = tempfile.mkdtemp(prefix=f"eme-cosim-batch-{os.getpid()}-")
            path = os.path.join(_TEMP["dir"], f"{source.digest[:16]}.fmu")
            pathlib.Path(path).write_bytes(source.data)
            _FILES[source.digest] = path
        return path


def _runner(source):
    """This thread's instance of *source*: created once, reset before every later use."""
    cache = getattr(_THREAD, "runners", None)
    if cache is None:
        cache = _THREAD.runners = {}
    entry = cache.get(source.digest)
    if entry is None:
        runner = FmuRunner(_fmu_file(source), instance_name=source.name, logging_on=False)
        with _LOCK:
            _RUNNERS.append(runner)
        cache[source.digest] = entry = [runner, False]
    elif entry[1]:
        entry[0].fmu.reset()
    entry[1] = True          # used: the next case resets it first
    del entry[0].messages[:]  # this case's log only (the list is shared with the callback)
    return entry[0]


def _discard(source):
    """Close this thread's instance of *source* (after a failed case)."""
    cache = getattr(_THREAD, "runners", {})
    entry = cache.pop(source.digest, None)
    if entry is not None:
        with _LOCK:
            _RUNNERS.remove(entry[0])
        try:
            entry[0].close()
        except Exception:  # noqa: BLE001 - an instance after an error; the next case starts afresh
            pass


@atexit.register
def _close_all():
    for runner in _RUNNERS:
        try:
            runner.close()
        except Exception:  # noqa: BLE001 - process exit: best effort
            pass
    if "dir" in _TEMP:
        shutil.rmtree(_TEMP["dir"], ignore_errors=True)


# --------------------------------------------------------------------------- one case
def case_table(job, values):
    """The input table of the case with axis *values* (scenario, noise, seed, scaling).

    Parameters
    ----------
    job : Job
        What the workers need besides the case's axis values.
    values : dict
        ``axis name -> value`` of the case (``scenario`` among them).
    """
    noise, seed, scale = 0.0, 0, {}
    for axis, target in job.targets.items():
        if target == "input.noise":
            noise = values[axis]
        elif target == "input.seed":
            seed = values[axis]
        elif target.startswith("input.scale."):
            scale[target[len("input.scale."):]] = values[axis]
    return case_inputs(job.scenarios[values["scenario"]].table(), noise, seed, scale)


def _parameters(job, values):
    """``FMU name -> {parameter: value}`` of the case."""
    out = {}
    for axis, target in job.targets.items():
        if not target.startswith("input."):
            fmu, _, variable = target.partition(".")
            out.setdefault(fmu, {})[variable] = float(values[axis])
    return out


def simulate_case(job, values):
    """Run the FMUs of *job* in lockstep on the case with axis *values*.

    Parameters
    ----------
    job : Job
        The study's job.
    values : dict
        ``axis name -> value`` (with ``scenario``).

    Returns
    -------
    SideBySide
        The reference (or the first FMU) as ``reference``, the others as candidates.

    Raises
    ------
    CaseTimeout
        When the case runs longer than ``job.timeout_s``.
    eme_cosim.cosim.runner.StepRejected, eme_cosim.errors.EmeCosimError
        On an FMU or input error.
    """
    start = time.perf_counter()
    table = case_table(job, values)
    grid, inputs = communication_grid(table, job.step_s)
    params = _parameters(job, values)
    deadline = start + job.timeout_s

    def check(k):
        if time.perf_counter() > deadline:
            raise CaseTimeout(f"case ran longer than the timeout of {job.timeout_s:g} s "
                              f"(stopped at t={float(grid[k]):.6g} s of "
                              f"{float(grid[-1]):.6g} s)")

    names = input_names(table)
    driven = []
    try:
        for source in job.fmus:
            runner = _runner(source)
            d = DrivenFmu(runner.fmu_path, names, driven[0] if driven else None,
                          record_linear=False, runner=runner)
            driven.append(d)
            runner.set(params.get(source.name, {}))
            d.initialize(inputs, grid[0], grid[-1])
        run_grid(driven, inputs, grid, job.step_s, check)
    except BaseException:
        for source in job.fmus:
            _discard(source)
        raise
    duration = float(grid[-1] - grid[0])
    runs = [d.result(duration) for d in driven]
    for run, source in zip(runs, job.fmus):
        run.name = source.name
    return SideBySide(grid, inputs, job.step_s, runs[0], runs[1:],
                      {n: driven[0].units.get(n, "") for n in names})


def case_metrics(job, result):
    """The metric columns of one case (``FMU.OUTPUT.METRIC -> float or None``).

    Parameters
    ----------
    job : Job
        What the workers need besides the case's axis values.
    result : SideBySide
        The case's run (:func:`simulate_case`).
    """
    row = {}
    if job.reference is not None and job.compare:
        metrics = compare(result)
        for cand, entry in metrics["candidates"].items():
            for output, m in entry["outputs"].items():
                if job.outputs is None or output in job.outputs:
                    for name in job.compare:
                        row[f"{cand}.{output}.{name}"] = m[name]
    for run in [result.reference, *result.candidates]:
        for output in job.final:
            if output in run.outputs:
                row[f"{run.name}.{output}.final"] = float(run.outputs[output][-1])
        for output in job.peak:
            if output in run.outputs:
                row[f"{run.name}.{output}.peak"] = float(np.max(run.outputs[output]))
    return row


def case_series(job, result):
    """The kept time series of one case: ``column -> array`` (``time``, inputs, outputs).

    Parameters
    ----------
    job : Job
        What the workers need besides the case's axis values.
    result : SideBySide
        The case's run (:func:`simulate_case`).
    """
    out = {"time": result.time_s, **result.inputs}
    for run in [result.reference, *result.candidates]:
        for output, values in run.outputs.items():
            if "*" in job.series or output in job.series:
                out[f"{run.name}.{output}"] = values
    return out


def closed_loop_case(job, values):
    """Run the closed-loop scenario of *values* with each FMU of *job* as the plant.

    Parameters
    ----------
    job : Job
        The study's job.
    values : dict
        ``axis name -> value`` (``scenario`` names a ``closed-loop`` scenario).

    Returns
    -------
    tuple of dict
        ``(metrics, series or None)``: the numeric fields of each run's ``metrics.json``
        (``PLANT.outputs.n_LC.rise_time_s`` ...), ``final``/``peak`` of the table's columns,
        and the kept columns (``time``, ``PLANT.COLUMN``).

    Raises
    ------
    CaseTimeout
        When the case runs longer than ``job.timeout_s``.
    eme_cosim.errors.EmeCosimError
        On an FMU, controller or initialisation error.
    """
    import json

    from ..control.controller_file import Controller
    from ..control.scenarios import Scenario
    from ..cosim.closed_loop import (FmuController, FmuPlant, LawController, run_closed_loop,
                                     scenario_metrics)

    start = time.perf_counter()
    spec = dict(job.scenarios[values["scenario"]].params)
    scenario = Scenario(spec["scenario"])
    params = _parameters(job, values)

    def check(_fraction):
        if time.perf_counter() > start + job.timeout_s:
            raise CaseTimeout(f"case ran longer than the timeout of {job.timeout_s:g} s "
                              f"(closed-loop scenario {scenario.name}, "
                              f"{100 * _fraction:.0f} % done)")

    metrics, series = {}, ({"time": None} if job.series else None)
    for source in job.fmus:
        if spec["controller_fmu"]:
            driver = FmuController(_fmu_file(FmuSource(
                "controller", spec["controller_digest"], spec["controller_name"],
                spec["controller_data"])))
            controller = driver.controller
        else:
            controller = Controller(json.loads(spec["controller_data"]),
                                    source=f"controller file {spec['controller_name']}")
            driver = LawController(controller, job.step_s)
        try:
            plant = FmuPlant(_fmu_file(source))
            try:
                plant.runner.set(params.get(source.name, {}))
                result = run_closed_loop(plant, driver, scenario, step_s=job.step_s,
                                         progress=check)
            finally:
                plant.close()
        finally:
            driver.close()
        found = scenario_metrics(result, scenario, controller)
        for key in ("outputs", "limits", "saturation_s"):
            _numbers(f"{source.name}.{key}", found[key], metrics)
        table = result["table"]
        for output in job.final:
            if output in table:
                metrics[f"{source.name}.{output}.final"] = float(table[output][-1])
        for output in job.peak:
            if output in table:
                metrics[f"{source.name}.{output}.peak"] = float(np.max(table[output]))
        if series is not None:
            series["time"] = table["time"]
            for column, v in table.items():
                if column != "time" and ("*" in job.series or column in job.series):
                    series[f"{source.name}.{column}"] = v
    return metrics, series


def _numbers(prefix, value, out):
    """The numeric leaves of *value* (nested dicts) into *out* as ``prefix.key...``; a
    ``None`` (an undefined metric) is kept as ``None``."""
    if isinstance(value, dict):
        for key, item in value.items():
            _numbers(f"{prefix}.{key}", item, out)
    elif value is None or (isinstance(value, (int, float)) and not isinstance(value, bool)):
        out[prefix] = None if value is None else float(value)


def run_case(job, case_id, values):
    """Run one case and return its row; a failure is a row whose ``status`` is the message.

    Parameters
    ----------
    job : Job
        The study's job.
    case_id : str
        The case id (``c000042``).
    values : dict
        ``axis name -> value`` (with ``scenario``).

    Returns
    -------
    dict
        ``{"case", "status", "wall_s", "metrics": {...}, "series": dict or None}``.
    """
    from ..errors import one_line

    start = time.perf_counter()
    series = None
    try:
        if job.scenarios[values["scenario"]].drives == "closed-loop":
            metrics, series = closed_loop_case(job, values)
        else:
            result = simulate_case(job, values)
            metrics = case_metrics(job, result)
            if job.series:
                series = case_series(job, result)
        status = OK
    except Exception as exc:  # noqa: BLE001 - every failure of a case is its recorded status
        metrics = {}
        status = one_line(f"{type(exc).__name__}: {exc}")
    return {"case": case_id, "status": status, "wall_s": time.perf_counter() - start,
            "metrics": metrics, "series": series}


def run_cases(job, key, cases):
    """Run a chunk of cases (one task): :func:`run_case` for each ``(case id, values)``.

    Parameters
    ----------
    job : Job
        The study's job.
    key : str
        The chunk's task key.
    cases : list of (str, dict)
        Case ids and axis values.

    Returns
    -------
    list of dict
        One row per case, in order.
    """
    if job.hard_timeout:
        from .host import run_case_hosted as run
    else:
        run = run_case
    rows = []
    for case_id, values in cases:
        if STOP.is_set():
            break
        rows.append(run(job, case_id, values))
    return rows
