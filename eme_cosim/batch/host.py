"""A hard per-case timeout: cases run in a child process that the worker can kill.

The per-case ``timeout`` of a study is checked between blocks of FMU calls
(:func:`eme_cosim.cosim.direct.run_grid`), so a C call that never returns (a hung FMU) is
not interrupted by it: no Python code runs in that thread until the call returns, and a
thread cannot be killed. With ``[study] hard_timeout = true`` each worker thread runs its
cases in a persistent child process (a *case host*, started once, holding the FMU instances
as a worker does) and waits for each row at most the timeout plus :data:`GRACE_S`; a case
that overruns that is recorded as failed with a ``CaseTimeout`` message, its host is killed
(``SIGKILL``: the hung call dies with it) and a new host is started for the next case. This
works under every scheduler (the host is a separate process), at the cost of one host
start-up per worker thread (about a second: Python and eme_cosim imports) and a
pickle round trip per case (well under a millisecond of CPU time for a row without series).

Protocol: the host reads pickled requests from one pipe and writes pickled replies to
another (file descriptors given on its command line, so an FMU printing to stdout cannot
corrupt them): ``("job", job)`` once per job, then ``("case", case id, values)`` answered
by :func:`eme_cosim.batch.case.run_case`'s row.
"""

import atexit
import os
import pickle
import select
import signal
import subprocess
import sys
import threading
import time

#: Extra time [s] a case gets beyond its timeout before its host is killed (so the soft
#: timeout, checked between steps, reports first whenever the FMU still returns).
GRACE_S = 5.0

_THREAD = threading.local()
_HOSTS = []
_LOCK = threading.Lock()


class _Host:
    """One child process running cases."""

    def __init__(self):
        to_child_r, self._to_child = os.pipe()
        self._from_child, from_child_w = os.pipe()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "eme_cosim.batch.host", str(to_child_r), str(from_child_w)],
            pass_fds=(to_child_r, from_child_w), stdin=subprocess.DEVNULL)
        os.close(to_child_r)
        os.close(from_child_w)
        self._writer = os.fdopen(self._to_child, "wb")
        self._reader = os.fdopen(self._from_child, "rb")
        self.job = None

    def _send(self, message):
        pickle.dump(message, self._writer, protocol=pickle.HIGHEST_PROTOCOL)
        self._writer.flush()

    def run(self, job, case_id, values, limit_s):
        """The row of one case, or ``None`` when it did not finish within *limit_s*."""
        if self.job is not job:
            self._send(("job", job))
            self.job = job
        self._send(("case", case_id, values))
        deadline = time.monotonic() + limit_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            ready, _, _ = select.select([self._from_child], [], [], min(left, 1.0))
            if ready:
                return pickle.load(self._reader)
            if self.proc.poll() is not None:
                raise EOFError(f"the case host process ended with status {self.proc.returncode}")

    def kill(self):
        """End the host (SIGKILL: a hung FMU call cannot stop it)."""
        try:
            self.proc.kill()
            self.proc.wait(timeout=30)
        except (OSError, subprocess.TimeoutExpired):
            pass
        for stream in (self._writer, self._reader):
            try:
                stream.close()
            except OSError:
                pass


def _host():
    host = getattr(_THREAD, "host", None)
    if host is None or host.proc.poll() is not None:
        host = _THREAD.host = _Host()
        with _LOCK:
            _HOSTS.append(host)
    return host


def _drop(host):
    host.kill()
    _THREAD.host = None
    with _LOCK:
        if host in _HOSTS:
            _HOSTS.remove(host)


def run_case_hosted(job, case_id, values):
    """:func:`eme_cosim.batch.case.run_case` in this thread's case host, with a hard limit of
    ``job.timeout_s + GRACE_S``.

    Parameters
    ----------
    job : eme_cosim.batch.case.Job
        The study's job.
    case_id : str
        The case id.
    values : dict
        ``axis name -> value``.

    Returns
    -------
    dict
        The row; a case over the hard limit (or whose host died) is a failed row.
    """
    from .case import CaseTimeout

    start = time.perf_counter()
    host = _host()
    limit = job.timeout_s + GRACE_S
    try:
        row = host.run(job, case_id, values, limit)
    except (EOFError, OSError, pickle.UnpicklingError) as exc:
        _drop(host)
        return _failed(case_id, start, f"{type(exc).__name__}: the case host process failed "
                                       f"({exc})")
    except BaseException:
        _drop(host)      # e.g. Ctrl-C while it runs a case: its reply must not be read later
        raise
    if row is None:
        _drop(host)
        error = CaseTimeout(f"case ran longer than the hard timeout of {limit:g} s (the study's "
                            f"timeout {job.timeout_s:g} s + {GRACE_S:g} s): an FMU call did "
                            f"not return; its case host process was killed")
        return _failed(case_id, start, f"{type(error).__name__}: {error}")
    return row


def _failed(case_id, start, status):
    from ..errors import one_line

    return {"case": case_id, "status": one_line(status), "wall_s": time.perf_counter() - start,
            "metrics": {}, "series": None}


@atexit.register
def close_hosts():
    """Kill every case host of this process (at exit)."""
    with _LOCK:
        hosts = list(_HOSTS)
        _HOSTS.clear()
    for host in hosts:
        host.kill()


def _serve(read_fd, write_fd):
    """The host's loop: requests in, rows out, until the parent closes the pipe."""
    from .case import run_case

    signal.signal(signal.SIGINT, signal.SIG_IGN)      # Ctrl-C is the parent's to handle
    job = None
    with os.fdopen(read_fd, "rb") as reader, os.fdopen(write_fd, "wb") as writer:
        while True:
            try:
                message = pickle.load(reader)
            except EOFError:
                return
            if message[0] == "job":
                job = message[1]
                continue
            _, case_id, values = message
            pickle.dump(run_case(job, case_id, values), writer,
                        protocol=pickle.HIGHEST_PROTOCOL)
            writer.flush()


if __name__ == "__main__":
    from ..cosim.runner import exit_process

    _serve(int(sys.argv[1]), int(sys.argv[2]))
    exit_process(0)     # safe after pythonfmu FMUs (see exit_process)
