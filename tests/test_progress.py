"""The progress bar: tqdm on a terminal, nothing on a pipe or when quiet."""

import io

from eme_cosim.progress import Progress


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_draws_a_tqdm_bar_on_a_terminal():
    stream = _Terminal()
    with Progress(4, "steady", stream=stream, unit="point") as bar:
        for _ in range(4):
            bar.update()
    text = stream.getvalue()
    assert "steady" in text and "4/4" in text and "100%" in text and "point/s" in text
    assert bar.done == 4


def test_resumed_bar_starts_at_initial_and_never_passes_total():
    stream = _Terminal()
    bar = Progress(10, "batch", stream=stream, initial=7, unit="case")
    bar.update(5)
    bar.close()
    assert bar.done == 10 and "10/10" in stream.getvalue() and "11/10" not in stream.getvalue()


def test_silent_on_a_pipe_and_when_quiet():
    for stream, quiet in ((io.StringIO(), False), (_Terminal(), True)):
        with Progress(3, "x", quiet=quiet, stream=stream) as bar:
            bar.update(3)
        assert stream.getvalue() == "" and bar.done == 3 and not bar.enabled
