"""The summary report of a batch study, ``DIR/index.html`` (self-contained, as every
eme-cosim report: :mod:`eme_cosim.report.html`, images embedded, written atomically).

Sections: the counts and timing; the failed cases with their messages; the distribution of
every metric (histograms and min/median/max); the worst cases of the chosen metric; a
parameter map of that metric over two axes (``[metrics].map``, default the first two axes
with several values).
"""

import math
import pathlib
import tempfile

import numpy as np

from ..data.atomic import write_text
from ..report.html import escape, image, number, page, table
from ..report.plots import pyplot

MAX_HISTOGRAMS = 12
MAX_LISTED = 50
WORST = 10


def metric_columns(table):
    """The metric column names of a cases table (everything after ``wall_s``)."""
    names = table.column_names
    return names[names.index("wall_s") + 1:]


def chosen_metric(study, table):
    """The metric of the worst-case list and the map: ``[metrics].map.metric``, else the
    first RMSE column, else the first metric column (``None`` without metrics).

    Parameters
    ----------
    study : Study
        The study (its ``[metrics]`` table).
    table : pyarrow.Table
        The case table.
    """
    metrics = metric_columns(table)
    wanted = (study.metrics.get("map") or {}).get("metric")
    if wanted in metrics:
        return wanted
    rmse = [m for m in metrics if m.endswith(".rmse")]
    return (rmse or metrics or [None])[0]


def _values(table, column):
    return np.array([np.nan if v is None else float(v)
                     for v in table.column(column).to_pylist()], dtype=float)


def write_summary(out_dir, study, cases):
    """Write ``index.html`` of the study's results into *out_dir*.

    Parameters
    ----------
    out_dir : path-like
        The study's output folder.
    study : eme_cosim.batch.study.Study
        The study.
    cases : pyarrow.Table
        The finished cases (``cases.parquet``).
    """
    out_dir = pathlib.Path(out_dir)
    axes = ["scenario"] + [a.name for a in study.axes]
    status = cases.column("status").to_pylist()
    wall = _values(cases, "wall_s")
    failed = [k for k, s in enumerate(status) if s != "ok"]
    intro = (f"<p>Study <b>{escape(study.name)}</b> ({escape(study.path.name)}): "
             f"{study.n_cases} cases, {cases.num_rows} finished, "
             f"{cases.num_rows - len(failed)} ok, {len(failed)} failed. Case wall time: "
             f"total {number(float(np.sum(wall)))} s, mean {number(float(np.mean(wall)))} s, "
             f"max {number(float(np.max(wall)))} s. Results: cases.parquet (one row per "
             f"case).</p>")
    sections = [("", intro)]
    rows = cases.to_pylist()
    if failed:
        listed = [[rows[k]["case"], *[_cell(rows[k][a]) for a in axes], rows[k]["status"]]
                  for k in failed[:MAX_LISTED]]
        more = (f"<p>... and {len(failed) - MAX_LISTED} more (status column of "
                f"cases.parquet).</p>" if len(failed) > MAX_LISTED else "")
        sections.append(("Failed cases", table(["case", *axes, "status"], listed,
                                               name_columns=len(axes) + 2) + more))
    metrics = metric_columns(cases)
    with tempfile.TemporaryDirectory(prefix="eme-cosim-summary-") as tmp:
        tmp = pathlib.Path(tmp)
        if metrics:
            sections.append(("Metric distributions", _distributions(cases, metrics, tmp)))
        metric = chosen_metric(study, cases)
        if metric is not None:
            sections.append((f"Worst cases by {metric}", _worst(rows, axes, metric)))
            sections.append((f"Parameter map of {metric}",
                             _map(study, cases, axes, metric, tmp)))
        write_text(out_dir / "index.html", page(f"Batch study: {study.name}", sections))


def _cell(value):
    return value if isinstance(value, str) else number(value)


def _distributions(cases, metrics, tmp):
    plt = pyplot()
    stats, images = [], []
    for k, name in enumerate(metrics):
        v = _values(cases, name)
        finite = v[np.isfinite(v)]
        if finite.size:
            stats.append([name, finite.size, float(np.min(finite)), float(np.median(finite)),
                          float(np.max(finite)), float(np.mean(finite))])
        else:
            stats.append([name, 0, None, None, None, None])
        if k < MAX_HISTOGRAMS and finite.size:
            fig, ax = plt.subplots(figsize=(4.2, 2.8))
            ax.hist(finite, bins=min(30, max(5, int(math.sqrt(finite.size)))), color="tab:blue")
            ax.set_xlabel(name)
            ax.set_ylabel("cases")
            fig.tight_layout()
            path = tmp / f"hist{k}.png"
            fig.savefig(path, dpi=80)
            plt.close(fig)
            images.append(image(path, f"distribution of {name}"))
    note = (f"<p>Histograms of the first {MAX_HISTOGRAMS} metrics.</p>"
            if len(metrics) > MAX_HISTOGRAMS else "")
    return (table(["metric", "cases", "min", "median", "max", "mean"], stats)
            + note + "".join(images))


def _worst(rows, axes, metric):
    scored = [r for r in rows if r.get(metric) is not None]
    # R² and fit %: low is bad; errors and everything else: high is bad
    low_is_bad = metric.endswith((".r2", ".fit_percent"))
    scored.sort(key=lambda r: r[metric], reverse=not low_is_bad)
    listed = [[r["case"], *[_cell(r[a]) for a in axes], r[metric]] for r in scored[:WORST]]
    return table(["case", *axes, metric], listed, name_columns=1)


def _map_axes(study, axes):
    chosen = study.metrics.get("map") or {}
    varied = [a.name for a in study.axes if len(a.values) > 1]
    if len(study.scenarios) > 1:
        varied.insert(0, "scenario")
    x = chosen.get("x") or (varied[0] if varied else axes[0])
    y = chosen.get("y") or next((a for a in varied if a != x), None)
    return x, y


def _map(study, cases, axes, metric, tmp):
    plt = pyplot()
    x, y = _map_axes(study, axes)
    v = _values(cases, metric)

    def coords(name):
        raw = cases.column(name).to_pylist()
        if all(isinstance(r, str) for r in raw):
            labels = sorted(set(raw))
            return np.array([labels.index(r) for r in raw], dtype=float), labels
        return np.array(raw, dtype=float), None

    fig, ax = plt.subplots(figsize=(6, 4))
    xs, xlabels = coords(x)
    ok = np.isfinite(v)
    if y is None:
        ax.plot(xs[ok], v[ok], "o", color="tab:blue")
        ax.set_ylabel(metric)
    else:
        ys, ylabels = coords(y)
        art = ax.scatter(xs[ok], ys[ok], c=v[ok], cmap="viridis")
        ax.scatter(xs[~ok], ys[~ok], marker="x", color="red", label="failed / undefined")
        fig.colorbar(art, ax=ax, label=metric)
        ax.set_ylabel(y)
        if ylabels:
            ax.set_yticks(range(len(ylabels)), ylabels)
        if (~ok).any():
            ax.legend(loc="best", fontsize="small")
    ax.set_xlabel(x)
    if xlabels:
        ax.set_xticks(range(len(xlabels)), xlabels)
    fig.tight_layout()
    path = tmp / "map.png"
    fig.savefig(path, dpi=80)
    plt.close(fig)
    caption = (f"{metric} over {x}" + (f" and {y}" if y else "")
               + " (every case: points of equal coordinates overlap)")
    return image(path, caption)
