"""Column tables read from and written to CSV, validated on the way in.

A :class:`Table` is an ordered mapping ``column name -> 1-D float array`` of equal lengths.
Reading checks everything a user's file can get wrong (missing column, non-numeric cell,
NaN/inf, unsorted time, negative physical inputs) and raises :class:`InputDataError` naming
the file, column, row (1-based data row, header excluded) and value. Writing uses 17
significant digits so a round trip is exact.
"""

import csv
import math
from collections import OrderedDict

import numpy as np

from .atomic import atomic_write
from ..errors import InputDataError


class Table(OrderedDict):
    """Ordered mapping of column name to a float array; all columns have the same length."""

    @property
    def n_rows(self):
        """Number of rows (0 for an empty table)."""
        return len(next(iter(self.values()))) if self else 0

    def require(self, names, source="table"):
        """Raise :class:`InputDataError` unless every column in *names* is present."""
        missing = [n for n in names if n not in self]
        if missing:
            raise InputDataError(
                f"{source}: missing column(s) {', '.join(missing)}; "
                f"expected {', '.join(names)}, found {', '.join(self) or 'none'}")

    def subset(self, names):
        """A new table with only *names*, in that order."""
        self.require(names)
        return Table((n, self[n]) for n in names)


def read_table(path, required=(), nonnegative=(), time_column=None):
    """Read a CSV file with a header row into a validated :class:`Table`.

    Parameters
    ----------
    path : str or path-like
        The CSV file.
    required : sequence of str
        Columns that must be present (others are kept but not checked).
    nonnegative : sequence of str
        Columns whose values must be >= 0 (e.g. ``W_f`` [kg/s], ``A_n`` [m²]).
    time_column : str, optional
        Column that must be strictly increasing (e.g. ``"time"`` [s]).

    Returns
    -------
    Table

    Raises
    ------
    InputDataError
        On a missing column, an empty file, a non-numeric, NaN or infinite cell in a required
        column, a negative value in a *nonnegative* column, or non-increasing time.
    """
    path = str(path)
    with open(path, newline="") as handle:
        rows = list(csv.reader(handle))
    rows = [r for r in rows if r and any(cell.strip() for cell in r)]
    if not rows:
        raise InputDataError(f"{path}: file is empty; expected a header row and data rows")
    header = [h.strip() for h in rows[0]]
    data = rows[1:]
    if not data:
        raise InputDataError(f"{path}: no data rows after the header")
    table = Table()
    required = list(required)
    if time_column and time_column not in required:
        required.insert(0, time_column)
    checked = set(required)
    for col_index, name in enumerate(header):
        values = np.empty(len(data))
        for row_index, row in enumerate(data):
            cell = row[col_index].strip() if col_index < len(row) else ""
            values[row_index] = _parse_cell(cell, path, name, row_index, strict=name in checked)
        table[name] = values
    table.require(required, source=path)
    for name in nonnegative:
        if name in table:
            bad = np.flatnonzero(table[name] < 0)
            if bad.size:
                r = bad[0]
                raise InputDataError(f"{path}: column {name}, row {r + 1}: value "
                                     f"{float(table[name][r])!r} is negative; expected >= 0")
    if time_column:
        check_increasing(table[time_column], time_column, path)
    return table


def _parse_cell(cell, path, column, row_index, strict):
    try:
        value = float(cell)
    except ValueError:
        if not strict:
            return math.nan
        raise InputDataError(f"{path}: column {column}, row {row_index + 1}: "
                             f"value {cell!r} is not a number") from None
    if strict and not math.isfinite(value):
        raise InputDataError(f"{path}: column {column}, row {row_index + 1}: "
                             f"value {cell!r} is not finite; expected a finite number")
    return value


def check_increasing(time_s, column="time", source="table"):
    """Raise :class:`InputDataError` unless *time_s* is strictly increasing."""
    time_s = np.asarray(time_s, dtype=float)
    steps = np.diff(time_s)
    bad = np.flatnonzero(~(steps > 0))
    if bad.size:
        r = bad[0] + 1
        raise InputDataError(f"{source}: column {column}, row {r + 1}: value {float(time_s[r])!r} "
                             f"does not exceed the previous {float(time_s[r - 1])!r}; "
                             f"expected strictly increasing time")


def write_table(path, table, columns=None):
    """Write *table* (a mapping of equal-length arrays) to CSV with 17 significant digits.

    Parameters
    ----------
    path : str or path-like
    table : mapping of str to array-like
    columns : sequence of str, optional
        Columns and their order (default: all, in mapping order).
    """
    columns = list(columns) if columns is not None else list(table)
    arrays = [np.asarray(table[c], dtype=float) for c in columns]
    lengths = {len(a) for a in arrays}
    if len(lengths) > 1:
        raise InputDataError(f"{path}: columns have different lengths {sorted(lengths)}")
    # atomic: a failure or a concurrent writer never leaves a partial or spliced file
    with atomic_write(path, "w") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in zip(*arrays):
            writer.writerow([repr(float(v)) for v in row])
