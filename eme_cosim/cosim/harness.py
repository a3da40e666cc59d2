"""Side-by-side co-simulation of a reference FMU and candidate FMUs with fmpy.

:func:`run_side_by_side` instantiates every FMU once, initialises each on the first input
sample, and drives them in lockstep: at every communication point it sets the same inputs in
each FMU, reads all of its outputs, then calls fmi2DoStep with the same step. Inputs are the
rows of a ``time, W_f, A_n`` table held between rows (zero-order hold) and sampled on the
communication grid. A candidate with the normalised interface of the paper presets
(``W_f_norm`` ...) gets the inputs normalised with the ranges the reference FMU carries
(``norm.W_f.low/high``), so no range is guessed.

:func:`compare` turns the runs into the per-output metrics of ``metrics.json`` in normalised
units (:func:`eme_cosim.eme.metrics.compare_responses`); :func:`write_report` writes
``timeseries.csv``, ``metrics.json``, ``metrics.csv``, ``fmu_log.txt`` (the FMUs' FMI log
messages, e.g. extrapolation warnings), the PNG plots and ``index.html``, built in a
temporary sibling folder that replaces the report folder only when complete
(:func:`eme_cosim.data.atomic.atomic_dir`: an existing folder is replaced only if a previous
run wrote it). ``metrics.json`` is standard JSON: an undefined metric is ``null`` with its
reason (:func:`eme_cosim.eme.metrics.compare_output`), and a non-finite number anywhere else
is refused (:func:`eme_cosim.data.atomic.json_text`).
"""

import dataclasses
import math
import pathlib
import re
import time as _time

import numpy as np

from ..data.atomic import atomic_dir, write_json, write_text
from ..data.names import shown
from ..data.table import Table, write_table
from ..errors import InputDataError
from .runner import FmuRunner, StepRejected

INPUT_NAMES = ("W_f", "A_n")
NORM_SUFFIX = "_norm"
#: Most communication points of one run: every point's outputs are kept in memory (a 1e9 s
#: gap at 0.01 s would need hundreds of GiB), and 2e6 points are already hours of FMU calls.
MAX_COMMUNICATION_POINTS = 2_000_000
#: Names of the EME FMUs' local-linear-model outputs (A_1_2, ...), optional in a run.
LINEAR_OUTPUT = re.compile(r"^[ABCD]_\d+_\d+$")


@dataclasses.dataclass
class FmuRun:
    """The recorded run of one FMU.

    Attributes
    ----------
    name : str
        Short name (the FMU file stem).
    fmu : str
        FMU path.
    outputs : dict
        ``output name -> numpy array`` on the communication grid (every output the FMU has).
    units : dict
        ``output name -> unit``.
    ranges : dict
        ``name -> (low, high)`` normalisation ranges the FMU carries (may be empty).
    wall_s : float
        Wall time spent in this FMU's calls (set, get, step) [s].
    realtime_factor : float or None
        Simulated time over ``wall_s`` (``None`` if no wall time was measured).
    messages : list of (int, str)
        FMI log messages.
    """

    name: str
    fmu: str
    outputs: dict
    units: dict
    ranges: dict
    wall_s: float
    realtime_factor: float
    messages: list


@dataclasses.dataclass
class SideBySide:
    """Result of :func:`run_side_by_side`: the input grid and every FMU's run."""

    time_s: np.ndarray
    inputs: dict
    step_s: float
    reference: FmuRun
    candidates: list


def communication_grid(table, step_s):
    """Inputs of *table* (``time, W_f, A_n``) held between rows, sampled every *step_s*.

    Returns
    -------
    tuple
        ``(time_s, {"W_f": array, "A_n": array})`` from the first to the last table time.

    Raises
    ------
    InputDataError
        On a non-positive or non-finite step, a table shorter than one step, or more than
        :data:`MAX_COMMUNICATION_POINTS` points.
    """
    table.require(("time",) + INPUT_NAMES)
    if not (step_s > 0 and math.isfinite(step_s)):
        raise InputDataError(f"communication step is {float(step_s)!r} s; expected a finite "
                             f"step > 0")
    t = np.asarray(table["time"], dtype=float)
    points = (t[-1] - t[0]) / step_s + 1e-9
    if not points < MAX_COMMUNICATION_POINTS:
        raise InputDataError(f"input table spans {float(t[-1] - t[0]):.6g} s: at a step of "
                             f"{step_s:g} s that is {points:.3g} communication points; expected "
                             f"at most {MAX_COMMUNICATION_POINTS} (a longer step or a shorter "
                             f"input)")
    n = int(math.floor(points))
    if n < 1:
        raise InputDataError(f"input table spans {float(t[-1] - t[0])!r} s; expected at least one "
                             f"communication step of {step_s} s")
    grid = t[0] + step_s * np.arange(n + 1)
    # zero-order hold: the row in force at each grid time (tolerance for float grids)
    rows = np.searchsorted(t, grid + 1e-9 * step_s, side="right") - 1
    return grid, {name: np.asarray(table[name], dtype=float)[rows] for name in INPUT_NAMES}


