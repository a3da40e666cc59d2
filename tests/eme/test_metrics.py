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
    # R² and fit % of a constant reference (SST = 0, e.g. a single row) are undefined: None
    # with the reason, never an infinity (issue 15: -inf made `metrics` write invalid JSON)
    assert metrics.r2([2, 2, 2], [2, 2, 2]) is None
    assert metrics.r2([2, 2, 2], [2, 2, 3]) is None
    assert metrics.fit_percent([2, 2], [2, 2]) is None
    assert metrics.fit_percent([2, 2], [2, 1]) is None
    out = metrics.compare_output([5.0], [4.0])
    assert out["r2"] is None and out["fit_percent"] is None
    assert out["undefined"] == {"r2": metrics.CONSTANT_REFERENCE,
                                "fit_percent": metrics.CONSTANT_REFERENCE}
    assert out["sse"] == 1.0 and out["rmse"] == 1.0 and out["max_abs"] == 1.0
    assert "undefined" not in metrics.compare_output(REF, CAND)
    # six equal values: their rounded mean differs from 0.4, so SST through the mean is
    # 1.8e-32, not 0, and R² came out as -3e28; equal values are detected directly
    assert metrics.r2([0.4] * 6, [0.41] * 6) is None
    assert metrics.fit_percent([0.4] * 6, [0.41] * 6) is None


def test_values_near_the_float64_limit_give_finite_metrics_or_none():
    ref, cand = [1e308, -1e308, 1e308, 0.0], [0.0, 0.0, 1e308, 0.0]
    out = metrics.compare_output(ref, cand)
    # the same numbers scaled down by 2**1000 (exact) give the unscaled reference values
    s = 2.0 ** 1000
    small = metrics.compare_output([v / s for v in ref], [v / s for v in cand])
    assert out["r2"] == small["r2"] and out["fit_percent"] == small["fit_percent"]
    # in units of 1e308: SSE 2, SST 0.5625 + 1.5625 + 0.5625 + 0.0625 = 2.75
    assert out["r2"] == pytest.approx(1 - 2 / 2.75, rel=1e-14)
    assert out["rmse"] == pytest.approx(small["rmse"] * s, rel=1e-14)
    assert out["max_abs"] == 1e308
    assert out["sse"] is None and out["undefined"] == {"sse": metrics.OUT_OF_RANGE}
    assert all(v is None or math.isfinite(v) for k, v in out.items() if k in metrics.METRICS)


def test_scaling_keeps_ordinary_values_bit_identical():
    rng = np.random.default_rng(3)
    ref, cand = rng.normal(size=50) * 7.3, rng.normal(size=50) * 7.3
    err = cand - ref
    assert metrics.sse(ref, cand) == float(np.sum(err ** 2))
    tot = float(np.sum((ref - ref.mean()) ** 2))
    assert metrics.r2(ref, cand) == pytest.approx(1 - float(np.sum(err ** 2)) / tot, rel=1e-15)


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
