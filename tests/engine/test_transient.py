"""Transient: step-size convergence, end on the steady state, full-range step, rollback,
an exact equilibrium at the start, reads without side effects."""

import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from eme_cosim.data.paths import standard_path
from eme_cosim.data.scaling import PAPER_INPUT_RANGES
from eme_cosim.engine import OUTPUTS
from eme_cosim.errors import InputDataError, OutOfDomainError

WF_LO, WF_HI = PAPER_INPUT_RANGES["W_f"]
AN_LO, AN_HI = PAPER_INPUT_RANGES["A_n"]


def _norm(engine, table, name):
    return engine.scaling.to_norm(name, table[name])


@pytest.mark.slow
def test_halving_the_step_changes_path12_by_less_than_1e3(engine):
    path = standard_path("path12")
    coarse = engine.simulate(path["time"], path["W_f"], path["A_n"], dt_max_s=0.01)
    fine = engine.simulate(path["time"], path["W_f"], path["A_n"], dt_max_s=0.005)
    worst = max(np.max(np.abs(_norm(engine, coarse, k) - _norm(engine, fine, k)))
                for k in ("n_HC", "n_LC", "EPR"))
    assert worst < 1e-3
    # and the comparison is not vacuous: the path moves every output by O(1)
    assert np.ptp(_norm(engine, fine, "n_LC")) > 0.8


def test_step_halving_on_a_step_response(engine):
    t = np.arange(0, 301) * 0.01
    wf = np.where(t < 0.5, WF_LO, WF_HI)
    an = np.where(t < 0.5, AN_HI, AN_LO)
    a = engine.simulate(t, wf, an, dt_max_s=0.01)
    b = engine.simulate(t, wf, an, dt_max_s=0.005)
    worst = max(np.max(np.abs(_norm(engine, a, k) - _norm(engine, b, k))) for k in OUTPUTS)
    assert worst < 1e-3
    # Heun is second order: the error against a 4x finer step shrinks ~4x from dt to dt/2
    c = engine.simulate(t, wf, an, dt_max_s=0.0025)
    e1 = np.max(np.abs(_norm(engine, a, "n_LC") - _norm(engine, c, "n_LC")))
    e2 = np.max(np.abs(_norm(engine, b, "n_LC") - _norm(engine, c, "n_LC")))
    assert e2 < 0.45 * e1


def test_held_input_ends_on_the_steady_state(engine):
    sim = engine.transient(1.8, 0.30)
    sim.step(2.2, 0.27, 0.5)      # move away
    for _ in range(400):          # hold for 4 s (time constants < 0.6 s)
        sim.step(2.2, 0.27, 0.01)
    steady = engine.steady_state(2.2, 0.27)
    out = sim.outputs
    for k in OUTPUTS:
        err = abs(engine.scaling.to_norm(k, out[k]) - engine.scaling.to_norm(k, steady[k]))
        assert err < 1e-6, k
    assert max(abs(d) for d in sim.derivatives) < 1e-3   # rpm/s


def test_full_range_fuel_step_converges(engine):
    t = np.arange(0, 501) * 0.01
    wf = np.where(t < 0.1, WF_LO, WF_HI)
    an = np.full_like(t, 0.5 * (AN_LO + AN_HI))
    table = engine.simulate(t, wf, an)
    end = engine.steady_state(WF_HI, an[-1])
    assert table["n_LC"][-1] == pytest.approx(end["n_LC"], rel=1e-5)
    assert table["n_HC"][-1] == pytest.approx(end["n_HC"], rel=1e-5)
    # the acceleration is monotone in n_HC and overshoots in T_t4 as real engines do
    assert np.all(np.diff(table["n_HC"][10:]) >= -1e-6)
    assert table["T_t4"].max() > end["T_t4"]
    assert np.all(table["SM_HPC"] > 0)


