"""Column tables read from and written to CSV, validated on the way in.

A :class:`Table` is an ordered mapping ``column name -> 1-D float array`` of equal lengths.
Reading checks everything a user's file can get wrong and raises :class:`InputDataError`
naming the file, column, row (1-based data row, header excluded) and value:

- the file is UTF-8 text (a UTF-8 byte-order mark is accepted and dropped); UTF-16, Latin-1
  or binary files (an FMU given as a CSV) are refused;
- the file is at most :data:`MAX_CSV_BYTES` long (checked before it is read);
- the CSV syntax is strict: an unterminated quote or a cell over :data:`MAX_CELL_CHARS`
  characters is an error naming the line, every row has as many cells as the header;
- header names are distinct variable names (:mod:`.names`; the ``<fmu>.<output>`` columns of
  the harness's ``timeseries.csv`` are such names joined by ``.``);
- numbers follow the plain ASCII float grammar :data:`NUMBER_PATTERN` (``1_000`` and
  non-ASCII digits, which Python's ``float`` accepts, are not numbers here); checked columns
  must be finite, *nonnegative* ones >= 0, the time column strictly increasing and within
  :data:`MAX_TIME_S`.

Writing uses 17 significant digits so a round trip is exact.
"""

import csv
import io
import math
import re
from collections import OrderedDict

import numpy as np

from .atomic import atomic_write
from ..errors import InputDataError
from .names import NAME_RULE, name_problem, shown

#: Longest cell accepted [characters] (the csv module's default field limit, stated here so
#: the message can name it).
MAX_CELL_CHARS = 131072

#: Largest CSV file read [bytes] (1 GiB: ~15 million rows of five columns). Reading keeps
#: the text and every cell in memory (about 5 times the file size at peak), so a larger or
#: endless file (a device, a mistaken log) would exhaust memory instead of being refused.
MAX_CSV_BYTES = 1 << 30

#: Largest time magnitude accepted [s] (about 116 days). Engine records last hours; a larger
#: value is a unit or format mistake (milliseconds, epoch timestamps) and would make a
#: simulator step or allocate for ever.
MAX_TIME_S = 1.0e7

#: A number cell: optional sign, decimal digits with an optional point, optional exponent;
#: or nan/inf/infinity (parsed so the message can say "not finite"). ASCII only, and
#: unambiguous (each cell matches one way), so a failing 131072-digit cell is refused in
#: linear time.
NUMBER_PATTERN = re.compile(r"[+-]?(?:(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
                            r"|(?i:nan|inf|infinity))\Z")
_OUTSIDE_ALPHABET = re.compile(r"[^0-9eE+\-.nNaAiIfFtTyY]")


class Table(OrderedDict):
    """Ordered mapping of column name to a float array; all columns have the same length."""

    @property
    def n_rows(self):
        """Number of rows (0 for an empty table)."""
        return len(next(iter(self.values()))) if self else 0

    def require(self, names, source="table"):
        """Raise :class:`InputDataError` unless every column in *names* is present.

        Parameters
        ----------
        names : iterable of str
            The columns needed.
        source : str, optional
            Name of the file or table, used in the error message.
        """
        missing = [n for n in names if n not in self]
        if missing:
            raise InputDataError(
                f"{source}: missing column(s) {', '.join(missing)}; "
                f"expected {', '.join(names)}, found {', '.join(self) or 'none'}")

    def subset(self, names):
        """A new table with only *names*, in that order."""
        self.require(names)
        return Table((n, self[n]) for n in names)


def read_table(path, required=(), nonnegative=(), time_column=None, min_rows=1):
    """Read a CSV file with a header row into a validated :class:`Table`.

    Parameters
    ----------
    path : str or path-like
        The CSV file (UTF-8, optionally with a byte-order mark).
    required : sequence of str
        Columns that must be present (others are kept but not checked: a cell that is not a
        number reads as NaN).
    nonnegative : sequence of str
        Columns whose values must be >= 0 (e.g. ``W_f`` [kg/s], ``A_n`` [m²]).
    time_column : str, optional
        Column that must be strictly increasing (e.g. ``"time"`` [s]), with magnitudes up to
        :data:`MAX_TIME_S`.
    min_rows : int
        Fewest data rows accepted (e.g. what a derivative window or a metric needs).

    Returns
    -------
    Table

    Raises
    ------
    InputDataError
        On a file that is not UTF-8 text, a CSV syntax error, a bad, repeated or missing
        column name, a row with the wrong number of cells, too few rows, a non-numeric, NaN
        or infinite cell in a required column, a negative value in a *nonnegative* column,
        or non-increasing or out-of-range time.
    """
    path = str(path)
    rows = _csv_rows(path)
    if not rows:
        raise InputDataError(f"{path}: file is empty; expected a header row and data rows")
    header = [h.strip() for h in rows[0][1]]
    _check_header(header, path)
    data = rows[1:]
    if not data:
        raise InputDataError(f"{path}: no data rows after the header")
    for line, row in data:
        if len(row) != len(header):
            raise InputDataError(f"{path}: line {line} has {len(row)} cell(s); expected "
                                 f"{len(header)} (one per header column)")
    if len(data) < min_rows:
        raise InputDataError(f"{path}: {len(data)} data row(s); expected at least {min_rows}")
    table = Table()
    required = list(required)
    if time_column and time_column not in required:
        required.insert(0, time_column)
    checked = set(required) | set(nonnegative)
    for col_index, name in enumerate(header):
        cells = [row[col_index].strip() for _, row in data]
        strict = name in checked
        values = _parse_column(cells) if strict else None
        if values is None or not np.all(np.isfinite(values)):
            values = np.array([_parse_cell(cell, path, name, row_index, strict)
                               for row_index, cell in enumerate(cells)], dtype=float)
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
        check_time(table[time_column], time_column, path)
    return table