class _Driven:
    """One FMU in the lockstep loop, with its input mapping and timing."""

    def __init__(self, path, input_ranges, record_linear=True):
        self.path = pathlib.Path(path)
        self.runner = FmuRunner(path, instance_name=self.path.stem, logging_on=True)
        self.ranges = self.runner.normalisation_ranges()
        self.input_map = self._input_map(input_ranges)
        self.output_names = [o for o in self.runner.outputs
                             if record_linear or not LINEAR_OUTPUT.match(o)]
        self.records = []
        self.wall_s = 0.0

    def _input_map(self, input_ranges):
        """``FMU input name -> (physical input, None or (low, high))``."""
        mapping = {}
        for name in self.runner.inputs:
            base = name[:-len(NORM_SUFFIX)] if name.endswith(NORM_SUFFIX) else name
            if base not in INPUT_NAMES:
                raise InputDataError(f"{self.path}: input {shown(name)} is not one of "
                                     f"{', '.join(INPUT_NAMES)} (or their _norm forms)")
            if name.endswith(NORM_SUFFIX):
                rng = self.ranges.get(base) or input_ranges.get(base)
                if rng is None:
                    raise InputDataError(f"{self.path}: input {name} is normalised but no FMU "
                                         f"carries the range of {base} (norm.{base}.low/high)")
                mapping[name] = (base, rng)
            else:
                mapping[name] = (base, None)
        return mapping

    def values(self, inputs, k):
        """This FMU's input values at grid point *k* (normalised where it wants that)."""
        out = {}
        for name, (base, rng) in self.input_map.items():
            v = float(inputs[base][k])
            out[name] = v if rng is None else (v - rng[0]) / (rng[1] - rng[0])
        return out

    def initialize(self, inputs, start_s, stop_s):
        """Set up and initialise on the first grid point's inputs (timed)."""
        t0 = _time.perf_counter()
        self.runner.initialize(self.values(inputs, 0), start_time_s=start_s, stop_time_s=stop_s)
        self.wall_s += _time.perf_counter() - t0

    def advance(self, inputs, k, time_s, step_s):
        """Set the inputs of point *k*, record every output, then step (timed)."""
        t0 = _time.perf_counter()
        try:
            self.runner.set(self.values(inputs, k))
            self.records.append(self.runner.get(self.output_names))
            if step_s is not None:
                self.runner.step(time_s, step_s)
        except StepRejected as exc:
            raise StepRejected(f"{exc.function} of {self.path.name} at t={float(time_s)!r} s",
                               exc.status, exc.messages) from None
        self.wall_s += _time.perf_counter() - t0

    def result(self, duration_s):
        """The :class:`FmuRun` of this FMU over *duration_s* simulated seconds."""
        data = np.array(self.records, dtype=float).reshape(len(self.records), -1)
        outputs = {name: data[:, j] for j, name in enumerate(self.output_names)}
        units = {name: self.runner.unit(name) for name in self.output_names}
        # no measurable wall time: the factor is undefined (null in metrics.json)
        rtf = duration_s / self.wall_s if self.wall_s > 0 else None
        return FmuRun(self.path.stem, str(self.path), outputs, units, self.ranges, self.wall_s,
                      rtf, list(self.runner.messages))


