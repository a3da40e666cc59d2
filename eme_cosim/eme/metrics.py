"""Accuracy metrics of a response against a reference (paper Table 3, plus fit % and plateaus).

Pure functions ``(y_ref, y) -> float`` in the units given (the callers pass normalised
values). Edge cases:

- Arrays must be 1-D, of equal non-zero length and finite, else :class:`InputDataError`.
- ``r2 = 1 - SSE / SST`` with ``SST = sum (y_ref - mean y_ref)^2``; for a constant reference
  (``SST = 0``, e.g. a single row) it is undefined: ``None``.
- ``fit_percent = 100 (1 - NRMSE)``, ``NRMSE = ||y - y_ref|| / ||y_ref - mean y_ref||``
  (the normalised root-mean-square error of MATLAB's ``compare``); undefined (``None``) for a
  constant reference. It can be negative (worse than the mean).
- Sums are formed on values scaled by the largest magnitude, so values near the float64
  limit (1e308) give finite R², fit % and RMSE; a metric whose value itself exceeds the
  float64 range (the SSE of such values) is ``None``.
- :func:`compare_output` reports every ``None`` metric with its reason under
  ``"undefined"``; its results hold finite floats or ``None`` only (standard JSON).

Runtime module: numpy, standard library, ``..errors``, ``..data`` only.
"""

import math

import numpy as np

from ..data.paths import plateau_end_indices
from ..errors import InputDataError


