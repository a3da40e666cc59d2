"""Closed-loop metrics on responses with known values."""

import math

import numpy as np
import pytest

from eme_cosim.control.metrics import limit_metrics, output_metrics, saturation_seconds


def test_first_order_step_response():
    tau, h, t_move = 0.5, 1e-4, 1.0
    t = np.arange(0, 8.0 + h / 2, h)
    r = np.where(t < t_move, 0.0, 2.0)
    y = np.where(t < t_move, 0.0, 2.0 * (1 - np.exp(-(t - t_move) / tau)))
    m, undefined = output_metrics(t, y, r, t_move, span=4.0)
    assert m["t95_s"] == pytest.approx(tau * math.log(20), abs=2 * h)
    assert m["rise_time_s"] == pytest.approx(tau * math.log(9), abs=2 * h)
    assert m["settling_time_s"] == pytest.approx(tau * math.log(50), abs=2 * h)
    assert m["overshoot_percent"] == 0.0
    assert m["steady_error_percent"] == pytest.approx(2.0 * math.exp(-7 / tau) / 4 * 100)
    assert m["coupling_percent"] is None and "coupling_percent" in undefined


def test_overshoot_and_coupling():
    t = np.linspace(0, 10, 1001)
    r = np.where(t < 1, 0.0, 1.0)
    y = np.where(t < 1, 0.0, 1 - np.exp(-(t - 1)) * np.cos(3 * (t - 1)))
    m, _ = output_metrics(t, y, r, 1.0, span=1.0)
    peak = np.max(y)
    assert m["overshoot_percent"] == pytest.approx((peak - 1) * 100)
    other = 0.01 * np.sin(t) * (t > 1)
    c, undefined = output_metrics(t, 0.5 + other, np.full_like(t, 0.5), 1.0, span=2.0)
    assert c["coupling_percent"] == pytest.approx(np.max(np.abs(other)) / 2 * 100)
    assert c["t95_s"] is None and "t95_s" in undefined


def test_limits_and_saturation():
    t = np.arange(0, 1.001, 0.1)
    y = np.array([0, 1, 3, 3, 1, 0, 0, 0, 0, 0, 0], dtype=float)
    lim = limit_metrics(t, y, 2.0)
    assert lim["seconds_over"] == pytest.approx(0.2) and lim["worst_excess"] == 1.0
    u = np.array([0, 0.5, 1, 1, 1, 0.5, 0, 0.2, 0.3, 0.4, 0.4])
    assert saturation_seconds(t, u, 0.0, 1.0) == pytest.approx(0.5)   # rows 0, 2-4, 6