def _csv_rows(path):
    """``(line number, cells)`` of every non-blank row of the UTF-8 CSV file *path*."""
    with open(path, "rb") as handle:
        raw = handle.read(MAX_CSV_BYTES + 1)   # bounded even where the size is unknown (a FIFO)
    if len(raw) > MAX_CSV_BYTES:
        raise InputDataError(f"{path}: larger than {MAX_CSV_BYTES} bytes; expected a CSV file of "
                             f"at most {MAX_CSV_BYTES} bytes (split the record)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputDataError(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset "
                             f"{exc.start}); expected a UTF-8 CSV file") from None
    if "\x00" in text:
        raise InputDataError(f"{path}: contains NUL bytes (a binary file?); expected a UTF-8 "
                             f"CSV file")
    reader = csv.reader(io.StringIO(text, newline=""), strict=True)
    rows = []
    try:
        for row in reader:
            if row and (row[0].strip() or any(cell.strip() for cell in row)):
                rows.append((reader.line_num, row))
    except csv.Error as exc:
        raise InputDataError(f"{path}: line {reader.line_num}: CSV syntax error ({exc}); "
                             f"expected cells of at most {MAX_CELL_CHARS} characters and "
                             f"closed quotes") from None
    return rows


def _check_header(header, path):
    for index, name in enumerate(header):
        if not all(name_problem(part) is None for part in name.split(".")):
            raise InputDataError(f"{path}: header column {index + 1} is {shown(name)}; "
                                 f"expected a variable name ({NAME_RULE}), or such names "
                                 f"joined by '.'")
    repeated = sorted({n for n in header if header.count(n) > 1})
    if repeated:
        raise InputDataError(f"{path}: column name(s) {', '.join(repeated)} repeated in the "
                             f"header; expected distinct column names")


def _parse_column(cells):
    """All *cells* as floats if each one is a number of :data:`NUMBER_PATTERN`, else ``None``.

    The fast path of reading (a 100 000-row file): Python's ``float`` parses exactly that
    grammar once underscores and non-ASCII characters are excluded, so one scan for a
    character outside the grammar's alphabet replaces a regex match per cell.
    """
    if _OUTSIDE_ALPHABET.search("".join(cells)):
        return None
    try:
        return np.array([float(cell) for cell in cells])
    except ValueError:
        return None


def _parse_cell(cell, path, column, row_index, strict):
    if NUMBER_PATTERN.match(cell):
        value = float(cell)
    elif not strict:
        return math.nan
    else:
        raise InputDataError(f"{path}: column {column}, row {row_index + 1}: "
                             f"value {shown(cell)} is not a number")
    if strict and not math.isfinite(value):
        raise InputDataError(f"{path}: column {column}, row {row_index + 1}: "
                             f"value {shown(cell)} is not finite; expected a finite number")
    return value


def check_time(time_s, column="time", source="table"):
    """Raise :class:`InputDataError` unless *time_s* is strictly increasing and every value
    lies within ``±``:data:`MAX_TIME_S`.

    Parameters
    ----------
    time_s : array_like
        Sample times [s].
    column : str
        Column name for the message.
    source : str
        File or table name for the message.
    """
    time_s = np.asarray(time_s, dtype=float)
    bad = np.flatnonzero(~(np.abs(time_s) <= MAX_TIME_S))
    if bad.size:
        r = bad[0]
        raise InputDataError(f"{source}: column {column}, row {r + 1}: value "
                             f"{float(time_s[r])!r} s; expected |time| <= {MAX_TIME_S:g} s")
    check_increasing(time_s, column, source)


def check_increasing(time_s, column="time", source="table"):
    """Raise :class:`InputDataError` unless *time_s* is strictly increasing.

    Parameters
    ----------
    time_s : array_like
        The column's values.
    column : str, optional
        Its name, used in the error message.
    source : str, optional
        Name of the file or table, used in the error message.
    """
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
