"""Vendoring the eme-cosim runtime into FMU resources under a unique package name.

An FMU must run where eme-cosim is not installed, and two FMUs in one process must not share
module names (pythonfmu issue 228: the second one would silently get the first one's
modules). So the builder copies ``eme_cosim/__init__.py``, ``errors.py``, ``data/`` and the
model runtime (``eme/`` or ``engine/``), plus ``fmu_src/fmu_runtime.py`` (the repository's
folder, or the wheel's bundled copy: :func:`eme_cosim.data.locations.resource_dir`), into a
package named after a digest of everything that defines the FMU's behaviour. Those modules use
only relative imports (docs/CONTRACTS.md), so the copy works under any name.
"""

import hashlib
import pathlib
import re
import shutil

from ..data.locations import resource_dir
from ..errors import FMUBuildError

PACKAGE_ROOT = pathlib.Path(__file__).resolve().parents[1]
#: Slave scripts, FMU runtime and C templates.
FMU_SRC = resource_dir("fmu_src")

#: Parts of eme_cosim every FMU carries.
COMMON_PARTS = ("__init__.py", "errors.py", "data")


def fmu_source(name):
    """Path of a file in ``fmu_src/``; :class:`FMUBuildError` if it is missing."""
    path = FMU_SRC / name
    if not path.is_file():
        raise FMUBuildError(f"FMU source {path} is missing; expected the fmu_src/ folder of the "
                            f"repository (editable install) or of the wheel "
                            f"(eme_cosim/_bundled/fmu_src); reinstall eme-cosim")
    return path


def package_files(runtime_part):
    """``(relative path, absolute path)`` of every file to vendor, sorted.

    Parameters
    ----------
    runtime_part : str
        ``"eme"`` or ``"engine"``.
    """
    files = []
    for part in (*COMMON_PARTS, runtime_part):
        path = PACKAGE_ROOT / part
        if path.is_file():
            files.append((part, path))
        elif path.is_dir():
            for f in sorted(path.rglob("*.py")):
                if "__pycache__" not in f.parts:
                    files.append((f.relative_to(PACKAGE_ROOT).as_posix(), f))
        else:
            raise FMUBuildError(f"eme_cosim/{part} is missing; expected it to vendor into the "
                                f"FMU")
    files.append(("fmu_runtime.py", fmu_source("fmu_runtime.py")))
    return sorted(files)


def data_files(folder, patterns=("*.json", "*.csv")):
    """``(relative path, absolute path)`` of the data files under *folder*, sorted.

    Parameters
    ----------
    folder : path-like
        Folder to search (recursively; ``__pycache__`` skipped).
    patterns : sequence of str, optional
        Glob patterns of the files to take.
    """
    folder = pathlib.Path(folder)
    found = []
    for pattern in patterns:
        found += [(f.relative_to(folder).as_posix(), f) for f in folder.rglob(pattern)
                  if "__pycache__" not in f.parts]
    return sorted(found)


def digest(entries, extra=""):
    """SHA-256 hex digest of named file contents plus *extra* text.

    Parameters
    ----------
    entries : iterable of (str, path-like)
        ``(name, path)``; the name enters the digest, so moving a file changes it.
    extra : str
        Build options and other text that change the FMU.
    """
    h = hashlib.sha256()
    for name, path in sorted(entries, key=lambda e: e[0]):
        h.update(name.encode() + b"\0")
        h.update(pathlib.Path(path).read_bytes() + b"\0")
    h.update(extra.encode())
    return h.hexdigest()


def copy_entries(entries, dest):
    """Copy ``(relative path, absolute path)`` entries below *dest*.

    Parameters
    ----------
    entries : iterable of (str, path-like)
        ``(relative path, absolute path)`` pairs, e.g. of :func:`data_files`.
    dest : path-like
        Destination folder (sub-folders are created).
    """
    dest = pathlib.Path(dest)
    for rel, path in entries:
        target = dest / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, target)


def c_identifier(text, max_len=40):
    """*text* reduced to a C identifier (letters, digits, ``_``; no leading digit).

    Parameters
    ----------
    text : str
        Any text.
    max_len : int, optional
        Longest result.
    """
    ident = re.sub(r"[^A-Za-z0-9_]", "_", text)[:max_len].strip("_") or "model"
    return ident if not ident[0].isdigit() else "m_" + ident
