"""Shared pytest fixtures."""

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
