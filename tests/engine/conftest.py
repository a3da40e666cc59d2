"""Fixtures of the engine tests: one loaded turbofan and its steady grid per session."""

import numpy as np
import pytest

from eme_cosim.engine import load_turbofan
from eme_cosim.engine.grid import steady_grid


@pytest.fixture(scope="session")
def engine():
    """The reference turbofan from the committed models/ folder."""
    return load_turbofan()


@pytest.fixture(scope="session")
def grid(engine):
    """The 10 x 10 steady grid as arrays of shape (W_f level, A_n level)."""
    table = steady_grid(engine, 10, 10)
    return {k: np.asarray(v).reshape(10, 10) for k, v in table.items()}