def run_side_by_side(reference, candidates, table, step_s=0.01, progress=None,
                     record_linear=True):
    """Drive *reference* and *candidates* in lockstep on the inputs of *table*.

    Parameters
    ----------
    reference : path-like
        The reference FMU (normally the NCL FMU; it must carry the input ranges when a
        candidate is normalised-only).
    candidates : sequence of path-like
        Candidate FMUs; their file stems must differ.
    table : Table
        ``time [s], W_f [kg/s], A_n [m2]`` rows held until the next row.
    step_s : float
        Communication step [s].
    progress : eme_cosim.progress.Progress, optional
        Advanced once per communication point.
    record_linear : bool
        Also read the EME FMUs' local linear model outputs (``A_1_1`` ...) at every point;
        they cost a linearization per read, so the timing is lower with them.

    Returns
    -------
    SideBySide

    Raises
    ------
    InputDataError
        On a bad table, step, or FMU interface.
    StepRejected
        If an FMU refuses a step (the message names the FMU's own log messages).
    """
    stems = [pathlib.Path(p).stem for p in [reference, *candidates]]
    dupes = sorted({s for s in stems if stems.count(s) > 1})
    if dupes:
        raise InputDataError(f"FMU names {', '.join(dupes)} repeat; expected distinct file "
                             f"stems (they name the candidates in the report)")
    grid, inputs = communication_grid(table, step_s)
    driven = []
    try:
        ref = _Driven(reference, {}, record_linear)
        driven.append(ref)
        for path in candidates:
            driven.append(_Driven(path, ref.ranges, record_linear))
        for d in driven:
            d.initialize(inputs, grid[0], grid[-1])
        for k in range(len(grid)):
            step = step_s if k + 1 < len(grid) else None
            for d in driven:
                d.advance(inputs, k, grid[k], step)
            if progress is not None:
                progress.update()
        duration = float(grid[-1] - grid[0])
        runs = [d.result(duration) for d in driven]
    finally:
        for d in driven:
            d.runner.close()
    return SideBySide(grid, inputs, step_s, runs[0], runs[1:])


def normalised_outputs(run, reference):
    """The outputs of *run* that *reference* also has, normalised with FMU metadata.

    The compared outputs are those the reference has in normalised form (``X_norm``). A
    physical output ``X`` of *run* is normalised with the reference FMU's ``norm.X`` range
    (so reference and candidate share one scale); a run with only ``X_norm`` (the paper
    presets) contributes that directly.

    Returns
    -------
    dict
        ``X -> normalised array`` for every comparable output name ``X``.
    """
    out = {}
    for name in reference.outputs:
        if not name.endswith(NORM_SUFFIX) or name.startswith("alpha_"):
            continue
        base = name[:-len(NORM_SUFFIX)]
        rng = reference.ranges.get(base)
        if base in run.outputs and rng is not None:
            out[base] = (np.asarray(run.outputs[base], dtype=float) - rng[0]) / (rng[1] - rng[0])
        elif name in run.outputs:
            out[base] = np.asarray(run.outputs[name], dtype=float)
    return out


def compare(result):
    """Per-candidate, per-output metrics in normalised units (the ``metrics.json`` content).

    Returns
    -------
    dict
        ``{"reference": {...}, "candidates": {NAME: {"fmu", "wall_s", "realtime_factor",
        "outputs": {OUTPUT: {"sse", "rmse", "r2", "max_abs", "fit_percent",
        "plateau_errors"}}}}, "settings": {...}}``.
    """
    from ..eme.metrics import compare_responses

    ref = result.reference
    ref_norm = normalised_outputs(ref, ref)
    metrics = {"reference": _timing(ref), "candidates": {},
               "settings": {"step_s": result.step_s, "start_s": float(result.time_s[0]),
                            "stop_s": float(result.time_s[-1]),
                            "samples": int(len(result.time_s)),
                            "units": "normalised (reference FMU norm.* ranges)"}}
    for cand in result.candidates:
        cand_norm = normalised_outputs(cand, ref)
        names = [n for n in ref_norm if n in cand_norm]
        if not names:
            raise InputDataError(f"candidate {cand.fmu} shares no output with the reference "
                                 f"{ref.fmu}; expected e.g. n_HC or n_HC_norm")
        reference = Table(time=result.time_s, **result.inputs, **{n: ref_norm[n] for n in names})
        candidate = Table(time=result.time_s, **{n: cand_norm[n] for n in names})
        entry = _timing(cand)
        entry["outputs"] = compare_responses(reference, candidate, names, inputs=INPUT_NAMES)
        metrics["candidates"][cand.name] = entry
    return metrics


