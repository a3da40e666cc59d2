"""The reference control law: its libm-free exp, the limit-loop band, the sensor lags."""

import copy
import math

import numpy as np
import pytest

from eme_cosim.control.controller_file import Controller
from eme_cosim.control.law import MEASURED, ControlLaw, exp_libc

H = 0.01


def test_exp_libc_within_one_ulp_of_math_exp():
    xs = np.concatenate([np.linspace(-60.0, 0.0, 6001), -np.logspace(-12, 2.8, 500)])
    worst = max(abs(exp_libc(float(x)) - math.exp(x)) / math.ulp(math.exp(x)) for x in xs)
    assert worst <= 1.0
    assert exp_libc(0.0) == 1.0 and exp_libc(-800.0) == 0.0


def _inputs(c, pla, n_hc_n, sp_index):
    """Law inputs at the set point *sp_index* with n_HC at *n_hc_n* (normalised)."""
    sp = c.setpoints
    return {"PLA": pla, "EPR_offset": 0.0, "n_HC": c.phys("n_HC", n_hc_n),
            "n_LC": c.phys("n_LC", sp["n_LC"][sp_index]),
            "EPR": c.phys("EPR", sp["EPR"][sp_index]),
            "T_t4": c.phys("T_t4", 0.3)}


def _law_at(c, n_hc_n):
    """A law started in equilibrium at PLA 0.5 (set point 10) with n_HC at *n_hc_n*."""
    law = ControlLaw(c, H)
    sp = c.setpoints
    law.initialise(_inputs(c, 0.5, n_hc_n, 10), c.phys("W_f", sp["W_f"][10]),
                   c.phys("A_n", sp["A_n"][10]))
    return law


def test_limit_loop_does_not_cap_a_fuel_rise_far_from_its_limit(designed):
    """The defect: a 5 % PLA step at mid power was capped by the n_HC regulator (an
    incremental integral regulator caps the rate of the W_f rise at g e however large the
    margin e) with n_HC 300 rpm below its maximum."""
    c = designed
    nhc_max = c.norm("n_HC", c.limits["n_HC_max"])
    far = nhc_max - 4 * c.limit_bands["n_HC"]
    law = _law_at(c, far)
    loops = []
    for _ in range(20):
        law.step(_inputs(c, 0.55, far, 10))
        loops.append(law.loop)
    assert loops == [0] * 20
    # the main command is what the actuator was sent: the feed-forward step went through
    assert law.c[0] > c.setpoints["W_f"][11] - 1e-3


def test_limit_loop_takes_over_within_its_band(designed):
    c = designed
    nhc_max = c.norm("n_HC", c.limits["n_HC_max"])
    near = nhc_max - 0.5 * c.limit_bands["n_HC"]
    law = _law_at(c, near)
    c_prev, a_prev = law.c[0], law.a[0]
    _, _, g_nhc = law._gains(law._measured(_inputs(c, 0.55, near, 10))[1])
    law.step(_inputs(c, 0.55, near, 10))
    assert law.loop == 2
    base = min(c_prev, a_prev)
    assert law.c[0] == base + H * g_nhc * (nhc_max - near)


def test_limit_loop_integrates_from_the_delivered_fuel_when_the_command_ran_ahead(designed):
    c = designed
    nhc_max = c.norm("n_HC", c.limits["n_HC_max"])
    near = nhc_max - 0.5 * c.limit_bands["n_HC"]
    law = _law_at(c, nhc_max - 4 * c.limit_bands["n_HC"])
    law.c[0] = law.a[0] + 0.1              # a command far ahead of the rate-limited actuator
    a_prev = law.a[0]
    _, _, g_nhc = law._gains(law._measured(_inputs(c, 0.55, near, 10))[1])
    law.step(_inputs(c, 0.55, near, 10))
    assert law.loop == 2
    assert law.c[0] == a_prev + H * g_nhc * (nhc_max - near)


def test_sensor_lags_follow_the_analytic_first_order_response(designed):
    data = copy.deepcopy(designed.to_dict())
    taus = {"n_HC": 0.02, "n_LC": 0.05, "EPR": 0.0, "T_t4": 0.3}
    data["sensor_tau_s"] = taus
    c = Controller(data)
    law = ControlLaw(c, H)
    start = _inputs(c, 0.5, c.setpoints["n_HC"][10], 10)
    sp = c.setpoints
    law.initialise(start, c.phys("W_f", sp["W_f"][10]), c.phys("A_n", sp["A_n"][10]))
    y0 = [c.norm(n, start[n]) for n in MEASURED]
    moved = dict(start)
    for name, dy in (("n_HC", 0.01), ("n_LC", -0.02), ("EPR", 0.03), ("T_t4", 0.05)):
        moved[name] = c.phys(name, c.norm(name, start[name]) + dy)
    y1 = [c.norm(n, moved[n]) for n in MEASURED]
    for k in range(1, 61):
        law.step(moved)
        for i, name in enumerate(MEASURED):
            tau = taus[name]
            want = y1[i] if tau == 0 else y1[i] + (y0[i] - y1[i]) * math.exp(-k * H / tau)
            assert law.ys[i] == pytest.approx(want, abs=1e-12), (name, k)
    assert law.ys[2] == y1[2]              # no lag: the measurement itself
    state = law.get_state()
    again = ControlLaw(c, H)
    again.set_state(state)
    assert again.get_state() == state


@pytest.mark.parametrize("bad", [0.0, -0.01, math.nan, math.inf, -math.inf])
def test_a_step_that_is_not_finite_and_positive_is_refused(designed, bad):
    from eme_cosim.errors import OutOfDomainError
    with pytest.raises(OutOfDomainError, match=r"step_s is .*; expected a finite number > 0"):
        ControlLaw(designed, bad)
    law = _law_at(designed, 0.5)
    before = law.get_state()
    with pytest.raises(OutOfDomainError, match=f"step_s is {bad!r}; expected a finite"):
        law.step(_inputs(designed, 0.5, 0.5, 10), bad)
    assert law.get_state() == before        # refused before anything moved
    law.step(_inputs(designed, 0.5, 0.5, 10), H)     # and the law goes on