# The transient starts on the equilibrium polished to round-off; steady_state stops at
# residuals < 1e-9, which leaves its outputs up to 1.6e-9 (relative) off that equilibrium
# (measured at the corners of the input rectangle), so it is compared with that tolerance.
STEADY_SOLVE_REL = 1e-8
# MINPACK's hybrd (scipy fsolve) on the same six residuals, from the steady state, with
# xtol 1e-14: the two equilibria agree to <= 6.4e-14 (relative) at these points.
EQUILIBRIUM_REL = 1e-12
# Outputs of a transient held 20 s at its start inputs, largest deviation from the start:
# <= 7.2e-14 (normalised) at these points over six different steady warm starts, <= 9.6e-14
# over the 10 x 10 grid (speeds moving by an ulp now and then); the tolerance leaves 2x for
# the warm start (the unpolished start drifted by up to 6.4e-9). dn/dt at the start:
# <= 5e-10 rpm/s over the grid (unpolished: up to 1.9e-5 rpm/s).
HELD_DRIFT_NORM = 2e-13
START_DN_DT_RPM_S = 1e-9
START_POINTS = [(WF_LO, AN_LO), (WF_LO, AN_HI), (2.0, 0.29), (WF_HI, AN_LO), (WF_HI, AN_HI)]


def _fsolve_equilibrium(engine, w_f, a_n):
    """Outputs of the steady state solved independently (MINPACK hybrd) to round-off."""
    fun = engine.steady_residuals(w_f, a_n)
    start = np.array(engine.steady_state(w_f, a_n).unknowns)
    x = [float(v) for v in fsolve(lambda v: fun(list(v)), start, xtol=1e-14,
                                  full_output=True)[0]]  # status: residuals checked below
    assert max(abs(r) for r in fun(x)) < 1e-13
    n = (x[4] * engine.hp_shaft.n_design, x[5] * engine.lp_shaft.n_design)
    info = engine.evaluate(x[:4], w_f, a_n, *n, full=True)[3]
    return engine.output_values(info, *n)


@pytest.mark.parametrize("w_f, a_n", [(2.0, 0.29), (WF_LO, AN_LO), (WF_HI, AN_HI)])
def test_first_row_is_the_steady_state(engine, w_f, a_n):
    t = np.array([0.0, 0.01])
    table = engine.simulate(t, [w_f, w_f], [a_n, a_n])
    op = engine.steady_state(w_f, a_n)
    exact = _fsolve_equilibrium(engine, w_f, a_n)
    for k in OUTPUTS:
        assert table[k][0] == pytest.approx(op[k], rel=STEADY_SOLVE_REL), k
        assert table[k][0] == pytest.approx(exact[k], rel=EQUILIBRIUM_REL), k
    assert list(table)[:3] == ["time", "W_f", "A_n"]


@pytest.mark.parametrize("w_f, a_n", START_POINTS)
def test_held_transient_stays_on_its_start(engine, w_f, a_n):
    sim = engine.transient(w_f, a_n)
    assert max(abs(d) for d in sim.derivatives) < START_DN_DT_RPM_S
    start = sim.outputs
    worst = 0.0
    for _ in range(2000):       # 20 s
        sim.step(w_f, a_n, 0.01)
        out = sim.outputs
        worst = max(worst, max(abs(engine.scaling.to_norm(k, out[k])
                                   - engine.scaling.to_norm(k, start[k])) for k in OUTPUTS))
    assert worst < HELD_DRIFT_NORM


def test_zoh_and_linear_interpolation_differ_on_ramps(engine):
    t = np.arange(0, 101) * 0.01
    wf = np.linspace(WF_LO, WF_HI, t.size)
    an = np.full_like(t, 0.29)
    z = engine.simulate(t, wf, an, interp="zoh")
    lin = engine.simulate(t, wf, an, interp="linear")
    assert not np.allclose(z["n_HC"], lin["n_HC"])
    assert z["n_HC"][-1] < lin["n_HC"][-1]     # zoh lags the ramp by half a sample


