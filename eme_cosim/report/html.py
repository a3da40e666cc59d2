"""Self-contained HTML reports: one file, images embedded as base64 data URIs, no scripts.

:func:`page` assembles sections; :func:`table` and :func:`image` make their parts;
:func:`validation_page` is the report of ``eme-cosim validate``.
"""

import base64
import html
import math
import pathlib

STYLE = """
body { font-family: sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 1.6em; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
th, td { border: 1px solid #bbb; padding: 0.25em 0.6em; text-align: right; }
th { background: #eee; } td.name { text-align: left; }
figure { margin: 1em 0; } figcaption { font-size: 0.9em; color: #555; }
img { max-width: 100%; }
"""


def escape(text):
    """HTML-escaped text."""
    return html.escape(str(text), quote=True)


#: Table cell of a metric that is undefined (``null`` in metrics.json, with its reason there).
UNDEFINED = "undefined"


def number(value, digits=4):
    """A number for a table cell: ``g`` format, non-finite values spelt out, ``None``
    (an undefined metric) as :data:`UNDEFINED`.

    Parameters
    ----------
    value : float or None
        The number.
    digits : int, optional
        Significant digits.
    """
    if value is None:
        return UNDEFINED
    try:
        value = float(value)
    except (TypeError, ValueError):
        return escape(value)
    if not math.isfinite(value):
        return "inf" if value > 0 else ("-inf" if value < 0 else "nan")
    return f"{value:.{digits}g}"


def r2_number(value):
    """R² for a table cell: six significant digits, since the values of interest crowd
    just below 1 (0.99997 would show as 1 with :func:`number`'s default four)."""
    return number(value, digits=6)


