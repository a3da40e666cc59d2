"""Sizing conditions and the paper's qualitative trends over the 10 x 10 steady grid."""

import json
import re

import numpy as np
import pytest

from eme_cosim.data.scaling import PAPER_INPUT_RANGES
from eme_cosim.engine.grid import scaling_from_grid, steady_grid


def test_grid_is_figure1_order(grid):
    assert np.allclose(grid["W_f"][:, 0], np.linspace(*PAPER_INPUT_RANGES["W_f"], 10))
    assert np.allclose(grid["A_n"][0], np.linspace(*PAPER_INPUT_RANGES["A_n"], 10))
    assert np.all(grid["W_f"] == grid["W_f"][:, :1])


def _documented_sizing_table(repo_root):
    """docs/engine.md's table of output ranges over the grid: ``{output: (min, max)}``."""
    text = (repo_root / "docs" / "engine.md").read_text(encoding="utf-8")
    table = text[text.index("| output | min | max |"):].split("\n\n", 1)[0]
    ranges = {}
    for row in table.split("\n")[2:]:
        name, low, high = (cell.strip() for cell in row.strip("|").split("|"))
        ranges[name.split(" ")[0]] = tuple(
            float(re.match(r"[\d ]*\d(\.\d+)?", cell).group(0).replace(" ", ""))
            for cell in (low, high))
    return ranges


def test_grid_ranges_are_the_documented_ones(grid, repo_root):
    """The sizing results docs/engine.md states (T_t4 at most 1718 K, surge margins at least
    33.3 % and 18.6 %, ...) are what the grid gives, to the digits printed there."""
    documented = _documented_sizing_table(repo_root)
    assert set(documented) == {"n_HC", "n_LC", "EPR", "PR_C", "T_t4", "F_n", "SM_fan",
                               "SM_HPC"}
    for name, (low, high) in documented.items():
        values = grid[name] / (1e3 if name == "F_n" else 1.0)      # the table has kN
        digits = {"n_HC": 0, "n_LC": 0, "T_t4": 0, "EPR": 3, "PR_C": 2}.get(name, 1)
        assert round(float(values.min()), digits) == low, (name, values.min())
        assert round(float(values.max()), digits) == high, (name, values.max())


def test_speeds_stay_near_design(engine, grid):
    for name in ("n_HC", "n_LC"):
        rel = grid[name] / engine.design_point[name]
        assert np.all(rel >= 0.60) and np.all(rel <= 1.05), name


def test_larger_nozzle_lowers_epr(grid):
    assert np.all(np.diff(grid["EPR"], axis=1) < 0)


def test_n_lc_rises_with_fuel_and_nozzle_area(grid):
    assert np.all(np.diff(grid["n_LC"], axis=1) > 0)
    assert np.all(np.diff(grid["n_LC"], axis=0) > 0)


def test_n_hc_rises_with_fuel(grid):
    assert np.all(np.diff(grid["n_HC"], axis=0) > 0)


def test_n_hc_sensitivity_to_nozzle_grows_with_fuel(grid):
    """Paper: A_n hardly moves n_HC at the lowest W_f, clearly at the highest (see docs/engine.md)."""
    span = grid["n_HC"][:, -1] - grid["n_HC"][:, 0]
    assert abs(span[0]) < 0.1 * abs(span[-1])
    assert span[-1] > 0


def test_stored_scaling_consistent_with_engine(engine, grid, repo_root):
    doc = json.loads((repo_root / "models/engine/turbofan_scaling.json").read_text())
    stored = doc["scaling"]
    fresh = scaling_from_grid({k: v.ravel() for k, v in grid.items()}).to_dict()
    assert set(stored) == set(fresh)
    for name, (lo, hi) in fresh.items():
        assert stored[name][0] == pytest.approx(lo, rel=1e-7, abs=1e-9), name
        assert stored[name][1] == pytest.approx(hi, rel=1e-7, abs=1e-9), name
    assert engine.scaling.to_dict() == stored


def test_grid_levels_argument(engine):
    t = steady_grid(engine, 2, 3)
    assert t.n_rows == 6
