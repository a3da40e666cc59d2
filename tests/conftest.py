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
    """Keep compiled-backend libraries of a test run out of the user's cache folder.

    Every worker (and subprocess) of one run shares one temporary cache, so the libraries are
    compiled once per run and the concurrent-build path is exercised for real.
    """
    import os
    import tempfile

    if "EME_COSIM_CACHE" not in os.environ:
        os.environ["EME_COSIM_CACHE"] = tempfile.mkdtemp(prefix="eme-cosim-test-cache-")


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