def test_get_set_state_repeats_bit_exactly(engine):
    sim = engine.transient(1.9, 0.28)
    sim.step(2.3, 0.26, 0.2)
    state = sim.get_state()
    sim.step(1.7, 0.31, 0.3)
    first = sim.outputs
    sim.set_state(state)
    sim.step(1.7, 0.31, 0.3)
    again = sim.outputs
    assert first == again


def _run_path(engine, path, read_after_step=False, probe_other_inputs=False):
    """Rows of the simulate() loop driven by hand, optionally with extra reads between."""
    t, wf, an = path["time"], path["W_f"], path["A_n"]
    sim = engine.transient(float(wf[0]), float(an[0]))
    rows = [sim.outputs]
    for i in range(1, t.size):
        sim.step(float(wf[i - 1]), float(an[i - 1]), float(t[i] - t[i - 1]))
        if read_after_step:
            sim.outputs           # at the old inputs: a match the next step does not use
            sim.derivatives
        if probe_other_inputs:    # an importer trying inputs, reading, then setting others
            sim.set_inputs(float(wf[i]) * 1.01, float(an[i]))
            sim.outputs
        sim.set_inputs(float(wf[i]), float(an[i]))
        rows.append(sim.outputs)
    return np.array([[row[k] for k in OUTPUTS] for row in rows])


@pytest.mark.slow
def test_reading_outputs_does_not_change_path12(engine):
    """Extra reads (each a match at inputs the next step does not keep) change nothing."""
    path = standard_path("path12")
    plain = _run_path(engine, path)
    read = _run_path(engine, path, read_after_step=True)
    assert np.array_equal(plain, read)
    table = engine.simulate(path["time"], path["W_f"], path["A_n"])
    assert np.array_equal(plain, np.column_stack([table[k] for k in OUTPUTS]))


def test_trying_other_inputs_does_not_change_results(engine):
    """Inputs set, read and replaced before the next step are no input jump."""
    path = standard_path("path12")
    keep = (path["time"] >= 8.0) & (path["time"] <= 12.0)   # crosses the step at 10 s
    path = {k: np.asarray(v)[keep] - (8.0 if k == "time" else 0.0) for k, v in path.items()}
    plain = _run_path(engine, path)
    probed = _run_path(engine, path, read_after_step=True, probe_other_inputs=True)
    assert np.array_equal(plain, probed)
    assert np.ptp(plain[:, OUTPUTS.index("n_LC")]) > 10.0


def test_get_set_state_repeats_with_a_pending_read(engine):
    sim = engine.transient(1.9, 0.28)
    sim.step(2.3, 0.26, 0.2)
    sim.set_inputs(2.1, 0.27)
    sim.outputs                         # a read's match, pending until the next step
    state = sim.get_state()
    assert state["pending"] is not None

    def run(sim):
        rows = []
        for k in range(30):
            sim.step(2.1 if k < 15 else 1.8, 0.27, 0.01)
            rows.append(sim.outputs)
        return rows

    runs = []
    for _ in range(2):
        sim.set_state(state)
        runs.append(run(sim))
    assert runs[0] == runs[1]
    # the step commits the pending match: the same run without the read gives the same rows
    unread = engine.transient(1.9, 0.28)
    unread.step(2.3, 0.26, 0.2)
    unread.set_inputs(2.1, 0.27)
    assert run(unread) == runs[0]


def test_sub_stepping_respects_dt_max(engine):
    sim = engine.transient(1.9, 0.28, dt_max_s=0.01, method="heun")
    m0 = sim.matches
    sim.step(2.0, 0.28, 0.05)
    sim.outputs
    # 5 sub-steps of Heun: two matches each, plus one re-match for the new input
    assert sim.matches - m0 == 11
    assert sim.time_s == pytest.approx(0.05)
    sim = engine.transient(1.9, 0.28, dt_max_s=0.01)
    m0 = sim.matches
    sim.step(2.0, 0.28, 0.05)
    sim.outputs
    # Adams-Bashforth: re-match, one Heun restart step (2), then one match per step (4)
    assert sim.matches - m0 == 7


