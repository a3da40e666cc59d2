"""Scenario kinds of a batch study: a registry, so a new kind is added by registering one
class in :data:`SCENARIO_KINDS`.

A scenario kind validates its table entry (``problems``), turns it into a picklable
:class:`ScenarioSpec` on the client (reading any file there, since workers share no file
system), and says how its cases run (``drives``): ``"inputs"`` kinds build the base input
table on a worker (``table``), and the study's FMUs are driven side by side on it; the
per-case input modifications (seeded noise, input scaling) are applied by
:func:`case_inputs`, the same for every such kind. The ``"closed-loop"`` kind runs each FMU
of the study as the plant of a controller (:mod:`eme_cosim.cosim.closed_loop`).

Kinds: ``path`` (a standard path), ``csv`` (an input file), ``flight-profile`` (a path or
file plus ``H``, ``Ma``, ``dT_ISA`` time series, for an NCL FMU exported with
``--flight-inputs``), ``closed-loop`` (a named control scenario and a controller file or
controller FMU).
"""

import dataclasses
import hashlib
import json
import math
import pathlib
import zipfile

import numpy as np

from ..data.paths import PATH_NAMES, read_input_path, standard_path
from ..data.scaling import PAPER_INPUT_RANGES, Normalisation
from ..data.table import Table
from ..data.variables import ENGINE_INPUTS, FLIGHT_COLUMNS as _FLIGHT_NAMES
from ..errors import EmeCosimError, InputDataError


@dataclasses.dataclass(frozen=True)
class ScenarioSpec:
    """A scenario as shipped to the workers.

    Attributes
    ----------
    name : str
        The scenario's name in the study.
    kind : str
        A key of :data:`SCENARIO_KINDS`.
    params : tuple of (str, object)
        The kind's settings (sorted items of its table entry, files already read).
    """

    name: str
    kind: str
    params: tuple

    @property
    def drives(self):
        """How the cases of this scenario run: ``"inputs"`` or ``"closed-loop"``."""
        return SCENARIO_KINDS[self.kind].drives

    def table(self):
        """The base input table ``time, W_f, A_n`` (and any flight columns; physical units)."""
        return SCENARIO_KINDS[self.kind].table(dict(self.params))


class PathScenario:
    """``kind = "path"``: a standard path of :mod:`eme_cosim.data.paths`.

    Keys: ``path`` (one of :data:`eme_cosim.data.paths.PATH_NAMES`), ``dt`` (sample
    interval [s], default 0.01), ``stop`` (optional end time [s]: the path is cut there).
    """

    keys = {"kind", "path", "dt", "stop"}
    drives = "inputs"

    @staticmethod
    def problems(where, entry, base_dir):
        """Every problem of *entry* (a list of messages)."""
        out = []
        if entry.get("path") not in PATH_NAMES:
            out.append(f"{where}.path is {entry.get('path')!r}; expected one of "
                       f"{', '.join(PATH_NAMES)}")
        dt = entry.get("dt", 0.01)
        if not (_is_number(dt) and 1e-3 <= dt <= 10.0
                and abs(10.0 / dt - round(10.0 / dt)) < 1e-9):
            out.append(f"{where}.dt is {dt!r}; expected a number in 0.001..10 s dividing 10 s")
        _check_stop(where, entry, out)
        return out

    @staticmethod
    def spec_params(entry, base_dir):
        """The picklable settings of *entry*."""
        return {"path": entry["path"], "dt": float(entry.get("dt", 0.01)),
                "stop": entry.get("stop")}

    @staticmethod
    def table(params):
        """The base input table of *params*."""
        table = standard_path(params["path"], dt_s=params["dt"])
        return _cut(table, params.get("stop"))


class CsvScenario:
    """``kind = "csv"``: a user input CSV ``time, W_f, A_n`` (read and validated on the
    client, shipped to the workers as arrays).

    Keys: ``file`` (relative to the study file), ``stop`` (optional end time [s]).
    """

    keys = {"kind", "file", "stop"}
    drives = "inputs"

    @staticmethod
    def problems(where, entry, base_dir):
        """Every problem of *entry* (a list of messages)."""
        out = []
        file = entry.get("file")
        if not isinstance(file, str):
            out.append(f"{where}.file is {file!r}; expected a CSV path")
        else:
            path = base_dir / file
            if not path.is_file():
                out.append(f"{where}.file {file!r} does not exist")
            else:
                try:
                    read_input_path(path)
                except (InputDataError, OSError) as exc:
                    out.append(f"{where}.file: {exc}")
        _check_stop(where, entry, out)
        return out

    @staticmethod
    def spec_params(entry, base_dir):
        """The picklable settings of *entry* (the file's columns as tuples)."""
        table = read_input_path(base_dir / entry["file"])
        return {"columns": tuple((c, tuple(float(v) for v in table[c]))
                                 for c in ("time",) + ENGINE_INPUTS),
                "stop": entry.get("stop")}

    @staticmethod
    def table(params):
        """The base input table of *params*."""
        table = Table((c, np.array(v, dtype=float)) for c, v in params["columns"])
        return _cut(table, params.get("stop"))


