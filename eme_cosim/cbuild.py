"""The one compiler rule: finding the C compiler, compiling shared libraries, the user cache.

Used by the native FMU builders (:mod:`eme_cosim.fmu.native_build`, which turns a
:class:`~eme_cosim.errors.CompilerError` into an ``FMUBuildError``), the compiled EME
simulation backend (:mod:`eme_cosim.fmu.native_sim`) and the compiled NCL cycle evaluation
(:mod:`eme_cosim.engine.compiled_cycle`), so all get the same compiler discovery, flags,
strictness and cache. Standard library only: the engine may import it (``docs/CONTRACTS.md``).

**Cache.** :func:`cache_dir` is ``$EME_COSIM_CACHE``, else ``$XDG_CACHE_HOME/eme-cosim``, else
``~/.cache/eme-cosim``. :func:`cached_library` names a library by the SHA-256 of what defines
it (source, compiler path, flags), compiles it to a unique temporary name in its folder and
renames it into place (atomic on POSIX), so concurrent processes never load a partial file; at
worst both compile and the second rename wins with identical content. A cached library that
does not load (cut off by a full disk or a killed copy) is built again once, the same way.
"""

import ctypes
import hashlib
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

from .errors import CompilerError

#: Compiler flags: warnings are errors; no FMA contraction (results equal the Python model
#: to rounding, or exactly where the C transcribes the Python operation by operation); only
#: symbols marked visible are exported.
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
          "-ffp-contract=off", "-fvisibility=hidden")
LDFLAGS = ("-shared", "-Wl,-z,defs")

#: Environment variable overriding the cache folder.
CACHE_ENV = "EME_COSIM_CACHE"


def find_compiler(cc=None, label="C build"):
    """Path of the C compiler: *cc*, else ``$CC``, else ``cc``, else ``gcc``.

    Parameters
    ----------
    cc : str, optional
        Compiler name or path.
    label : str
        What needs the compiler, for the message.

    Returns
    -------
    str

    Raises
    ------
    CompilerError
        If none is found (the message names every candidate tried).
    """
    candidates = [cc] if cc else [os.environ.get("CC"), "cc", "gcc"]
    for name in candidates:
        if name:
            path = shutil.which(name)
            if path:
                return path
    tried = ", ".join(c for c in candidates if c)
    raise CompilerError(f"{label}: no C compiler found (tried {tried}); install gcc or "
                        f"set CC")


def run_compiler(sources, out_file, include_dirs=(), cc=None, extra_flags=(),
                 label="C build", libs=()):
    """Compile C *sources* into the shared library *out_file* with :data:`CFLAGS`.

    Parameters
    ----------
    sources : sequence of path-like
        C files, in compile order.
    out_file : path-like
        The shared library to write (parent folders are created).
    include_dirs : sequence of path-like
        ``-I`` folders.
    cc : str, optional
        Compiler (see :func:`find_compiler`).
    extra_flags : sequence of str
        Appended to :data:`CFLAGS`.
    label : str
        What is being built, at the start of every message.
    libs : sequence of str
        Linker arguments after the sources (e.g. ``-lm``).

    Returns
    -------
    tuple
        ``(command, output)``: the command run and what the compiler printed (empty).

    Raises
    ------
    CompilerError
        If no compiler is found, the compiler fails or it prints anything (``-Werror``
        makes warnings fatal); the message holds the command and the compiler's output.
    """
    out_file = pathlib.Path(out_file)
    out_file.parent.mkdir(parents=True, exist_ok=True)
    command = [find_compiler(cc, label=label), *CFLAGS, *extra_flags,
               *[f"-I{folder}" for folder in include_dirs],
               *[str(source) for source in sources], *LDFLAGS, *libs, "-o", str(out_file)]
    try:
        proc = subprocess.run(command, capture_output=True, text=True, timeout=300)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise CompilerError(f"{label}: running the C compiler failed: {exc}") from None
    output = (proc.stdout + proc.stderr).strip()
    if proc.returncode != 0 or not out_file.is_file():
        raise CompilerError(f"{label}: the C compiler failed (exit status "
                            f"{proc.returncode}) for {' '.join(command)}:\n{output}")
    if output:
        # -Werror makes warnings fatal; anything else printed is still unexpected
        raise CompilerError(f"{label}: the C compiler printed messages for "
                            f"{' '.join(command)}:\n{output}")
    return tuple(command), output


def cache_dir():
    """Folder of the compiled-library cache (created on first use).

    Returns
    -------
    pathlib.Path
        ``$EME_COSIM_CACHE`` if set, else ``$XDG_CACHE_HOME/eme-cosim``, else
        ``~/.cache/eme-cosim``.
    """
    override = os.environ.get(CACHE_ENV)
    if override:
        return pathlib.Path(override).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = pathlib.Path(xdg).expanduser() if xdg else pathlib.Path.home() / ".cache"
    return base / "eme-cosim"


