"""The paper's steady grid (Figure 1) and the output normalisation derived from it.

At each of ``wf_levels`` fuel flows, the nozzle area steps through ``an_levels`` values
across the paper's input rectangle; every point is a converged steady state (warm-started
from its neighbour). The output normalisation maps the min..max of the 10 x 10 grid to 0..1
and is stored in ``models/engine/turbofan_scaling.json``; :func:`write_scaling` regenerates
it (``python -m eme_cosim.engine.grid``).
"""

import pathlib

import numpy as np

from ..data.atomic import write_json
from ..data.locations import models_dir as default_models_dir
from ..data.scaling import PAPER_INPUT_RANGES, Normalisation
from ..data.table import Table
from .turbofan import INPUTS, OUTPUTS

GRID_COLUMNS = INPUTS + OUTPUTS


def steady_grid(engine, wf_levels=10, an_levels=10, progress=None, input_ranges=None,
                flight=None):
    """Steady states over the input rectangle, as a :class:`Table` (physical units).

    Rows are ordered as the paper's Figure 1: W_f level by level, A_n rising within each.

    Parameters
    ----------
    engine : Turbofan
    wf_levels, an_levels : int
        Levels of each input (>= 2).
    progress : object, optional
        Progress bar with ``update(n)``.
    input_ranges : dict, optional
        The rectangle at SLS (default the paper's).
    flight : FlightCondition or dict, optional
        Flight condition (default the engine's current one); the rectangle's fuel flow is
        scaled to it as corrected fuel flow (:meth:`Turbofan.input_ranges`).
    """
    if flight is not None:
        engine.set_flight_condition(flight)
    ranges = engine.input_ranges(input_ranges or PAPER_INPUT_RANGES)
    for name, levels in (("wf_levels", wf_levels), ("an_levels", an_levels)):
        if not (isinstance(levels, int) and levels >= 2):
            from ..errors import InputDataError
            raise InputDataError(f"{name} is {levels!r}; expected an integer >= 2")
    wf = np.linspace(*ranges["W_f"], wf_levels)
    an = np.linspace(*ranges["A_n"], an_levels)
    rows = {c: [] for c in GRID_COLUMNS}
    for w in wf:
        for a in an:
            op = engine.steady_state(float(w), float(a))
            for c in GRID_COLUMNS:
                rows[c].append(op[c])
            if progress is not None:
                progress.update(1)
    return Table((c, np.array(v)) for c, v in rows.items())


def scaling_from_grid(table):
    """Normalisation: paper input ranges + output min..max over *table*."""
    ranges = dict(PAPER_INPUT_RANGES)
    for name in OUTPUTS:
        ranges[name] = (float(np.min(table[name])), float(np.max(table[name])))
    return Normalisation(ranges)


def write_scaling(engine=None, models_dir=None):
    """Recompute the 10 x 10 grid and write ``engine/turbofan_scaling.json``; returns the path.

    Parameters
    ----------
    engine : Turbofan, optional
        The engine to run (default: loaded from *models_dir*).
    models_dir : path-like, optional
        Models folder to write into (default the built-in one).
    """
    from .turbofan import load_turbofan
    root = pathlib.Path(models_dir) if models_dir is not None else default_models_dir()
    engine = engine or load_turbofan(root)
    table = steady_grid(engine)
    scaling = scaling_from_grid(table)
    path = root / "engine" / "turbofan_scaling.json"
    doc = {"description": "Normalisation of the reference turbofan: inputs map the paper's "
                          "ranges to 0..1, outputs the min..max of the 10 x 10 steady grid "
                          "(regenerate: python -m eme_cosim.engine.grid)",
           "grid": {"wf_levels": 10, "an_levels": 10},
           "scaling": scaling.to_dict()}
    write_json(path, doc, indent=2)     # atomic, standard JSON
    return path


if __name__ == "__main__":
    print(write_scaling())
