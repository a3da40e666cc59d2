"""Pass/fail limits on a comparison (``validate --fail-on``, :func:`eme_cosim.testing.
assert_fmus_close`): parsing, checking, and the table of what failed.

A limit is an upper bound on an error metric (``rmse``, ``max_abs``, ``sse``, normalised
units), a lower bound on a goodness metric (``r2``, ``fit_percent``), or ``band`` (no sample
outside the tolerance band). An undefined metric (``null`` in metrics.json, e.g. R² of a
constant reference) fails its limit: it cannot be shown to hold.
"""

import math

from ..data.names import shown
from ..errors import InputDataError

#: ``metric -> (kind, low, high)``: accepted values of each limit (inclusive); ``max``
#: limits fail above the value, ``min`` limits below it.
LIMITS = {"rmse": ("max", 0.0, 1e3), "max_abs": ("max", 0.0, 1e3), "sse": ("max", 0.0, 1e12),
          "r2": ("min", -1e6, 1.0), "fit_percent": ("min", -1e6, 100.0)}
BAND = "band"
SYNTAX = "METRIC=VALUE[,...][,band] with METRIC one of " + ", ".join(LIMITS)


def check_limits(limits):
    """Validate ``{metric: value}`` (``band``: ``True``) against :data:`LIMITS`.

    Parameters
    ----------
    limits : mapping
        The limits.

    Returns
    -------
    dict
        The limits with float values (``band`` only when true).

    Raises
    ------
    InputDataError
        Naming every unknown metric and value out of range.
    """
    out, problems = {}, []
    for key, value in dict(limits).items():
        if key == BAND:
            if value not in (True, False):
                problems.append(f"band = {shown(value)} (expected true or false)")
            elif value:
                out[BAND] = True
            continue
        if key not in LIMITS:
            problems.append(f"unknown metric {shown(key)}")
            continue
        _, low, high = LIMITS[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not (math.isfinite(value) and low <= value <= high):
            problems.append(f"{key} = {shown(value)} (expected {low:g}..{high:g})")
            continue
        out[key] = float(value)
    if problems:
        raise InputDataError(f"limits: {'; '.join(problems)}; expected {SYNTAX}")
    return out


def parse_limits(text):
    """Parse ``rmse=0.01,max_abs=0.05,band`` into checked limits.

    Parameters
    ----------
    text : str
        The ``--fail-on`` value.

    Returns
    -------
    dict

    Raises
    ------
    InputDataError
        One message naming every bad item.
    """
    limits, problems = {}, []
    for item in str(text).split(","):
        item = item.strip()
        if item == BAND:
            limits[BAND] = True
            continue
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            problems.append(f"{shown(item)} is not METRIC=VALUE")
            continue
        if key in limits:
            problems.append(f"{shown(key)} given twice")
            continue
        try:
            limits[key] = float(value)
        except ValueError:
            problems.append(f"{shown(value.strip())} for {shown(key)} is not a number")
    if problems:
        raise InputDataError(f"limits {shown(text)}: {'; '.join(problems)}; expected {SYNTAX}")
    if not limits:
        raise InputDataError(f"limits {shown(text)}: none given; expected {SYNTAX}")
    return check_limits(limits)


def failures(metrics, limits):
    """Every limit a compared output exceeds.

    Parameters
    ----------
    metrics : dict
        As returned by :func:`eme_cosim.cosim.compare.compare`.
    limits : mapping
        Checked limits (:func:`check_limits`).

    Returns
    -------
    list of dict
        ``{"candidate", "output", "metric", "value", "limit"}`` (``value`` ``None`` when the
        metric is undefined; for ``band`` the samples outside, the limit 0).
    """
    found = []
    for name, entry in metrics["candidates"].items():
        for output, m in entry["outputs"].items():
            for key, limit in limits.items():
                if key == BAND:
                    n = m["band"]["samples_outside"]
                    if n:
                        found.append({"candidate": name, "output": output, "metric": "band",
                                      "value": n, "limit": 0})
                    continue
                value = m[key]
                kind = LIMITS[key][0]
                bad = value is None or (value > limit if kind == "max" else value < limit)
                if bad:
                    found.append({"candidate": name, "output": output, "metric": key,
                                  "value": value, "limit": limit})
    return found


def _cell(row):
    if row["metric"] == "band":
        return (f"{row['value']} samples outside", "0 outside")
    kind = "<=" if LIMITS[row["metric"]][0] == "max" else ">="
    value = "undefined" if row["value"] is None else f"{row['value']:.6g}"
    return value, f"{kind} {row['limit']:.6g}"


def failure_table(rows):
    """The failing limits as an aligned plain-text table (one line per failure).

    Parameters
    ----------
    rows : list of dict
        As returned by :func:`failures`.

    Returns
    -------
    str
    """
    header = ("candidate", "output", "metric", "value", "limit")
    body = [(r["candidate"], r["output"], r["metric"], *_cell(r)) for r in rows]
    widths = [max(len(str(x)) for x in col) for col in zip(header, *body)]
    lines = ["  ".join(str(x).ljust(w) for x, w in zip(line, widths)).rstrip()
             for line in [header, *body]]
    return "\n".join(lines)