#: The flight variables of an NCL FMU exported with ``--flight-inputs`` and their value when
#: a flight profile leaves one out (sea-level static, ISA day).
FLIGHT_COLUMNS = dict.fromkeys(_FLIGHT_NAMES, 0.0)


class FlightProfileScenario:
    """``kind = "flight-profile"``: the W_f, A_n inputs of a standard path (``path``, ``dt``)
    or of an input CSV (``file``), plus the flight condition as time series, for an NCL FMU
    exported with ``--flight-inputs`` (every FMU of the study needs inputs H, Ma, dT_ISA).

    Keys: ``path`` or ``file`` (as in kinds ``path`` and ``csv``), ``dt``, ``stop``, and
    ``H`` [m], ``Ma`` [1], ``dT_ISA`` [K]: each a number (constant) or a list of
    ``[time s, value]`` breakpoints with increasing times (linear in between, held before the
    first and after the last); a variable left out is 0. The FMU checks the condition against
    the envelope at every step (a case outside it fails with the FMU's message).
    """

    keys = {"kind", "path", "file", "dt", "stop"} | set(FLIGHT_COLUMNS)
    drives = "inputs"

    @staticmethod
    def problems(where, entry, base_dir):
        """Every problem of *entry* (a list of messages)."""
        sources = [k for k in ("path", "file") if k in entry]
        if len(sources) != 1:
            return [f"{where}: expected exactly one of path, file; found "
                    f"{', '.join(sources) or 'none'}"]
        base = PathScenario if sources[0] == "path" else CsvScenario
        if base is CsvScenario and "dt" in entry:
            return [f"{where}.dt applies to a standard path, not to an input file"]
        out = base.problems(where, {k: v for k, v in entry.items() if k in base.keys},
                            base_dir)
        for name in FLIGHT_COLUMNS:
            if name in entry:
                out.extend(_series_problems(f"{where}.{name}", entry[name]))
        return out

    @staticmethod
    def spec_params(entry, base_dir):
        """The picklable settings of *entry* (breakpoints as tuples)."""
        base = PathScenario if "path" in entry else CsvScenario
        params = base.spec_params({k: v for k, v in entry.items() if k in base.keys},
                                  base_dir)
        params["base"] = "path" if base is PathScenario else "csv"
        for name, default in FLIGHT_COLUMNS.items():
            value = entry.get(name, default)
            params[name] = (tuple((float(t), float(v)) for t, v in value)
                            if isinstance(value, list) else float(value))
        return params

    @staticmethod
    def table(params):
        """The base input table of *params*: time, W_f, A_n, H, Ma, dT_ISA."""
        base = PathScenario if params["base"] == "path" else CsvScenario
        table = base.table(params)
        t = np.asarray(table["time"], dtype=float)
        for name in FLIGHT_COLUMNS:
            value = params[name]
            if isinstance(value, tuple):
                times, values = zip(*value)
                table[name] = np.interp(t, times, values)
            else:
                table[name] = np.full(t.shape, value)
        return table


def _series_problems(where, value):
    """Problems of a flight variable: a finite number or ``[[time, value], ...]``."""
    if _is_number(value):
        return []
    if (isinstance(value, list) and value
            and all(isinstance(p, list) and len(p) == 2 and all(map(_is_number, p))
                    for p in value)):
        times = [p[0] for p in value]
        if all(b > a for a, b in zip(times, times[1:])):
            return []
        return [f"{where} breakpoint times {times[:10]} are not increasing"]
    return [f"{where} is {value!r:.80}; expected a number or a list of [time s, value] "
            f"pairs"]