def test_jumping_inputs_cost_two_matches_per_step(engine):
    sim = engine.transient(1.9, 0.28)
    sim.set_inputs(1.91, 0.28)
    sim.outputs
    m0 = sim.matches
    for k in range(10):
        # the order simulate() uses: advance with the held input, then switch and read
        sim.step(sim.u[0], 0.28, 0.01)
        sim.set_inputs(1.9 + 0.01 * (k % 2), 0.28)
        sim.outputs
    # Heun restart predictor + the match at the new input (read as outputs, reused as the
    # next step's first stage); the end-of-step match at the old input is never computed
    assert sim.matches - m0 == 20


def test_ab2_agrees_with_rk4_reference(engine):
    t = np.arange(0, 201) * 0.01
    wf = np.where(t < 0.3, WF_LO, WF_HI)
    an = np.where(t < 1.0, AN_LO, AN_HI)
    ref = engine.simulate(t, wf, an, dt_max_s=0.0025, method="rk4")
    ab2 = engine.simulate(t, wf, an)
    heun = engine.simulate(t, wf, an, method="heun")
    for table in (ab2, heun):
        worst = max(np.max(np.abs(_norm(engine, table, k) - _norm(engine, ref, k)))
                    for k in OUTPUTS)
        assert worst < 1e-3


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1.0])
def test_bad_transient_inputs(engine, bad):
    sim = engine.transient(1.9, 0.28)
    with pytest.raises(OutOfDomainError, match="W_f"):
        sim.step(bad, 0.28, 0.01)
    with pytest.raises(InputDataError, match="dt_s"):
        sim.step(1.9, 0.28, bad if bad != math.inf else 0.0)


def test_simulate_rejects_unsorted_time(engine):
    with pytest.raises(InputDataError, match="increasing"):
        engine.simulate([0.0, 0.02, 0.01], [2.0] * 3, [0.29] * 3)


@pytest.mark.parametrize("span_s", [9.9e6, 1e300])
def test_a_huge_time_span_is_refused_before_stepping(engine, span_s):
    """A CSV spanning 9.9e6 s passed the reader and `ncl simulate` then took ~1e9 steps
    (days); the step count is now bounded up front, and the message names the span."""
    from eme_cosim.engine.transient import MAX_TRANSIENT_STEPS
    with pytest.raises(InputDataError, match=f"expected at most {MAX_TRANSIENT_STEPS}") as info:
        engine.simulate([0.0, 1.0, span_s], [2.0] * 3, [0.29] * 3)
    assert f"{span_s:.6g} s" in str(info.value)


def test_the_step_bound_admits_its_limit(engine):
    """Exactly MAX_TRANSIENT_STEPS steps are allowed: checked on the count, not run."""
    from eme_cosim.engine import transient
    old = transient.MAX_TRANSIENT_STEPS
    transient.MAX_TRANSIENT_STEPS = 3
    try:
        table = engine.simulate([0.0, 0.01, 0.02, 0.03], [2.0] * 4, [0.29] * 4)
        assert len(table["time"]) == 4
        with pytest.raises(InputDataError, match="4 internal steps"):
            engine.simulate([0.0, 0.01, 0.02, 0.03, 0.04], [2.0] * 5, [0.29] * 5)
    finally:
        transient.MAX_TRANSIENT_STEPS = old


@pytest.mark.parametrize("w_f_end", [0.5, 1.0])
def test_transient_leaving_the_maps_is_a_clear_error(engine, w_f_end):
    """A deceleration far below the rectangle would need the maps beyond their grids."""
    sim = engine.transient(WF_HI, AN_HI)
    with pytest.raises(OutOfDomainError, match="map"):
        sim.step(w_f_end, AN_HI, 1.0)
