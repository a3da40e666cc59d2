"""Reading a project data file (JSON) and checking its fields, with errors that name the file.

The engine definition, its normalisation and the component maps are data a user may edit, so
they get the same treatment as a model file: the bytes must be UTF-8 JSON (a byte-order mark
is accepted; ``NaN``/``Infinity`` tokens, nesting 100 000 deep and 5000-digit integers are
refused), then the loader collects every problem with the checks below (each returns a
message or ``None``) and raises one :class:`ModelFileError` listing them all
(:func:`data_file_error`, attribute ``problems``).
"""

import json
import math
import pathlib

from ..errors import ModelFileError
from .names import shown

#: Largest data file read [bytes]; the committed maps are ~20 kB.
MAX_DATA_FILE_BYTES = 16 * 2 ** 20


def _refuse_constant(token):
    raise ValueError(f"{token} is not a JSON number")


def read_json(path, what):
    """Parse the JSON file at *path*.

    Parameters
    ----------
    path : str or path-like
    what : str
        What the file is, for messages (e.g. ``"map file"``, ``"engine definition"``).

    Raises
    ------
    ModelFileError
        If the file cannot be read, is larger than :data:`MAX_DATA_FILE_BYTES`, is not UTF-8
        text or not valid JSON; the message names *what*, the path and the reason.
    """
    path = pathlib.Path(path)
    try:
        with open(path, "rb") as handle:
            raw = handle.read(MAX_DATA_FILE_BYTES + 1)
    except OSError as exc:
        raise ModelFileError(f"{what} {path}: {exc.strerror}") from None
    if len(raw) > MAX_DATA_FILE_BYTES:
        raise ModelFileError(f"{what} {path}: larger than {MAX_DATA_FILE_BYTES} bytes")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ModelFileError(f"{what} {path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at "
                             f"offset {exc.start}); expected a JSON file") from None
    try:
        return json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        raise ModelFileError(f"{what} {path}: not valid JSON ({exc})") from None
    except (ValueError, RecursionError) as exc:
        raise ModelFileError(f"{what} {path}: not valid JSON "
                             f"({shown(str(exc) or type(exc).__name__, 80)})") from None


def data_file_error(what, path, problems):
    """One :class:`ModelFileError` listing every problem of a data file.

    Parameters
    ----------
    what : str
        What the file is (``"map file"``).
    path : str or path-like
        The file.
    problems : list of str
        Every problem found (at most 20 are shown, each cut to 300 characters).

    Returns
    -------
    ModelFileError
        With attribute ``problems`` (the full list).
    """
    shown_problems = [p if len(p) <= 300 else p[:300] + "..." for p in problems[:20]]
    more = f"; and {len(problems) - 20} more" if len(problems) > 20 else ""
    err = ModelFileError(f"{what} {path}: {'; '.join(shown_problems)}{more}")
    err.problems = list(problems)
    return err


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def number_problem(value, where, low=None, high=None, low_open=False, high_open=False):
    """The problem with *value* as a finite number in ``[low, high]``, or ``None``.

    Parameters
    ----------
    value : object
        The parsed field.
    where : str
        The field's name for the message (``"design.fan_PR"``).
    low, high : float, optional
        Bounds (``None``: unbounded).
    low_open, high_open : bool
        Exclude the bound itself (``low_open=True, low=0`` means "> 0").

    Returns
    -------
    str or None
    """
    if not _is_number(value) or not math.isfinite(value):
        return f"{where} is {shown(value)}; expected a finite number"
    if ((low is not None and (value < low or (low_open and value == low)))
            or (high is not None and (value > high or (high_open and value == high)))):
        lo = "" if low is None else f"{low!r} {'<' if low_open else '<='} "
        hi = "" if high is None else f" {'<' if high_open else '<='} {high!r}"
        return f"{where} is {value!r}; expected {lo}{where.rsplit('.', 1)[-1]}{hi}"
    return None


def axis_problem(value, where, low=None, low_open=False):
    """The problem with *value* as a grid axis (>= 2 finite, strictly increasing numbers).

    Parameters
    ----------
    value : object
        The parsed field.
    where : str
        The field's name for the message.
    low : float, optional
        Lower bound of every element.
    low_open : bool
        Exclude *low* itself.

    Returns
    -------
    str or None
    """
    if not (isinstance(value, list) and len(value) >= 2
            and all(_is_number(v) and math.isfinite(v) for v in value)):
        return f"{where} is {shown(value)}; expected a list of at least 2 finite numbers"
    for k in range(1, len(value)):
        if not value[k] > value[k - 1]:
            return (f"{where}[{k}] is {value[k]!r} after {value[k - 1]!r}; expected strictly "
                    f"increasing values")
    if not math.isfinite(value[-1] - value[0]):
        return f"{where} spans {value[0]!r} to {value[-1]!r}; expected a finite span"
    if low is not None:
        return number_problem(value[0], f"{where}[0]", low=low, low_open=low_open)
    return None


def table_problem(value, where, shape, low=None, high=None, low_open=False):
    """The problem with *value* as a 2-D table of finite numbers of *shape*, or ``None``.

    Parameters
    ----------
    value : object
        The parsed field (a list of rows).
    where : str
        The field's name for the message.
    shape : tuple of int or None
        ``(rows, columns)`` expected (the lengths of the two axes); ``None`` when unknown
        (then the rows must have the first row's length).
    low, high : float, optional
        Bounds of every element.
    low_open : bool
        Exclude *low* itself.

    Returns
    -------
    str or None
    """
    if shape is None and isinstance(value, list) and value and isinstance(value[0], list):
        shape = (len(value), len(value[0]))           # axes unusable: check what we can
    rows, cols = shape if shape is not None else (None, None)
    if not (isinstance(value, list) and len(value) == rows
            and all(isinstance(r, list) and len(r) == cols for r in value)):
        if isinstance(value, list):
            lengths = sorted({len(r) if isinstance(r, list) else -1 for r in value})
            got = f"{len(value)} row(s) of lengths {shown(lengths)} (-1: not a list)"
        else:
            got = shown(value)
        if rows is None:
            return f"{where} is {got}; expected a table (list of rows of numbers)"
        return f"{where} is {got}; expected {rows} rows of {cols} numbers (the axes' lengths)"
    for i, row in enumerate(value):
        for j, v in enumerate(row):
            problem = number_problem(v, f"{where}[{i}][{j}]", low=low, high=high,
                                     low_open=low_open)
            if problem:
                return problem
    return None
