"""The stability survey's grid (eme/stability.py): bounded for any number of variables."""

import numpy as np
import pytest

from eme_cosim.eme import stability
from eme_cosim.eme.stability import (DENSE_POINTS, MAX_SURVEY_POINTS, MIN_AXIS_POINTS,
                                     dense_grid)


def _box(m):
    names = [f"a{i}" for i in range(m)]
    return {n: (float(i), float(i) + 2.0) for i, n in enumerate(names)}, names


@pytest.mark.parametrize("m,per_axis", [(1, DENSE_POINTS), (2, DENSE_POINTS), (3, 11), (4, 6),
                                        (5, 4), (6, 3)])
def test_regular_grid_keeps_within_the_point_budget(m, per_axis):
    """Two variables keep today's 41 x 41; more get floor(1681^(1/m)) per axis."""
    domain, names = _box(m)
    grid = dense_grid(domain, names)
    assert grid.shape == (per_axis ** m, m)
    assert len(grid) <= MAX_SURVEY_POINTS
    for i, n in enumerate(names):   # every axis spans its whole interval, both ends included
        assert np.unique(grid[:, i]).size == per_axis
        assert grid[:, i].min() == domain[n][0] and grid[:, i].max() == domain[n][1]


@pytest.mark.parametrize("m", [7, 32])
def test_many_variables_get_a_seeded_sample_of_the_box(m):
    """32 inputs asked for 41^32 points (an out-of-memory crash); now a fixed-size sample."""
    domain, names = _box(m)
    grid = dense_grid(domain, names)
    assert int(MAX_SURVEY_POINTS ** (1 / m)) < MIN_AXIS_POINTS
    assert grid.shape == (MAX_SURVEY_POINTS, m)
    low = np.array([domain[n][0] for n in names])
    assert np.array_equal(grid[0], low + 1.0)                 # the centre comes first
    assert np.all(grid >= low) and np.all(grid <= low + 2.0)
    assert np.array_equal(grid, dense_grid(domain, names))    # the same on every call
    # spread over the box, not a corner: each axis' sample mean is near the centre
    assert np.all(np.abs(grid.mean(axis=0) - (low + 1.0)) < 0.1)


def test_explicit_points_are_capped_too():
    domain, names = _box(3)
    assert len(stability.dense_grid(domain, names, points=100)) == 11 ** 3


def test_hull_membership_by_lp_agrees_with_qhull():
    """Above MAX_DELAUNAY_DIM variables the hull test is an LP; on a 3-D set both agree."""
    rng = np.random.default_rng(1)
    points = rng.random((30, 3))
    queries = rng.random((200, 3)) * 1.4 - 0.2
    from scipy.spatial import Delaunay
    qhull = Delaunay(points).find_simplex(queries, tol=stability.HULL_TOL) >= 0
    assert qhull.any() and not qhull.all()
    assert np.array_equal(stability._inside_hull_lp(points, queries), qhull)


def test_survey_grid_of_many_variables_stays_in_the_steady_hull():
    domain, names = _box(7)
    low = np.array([domain[n][0] for n in names])
    steady = low + 0.5 + np.random.default_rng(2).random((40, 7))   # inside [0.5, 1.5]
    grid = stability.survey_grid(domain, names, steady)
    assert 0 < len(grid) < MAX_SURVEY_POINTS
    assert np.all(grid >= low + 0.5 - 1e-9) and np.all(grid <= low + 1.5 + 1e-9)
