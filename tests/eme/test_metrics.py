"""Metrics against hand-computed values and their documented edge cases."""

import math

import numpy as np
import pytest

from eme_cosim.data.scaling import Normalisation
from eme_cosim.eme import metrics
from eme_cosim.errors import InputDataError

REF = [1.0, 2.0, 3.0, 4.0]
CAND = [1.0, 2.5, 2.0, 4.0]
# errors 0, 0.5, -1, 0: SSE 1.25; RMSE sqrt(1.25/4); SST = 5 (mean 2.5)


def test_hand_computed_values():
    assert metrics.sse(REF, CAND) == 1.25
    assert metrics.rmse(REF, CAND) == pytest.approx(math.sqrt(1.25 / 4), abs=1e-15)
    assert metrics.r2(REF, CAND) == pytest.approx(1 - 1.25 / 5, abs=1e-15)
    assert metrics.max_abs(REF, CAND) == 1.0
    assert metrics.fit_percent(REF, CAND) == pytest.approx(100 * (1 - math.sqrt(1.25 / 5)),
                                                           abs=1e-12)


def test_constant_reference_edge_cases():
    assert metrics.r2([2, 2, 2], [2, 2, 2]) == 1.0
    assert metrics.r2([2, 2, 2], [2, 2, 3]) == -math.inf
    assert metrics.fit_percent([2, 2], [2, 2]) == 100.0
    assert metrics.fit_percent([2, 2], [2, 1]) == -math.inf


def test_bad_arrays_raise():
    with pytest.raises(InputDataError, match="equal non-empty"):
        metrics.sse([1, 2], [1, 2, 3])
    with pytest.raises(InputDataError, match="equal non-empty"):
        metrics.rmse([], [])
    with pytest.raises(InputDataError, match="candidate value nan at index 1"):
        metrics.r2([1, 2], [1, np.nan])


def test_plateau_errors_at_the_end_of_every_plateau():
    t = np.arange(0, 6.0, 0.5)                 # plateaus: 0-2.5 s (u=0), 3-5.5 s (u=1)
    u = (t >= 3).astype(float)
    ref = np.arange(t.size, dtype=float)
    cand = ref + np.where(t >= 3, 0.2, -0.1)
    errs = metrics.plateau_errors(t, [u], ref, cand)
    assert errs == pytest.approx([-0.1, 0.2], abs=1e-15)


def test_compare_responses_layout_and_normalisation():
    t = np.arange(0, 4.0, 1.0)
    ref = {"time": t, "W_f": np.zeros(4), "EPR": np.array(REF) * 2}
    cand = {"time": t, "W_f": np.zeros(4), "EPR": np.array(CAND) * 2}
    out = metrics.compare_responses(ref, cand, ["EPR"], inputs=["W_f"],
                                    scaling=Normalisation({"EPR": (0.0, 2.0)}))
    assert set(out["EPR"]) == {"sse", "rmse", "r2", "max_abs", "fit_percent",
                               "plateau_errors"}
    assert out["EPR"]["sse"] == 1.25            # normalisation undoes the factor 2
    assert out["EPR"]["plateau_errors"] == [0.0]
    with pytest.raises(InputDataError, match="missing column.*EPR in candidate"):
        metrics.compare_responses(ref, {"time": t}, ["EPR"])
