"""The steady map of the engine over the flight envelope.

Flight conditions on a grid over :data:`~.ambient.ENVELOPE`: ``h_levels`` altitudes from the
bottom to the top of the box and, at each, ``ma_levels`` Mach numbers from the ceiling line to
the floor line (:func:`~.ambient.mach_limits`), all at one ``dT_ISA``. At every condition the
paper's input rectangle scaled to it (corrected fuel flow, :meth:`Turbofan.input_ranges`) is
stepped through ``wf_levels x an_levels`` steady states, warm-started from the neighbour.

A point that does not converge (or converges off the component maps) is recorded, not
raised: the ``converged`` column is 0 and the outputs are NaN in the table (never written to
JSON), and its reason is kept in the summary. The converged region is the envelope map's
boundary.
"""

import numpy as np

from ..data.scaling import PAPER_INPUT_RANGES
from ..data.table import Table
from ..data.variables import FLIGHT_COLUMNS
from ..errors import ConvergenceError, InputDataError, OutOfDomainError
from .ambient import ENVELOPE, FlightCondition, mach_limits
from .turbofan import INPUTS, OUTPUTS

ENVELOPE_COLUMNS = FLIGHT_COLUMNS + INPUTS + ("W_f_corrected", "converged") + OUTPUTS


def flight_grid(h_levels=5, ma_levels=5, dt_isa=0.0):
    """Flight conditions of the envelope grid (see module docstring).

    Parameters
    ----------
    h_levels, ma_levels : int
        Altitudes and Mach numbers per altitude (>= 2).
    dt_isa : float
        ISA temperature offset of every condition [K].

    Returns
    -------
    tuple
        ``(conditions, excluded)``: the valid :class:`FlightCondition` s and, for grid points
        the envelope refuses (a cold day high up: static temperature below the gas data),
        ``{"H", "Ma", "dT_ISA", "reason"}`` dicts.
    """
    for name, levels in (("h_levels", h_levels), ("ma_levels", ma_levels)):
        if not (isinstance(levels, int) and not isinstance(levels, bool) and levels >= 2):
            raise InputDataError(f"{name} is {levels!r}; expected an integer >= 2")
    out, excluded = [], []
    for h in np.linspace(*ENVELOPE["H_m"], h_levels):
        lo, hi = mach_limits(float(h))
        for ma in np.linspace(lo, hi, ma_levels):
            try:
                out.append(FlightCondition(float(h), float(ma), dt_isa))
            except OutOfDomainError as exc:
                excluded.append({"H": float(h), "Ma": float(ma), "dT_ISA": float(dt_isa),
                                 "reason": str(exc)})
    if not out:
        raise OutOfDomainError(f"no flight condition of the grid lies in the envelope at "
                               f"dT_ISA = {dt_isa!r} K: {excluded[0]['reason']}")
    return out, excluded


def envelope_map(engine, conditions, wf_levels=10, an_levels=10, progress=None):
    """Steady states at every condition over the scaled input rectangle.

    Parameters
    ----------
    engine : Turbofan
        Left at SLS afterwards.
    conditions : sequence of FlightCondition
    wf_levels, an_levels : int
        Input levels (>= 2).
    progress : object, optional
        Progress bar with ``update(n)`` (one per condition).

    Returns
    -------
    tuple
        ``(table, summary)``: a :class:`Table` with :data:`ENVELOPE_COLUMNS` (one row per
        point) and a list of per-condition dicts (flight condition, points, converged,
        first failure message).
    """
    for name, levels in (("wf_levels", wf_levels), ("an_levels", an_levels)):
        if not (isinstance(levels, int) and not isinstance(levels, bool) and levels >= 2):
            raise InputDataError(f"{name} is {levels!r}; expected an integer >= 2")
    rows = {c: [] for c in ENVELOPE_COLUMNS}
    summary = []
    try:
        for fc in conditions:
            engine.set_flight_condition(fc)
            factor = engine.corrected_fuel_factor()
            ranges = engine.input_ranges(PAPER_INPUT_RANGES)
            ok, failure = 0, None
            for w in np.linspace(*ranges["W_f"], wf_levels):
                for a in np.linspace(*ranges["A_n"], an_levels):
                    try:
                        op = engine.steady_state(float(w), float(a))
                        values = [op[k] for k in OUTPUTS]
                        ok += 1
                        conv = 1.0
                    except (ConvergenceError, OutOfDomainError) as exc:
                        values = [float("nan")] * len(OUTPUTS)
                        conv = 0.0
                        failure = failure or str(exc)
                    for c, v in zip(ENVELOPE_COLUMNS, (fc.H, fc.Ma, fc.dT_ISA, float(w),
                                                       float(a), float(w) / factor, conv,
                                                       *values)):
                        rows[c].append(v)
            summary.append({"flight_condition": fc.as_dict(), "points": wf_levels * an_levels,
                            "converged": ok, "first_failure": failure,
                            "W_f_range_kg_s": list(ranges["W_f"]),
                            "corrected_fuel_factor": factor})
            if progress is not None:
                progress.update(1)
    finally:
        engine.set_flight_condition(None)
    return Table((c, np.array(v, dtype=float)) for c, v in rows.items()), summary
