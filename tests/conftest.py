"""Shared pytest fixtures."""

import os
import pathlib

import pytest

REPO_ROOT = pathlib.Path(__file__).resolve().parents[1]
MODELS_DIR = REPO_ROOT / "models"


@pytest.fixture(scope="session")
def repo_root():
    """The repository root."""
    return REPO_ROOT


def pytest_configure(config):
    """Keep compiled-backend libraries of a test run out of the user's cache folder, and
    give the run the terminal's Ctrl-C.

    Every worker (and subprocess) of one run shares one temporary cache, so the libraries are
    compiled once per run and the concurrent-build path is exercised for real.
    """
    import os
    import signal
    import tempfile

    if "EME_COSIM_CACHE" not in os.environ:
        os.environ["EME_COSIM_CACHE"] = tempfile.mkdtemp(prefix="eme-cosim-test-cache-")
    # A run started in the background of a non-interactive shell (``make test &``, nohup)
    # inherits SIGINT ignored, and so would every command a test starts: the Ctrl-C tests
    # (tests/test_interrupts.py, the validate and batch subprocess tests) then fail. Ctrl-C
    # behaves as in a terminal here and, since a handler resets to the default at exec, in
    # the commands the tests start.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(autouse=True)
def _working_directory_is_restored(request):
    """Fail a test that leaves the working directory changed (and restore it), so a later
    test on the same xdist worker never runs in the wrong folder: a CI run once saw two
    tests resolve ``models/...`` from somewhere else."""
    before = os.getcwd()
    yield
    after = os.getcwd()
    if after != before:
        os.chdir(before)
        pytest.fail(f"{request.node.nodeid} changed the working directory from {before} to "
                    f"{after} and did not restore it")

