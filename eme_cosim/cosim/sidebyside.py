"""Side-by-side co-simulation of a reference FMU and candidate FMUs with fmpy.

:func:`run_side_by_side` instantiates every FMU once, initialises each on the first input
sample, and drives them in lockstep: at every communication point it sets the same inputs in
each FMU, reads all of its outputs, then calls fmi2DoStep with the same step. Inputs are the
columns of a ``time, <input>...`` table besides ``time`` (any names: every FMU must have each
of them, directly or through its name map), held between rows (zero-order hold) and sampled
on the communication grid. Input values are in the reference FMU's units; a candidate that
declares another convertible unit gets them converted (:mod:`.units`). A candidate with the
normalised interface of the paper presets (``W_f_norm`` ...) gets the inputs normalised with
the ranges the reference FMU carries (``norm.W_f.low/high``), so no range is guessed.

A **name map** per FMU (``{"Wf": "W_f", "N2": "n_HC"}``: the FMU's variable -> the common
name) lets FMUs that name things differently be driven and compared; every recorded output
is keyed by its common name. The metrics are :mod:`.compare`'s, the report files
:mod:`.report`'s.
"""

import dataclasses
import math
import pathlib
import re
import time as _time

import numpy as np

from ..data.names import check_name, shown
from ..data.paths import INPUT_NAMES
from ..data.table import Table, read_table
from ..errors import InputDataError
from .runner import FmuRunner, StepRejected
from .units import conversion, definitions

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
        ``output name -> numpy array`` on the communication grid (every output the FMU has,
        by its common name: the name map applied).
    units : dict
        ``output name -> unit`` (``""`` when the FMU declares none).
    ranges : dict
        ``name -> (low, high)`` normalisation ranges the FMU carries (may be empty).
    wall_s : float
        Wall time spent in this FMU's calls (set, get, step) [s].
    realtime_factor : float or None
        Simulated time over ``wall_s`` (``None`` if no wall time was measured).
    messages : list of (int, str)
        FMI log messages.
    unit_definitions : dict
        The FMU's unit definitions (:func:`eme_cosim.cosim.units.definitions`).
    variables : dict
        ``common name -> the FMU's own variable name`` where the name map renamed one.
    unset_inputs : list of str
        FMU inputs (its own names) the input table does not drive (held at their start
        values).
    """

    name: str
    fmu: str
    outputs: dict
    units: dict
    ranges: dict
    wall_s: float
    realtime_factor: float
    messages: list
    unit_definitions: dict = dataclasses.field(default_factory=dict)
    variables: dict = dataclasses.field(default_factory=dict)
    unset_inputs: list = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class SideBySide:
    """Result of :func:`run_side_by_side`: the input grid and every FMU's run.

    ``input_units`` holds the reference FMU's unit of every input (the table's units).

    Attributes
    ----------
    time_s : numpy.ndarray
        The communication points [s].
    inputs : dict
        ``input name -> values`` at the communication points (reference units).
    step_s : float
        Communication step [s].
    reference : FmuRun
        The reference FMU's run.
    candidates : list of FmuRun
        The candidates' runs, in the order given.
    input_units : dict
        The reference FMU's unit of every input (the table's units).
    """

    time_s: np.ndarray
    inputs: dict
    step_s: float
    reference: FmuRun
    candidates: list
    input_units: dict = dataclasses.field(default_factory=dict)


def input_names(table):
    """The input columns of *table*: every column besides ``time``, in table order.

    Parameters
    ----------
    table : mapping
        The input table.

    Returns
    -------
    tuple of str

    Raises
    ------
    InputDataError
        Without a ``time`` column or without any other column.
    """
    if "time" not in table:
        raise InputDataError("input table has no column 'time'; expected time [s] and one "
                             "column per FMU input")
    names = tuple(k for k in table if k != "time")
    if not names:
        raise InputDataError("input table has only the column 'time'; expected one column "
                             "per FMU input besides it")
    for name in names:
        check_name(name, "input column", InputDataError)
    return names


def read_inputs(path):
    """Read an input CSV: ``time`` strictly increasing, every other column an FMU input.

    Every cell of every column must be a finite number (the columns are all inputs);
    ``W_f`` and ``A_n``, where present, must be >= 0 as in :func:`eme_cosim.data.paths.
    read_input_path`.

    Parameters
    ----------
    path : path-like
        The CSV file.

    Returns
    -------
    Table
    """
    import csv

    with open(path, newline="") as handle:
        header = next(csv.reader(handle), [])
    columns = [h.strip() for h in header]
    table = read_table(path, required=columns, nonnegative=INPUT_NAMES, time_column="time")
    input_names(table)
    return table


def communication_grid(table, step_s):
    """Inputs of *table* (``time`` and input columns) held between rows, sampled every *step_s*.

    Parameters
    ----------
    table : mapping
        ``time`` [s] and one column per input (:func:`input_names`).
    step_s : float
        Communication step [s].

    Returns
    -------
    tuple
        ``(time_s, {input: array})`` from the first to the last table time.

    Raises
    ------
    InputDataError
        On a non-positive or non-finite step, a table shorter than one step, or more than
        :data:`MAX_COMMUNICATION_POINTS` points.
    """
    names = input_names(table)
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
    return grid, {name: np.asarray(table[name], dtype=float)[rows] for name in names}


def check_name_map(path, name_map, variables):
    """Validate the name map of one FMU: ``{FMU variable: common name}``.

    Parameters
    ----------
    path : path-like
        The FMU (for messages).
    name_map : mapping of str to str
        The FMU's variable names mapped to the names used in the table and the report.
    variables : collection of str
        The FMU's input and output names.

    Returns
    -------
    dict
        ``{FMU variable: common name}`` for every input and output (identity where unmapped).

    Raises
    ------
    InputDataError
        On a name the FMU does not have, an invalid common name, or two variables that
        would get one common name.
    """
    name_map = dict(name_map or {})
    problems = []
    for var, common in name_map.items():
        if var not in variables:
            problems.append(f"{shown(var)} is not an input or output of the FMU")
        try:
            check_name(common, f"map target of {shown(var)}", InputDataError)
        except InputDataError as exc:
            problems.append(str(exc))
    full = {v: name_map.get(v, v) for v in variables}
    seen = {}
    for var, common in full.items():
        if common in seen:
            problems.append(f"{shown(seen[common])} and {shown(var)} would both be "
                            f"{shown(common)}")
        seen[common] = var
    if problems:
        raise InputDataError(f"{path}: name map {_map_text(name_map)}: " + "; ".join(problems)
                             + "; expected FMU_NAME=COMMON_NAME pairs of distinct variables")
    return full


def _map_text(name_map):
    return ",".join(f"{shown(k)}={shown(v)}" for k, v in name_map.items()) or "(none)"


def _fmu_value(v, rng, convert):
    """A table value (float or array) in an FMU's unit (``a v + b``) and, for a normalised
    input, normalised with ``rng``: one rule for the point-wise and the whole-grid path."""
    if convert is not None:
        v = convert[0] * v + convert[1]
    return v if rng is None else (v - rng[0]) / (rng[1] - rng[0])


class DrivenFmu:
    """One FMU in the lockstep loop, with its name map, input mapping and timing.

    Parameters
    ----------
    path : path-like
        The FMU file.
    names : sequence of str
        The input table's columns (:func:`input_names`).
    reference : DrivenFmu, optional
        The reference FMU (its units and ranges convert and normalise this FMU's inputs).
    name_map : mapping, optional
        ``{FMU variable: common name}``.
    record_linear : bool
        Also record the local-linear-model outputs (``A_1_1`` ...).
    runner : eme_cosim.cosim.runner.FmuRunner, optional
        An instance of *path* to drive (a cached one, reset by the caller); it is not closed
        here. Without it a new instance is made (with FMI debug logging), closed by the
        caller through ``self.runner``.

    Attributes
    ----------
    input_map : dict
        ``FMU input -> (table column, None or (low, high), None or (a, b))``.
    output_vars : list of str
        The FMU outputs recorded at every point, in column order.
    records : list or numpy.ndarray
        The recorded outputs, one row per point (:meth:`advance` appends;
        :func:`eme_cosim.cosim.direct.run_grid` sets an array).
    wall_s : float
        Time spent in this FMU's calls [s].
    """

    def __init__(self, path, names, reference=None, name_map=None, record_linear=True,
                 runner=None):
        self.path = pathlib.Path(path)
        owned = runner is None
        self.runner = runner if not owned else FmuRunner(path, instance_name=self.path.stem,
                                                        logging_on=True)
        try:
            self._setup(names, reference, name_map, record_linear)
        except BaseException:
            if owned:
                self.runner.close()
            raise

    def _setup(self, names, reference, name_map, record_linear):
        runner = self.runner
        self.common = check_name_map(self.path, name_map, runner.inputs + runner.outputs)
        self.unit_definitions = definitions(runner.model_description)
        self.ranges = {self.common.get(n, n): r
                       for n, r in runner.normalisation_ranges().items()}
        self.units = {self.common[v]: runner.unit(v) for v in runner.inputs + runner.outputs}
        self.input_map = self._input_map(names, reference)
        self.output_vars = [o for o in runner.outputs
                            if record_linear or not LINEAR_OUTPUT.match(self.common[o])]
        self.records = []
        self.wall_s = 0.0

    def _input_map(self, names, reference):
        """``FMU input -> (table column, None or (low, high), None or (a, b))``.

        The table's values are in the reference's units: a candidate input in another
        convertible unit gets ``a * value + b``; a normalised one ``(value - low) / (high -
        low)`` with the range one of the FMUs carries.
        """
        by_common = {self.common[v]: v for v in self.runner.inputs}
        mapping, missing = {}, []
        for column in names:
            if column in by_common:
                var = by_common[column]
                convert = None
                if reference is not None:
                    convert = conversion(
                        reference.units.get(column, ""), self.units[column],
                        reference.unit_definitions, self.unit_definitions,
                        what=f"input {column} of {self.path.name} (FMU variable {var}) "
                             f"against the reference")
                mapping[var] = (column, None, convert)
            elif column + NORM_SUFFIX in by_common:
                var = by_common[column + NORM_SUFFIX]
                rng = self.ranges.get(column) or (reference.ranges.get(column)
                                                  if reference is not None else None)
                if rng is None:
                    raise InputDataError(f"{self.path}: input {var} is normalised but no FMU "
                                         f"carries the range of {column} (norm.{column}."
                                         f"low/high)")
                mapping[var] = (column, rng, None)
            else:
                missing.append(column)
        if missing:
            have = ", ".join(shown(v) for v in self.runner.inputs) or "none"
            raise InputDataError(f"{self.path}: no input {', '.join(shown(m) for m in missing)} "
                                 f"(nor its _norm form) for the input table's column(s); the FMU's "
                                 f"inputs are {have}; expected every table column among them, "
                                 f"or a name map (--map {self.path.name}:FMU_NAME=COLUMN)")
        self.unset_inputs = [v for v in self.runner.inputs if v not in mapping]
        return mapping

    def values(self, inputs, k):
        """This FMU's input values at grid point *k* (converted or normalised where needed).

        Parameters
        ----------
        inputs : dict
            ``column -> array`` on the communication grid.
        k : int
            The grid point.
        """
        return {name: _fmu_value(float(inputs[column][k]), rng, convert)
                for name, (column, rng, convert) in self.input_map.items()}

    def input_array(self, inputs):
        """This FMU's input values at every grid point, ``(points, inputs)`` in
        :attr:`input_map` order: the values of :meth:`values` (the same IEEE operations,
        elementwise)."""
        columns = [_fmu_value(np.asarray(inputs[column], dtype=float), rng, convert)
                   for column, rng, convert in self.input_map.values()]
        n = len(next(iter(inputs.values()))) if inputs else 0
        return np.column_stack(columns) if columns else np.empty((n, 0))

    def initialize(self, inputs, start_s, stop_s):
        """Set up and initialise on the first grid point's inputs (timed).

        Parameters
        ----------
        inputs : dict
            ``column -> array`` on the communication grid.
        start_s, stop_s : float
            Start and stop time of the experiment [s].
        """
        t0 = _time.perf_counter()
        self.runner.initialize(self.values(inputs, 0), start_time_s=start_s, stop_time_s=stop_s)
        self.wall_s += _time.perf_counter() - t0

    def advance(self, inputs, k, time_s, step_s):
        """Set the inputs of point *k*, record every output, then step (timed).

        Parameters
        ----------
        inputs : dict
            ``column -> array`` on the communication grid.
        k : int
            The grid point.
        time_s : float
            Its time [s].
        step_s : float or None
            Communication step [s]; ``None`` at the last point (no step).
        """
        t0 = _time.perf_counter()
        try:
            self.runner.set(self.values(inputs, k))
            self.records.append(self.runner.get(self.output_vars))
            if step_s is not None:
                self.runner.step(time_s, step_s)
        except StepRejected as exc:
            raise StepRejected(f"{exc.function} of {self.path.name} at t={float(time_s)!r} s",
                               exc.status, exc.messages) from None
        self.wall_s += _time.perf_counter() - t0

    def placeholder(self):
        """An :class:`FmuRun` with one zero sample per output: the interface without a run
        (for checks of names and units before the first step)."""
        outputs = {self.common[v]: np.zeros(1) for v in self.output_vars}
        units = {self.common[v]: self.runner.unit(v) for v in self.output_vars}
        return FmuRun(self.path.stem, str(self.path), outputs, units, self.ranges, 0.0, None,
                      [], self.unit_definitions, {c: v for v, c in self.common.items() if c != v},
                      list(self.unset_inputs))

    def result(self, duration_s):
        """The :class:`FmuRun` of this FMU over *duration_s* simulated seconds."""
        data = np.array(self.records, dtype=float).reshape(len(self.records), -1)
        outputs = {self.common[v]: data[:, j] for j, v in enumerate(self.output_vars)}
        units = {self.common[v]: self.runner.unit(v) for v in self.output_vars}
        renamed = {c: v for v, c in self.common.items() if c != v}
        # no measurable wall time: the factor is undefined (null in metrics.json)
        rtf = duration_s / self.wall_s if self.wall_s > 0 else None
        return FmuRun(self.path.stem, str(self.path), outputs, units, self.ranges, self.wall_s,
                      rtf, list(self.runner.messages), self.unit_definitions, renamed,
                      list(self.unset_inputs))


def _map_for(path, maps):
    """The name map of FMU *path* in *maps* (keyed by path, file name or stem), or ``{}``."""
    if not maps:
        return {}
    path = pathlib.Path(path)
    for key in (str(path), path.name, path.stem):
        if key in maps:
            return maps[key]
    resolved = path.resolve()
    for key, value in maps.items():
        if pathlib.Path(key).resolve() == resolved:
            return value
    return {}


def check_maps(maps, fmus):
    """Refuse name maps for FMUs that are not among *fmus* (a mistyped file name).

    Parameters
    ----------
    maps : mapping or None
        ``{FMU path, file name or stem: {FMU variable: common name}}``.
    fmus : sequence of path-like
        The reference and candidate FMUs.

    Raises
    ------
    InputDataError
    """
    if not maps:
        return
    known = set()
    for p in fmus:
        p = pathlib.Path(p)
        known |= {str(p), p.name, p.stem, str(p.resolve())}
    unknown = [k for k in maps if k not in known and str(pathlib.Path(k).resolve()) not in known]
    if unknown:
        raise InputDataError(f"name map for {', '.join(shown(k) for k in unknown)}: not one of "
                             f"the FMUs ({', '.join(pathlib.Path(p).name for p in fmus)}); "
                             f"expected FMU.fmu:FMU_NAME=COMMON_NAME,...")


def run_side_by_side(reference, candidates, table, step_s=0.01, progress=None,
                     record_linear=True, maps=None, before_run=None):
    """Drive *reference* and *candidates* in lockstep on the inputs of *table*.

    Parameters
    ----------
    reference : path-like
        The reference FMU (normally the NCL FMU; it must carry the input ranges when a
        candidate is normalised-only).
    candidates : sequence of path-like
        Candidate FMUs; their file stems must differ.
    table : Table
        ``time [s]`` and one column per input (every FMU must have each), values in the
        reference FMU's units, held until the next row.
    step_s : float
        Communication step [s].
    progress : eme_cosim.progress.Progress, optional
        Advanced once per communication point.
    record_linear : bool
        Also read the EME FMUs' local linear model outputs (``A_1_1`` ...) at every point;
        they cost a linearization per read, so the timing is lower with them.
    maps : mapping, optional
        Name maps, ``{FMU path, file name or stem: {FMU variable: common name}}``.
    before_run : callable, optional
        Called as ``before_run(reference, candidates)`` with one-sample placeholder
        :class:`FmuRun` objects once every FMU is loaded, before the first step: a check that
        raises (e.g. on an incompatible unit) stops the run before minutes of co-simulation.

    Returns
    -------
    SideBySide

    Raises
    ------
    InputDataError
        On a bad table, step, name map, or FMU interface (missing input, incompatible unit).
    StepRejected
        If an FMU refuses a step (the message names the FMU's own log messages).
    """
    stems = [pathlib.Path(p).stem for p in [reference, *candidates]]
    dupes = sorted({s for s in stems if stems.count(s) > 1})
    if dupes:
        raise InputDataError(f"FMU names {', '.join(dupes)} repeat; expected distinct file "
                             f"stems (they name the candidates in the report)")
    check_maps(maps, [reference, *candidates])
    names = input_names(table)
    grid, inputs = communication_grid(table, step_s)
    driven = []
    try:
        ref = DrivenFmu(reference, names, None, _map_for(reference, maps), record_linear)
        driven.append(ref)
        for path in candidates:
            driven.append(DrivenFmu(path, names, ref, _map_for(path, maps), record_linear))
        if before_run is not None:
            before_run(ref.placeholder(), [d.placeholder() for d in driven[1:]])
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
    return SideBySide(grid, inputs, step_s, runs[0], runs[1:],
                      {n: ref.units.get(n, "") for n in names})
