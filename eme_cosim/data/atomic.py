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


class OutputRefused(ValueError):
    """An output this module refuses to write: a non-finite number for JSON, an output path
    that is an input, a directory where a file is expected, a folder not written by us.
    The command-line interface reports it as one line, exit status 2."""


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
    OutputRefused
        If *value* holds NaN or an infinity, naming the path to it (``metrics.r2``).
    """
    bad = _non_finite_path(value, "")
    if bad is not None:
        raise OutputRefused(f"{bad or 'value'} is not finite; JSON output holds finite numbers "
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


def first_non_finite(value):
    """Dotted path (``points.2.A.0.1``) of the first non-finite float in *value*, or ``None``.

    Parameters
    ----------
    value : object
        JSON-able data.

    Returns
    -------
    str or None
        ``""`` when *value* itself is a non-finite float.
    """
    return _non_finite_path(value, "")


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
    """Raise :class:`OutputRefused` (a ``ValueError``) if an output path is one of the input
    paths (or the same file).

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
                raise OutputRefused(f"{out_label} {str(out)!r} is the input {in_label}; "
                                    f"expected a different path (writing it would destroy "
                                    f"the input)")


def _same_file(a, b):
    """True if *a* and *b* name the same file (existing or not)."""
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_file_target(path, label="--out"):
    """Raise :class:`OutputRefused` if *path* names an existing directory (a file output expected).

    Parameters
    ----------
    path : str or path-like
        The output file a command is about to write.
    label : str
        The option naming it, for the message.
    """
    path = pathlib.Path(path)
    if path.is_dir():
        raise OutputRefused(f"{label} {str(path)!r} is an existing directory; expected a file "
                            f"path (the file is written there, nothing is moved into a folder)")


@contextlib.contextmanager
def atomic_path(path, label="--out"):
    """Context manager yielding a temporary file path that replaces *path* on success.

    For files produced by other programs (a zip packer, a compiler): build into the yielded
    path, validate it there, and leave the ``with`` block cleanly to have it renamed over
    *path*; on an exception it is removed and an existing *path* stays as it was.

    Parameters
    ----------
    path : str or path-like
        Destination file (refused if it is an existing directory); its folder is created.
    label : str
        The option naming *path*, for the message of that refusal.

    Yields
    ------
    pathlib.Path
        A fresh empty file in the destination folder (``.NAME.XXXX.part``).
    """
    path = pathlib.Path(path)
    check_file_target(path, label)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, partial = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part",
                                       dir=path.parent)
    os.close(handle)
    try:
        yield pathlib.Path(partial)
        os.chmod(partial, 0o666 & ~_umask())
        os.replace(partial, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(partial)
        raise


#: Name of the file that marks a folder as written by eme-cosim (``demo``, ``validate``);
#: only a folder carrying it may be replaced by a new run.
OUTPUT_MARKER = ".eme-cosim-output"


def check_output_dir(path, label="--out"):
    """Raise :class:`OutputRefused` unless *path* may receive a new report folder.

    Accepted: a path that does not exist, an empty folder, or a folder carrying
    :data:`OUTPUT_MARKER` (written by a previous run, so everything in it is ours).

    Parameters
    ----------
    path : str or path-like
        The report folder.
    label : str
        The option naming it, for the message.
    """
    import stat

    path = pathlib.Path(path)
    try:
        mode = os.lstat(path).st_mode
    except FileNotFoundError:
        return
    if not stat.S_ISDIR(mode):  # a file, or a symlink (never followed, never replaced)
        raise OutputRefused(f"{label} {str(path)!r} exists and is not a folder; expected a new "
                            f"or empty folder, or one written by a previous eme-cosim run")
    try:
        if (path / OUTPUT_MARKER).is_file() or not any(path.iterdir()):
            return
    except FileNotFoundError:  # moved away meanwhile (another run replacing it)
        return
    raise OutputRefused(f"{label} {str(path)!r} is a non-empty folder not written by eme-cosim "
                        f"(no {OUTPUT_MARKER} file); expected a new or empty folder, or one "
                        f"written by a previous run (nothing in it is deleted or overwritten)")


@contextlib.contextmanager
def atomic_dir(path, kind, label="--out"):
    """Context manager yielding a fresh folder that replaces the folder *path* on success.

    The new content is built in a temporary sibling folder; on a clean exit of the ``with``
    block :data:`OUTPUT_MARKER` is written into it and it is renamed to *path*. An existing
    *path* is replaced only if :func:`check_output_dir` accepts it (checked before and again
    just before the rename), so nothing the command did not write is ever deleted. On an
    exception the temporary folder is removed and *path* stays as it was. Two processes
    with the same *path* each install a complete folder; the last one wins whole.

    Parameters
    ----------
    path : str or path-like
        The report folder.
    kind : str
        What wrote it (``"demo"``, ``"validate"``), recorded in the marker.
    label : str
        The option naming *path*, for messages.

    Yields
    ------
    pathlib.Path
        The temporary folder to fill (``.NAME.XXXX.part`` beside *path*).
    """
    import shutil

    check_output_dir(path, label)
    path = pathlib.Path(path).resolve()  # "." has no name and cannot be renamed
    path.parent.mkdir(parents=True, exist_ok=True)
    fresh = pathlib.Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".part",
                                          dir=path.parent))
    try:
        yield fresh
        (fresh / OUTPUT_MARKER).write_text(json.dumps({"written_by": "eme-cosim",
                                                       "kind": kind}) + "\n")
        os.chmod(fresh, 0o777 & ~_umask())
        _install_dir(fresh, path, label)
    except BaseException:
        shutil.rmtree(fresh, ignore_errors=True)
        raise


#: ``renameat2`` flag swapping two paths atomically (Linux >= 3.15, glibc >= 2.28).
_RENAME_EXCHANGE = 2


def _exchange(a, b):
    """Swap the folders *a* and *b* in one step; False where the system cannot."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):     # not Linux/glibc: the two-rename fallback
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                          ctypes.c_uint]
    at_fdcwd = -100
    done = renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), _RENAME_EXCHANGE)
    return done == 0      # EINVAL (file system without exchange), ENOENT (b vanished): fall back


def _install_dir(fresh, path, label):
    """Put *fresh* at *path*; an existing folder carrying our marker is swapped out whole.

    Where the system can (Linux ``renameat2(RENAME_EXCHANGE)``) the old and the new folder
    trade places in one step, so a reader sees the old or the new report, never neither;
    elsewhere the old folder is first renamed aside (a brief moment without *path*).
    """
    import shutil

    aside = []      # previous reports moved out of the way, deleted once the new one is in
    try:
        for _ in range(100):
            try:
                os.rename(fresh, path)  # succeeds onto a missing or empty folder
                return
            except OSError:
                if not path.exists():
                    continue
            check_output_dir(path, label)
            if _exchange(fresh, path):
                aside.append(fresh)     # now holds the previous report
                return
            old = pathlib.Path(tempfile.mkdtemp(prefix=f".{path.name}.", suffix=".old",
                                                dir=path.parent))
            aside.append(old)
            try:
                os.rename(path, old / "previous")
            except FileNotFoundError:  # another process moved it first
                pass
    finally:
        for folder in aside:
            shutil.rmtree(folder, ignore_errors=True)
    raise OSError(f"{label} {str(path)!r}: could not install the new folder (another process "
                  f"keeps replacing it)")
