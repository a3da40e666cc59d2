"""Accuracy metrics of a response against a reference (paper Table 3, plus fit % and plateaus).

Pure functions ``(y_ref, y) -> float`` in the units given (the callers pass normalised
values). Edge cases:

- Arrays must be 1-D, of equal non-zero length and finite, else :class:`InputDataError`.
- ``r2 = 1 - SSE / SST`` with ``SST = sum (y_ref - mean y_ref)^2``; for a constant reference
  (``SST = 0``) it is 1.0 when ``SSE = 0`` and ``-inf`` otherwise.
- ``fit_percent = 100 (1 - NRMSE)``, ``NRMSE = ||y - y_ref|| / ||y_ref - mean y_ref||``
  (the normalised root-mean-square error of MATLAB's ``compare``); constant reference: 100
  when exact, ``-inf`` otherwise. It can be negative (worse than the mean).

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


def sse(y_ref, y):
    """Sum of squared errors ``sum (y - y_ref)^2``."""
    y_ref, y = _pair(y_ref, y)
    return float(np.sum((y - y_ref) ** 2))


def rmse(y_ref, y):
    """Root-mean-square error ``sqrt(SSE / N)``."""
    y_ref, y = _pair(y_ref, y)
    return float(math.sqrt(np.mean((y - y_ref) ** 2)))


def r2(y_ref, y):
    """Coefficient of determination ``1 - SSE / SST`` (see the module docstring)."""
    y_ref, y = _pair(y_ref, y)
    err = float(np.sum((y - y_ref) ** 2))
    tot = float(np.sum((y_ref - np.mean(y_ref)) ** 2))
    if tot == 0.0:
        return 1.0 if err == 0.0 else -math.inf
    return 1.0 - err / tot


def max_abs(y_ref, y):
    """Largest absolute error ``max |y - y_ref|``."""
    y_ref, y = _pair(y_ref, y)
    return float(np.max(np.abs(y - y_ref)))


def fit_percent(y_ref, y):
    """Normalised fit ``100 (1 - NRMSE)`` in percent (see the module docstring)."""
    y_ref, y = _pair(y_ref, y)
    err = float(np.linalg.norm(y - y_ref))
    spread = float(np.linalg.norm(y_ref - np.mean(y_ref)))
    if spread == 0.0:
        return 100.0 if err == 0.0 else -math.inf
    return 100.0 * (1.0 - err / spread)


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
    list of float
    """
    y_ref, y = _pair(y_ref, y)
    idx = plateau_end_indices(time_s, *inputs, min_plateau_s=min_plateau_s)
    return [float(y[i] - y_ref[i]) for i in idx]


def compare_output(y_ref, y, time_s=None, inputs=None):
    """Every metric of one output: ``{"sse", "rmse", "r2", "max_abs", "fit_percent",
    "plateau_errors"}`` (``plateau_errors`` empty without *time_s*/*inputs*)."""
    result = {"sse": sse(y_ref, y), "rmse": rmse(y_ref, y), "r2": r2(y_ref, y),
              "max_abs": max_abs(y_ref, y), "fit_percent": fit_percent(y_ref, y),
              "plateau_errors": []}
    if time_s is not None and inputs:
        result["plateau_errors"] = plateau_errors(time_s, inputs, y_ref, y)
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
