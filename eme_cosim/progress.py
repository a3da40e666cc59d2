"""A minimal progress display for long runs.

Drawn on stderr only when stderr is a terminal and the caller did not ask for quiet, so logs,
pipes and CI stay clean.
"""

import sys
import time


class Progress:
    """Progress bar for a loop of known length.

    Parameters
    ----------
    total : int
        Number of work units.
    label : str
        Text shown before the bar.
    quiet : bool
        Suppress all output.
    stream : file-like, optional
        Where to draw (default ``sys.stderr``).
    """

    def __init__(self, total, label="", quiet=False, stream=None):
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = (not quiet) and getattr(self.stream, "isatty", lambda: False)()
        self.done = 0
        self._last_draw = 0.0
        self._start = time.perf_counter()

    def update(self, n=1):
        """Advance by *n* units and redraw at most ten times a second."""
        self.done = min(self.done + n, self.total)
        now = time.perf_counter()
        if self.enabled and (now - self._last_draw > 0.1 or self.done == self.total):
            self._last_draw = now
            self._draw(now)

    def close(self):
        """Finish the bar with a newline."""
        if self.enabled:
            self._draw(time.perf_counter())
            self.stream.write("\n")
            self.stream.flush()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def _draw(self, now):
        width = 30
        frac = self.done / self.total
        filled = int(round(width * frac))
        elapsed = now - self._start
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (width - filled)}] "
                          f"{100 * frac:5.1f}% {elapsed:6.1f}s")
        self.stream.flush()


def stage(message, quiet=False, stream=None):
    """Print a one-line stage heading (for multi-stage jobs such as the demo).

    Parameters
    ----------
    message : str
        The heading.
    quiet : bool, optional
        Print nothing.
    stream : file-like, optional
        Where to print (default stderr).
    """
    if not quiet:
        print(message, file=stream if stream is not None else sys.stderr, flush=True)
