"""The progress display of long runs: a ``tqdm`` bar (rate, ETA) with the project's rules.

Drawn on stderr only when the stream is a terminal and the caller did not ask for quiet, so
logs, pipes and CI stay clean (tqdm itself would draw into a pipe). One configuration for every
command: the CLI's loops, the demo's stages and the batch runner.
"""

import sys


class Progress:
    """Progress bar for a loop of known length (a configured ``tqdm.tqdm``).

    Parameters
    ----------
    total : int
        Number of work units.
    label : str
        Text shown before the bar.
    quiet : bool
        Suppress all output.
    stream : file-like, optional
        Where to draw (default ``sys.stderr``); nothing is drawn unless it is a terminal.
    initial : int
        Units already done (a resumed run).
    unit : str
        Name of one unit in the rate (``"case"``: cases/s).
    """

    def __init__(self, total, label="", quiet=False, stream=None, initial=0, unit="it"):
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = (not quiet) and getattr(self.stream, "isatty", lambda: False)()
        self.done = min(int(initial), self.total)
        self._bar = None
        if self.enabled:
            from tqdm import tqdm   # only when a bar is drawn: keeps the CLI start-up light
            self._bar = tqdm(total=self.total, initial=self.done, desc=label, unit=unit,
                             file=self.stream, dynamic_ncols=True, mininterval=0.1)

    def update(self, n=1):
        """Advance by *n* units (tqdm redraws at most ten times a second)."""
        n = min(int(n), self.total - self.done)
        self.done += n
        if self._bar is not None and n > 0:
            self._bar.update(n)

    def close(self):
        """Finish the bar (its last line stays on the terminal)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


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
