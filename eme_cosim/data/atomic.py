"""Writing output files so that a reader never sees a partial, mixed or replaced-by-garbage file.

Every file a command writes goes through :func:`atomic_write` (or :func:`write_text` /
:func:`write_json`): the content is written to a temporary file in the destination folder and
renamed over the destination only when it is complete. A failure (an exception while
producing the content, a full disk) leaves any existing file untouched and no temporary file
behind. Two processes writing the same path each rename a complete file: the last one wins
whole, never a splice.

:func:`check_distinct` refuses an output path that is one of the command's inputs (an output
written over its own input destroys the input). :func:`json_text` refuses non-finite numbers:
JSON has no ``Infinity``/``NaN`` tokens and standard readers reject them.

This module imports nothing but the standard library.
"""

import contextlib
import json
import math
import os
import pathlib
import tempfile


@contextlib.contextmanager
def atomic_write(path, mode="w", encoding="utf-8"):
    """Context manager yielding a file object whose content replaces *path* on success.

    Parameters
    ----------
    path : str or path-like
        Destination file; its folder must exist.
    mode : {"w", "wb"}
        Text or binary.
    encoding : str
        Text encoding (text mode only).

    Yields
    ------
    file object
        Write the whole content to it; on a clean exit of the ``with`` block it is flushed,
        fsynced and renamed to *path* (``os.replace``); on an exception it is removed and
        *path* is left as it was.
    """
    path = pathlib.Path(path)
    if mode not in ("w", "wb"):
        raise ValueError(f"mode is {mode!r}; expected 'w' or 'wb'")
    handle, partial = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part",
                                       dir=path.parent)
    try:
        with os.fdopen(handle, mode, **({} if "b" in mode else {"encoding": encoding,
                                                                   "newline": ""})) as out:
            yield out
            out.flush()
            os.fsync(out.fileno())
        os.chmod(partial, 0o666 & ~_umask())
        os.replace(partial, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(partial)
        raise


def _umask():
    """The process umask (read without changing it for longer than one call)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text(path, text):
    """Write *text* (UTF-8) to *path* atomically.

    Parameters
    ----------
    path : str or path-like
        Destination file.
    text : str
        The whole content.
    """
    with atomic_write(path, "w") as out:
        out.write(text)


def write_bytes(path, data):
    """Write *data* to *path* atomically.

    Parameters
    ----------
    path : str or path-like
        Destination file.
    data : bytes
        The whole content.
    """
    with atomic_write(path, "wb") as out:
        out.write(data)


def json_text(value, indent=1):
    """*value* as standard JSON text (with a final newline); non-finite numbers are refused.

    Parameters
    ----------
    value : object
        JSON-able data (dicts, lists, str, int, float, bool, None).
    indent : int or None
        Passed to :func:`json.dumps`.

    Returns
    -------
    str

    Raises
    ------
    ValueError
        If *value* holds NaN or an infinity, naming the path to it (``metrics.r2``).
    """
    bad = _non_finite_path(value, "")
    if bad is not None:
        raise ValueError(f"{bad or 'value'} is not finite; JSON output holds finite numbers "
                         f"only (report a non-finite result as null with a reason)")
    return json.dumps(value, indent=indent, allow_nan=False) + "\n"


def write_json(path, value, indent=1):
    """Write *value* as standard JSON to *path* atomically (see :func:`json_text`).

    Parameters
    ----------
    path : str or path-like
        Destination file.
    value : object
        JSON-able data with finite numbers only.
    indent : int or None
        Passed to :func:`json.dumps`.
    """
    write_text(path, json_text(value, indent))


def _non_finite_path(value, where):
    """Dotted path of the first non-finite float in *value*, or ``None``."""
    if isinstance(value, float):
        return None if math.isfinite(value) else where
    if isinstance(value, dict):
        items = value.items()
    elif isinstance(value, (list, tuple)):
        items = enumerate(value)
    else:
        return None
    for key, item in items:
        found = _non_finite_path(item, f"{where}.{key}" if where else str(key))
        if found is not None:
            return found
    return None


def check_distinct(outputs, inputs):
    """Raise ``ValueError`` if an output path is one of the input paths (or the same file).

    Parameters
    ----------
    outputs : iterable of (str, path-like)
        ``(option name, path)`` of every file or folder the command writes.
    inputs : iterable of (str, path-like)
        ``(option name, path)`` of every file the command reads.
    """
    ins = [(label, pathlib.Path(p)) for label, p in inputs if p is not None]
    for out_label, out in outputs:
        if out is None:
            continue
        out = pathlib.Path(out)
        for in_label, src in ins:
            if _same_file(out, src):
                raise ValueError(f"{out_label} {str(out)!r} is the input {in_label}; "
                                 f"expected a different path (writing it would destroy "
                                 f"the input)")


def _same_file(a, b):
    """True if *a* and *b* name the same file (existing or not)."""
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False