def _pair(y_ref, y):
    y_ref = np.asarray(y_ref, dtype=float)
    y = np.asarray(y, dtype=float)
    if y_ref.ndim != 1 or y.shape != y_ref.shape or y_ref.size == 0:
        raise InputDataError(f"metrics: reference shape {y_ref.shape} and candidate shape "
                             f"{y.shape}; expected equal non-empty 1-D arrays")
    for label, arr in (("reference", y_ref), ("candidate", y)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise InputDataError(f"metrics: {label} value {float(arr[bad[0]])!r} at index "
                                 f"{bad[0]} is not finite")
    return y_ref, y


#: Why a metric is ``None``: the reference is constant, or the value exceeds float64.
CONSTANT_REFERENCE = "undefined: the reference is constant (SST = 0)"
OUT_OF_RANGE = "not representable: the value exceeds the float64 range"

#: The scalar metrics of :func:`compare_output`, in report order.
METRICS = ("sse", "rmse", "r2", "max_abs", "fit_percent")


def _scaled(y_ref, y):
    """*y_ref* and the errors divided by *s*, a power of two near the largest magnitude, and *s*.

    Dividing first keeps differences and squares of values near 1e308 finite; a power of two
    divides exactly, so ordinary values give the same bits as the unscaled formulas."""
    s = math.ldexp(1.0, math.frexp(max(float(np.max(np.abs(y_ref))),
                                       float(np.max(np.abs(y)))))[1] - 1)
    r, c = y_ref / s, y / s
    return r, c - r, s


def _constant(y_ref):
    """True if every reference value is the same (SST = 0 exactly; the rounded mean of equal
    values can differ from them, so ``SST`` computed through the mean need not be 0)."""
    return bool(np.all(y_ref == y_ref[0]))


def _finite(value):
    """*value* as a float, or ``None`` if it exceeds the float64 range."""
    value = float(value)
    return value if math.isfinite(value) else None


def sse(y_ref, y):
    """Sum of squared errors ``sum (y - y_ref)^2``; ``None`` beyond the float64 range.

    Parameters
    ----------
    y_ref : array_like
        Reference values (e.g. the NCL response), normalised units.
    y : array_like
        Candidate values at the same samples.
    """
    y_ref, y = _pair(y_ref, y)
    _, err, s = _scaled(y_ref, y)
    with np.errstate(over="ignore"):
        return _finite(float(np.sum(err ** 2)) * s * s)


def rmse(y_ref, y):
    """Root-mean-square error ``sqrt(SSE / N)``; ``None`` beyond the float64 range.

    Parameters
    ----------
    y_ref : array_like
        Reference values (e.g. the NCL response), normalised units.
    y : array_like
        Candidate values at the same samples.
    """
    y_ref, y = _pair(y_ref, y)
    _, err, s = _scaled(y_ref, y)
    return _finite(math.sqrt(float(np.mean(err ** 2))) * s)


def r2(y_ref, y):
    """Coefficient of determination ``1 - SSE / SST``; ``None`` for a constant reference.

    Parameters
    ----------
    y_ref : array_like
        Reference values (e.g. the NCL response), normalised units.
    y : array_like
        Candidate values at the same samples.
    """
    y_ref, y = _pair(y_ref, y)
    if _constant(y_ref):
        return None
    ref, err, _ = _scaled(y_ref, y)
    tot = float(np.sum((ref - np.mean(ref)) ** 2))
    return _finite(1.0 - float(np.sum(err ** 2)) / tot)


def max_abs(y_ref, y):
    """Largest absolute error ``max |y - y_ref|``; ``None`` beyond the float64 range.

    Parameters
    ----------
    y_ref : array_like
        Reference values (e.g. the NCL response), normalised units.
    y : array_like
        Candidate values at the same samples.
    """
    y_ref, y = _pair(y_ref, y)
    _, err, s = _scaled(y_ref, y)
    return _finite(float(np.max(np.abs(err))) * s)


def fit_percent(y_ref, y):
    """Normalised fit ``100 (1 - NRMSE)`` in percent; ``None`` for a constant reference.

    Parameters
    ----------
    y_ref : array_like
        Reference values (e.g. the NCL response), normalised units.
    y : array_like
        Candidate values at the same samples.
    """
    y_ref, y = _pair(y_ref, y)
    if _constant(y_ref):
        return None
    ref, err, _ = _scaled(y_ref, y)
    spread = float(np.linalg.norm(ref - np.mean(ref)))
    return _finite(100.0 * (1.0 - float(np.linalg.norm(err)) / spread))


def plateau_errors(time_s, inputs, y_ref, y, min_plateau_s=1.0):
    """Steady-state errors ``y - y_ref`` at the last sample of every input plateau.

    Parameters
    ----------
    time_s : array_like
        Sample times [s].
    inputs : sequence of array_like
        The input columns; a plateau is a run of identical rows lasting >= *min_plateau_s*.
    y_ref, y : array_like
        Reference and candidate.
    min_plateau_s : float
        Shortest run of constant inputs that counts as a plateau [s].

    Returns
    -------
    list of float or None
        ``None`` where the error exceeds the float64 range.
    """
    y_ref, y = _pair(y_ref, y)
    idx = plateau_end_indices(time_s, *inputs, min_plateau_s=min_plateau_s)
    with np.errstate(over="ignore"):
        return [_finite(y[i] - y_ref[i]) for i in idx]


def compare_output(y_ref, y, time_s=None, inputs=None):
    """Every metric of one output.

    Parameters
    ----------
    y_ref, y : array_like
        Reference and candidate.
    time_s : array_like, optional
        Sample times [s] (for the plateau errors).
    inputs : sequence of array_like, optional
        Input columns defining the plateaus.

    Returns
    -------
    dict
        ``{"sse", "rmse", "r2", "max_abs", "fit_percent", "plateau_errors"}``
        (``plateau_errors`` empty without *time_s*/*inputs*), each a finite float or
        ``None``; when one is ``None``, ``"undefined": {metric: reason}`` says why.
    """
    result = {"sse": sse(y_ref, y), "rmse": rmse(y_ref, y), "r2": r2(y_ref, y),
              "max_abs": max_abs(y_ref, y), "fit_percent": fit_percent(y_ref, y),
              "plateau_errors": []}
    if time_s is not None and inputs:
        result["plateau_errors"] = plateau_errors(time_s, inputs, y_ref, y)
    constant = _constant(np.asarray(y_ref, dtype=float))
    reasons = {key: CONSTANT_REFERENCE if key in ("r2", "fit_percent") and constant
               else OUT_OF_RANGE for key in METRICS if result[key] is None}
    if any(e is None for e in result["plateau_errors"]):
        reasons["plateau_errors"] = OUT_OF_RANGE
    if reasons:
        result["undefined"] = reasons
    return result


def compare_responses(reference, candidate, outputs, time_column="time", inputs=(),
                      scaling=None):
    """Metrics of every output of two responses, the harness's ``metrics.json`` layout.

    Parameters
    ----------
    reference, candidate : mapping of str to array_like
        Responses sampled at the same times (e.g. :class:`..data.table.Table`).
    outputs : sequence of str
        Output columns to compare.
    time_column : str
        Time column (used with *inputs* for the plateau errors).
    inputs : sequence of str
        Input columns of *reference* that define the plateaus.
    scaling : Normalisation, optional
        Normalises each output (and nothing else) before the metrics; ``None`` compares the
        values as given.

    Returns
    -------
    dict
        ``{output: {"sse", "rmse", "r2", "max_abs", "fit_percent", "plateau_errors"}}``.
    """
    def norm(name, values):
        if scaling is None:
            return np.asarray(values, dtype=float)
        if name not in scaling:
            raise InputDataError(f"metrics: no normalisation range for {name}")
        return scaling.to_norm(name, values)

    missing = [(label, o) for label, table in (("reference", reference),
                                               ("candidate", candidate))
               for o in outputs if o not in table]
    if missing:
        raise InputDataError("metrics: missing column(s) " + ", ".join(
            f"{o} in {label}" for label, o in missing))
    time_s = reference.get(time_column) if inputs else None
    input_cols = [reference[i] for i in inputs] if inputs else None
    return {o: compare_output(norm(o, reference[o]), norm(o, candidate[o]), time_s, input_cols)
            for o in outputs}