def _timing(run):
    return {"fmu": run.fmu, "wall_s": run.wall_s, "realtime_factor": run.realtime_factor}


def timeseries_table(result):
    """``time, W_f, A_n`` and every FMU's outputs as ``<name>.<output>`` columns."""
    table = Table(time=result.time_s, **result.inputs)
    for run in [result.reference, *result.candidates]:
        for name, values in run.outputs.items():
            table[f"{run.name}.{name}"] = values
    return table


METRIC_COLUMNS = ("sse", "rmse", "r2", "max_abs", "fit_percent")


def _csv_number(value):
    """A metrics.csv cell: the float's repr, empty for an undefined (``None``) value."""
    return "" if value is None else repr(float(value))


def write_metrics(metrics, out_dir):
    """Write ``metrics.json`` and ``metrics.csv`` into *out_dir* (each atomically).

    Parameters
    ----------
    metrics : dict
        As returned by :func:`compare`.
    out_dir : path-like
        An existing folder.
    """
    out_dir = pathlib.Path(out_dir)
    write_json(out_dir / "metrics.json", json_safe(metrics))
    lines = ["fmu,role,output," + ",".join(METRIC_COLUMNS)
             + ",plateau_errors,wall_s,realtime_factor"]
    ref = metrics["reference"]
    lines.append(f"{pathlib.Path(ref['fmu']).stem},reference,,,,,,,,"
                 f"{_csv_number(ref['wall_s'])},{_csv_number(ref['realtime_factor'])}")
    for name, entry in metrics["candidates"].items():
        for output, m in entry["outputs"].items():
            values = ",".join(_csv_number(m[c]) for c in METRIC_COLUMNS)
            plateaus = ";".join(_csv_number(v) for v in m["plateau_errors"])
            lines.append(f"{name},candidate,{output},{values},{plateaus},"
                         f"{_csv_number(entry['wall_s'])},"
                         f"{_csv_number(entry['realtime_factor'])}")
    write_text(out_dir / "metrics.csv", "\n".join(lines) + "\n")


def json_safe(value):
    """*value* with numpy arrays and scalars as Python lists, floats, ints and bools.

    Non-finite floats are kept: :func:`eme_cosim.data.atomic.json_text` refuses them (one
    policy for every JSON file: an undefined result is ``None`` with a reason, made where it
    is computed; any other non-finite number is an error, never a token or a string).
    """
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    return value


def write_report(result, out_dir, title="FMU side-by-side validation"):
    """Write every artefact of a side-by-side run into *out_dir*.

    Parameters
    ----------
    result : SideBySide
        The run.
    out_dir : path-like
        The report folder: built in a temporary sibling folder and renamed to *out_dir* when
        complete; an existing *out_dir* must be empty or written by a previous run (it
        carries :data:`eme_cosim.data.atomic.OUTPUT_MARKER`), else
        :class:`eme_cosim.data.atomic.OutputRefused` and nothing is written.
    title : str
        Heading of ``index.html``.

    Returns
    -------
    dict
        The metrics (as in ``metrics.json``).
    """
    from ..report.html import validation_page
    from ..report.plots import plot_side_by_side

    metrics = compare(result)
    with atomic_dir(out_dir, "validate") as work:
        write_table(work / "timeseries.csv", timeseries_table(result))
        write_metrics(metrics, work)
        ref_norm = normalised_outputs(result.reference, result.reference)
        cand_norm = {c.name: normalised_outputs(c, result.reference)
                     for c in result.candidates}
        images = plot_side_by_side(result.time_s, result.inputs, result.reference.name,
                                   ref_norm, cand_norm, work)
        log = fmu_log(result)
        write_text(work / "fmu_log.txt", "".join(f"{line}\n" for line in log))
        write_text(work / "index.html", validation_page(title, metrics, images, log))
    return metrics


def fmu_log(result):
    """Every FMI log message of the run as ``"<fmu>: <status>: <text>"`` lines."""
    from .runner import STATUS_NAMES

    return [f"{run.name}: {STATUS_NAMES[status]}: {text}"
            for run in [result.reference, *result.candidates] for status, text in run.messages]