class ClosedLoopScenario:
    """``kind = "closed-loop"``: a named control scenario (``eme-cosim control scenarios``)
    run in closed loop with a controller, each FMU of the study being the plant
    (:func:`eme_cosim.cosim.closed_loop.run_closed_loop`, at the study's step; the plant needs
    inputs W_f, A_n and outputs n_HC, n_LC, EPR, T_t4). The row's metrics are the numeric
    fields of the run's ``metrics.json`` (``outputs``, ``limits``, ``saturation_s``), as
    ``PLANT.outputs.n_LC.rise_time_s`` ...; ``[metrics] final`` and ``peak`` apply to the
    closed-loop table's columns.

    Keys: ``scenario`` (a name), ``controller`` (a controller file ``.json`` of ``eme-cosim
    control design``, or a controller FMU ``.fmu`` of ``eme-cosim control export``, relative
    to the study file; read on the client and shipped to the workers).
    """

    keys = {"kind", "scenario", "controller"}
    drives = "closed-loop"

    @staticmethod
    def problems(where, entry, base_dir):
        """Every problem of *entry* (a list of messages)."""
        from ..control.scenarios import SCENARIOS

        out = []
        if entry.get("scenario") not in SCENARIOS:
            out.append(f"{where}.scenario is {entry.get('scenario')!r}; expected one of "
                       f"{', '.join(SCENARIOS)}")
        file = entry.get("controller")
        if not isinstance(file, str):
            out.append(f"{where}.controller is {file!r}; expected a controller file (.json) "
                       f"or controller FMU (.fmu)")
        elif not (base_dir / file).is_file():
            out.append(f"{where}.controller {file!r} does not exist")
        else:
            try:
                _controller(base_dir / file)
            except EmeCosimError as exc:
                out.append(f"{where}.controller: {exc}")
        return out

    @staticmethod
    def spec_params(entry, base_dir):
        """The picklable settings of *entry* (the controller file's bytes inside)."""
        path = base_dir / entry["controller"]
        data = path.read_bytes()
        return {"scenario": entry["scenario"], "controller_name": path.name,
                "controller_fmu": path.suffix.lower() == ".fmu", "controller_data": data,
                "controller_digest": hashlib.sha256(data).hexdigest()}

    @staticmethod
    def table(params):
        """Not an input-driven kind."""
        raise TypeError("a closed-loop scenario has no input table")


def _controller(path):
    """The :class:`~eme_cosim.control.controller_file.Controller` of a controller file or
    controller FMU at *path* (validated)."""
    from ..control.controller_file import Controller

    path = pathlib.Path(path)
    if path.suffix.lower() != ".fmu":
        return Controller.load(path)
    try:
        with zipfile.ZipFile(path) as archive:
            data = archive.read("resources/controller.json")
        return Controller(json.loads(data), source=f"controller FMU {path.name}")
    except (OSError, KeyError, ValueError, zipfile.BadZipFile) as exc:
        raise InputDataError(f"controller FMU {path.name}: no readable "
                             f"resources/controller.json ({exc}); expected an FMU of "
                             f"eme-cosim control export") from None


#: Scenario kinds by their ``kind`` key.
SCENARIO_KINDS = {"path": PathScenario, "csv": CsvScenario,
                  "flight-profile": FlightProfileScenario, "closed-loop": ClosedLoopScenario}


def _is_number(value):
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))


def _check_stop(where, entry, out):
    stop = entry.get("stop")
    if stop is not None and not (_is_number(stop) and stop > 0):
        out.append(f"{where}.stop is {stop!r}; expected an end time > 0 s")


def _cut(table, stop):
    """*table* up to time *stop* (all rows if ``None``)."""
    if stop is None:
        return table
    t = np.asarray(table["time"], dtype=float)
    keep = t <= t[0] + float(stop) + 1e-9
    if keep.sum() < 2:
        raise InputDataError(f"scenario stop {stop!r} s leaves fewer than 2 input rows")
    return Table((c, np.asarray(v)[keep]) for c, v in table.items())


def case_inputs(table, noise=0.0, seed=0, scale=None):
    """The inputs of one case: *table* with seeded noise and input scaling applied.

    Noise is Gaussian with standard deviation *noise* in normalised units (the paper's input
    ranges), drawn independently for W_f then A_n at every sample with
    ``numpy.random.default_rng(seed)``: the rule of the ``path12-noise`` path
    (:func:`eme_cosim.data.paths.normalised_path`), applied to any scenario (equal to
    ``path12-noise`` up to the rounding of the physical -> normalised -> physical round trip).

    Parameters
    ----------
    table : Table
        ``time, W_f, A_n`` (physical units) and any other input columns (kept as they are).
    noise : float
        Noise standard deviation (normalised units), >= 0; 0 adds none.
    seed : int
        Noise seed.
    scale : mapping, optional
        ``{"W_f": factor, "A_n": factor}`` multiplying the physical inputs (after noise).

    Returns
    -------
    Table
    """
    if not (_is_number(noise) and noise >= 0):
        raise InputDataError(f"input noise is {noise!r}; expected a finite value >= 0")
    # every column is kept (a flight profile's H, Ma, dT_ISA pass through unchanged)
    out = Table((n, np.asarray(v, dtype=float)) for n, v in table.items())
    if noise > 0:
        scaling = Normalisation(PAPER_INPUT_RANGES)
        rng = np.random.default_rng(int(seed))
        for name in ENGINE_INPUTS:
            norm = scaling.to_norm(name, out[name]) + rng.normal(0.0, noise, out.n_rows)
            out[name] = scaling.to_phys(name, norm)
    for name, factor in (scale or {}).items():
        out[name] = out[name] * float(factor)
    return out


def base_dir_of(path):
    """The folder that relative paths of the study file at *path* start from."""
    return pathlib.Path(path).resolve().parent
