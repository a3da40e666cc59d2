"""The results of a batch study on disk: part files, ``cases.parquet``, time series.

Finished cases are written incrementally as part files ``DIR/parts/part-*.parquet`` (each
one atomic), so an interrupted run keeps everything finished; :func:`consolidate` merges
``cases.parquet`` and the parts into a new ``cases.parquet`` (one row per case, sorted by
case id, no duplicates) and then removes the merged parts. :func:`finished` reads both, so a
run killed between the two steps loses nothing and duplicates nothing.

Columns: ``case``, every axis (``scenario`` first), ``status`` (``ok`` or the error
message), ``wall_s``, then every metric ``FMU.OUTPUT.METRIC`` (float64, null where a case
failed or a metric is undefined).
"""

import os
import pathlib
import time

from ..data.atomic import atomic_path

FIXED = ("case", "status", "wall_s")
PARTS = "parts"
CASES = "cases.parquet"
SERIES = "series"


def _pa():
    import pyarrow as pa
    import pyarrow.parquet as pq
    return pa, pq


def rows_table(rows, axes):
    """A pyarrow table of finished *rows* (dicts from :func:`eme_cosim.batch.case.run_case`
    with ``values``).

    Parameters
    ----------
    rows : list of dict
        ``{"case", "values", "status", "wall_s", "metrics"}``.
    axes : list of (str, str)
        ``(axis name, arrow type name)`` in column order (``string``, ``int64``, ``double``).

    Returns
    -------
    pyarrow.Table
    """
    pa, _ = _pa()
    metrics = []
    for row in rows:
        for name in row["metrics"]:
            if name not in metrics:
                metrics.append(name)
    arrays, names = [pa.array([r["case"] for r in rows], pa.string())], ["case"]
    for axis, kind in axes:
        arrays.append(pa.array([r["values"][axis] for r in rows], getattr(pa, kind)()))
        names.append(axis)
    arrays.append(pa.array([r["status"] for r in rows], pa.string()))
    arrays.append(pa.array([float(r["wall_s"]) for r in rows], pa.float64()))
    names += ["status", "wall_s"]
    for name in metrics:
        arrays.append(pa.array([_float(r["metrics"].get(name)) for r in rows], pa.float64()))
        names.append(name)
    return pa.Table.from_arrays(arrays, names=names)


def _float(value):
    return None if value is None else float(value)


def write_parquet(path, table):
    """Write *table* to *path* atomically (temporary file renamed when complete).

    Parameters
    ----------
    path : path-like
        Destination ``.parquet`` file.
    table : pyarrow.Table
        The content.
    """
    _, pq = _pa()
    with atomic_path(path) as partial:
        pq.write_table(table, partial)


def write_part(out_dir, table):
    """Write *table* as a new part file of *out_dir*; returns its path.

    Parameters
    ----------
    out_dir : path-like
        The study's output folder.
    table : pyarrow.Table
        Finished rows.
    """
    path = pathlib.Path(out_dir) / PARTS / f"part-{time.time_ns()}-{os.getpid()}.parquet"
    write_parquet(path, table)
    return path


def _tables(out_dir):
    """``(paths, tables)`` of ``cases.parquet`` and every part file of *out_dir*."""
    _, pq = _pa()
    out_dir = pathlib.Path(out_dir)
    paths = []
    if (out_dir / CASES).is_file():
        paths.append(out_dir / CASES)
    paths += sorted((out_dir / PARTS).glob("part-*.parquet"))
    return paths, [pq.read_table(p) for p in paths]


def merged(tables):
    """One table of *tables*: columns unified (missing -> null), first row per case kept,
    sorted by case id.

    Parameters
    ----------
    tables : list of pyarrow.Table
        Tables of finished cases.

    Returns
    -------
    pyarrow.Table or None
        ``None`` when there are no rows.
    """
    pa, _ = _pa()
    tables = [t for t in tables if t.num_rows]
    if not tables:
        return None
    table = pa.concat_tables(tables, promote_options="default")
    for k, field in enumerate(table.schema):
        if pa.types.is_null(field.type):   # a metric no case has computed yet
            table = table.set_column(k, field.name, table.column(k).cast(pa.float64()))
    seen, keep = set(), []
    for k, case in enumerate(table.column("case").to_pylist()):
        if case not in seen:
            seen.add(case)
            keep.append(k)
    table = table.take(pa.array(keep, pa.int64()))
    return table.sort_by("case")


def finished(out_dir):
    """The finished cases in *out_dir* (``cases.parquet`` and parts), or ``None``.

    Parameters
    ----------
    out_dir : path-like
        The study's output folder.

    Returns
    -------
    pyarrow.Table or None
    """
    return merged(_tables(out_dir)[1])


def consolidate(out_dir):
    """Merge ``cases.parquet`` and the parts into ``cases.parquet``; remove merged parts.

    Parameters
    ----------
    out_dir : path-like
        The study's output folder.

    Returns
    -------
    pyarrow.Table or None
        The merged table (``None`` when no case has finished).
    """
    out_dir = pathlib.Path(out_dir)
    paths, tables = _tables(out_dir)
    table = merged(tables)
    if table is not None:
        write_parquet(out_dir / CASES, table)
    for path in paths:
        if path.parent.name == PARTS:
            path.unlink()
    return table


def write_series(out_dir, case_id, series):
    """Write the time series of one case to ``DIR/series/<case>.parquet`` (atomic).

    Parameters
    ----------
    out_dir : path-like
        The study's output folder.
    case_id : str
        The case id.
    series : dict
        ``column -> array``.
    """
    pa, _ = _pa()
    table = pa.table({name: pa.array(values, pa.float64()) for name, values in series.items()})
    write_parquet(pathlib.Path(out_dir) / SERIES / f"{case_id}.parquet", table)


def drop_failed(out_dir):
    """Consolidate *out_dir* and remove the failed cases' rows (``--retry-failed``).

    ``cases.parquet`` is rewritten atomically without them, so a run stopped afterwards
    simply finds them missing and runs them again; a failed case has no time series file.

    Parameters
    ----------
    out_dir : path-like
        The study's output folder.

    Returns
    -------
    pyarrow.Table or None
        The kept (ok) rows.
    """
    import pyarrow.compute as pc

    table = consolidate(out_dir)
    if table is None:
        return None
    kept = table.filter(pc.equal(table.column("status"), "ok"))
    if kept.num_rows != table.num_rows:
        write_parquet(pathlib.Path(out_dir) / CASES, kept)
    return kept
