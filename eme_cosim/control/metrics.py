"""Closed-loop metrics of one scenario run (the ``metrics.json`` of ``closed-loop``).

Per tracked output (n_LC, EPR), from the start of the scenario's move ``t_m``, relative to the
commanded change ``dr = r(end) - r(t_m)`` of that output's reference:

- ``rise_time_s``: 10 % -> 90 % of ``dr``; ``t95_s``: first time within 5 % of the final
  reference after which... (first reaching 95 % of ``dr``), from ``t_m``;
- ``overshoot_percent``: largest excursion beyond the final reference, % of ``|dr|``;
- ``settling_time_s``: from ``t_m`` to the last time outside +-2 % of ``|dr|`` around the final
  reference;
- ``steady_error_percent``: ``|y(end) - r(end)|`` in % of the output's normalisation range;
- ``coupling_percent``: for the output whose reference does not move, the peak deviation
  from its initial value in % of its normalisation range (e.g. n_LC in ``epr-step``).

A metric that does not apply (the reference does not move) is ``null`` with its reason under
``"undefined"``. Limits: seconds above ``T_t4`` and ``n_HC`` maxima and the worst excess
(physical units); ``saturation_s``: seconds each actuator sits at a position limit.
"""

import numpy as np


def _first(mask, t):
    idx = np.flatnonzero(mask)
    return float(t[idx[0]]) if idx.size else None


def output_metrics(t, y, r, t_move, span):
    """The metrics of one output (see the module docstring).

    Parameters
    ----------
    t, y, r : array_like
        Time [s], output and its reference (physical).
    t_move : float
        Start of the move [s].
    span : float
        The output's normalisation range (physical).

    Returns
    -------
    tuple of (dict, dict)
        The metrics and the reasons of the undefined (``None``) ones.
    """
    t, y, r = (np.asarray(a, dtype=float) for a in (t, y, r))
    after = t >= t_move
    # the values just before the move (the row at t_move already has the new reference)
    k0 = max(0, int(np.flatnonzero(after)[0]) - 1)
    r0, rf, y0 = r[k0], r[-1], y[k0]
    dr = rf - r0
    out = {"steady_error_percent": float(abs(y[-1] - rf) / span * 100.0)}
    undefined = {}
    keys = ("rise_time_s", "t95_s", "overshoot_percent", "settling_time_s", "coupling_percent")
    if abs(dr) <= 1e-9 * span:
        for key in keys[:4]:
            out[key] = None
            undefined[key] = "undefined: the reference of this output does not move"
        out["coupling_percent"] = float(np.max(np.abs(y[after] - y0)) / span * 100.0)
        return out, undefined
    frac = (y - y0) / (rf - y0) if rf != y0 else (y - y0) / dr
    ta, fa = t[after], frac[after]
    t10, t90, t95 = _first(fa >= 0.1, ta), _first(fa >= 0.9, ta), _first(fa >= 0.95, ta)
    out["rise_time_s"] = None if t10 is None or t90 is None else t90 - t10
    out["t95_s"] = None if t95 is None else t95 - t_move
    out["overshoot_percent"] = float(max(0.0, np.max((y[after] - rf) * np.sign(dr)))
                                     / abs(dr) * 100.0)
    outside = np.abs(y[after] - rf) > 0.02 * abs(dr)
    idx = np.flatnonzero(outside)
    if idx.size and idx[-1] == len(ta) - 1:
        out["settling_time_s"] = None
        undefined["settling_time_s"] = "undefined: not settled within 2 % by the end of the run"
    else:
        out["settling_time_s"] = 0.0 if not idx.size else float(ta[idx[-1] + 1] - t_move)
    for key in ("rise_time_s", "t95_s"):
        if out[key] is None:
            undefined[key] = "undefined: the level is never reached"
    out["coupling_percent"] = None
    undefined["coupling_percent"] = "undefined: this output's reference moves"
    return out, undefined


def limit_metrics(t, y, limit):
    """Seconds above *limit* and the worst excess.

    Parameters
    ----------
    t, y : array_like
    limit : float
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    dt = np.diff(t)
    over = y[:-1] > limit
    return {"limit": float(limit), "seconds_over": float(np.sum(dt[over])),
            "worst_excess": float(max(0.0, np.max(y - limit)))}


def saturation_seconds(t, u, low, high, tol=1e-12):
    """Seconds an actuator position sits at its limits.

    Parameters
    ----------
    t, u : array_like
    low, high : float
    tol : float
        Relative to the range.
    """
    t, u = np.asarray(t, dtype=float), np.asarray(u, dtype=float)
    eps = tol * (high - low)
    at = (u[:-1] <= low + eps) | (u[:-1] >= high - eps)
    return float(np.sum(np.diff(t)[at]))
