"""Ctrl-C across FMI calls: an interrupt that a ctypes callback swallowed is raised afterwards.

An FMU calls back into Python during its FMI calls (the FMI logger). Python raises a
KeyboardInterrupt in the first Python code that runs after SIGINT arrives, and while an FMU
computes that is such a callback, at its very first instruction; ctypes prints the exception
and swallows it, and the FMI call returns as if nothing had happened (``eme-cosim validate``
ran on after Ctrl-C). So an interrupt is recorded where it arrives, in :data:`PENDING`:

- by the SIGINT handler that :func:`recorded` installs around a command (the CLI, a batch
  study), before it raises the KeyboardInterrupt as Python's own handler does;
- by :func:`callback`, the wrapper of the Python function of a ctypes callback, for a
  KeyboardInterrupt raised in its body (also without that handler, e.g. in a notebook).

:func:`raise_pending` raises it again in the main thread once the FMI call has returned:
:class:`eme_cosim.cosim.runner.FmuRunner` after every call, the direct driver
(:mod:`eme_cosim.cosim.direct`) after every block of steps, the libcosim runner
(:func:`eme_cosim.cosim.libcosim_runner.run_libcosim`) after every step, the batch runner
between cases.
Signals reach the main thread only, so threads other than the main one never raise it (the
batch runner stops its worker threads itself).
"""

import contextlib
import functools
import signal
import sys
import threading

#: Set by Ctrl-C that arrived while :func:`recorded` was active or inside a :func:`callback`;
#: cleared by :func:`raise_pending` when it raises, and on entering and leaving
#: :func:`recorded`.
PENDING = threading.Event()


def raise_pending():
    """Raise KeyboardInterrupt (and clear :data:`PENDING`) when an interrupt is pending and
    this is the main thread; else do nothing. Call it after an FMI call returns.

    While a KeyboardInterrupt is already on its way up (this runs in a ``finally`` or
    ``except`` it passes, e.g. ``FmuRunner.close`` in a cleanup) the pending one is that
    interrupt, which the handler both recorded and raised: it is cleared, not raised again,
    so the rest of the cleanup (other runners, temporary folders) still runs."""
    if PENDING.is_set() and threading.current_thread() is threading.main_thread():
        PENDING.clear()
        if isinstance(sys.exc_info()[1], KeyboardInterrupt):
            return
        raise KeyboardInterrupt


def _record_and_raise(signum, frame):
    PENDING.set()
    raise KeyboardInterrupt


@contextlib.contextmanager
def recorded():
    """While the block runs, Ctrl-C is recorded in :data:`PENDING` before it raises
    KeyboardInterrupt as usual (so it survives being swallowed by a ctypes callback). A no-op
    outside the main thread, where signals cannot be handled, and where SIGINT is not
    Python's default handler (someone else has chosen what Ctrl-C does)."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) not in (signal.default_int_handler,
                                                        _record_and_raise)):
        yield
        return
    PENDING.clear()
    previous = signal.signal(signal.SIGINT, _record_and_raise)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        PENDING.clear()


def callback(function):
    """*function*, for use as a ctypes callback: a KeyboardInterrupt raised in it is recorded
    in :data:`PENDING` (for :func:`raise_pending`) instead of being lost in ctypes; the
    callback then returns None."""
    @functools.wraps(function)
    def recording(*args):
        try:
            return function(*args)
        except KeyboardInterrupt:
            PENDING.set()
            return None
    return recording
