"""``eme-cosim ncl steady|envelope --scheduler ...``: steady grids on the batch machinery.

One task per W_f level computes that level's A_n points in order (warm-started from its
neighbour, as :func:`eme_cosim.engine.grid.steady_grid`), on a copy of a pristine engine
loaded once per worker process: every task starts from the same solver state, so the
result does not depend on the scheduler or the number of workers (``--scheduler serial``
and ``local`` agree bit for bit). It differs from the run without ``--scheduler`` (one
warm start across the whole grid) within the solver's tolerance only.

The envelope map (:func:`envelope_map_on`) is one task per flight condition, each
:func:`eme_cosim.engine.envelope.envelope_map` of that condition alone on a pristine engine
(same rule: scheduler-independent results, within the solver's tolerance of the sequential
map, whose warm start runs across the conditions).
"""

import copy
import threading

import numpy as np

from ..data.scaling import PAPER_INPUT_RANGES
from ..data.table import Table
from ..engine.grid import GRID_COLUMNS
from .runner import run_tasks

_ENGINES = {}
_LOCK = threading.Lock()


def _pristine(models_dir):
    from ..engine import load_turbofan

    with _LOCK:
        if models_dir not in _ENGINES:
            _ENGINES[models_dir] = load_turbofan(models_dir)
        return copy.deepcopy(_ENGINES[models_dir])


def _level(models_dir, key, args):
    """The steady points of one W_f level (a task)."""
    w_f, a_n_range, an_levels, flight = args
    engine = _pristine(models_dir)
    if flight is not None:
        engine.set_flight_condition(flight)
    rows = {c: [] for c in GRID_COLUMNS}
    for a_n in np.linspace(*a_n_range, an_levels):
        op = engine.steady_state(w_f, float(a_n))
        for c in GRID_COLUMNS:
            rows[c].append(float(op[c]))
    return rows


def _results(func, models_dir, items, scheduler, workers, progress, per_task):
    """``key -> result`` of every task; the first task error (a killed worker) is raised."""
    done, errors = {}, []

    def on_result(key, result, error):
        if error is not None:
            errors.append(error)
        done[key] = result
        if progress is not None:
            progress.update(per_task)

    run_tasks(func, models_dir, items, on_result, scheduler, workers)
    if errors:
        raise errors[0]
    return done


def steady_grid_on(scheduler, workers, wf_levels=10, an_levels=10, models_dir=None,
                   progress=None, flight=None):
    """The steady grid of :func:`eme_cosim.engine.grid.steady_grid`, one task per W_f level.

    Parameters
    ----------
    scheduler : str
        As ``eme-cosim batch --scheduler``.
    workers : int
        Workers (processes or threads).
    wf_levels, an_levels : int
        Levels per input (>= 2).
    models_dir : path-like, optional
        The models folder (default: built-in).
    progress : eme_cosim.progress.Progress, optional
        Advanced by *an_levels* per finished level.
    flight : dict, optional
        Flight condition (``H``, ``Ma``, ``dT_ISA``; default sea-level static); the paper's
        rectangle is scaled to it as :func:`eme_cosim.engine.grid.steady_grid` does.

    Returns
    -------
    Table
        Rows in the order of :func:`eme_cosim.engine.grid.steady_grid`.
    """
    models_dir = None if models_dir is None else str(models_dir)
    engine = _pristine(models_dir)
    if flight is not None:
        engine.set_flight_condition(flight)
    ranges = engine.input_ranges(PAPER_INPUT_RANGES)
    wf = np.linspace(*ranges["W_f"], wf_levels)
    a_n_range = tuple(float(v) for v in ranges["A_n"])
    items = [(f"wf{k:04d}", (float(w), a_n_range, an_levels, flight))
             for k, w in enumerate(wf)]
    done = _results(_level, models_dir, items, scheduler, workers, progress, an_levels)
    rows = {c: [] for c in GRID_COLUMNS}
    for key, _ in items:
        for c in GRID_COLUMNS:
            rows[c].extend(done[key][c])
    return Table((c, np.array(v)) for c, v in rows.items())


def _condition(models_dir, key, args):
    """The envelope map of one flight condition (a task): ``(table, summary entry)``."""
    from ..engine.envelope import envelope_map

    condition, wf_levels, an_levels = args
    table, summary = envelope_map(_pristine(models_dir), [condition], wf_levels, an_levels)
    return {c: table[c] for c in table}, summary[0]


def envelope_map_on(scheduler, workers, conditions, wf_levels=10, an_levels=10,
                    models_dir=None, progress=None):
    """:func:`eme_cosim.engine.envelope.envelope_map`, one task per flight condition.

    Parameters
    ----------
    scheduler : str
        As ``eme-cosim batch --scheduler``.
    workers : int
        Workers (processes or threads).
    conditions : sequence of eme_cosim.engine.ambient.FlightCondition
        The flight conditions.
    wf_levels, an_levels : int
        Input levels per condition (>= 2).
    models_dir : path-like, optional
        The models folder (default: built-in).
    progress : object, optional
        Progress bar with ``update(n)`` (one per condition).

    Returns
    -------
    tuple
        ``(table, summary)`` as :func:`~eme_cosim.engine.envelope.envelope_map`, the
        conditions in the given order.
    """
    models_dir = None if models_dir is None else str(models_dir)
    items = [(f"fc{k:04d}", (fc, wf_levels, an_levels)) for k, fc in enumerate(conditions)]
    done = _results(_condition, models_dir, items, scheduler, workers, progress, 1)
    columns = list(done[items[0][0]][0]) if items else []
    table = Table((c, np.concatenate([done[k][0][c] for k, _ in items])) for c in columns)
    return table, [done[k][1] for k, _ in items]
