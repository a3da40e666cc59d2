"""Report of a side-by-side run: the files of ``eme-cosim validate``'s report folder.

:func:`write_report` writes ``timeseries.csv``, ``metrics.json``, ``metrics.csv``,
``fmu_log.txt`` (the FMUs' FMI log messages, e.g. extrapolation warnings), the PNG plots
(responses with the absolute error, and the tolerance band with the samples outside it) and
``index.html``, built in a temporary sibling folder that replaces the report folder only when
complete (:func:`eme_cosim.data.atomic.atomic_dir`: an existing folder is replaced only if a
previous run wrote it). ``metrics.json`` is standard JSON: an undefined metric is ``null``
with its reason (:func:`eme_cosim.eme.metrics.compare_output`), and a non-finite number
anywhere else is refused (:func:`eme_cosim.data.atomic.json_text`).
"""

import pathlib

import numpy as np

from ..data.atomic import atomic_dir, write_json, write_text
from ..data.table import Table, write_table
from .compare import Band, band_check, compare, compared_outputs


def timeseries_table(result):
    """``time``, the inputs and every FMU's outputs as ``<name>.<output>`` columns.

    Parameters
    ----------
    result : SideBySide
        The run.

    Returns
    -------
    Table
    """
    table = Table(time=result.time_s, **result.inputs)
    for run in [result.reference, *result.candidates]:
        for name, values in run.outputs.items():
            table[f"{run.name}.{name}"] = values
    return table


METRIC_COLUMNS = ("sse", "rmse", "r2", "max_abs", "fit_percent")


def _csv_number(value):
    """A metrics.csv cell: the float's repr, empty for an undefined (``None``) value."""
    return "" if value is None else repr(float(value))


def write_metrics(metrics, out_dir):
    """Write ``metrics.json`` and ``metrics.csv`` into *out_dir* (each atomically).

    Parameters
    ----------
    metrics : dict
        As returned by :func:`compare`.
    out_dir : path-like
        An existing folder.
    """
    out_dir = pathlib.Path(out_dir)
    write_json(out_dir / "metrics.json", json_safe(metrics))
    lines = ["fmu,role,output," + ",".join(METRIC_COLUMNS)
             + ",plateau_errors,wall_s,realtime_factor,band_samples_outside,normalisation"]
    ref = metrics["reference"]
    lines.append(f"{pathlib.Path(ref['fmu']).stem},reference,,,,,,,,"
                 f"{_csv_number(ref['wall_s'])},{_csv_number(ref['realtime_factor'])},,")
    for name, entry in metrics["candidates"].items():
        for output, m in entry["outputs"].items():
            values = ",".join(_csv_number(m[c]) for c in METRIC_COLUMNS)
            plateaus = ";".join(_csv_number(v) for v in m["plateau_errors"])
            band = m.get("band", {}).get("samples_outside", "")
            source = m.get("normalisation", {}).get("source", "")
            lines.append(f"{name},candidate,{output},{values},{plateaus},"
                         f"{_csv_number(entry['wall_s'])},"
                         f"{_csv_number(entry['realtime_factor'])},{band},{source}")
    write_text(out_dir / "metrics.csv", "\n".join(lines) + "\n")


def json_safe(value):
    """*value* with numpy arrays and scalars as Python lists, floats, ints and bools.

    Non-finite floats are kept: :func:`eme_cosim.data.atomic.json_text` refuses them (one
    policy for every JSON file: an undefined result is ``None`` with a reason, made where it
    is computed; any other non-finite number is an error, never a token or a string).
    """
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    return value


def normalised_series(result, outputs=None, ranges=None, band=None):
    """The compared outputs as plotted: normalised reference, candidates and the band.

    Parameters
    ----------
    result : SideBySide
        The run.
    outputs : sequence of str, optional
        As for :func:`eme_cosim.cosim.compare.compare`.
    ranges : mapping, optional
        As for :func:`eme_cosim.cosim.compare.compare`.
    band : Band, optional
        As for :func:`eme_cosim.cosim.compare.compare`.

    Returns
    -------
    tuple
        ``(reference, candidates, bands)``: ``{output: values}``, ``{candidate: {output:
        values}}`` and ``{output: (lower, upper, {candidate: outside mask})}``.
    """
    band = band or Band()
    reference, candidates, bands = {}, {}, {}
    for cand in result.candidates:
        candidates[cand.name] = {}
        for pair in compared_outputs(result.reference, cand, outputs, ranges):
            reference.setdefault(pair.name, pair.reference)
            candidates[cand.name][pair.name] = pair.candidate
            _, lower, upper, outside = band_check(result.time_s, pair, band)
            bands.setdefault(pair.name, (lower, upper, {}))[2][cand.name] = outside
    return reference, candidates, bands


def write_report(result, out_dir, title="FMU side-by-side validation", metrics=None,
                 outputs=None, ranges=None, band=None, limits=None):
    """Write every artefact of a side-by-side run into *out_dir*.

    Parameters
    ----------
    result : SideBySide
        The run.
    out_dir : path-like
        The report folder: built in a temporary sibling folder and renamed to *out_dir* when
        complete; an existing *out_dir* must be empty or written by a previous run (it
        carries :data:`eme_cosim.data.atomic.OUTPUT_MARKER`), else
        :class:`eme_cosim.data.atomic.OutputRefused` and nothing is written.
    title : str
        Heading of ``index.html``.
    metrics : dict, optional
        The result of :func:`eme_cosim.cosim.compare.compare` with the same *outputs*,
        *ranges* and *band* (computed when omitted).
    outputs : sequence of str, optional
        Outputs compared (default every shared one).
    ranges : mapping, optional
        Normalisation ranges ``{output: (low, high)}`` (reference units).
    band : Band, optional
        Tolerance band (default :class:`eme_cosim.cosim.compare.Band`).
    limits : mapping, optional
        Pass/fail limits (:mod:`eme_cosim.cosim.limits`): the report lists what exceeds them.

    Returns
    -------
    dict
        The metrics (as in ``metrics.json``).
    """
    from ..report import plots
    from ..report.html import validation_page
    from .limits import failures

    if metrics is None:
        metrics = compare(result, outputs, ranges, band)
    failed = failures(metrics, limits) if limits else None
    with atomic_dir(out_dir, "validate") as work:
        write_table(work / "timeseries.csv", timeseries_table(result))
        write_metrics(metrics, work)
        reference, candidates, bands = normalised_series(result, outputs, ranges, band)
        images = plots.plot_side_by_side(result.time_s, result.inputs, result.reference.name,
                                         reference, candidates, work, result.input_units)
        images += plots.plot_bands(result.time_s, result.reference.name, reference, candidates,
                                   bands, work)
        log = fmu_log(result)
        write_text(work / "fmu_log.txt", "".join(f"{line}\n" for line in log))
        write_text(work / "index.html", validation_page(title, metrics, images, log,
                                                        limits=limits, failed=failed))
    return metrics


def fmu_log(result):
    """Every FMI log message of the run as ``"<fmu>: <status>: <text>"`` lines.

    Parameters
    ----------
    result : SideBySide
        The run.

    Returns
    -------
    list of str
    """
    from .runner import STATUS_NAMES

    return [f"{run.name}: {STATUS_NAMES[status]}: {text}"
            for run in [result.reference, *result.candidates] for status, text in run.messages]
