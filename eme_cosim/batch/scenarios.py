"""Scenario kinds of a batch study: a registry, so new kinds (closed-loop scenarios, flight
profiles) are added by registering one class.

A scenario kind validates its table entry (``problems``), turns it into a picklable
:class:`ScenarioSpec` on the client (reading any file there, since workers share no file
system), and builds the base input table on a worker (``table``). The per-case input
modifications (seeded noise, input scaling) are applied by :func:`case_inputs`, the same for
every kind.
"""

import dataclasses
import math
import pathlib

import numpy as np

from ..data.paths import PATH_NAMES, read_input_path, standard_path
from ..data.variables import ENGINE_INPUTS
from ..data.scaling import PAPER_INPUT_RANGES, Normalisation
from ..data.table import Table
from ..errors import InputDataError

INPUT_NAMES = ENGINE_INPUTS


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

    def table(self):
        """The base input table ``time, W_f, A_n`` (physical units)."""
        return SCENARIO_KINDS[self.kind].table(dict(self.params))


class PathScenario:
    """``kind = "path"``: a standard path of :mod:`eme_cosim.data.paths`.

    Keys: ``path`` (one of :data:`eme_cosim.data.paths.PATH_NAMES`), ``dt`` (sample
    interval [s], default 0.01), ``stop`` (optional end time [s]: the path is cut there).
    """

    keys = {"kind", "path", "dt", "stop"}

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
                                 for c in ("time",) + INPUT_NAMES),
                "stop": entry.get("stop")}

    @staticmethod
    def table(params):
        """The base input table of *params*."""
        table = Table((c, np.array(v, dtype=float)) for c, v in params["columns"])
        return _cut(table, params.get("stop"))


#: Scenario kinds by their ``kind`` key. Closed-loop scenarios (issue 10) and flight
#: profiles (issue 11) register here.
SCENARIO_KINDS = {"path": PathScenario, "csv": CsvScenario}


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
        ``time, W_f, A_n`` (physical units).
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
    out = Table(time=np.asarray(table["time"], dtype=float),
                **{n: np.asarray(table[n], dtype=float) for n in INPUT_NAMES})
    if noise > 0:
        scaling = Normalisation(PAPER_INPUT_RANGES)
        rng = np.random.default_rng(int(seed))
        for name in INPUT_NAMES:
            norm = scaling.to_norm(name, out[name]) + rng.normal(0.0, noise, out.n_rows)
            out[name] = scaling.to_phys(name, norm)
    for name, factor in (scale or {}).items():
        out[name] = out[name] * float(factor)
    return out


def base_dir_of(path):
    """The folder that relative paths of the study file at *path* start from."""
    return pathlib.Path(path).resolve().parent