def table(headers, rows, name_columns=1):
    """An HTML table; the first *name_columns* cells of each row are left-aligned text.

    Parameters
    ----------
    headers : sequence of str
        Column headings.
    rows : iterable of sequence
        Cells of each row (numbers are formatted with :func:`number`).
    name_columns : int, optional
        Leading columns of text (left-aligned).
    """
    head = "".join(f"<th>{escape(h)}</th>" for h in headers)
    body = []
    for row in rows:
        cells = []
        for k, cell in enumerate(row):
            if k < name_columns:
                cells.append(f'<td class="name">{escape(cell)}</td>')
            else:
                cells.append(f"<td>{cell if isinstance(cell, str) else number(cell)}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def image(path, caption):
    """A figure with the PNG at *path* embedded as a data URI.

    Parameters
    ----------
    path : path-like
        PNG file.
    caption : str
        Figure caption.
    """
    data = base64.b64encode(pathlib.Path(path).read_bytes()).decode("ascii")
    return (f'<figure><img alt="{escape(caption)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{escape(caption)}</figcaption></figure>")


def page(title, sections):
    """A complete HTML document.

    Parameters
    ----------
    title : str
    sections : sequence of (str, str)
        ``(heading, HTML body)``; an empty heading adds the body without one.
    """
    parts = [f"<h1>{escape(title)}</h1>"]
    for heading, body in sections:
        if heading:
            parts.append(f"<h2>{escape(heading)}</h2>")
        parts.append(body)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{escape(title)}</title><style>{STYLE}</style></head><body>"
            + "\n".join(parts) + "</body></html>\n")


def validation_page(title, metrics, images, log=(), limits=None, failed=None):
    """The report of a side-by-side validation (see :mod:`eme_cosim.cosim.report`).

    Parameters
    ----------
    title : str
    metrics : dict
        As in ``metrics.json``.
    images : sequence of (str, path)
        Captions and PNG files.
    log : sequence of str
        The FMUs' log messages (shown, at most :data:`MAX_LOG_LINES` of them).
    limits : mapping, optional
        Pass/fail limits (``validate --fail-on``).
    failed : list of dict, optional
        The limits exceeded (:func:`eme_cosim.cosim.limits.failures`).
    """
    ref = metrics["reference"]
    settings = metrics.get("settings", {})
    timing_rows = [[pathlib.Path(ref["fmu"]).stem, "reference", ref["wall_s"],
                    ref["realtime_factor"]]]
    metric_rows, band_rows, unit_rows = [], [], []
    for name, entry in metrics["candidates"].items():
        timing_rows.append([name, "candidate", entry["wall_s"], entry["realtime_factor"]])
        for output, m in entry["outputs"].items():
            plateaus = m["plateau_errors"]
            worst = max((abs(v) for v in plateaus if v is not None), default=None)
            metric_rows.append([name, output, m["sse"], m["rmse"], r2_number(m["r2"]), m["max_abs"],
                                m["fit_percent"], len(plateaus), worst])
            band = m.get("band")
            if band:
                band_rows.append([name, output, band["samples_outside"], band["samples"],
                                  band["max_excess"],
                                  "-" if band["first_outside_s"] is None
                                  else number(band["first_outside_s"]),
                                  "pass" if band["passed"] else "FAIL"])
            unit, norm = m.get("unit", {}), m.get("normalisation", {})
            if unit or norm:
                converted = (f"x {number(unit['factor'], 8)} + {number(unit['offset'], 8)}"
                             if unit.get("converted") else "-")
                unit_rows.append([name, output, escape(unit.get("reference", "") or "-"),
                                  escape(unit.get("candidate", "") or "-"), converted,
                                  escape(norm.get("source", "")), norm.get("low", "-"),
                                  norm.get("high", "-")])
    intro = (f"<p>Reference <b>{escape(pathlib.Path(ref['fmu']).name)}</b> and "
             f"{len(metrics['candidates'])} candidate FMU(s) driven in lockstep with fmpy, "
             f"communication step {number(settings.get('step_s', ''))} s, "
             f"{escape(settings.get('samples', ''))} samples from "
             f"{number(settings.get('start_s', ''))} s to {number(settings.get('stop_s', ''))} s. "
             f"Errors are in normalised units ({escape(settings.get('units', ''))}).</p>")
    sections = [
        ("", intro),
        *([("Limits", _limits_html(limits, failed))] if limits else []),
        ("Accuracy (normalised units)", table(
            ["candidate", "output", "SSE", "RMSE", "R²", "max |error|", "fit %",
             "plateaus", "max |plateau error|"], metric_rows, name_columns=2)),
        ("Tolerance band", _band_intro(settings.get("band")) + table(
            ["candidate", "output", "samples outside", "samples", "max excess",
             "first outside [s]", "verdict"], band_rows, name_columns=2)),
        ("Units and normalisation", table(
            ["candidate", "output", "reference unit", "candidate unit", "conversion",
             "normalisation", "low", "high"], unit_rows, name_columns=2)),
        ("Speed", table(["FMU", "role", "wall time [s]", "real-time factor"], timing_rows,
                        name_columns=2)),
        ("Figures", "".join(image(path, caption) for caption, path in images)),
        ("FMU log", _log_html(log)),
    ]
    return page(title, sections)


MAX_LOG_LINES = 50


def _band_intro(band):
    if not band:
        return ""
    return (f"<p>Band half-width {number(band['abs'])} (normalised) + {number(band['rel'])} "
            f"× |reference|, time-shift tolerance ±{number(band['shift_s'])} s.</p>")


def _limits_html(limits, failed):
    given = ", ".join(escape(k if k == "band" else f"{k}={v:g}") for k, v in limits.items())
    if not failed:
        return f"<p>Limits {given}: <b>all met</b>.</p>"
    rows = [[r["candidate"], r["output"], r["metric"], number(r["value"]),
             number(r["limit"])] for r in failed]
    return (f"<p>Limits {given}: <b>{len(failed)} exceeded</b>.</p>"
            + table(["candidate", "output", "metric", "value", "limit"], rows, name_columns=3))


def _log_html(log):
    if not log:
        return "<p>No FMU logged a message.</p>"
    shown = "\n".join(escape(line) for line in log[:MAX_LOG_LINES])
    more = (f"<p>... and {len(log) - MAX_LOG_LINES} more in fmu_log.txt.</p>"
            if len(log) > MAX_LOG_LINES else "")
    return f"<pre>{shown}</pre>{more}"