def library_suffix(label="C build"):
    """Shared-library suffix of this platform (Linux only, as the FMU builders).

    Parameters
    ----------
    label : str
        What is being built, for the message.
    """
    if sys.platform.startswith("linux"):
        return ".so"
    raise CompilerError(f"{label}: compiling on {sys.platform} is not supported by "
                        f"eme-cosim (Linux only)")


def digest(*parts):
    """SHA-256 (hex) of byte strings, each prefixed by its length (no two splits collide).

    Parameters
    ----------
    *parts : bytes
        What defines the build.
    """
    h = hashlib.sha256()
    for part in parts:
        h.update(len(part).to_bytes(8, "little") + part)
    return h.hexdigest()


def compile_into_place(compile_fn, path, label="C build"):
    """Build a library into a unique temporary file next to *path*, then rename it into place.

    The one cache-writing scheme of every compiled library (a partial file is never seen
    under the final name; a failed build leaves nothing behind).

    Parameters
    ----------
    compile_fn : callable
        ``compile_fn(partial, stage)`` writes the library to the file *partial*, using the
        empty temporary folder *stage* for its sources; what it raises propagates.
    path : pathlib.Path
        The library to create (its folder is created).
    label : str
        What is being built, for messages.

    Raises
    ------
    CompilerError
        If the folder is not writable or the library cannot be renamed into place.
    """
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, partial = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=".part",
                                           dir=path.parent)
        os.close(handle)
    except OSError as exc:
        raise CompilerError(f"{label}: cannot write to the cache folder {path.parent}: "
                            f"{exc}; set {CACHE_ENV} to a writable folder") from None
    partial = pathlib.Path(partial)
    try:
        with tempfile.TemporaryDirectory(prefix="emecosim_cbuild_") as tmp:
            compile_fn(partial, pathlib.Path(tmp))
        os.replace(partial, path)
    except OSError as exc:
        raise CompilerError(f"{label}: writing {path} failed: {exc}") from None
    finally:
        partial.unlink(missing_ok=True)


def load_shared(path, label="C build"):
    """Load the shared library *path* with :mod:`ctypes`.

    Parameters
    ----------
    path : path-like
        The library.
    label : str
        What it is, for the message.

    Returns
    -------
    ctypes.CDLL

    Raises
    ------
    CompilerError
        If it does not load (the message names the file and the loader's reason).
    """
    try:
        return ctypes.CDLL(str(path))
    except OSError as exc:
        raise CompilerError(f"{label}: cannot load {path}: {exc}") from None


def cached_library(name, c_source, compiler, extra_flags=(), libs=(), label="C build",
                   subdir="cbuild", load=None):
    """The shared library compiled from the single file *c_source*: cached or compiled now.

    Parameters
    ----------
    name : str
        Stem of the library file (the digest is appended).
    c_source : str
        The whole C source.
    compiler : str
        Compiler path (:func:`find_compiler`).
    extra_flags, libs : sequence of str
        As for :func:`run_compiler` (part of the digest).
    label : str
        What is being built, for messages.
    subdir : str
        Folder under :func:`cache_dir`.
    load : callable, optional
        ``load(path)`` loads the library and returns what the caller uses, raising
        :class:`~eme_cosim.errors.CompilerError` if it cannot (default :func:`load_shared`).

    Returns
    -------
    tuple
        ``(path, compiled, loaded)``: the library, whether it was compiled now and what
        *load* returned.

    Raises
    ------
    CompilerError
        If it cannot be compiled (see :func:`compile_into_place`), or *load* fails on the
        library just compiled. A cached library that *load* refuses is compiled again once
        (atomically, over the bad file) before giving up.
    """
    if load is None:
        def load(lib):
            return load_shared(lib, label=label)
    key = digest(compiler.encode(), " ".join(CFLAGS + tuple(extra_flags) + LDFLAGS
                                             + tuple(libs)).encode(), c_source.encode())
    path = cache_dir() / subdir / f"{name}_{key[:32]}{library_suffix(label)}"
    if path.is_file():
        try:
            return path, False, load(path)
        except CompilerError:
            pass    # corrupt (cut off, not a library for this loader): build it again

    def compile_fn(partial, stage):
        src = stage / f"{name}.c"
        src.write_text(c_source)
        run_compiler([src], partial, cc=compiler, extra_flags=extra_flags, label=label,
                     libs=libs)

    compile_into_place(compile_fn, path, label=label)
    return path, True, load(path)
