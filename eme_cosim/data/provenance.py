"""Provenance records of files derived from data: which files (SHA-256), which tool, when.

One builder for the provenance of an identified model, used by ``eme-cosim identify`` and
the demo's identification stage (the model file stores it as ``provenance``), and the file
digest used wherever a file's identity is recorded (controller files).

Standard library only (vendored into FMUs with the rest of ``data/``).
"""

import datetime
import hashlib


def file_sha256(path):
    """SHA-256 (hex) of the file at *path*, read in 1 MiB blocks."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def file_record(path, name=None):
    """``{"file": name, "sha256": digest}`` of the file at *path*.

    Parameters
    ----------
    path : path-like
        The file.
    name : str, optional
        How the record names it; default ``str(path)``.

    Returns
    -------
    dict
    """
    return {"file": str(path) if name is None else name, "sha256": file_sha256(path)}


def identification_provenance(tool, steady, dynamic, settings=None, names=None):
    """The provenance of a model identified from steady and dynamic data files.

    Parameters
    ----------
    tool : str
        The tool and its version (``"eme-cosim 0.1.0"``).
    steady : path-like
        The steady-state data file.
    dynamic : sequence of path-like
        The dynamic data files.
    settings : mapping, optional
        The identification settings (alpha, orders, methods...), stored under ``settings``.
    names : callable, optional
        ``names(path) -> str``: how the records name the files (default ``str(path)``; the
        demo uses the bare file name).

    Returns
    -------
    dict
        ``{"tool", "date" (UTC, ISO 8601), "steady": record, "dynamic": [records],
        "settings"}``; see :func:`file_record`.
    """
    name = names or str
    return {
        "tool": tool,
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "steady": file_record(steady, name(steady)),
        "dynamic": [file_record(d, name(d)) for d in dynamic],
        "settings": dict(settings or {}),
    }
