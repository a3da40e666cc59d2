"""The pythonfmu NCL FMU: validation, equality with engine.simulate, state, sub-stepping."""

import numpy as np
import pytest

from drive import run_fmpy
from eme_cosim.cosim.runner import FmuRunner
from eme_cosim.data.paths import standard_path
from eme_cosim.engine import load_turbofan
from eme_cosim.fmu.pythonfmu_build import validate

EQUAL_TOL = 1e-9  # normalised units
DURATION_S = 12.0
# The transient starts on an equilibrium polished to round-off: held 20 s, its outputs move
# by <= 9.6e-14 (normalised) over the 10 x 10 grid, and not at all on path12's first plateau
# (before the polish: ~1e-10 there). The FMU's held outputs hide only this round-off (the
# bound of tests/engine/test_transient.py).
HELD_ROUNDOFF_NORM = 2e-13


@pytest.fixture(scope="module")
def engine():
    return load_turbofan()


def _short_path(name="path12", dt_s=0.01, duration_s=DURATION_S):
    table = standard_path(name, dt_s)
    keep = table["time"] <= duration_s + 1e-9
    return {k: np.asarray(v)[keep] for k, v in table.items()}


def test_ncl_fmu_passes_fmpy_validate(ncl_fmu):
    assert validate(ncl_fmu.path) == []
    itf = ncl_fmu.interface
    assert itf.by_name("T_t4").unit == "K" and itf.by_name("F_n").unit == "N"
    assert itf.by_name("SM_HPC").unit == "%" and itf.by_name("dt_max").start == 0.01


@pytest.mark.slow
def test_ncl_fmu_equals_engine_simulate(ncl_fmu, engine):
    """The whole of path12 (180 s, both staircases and the full deceleration)."""
    table = _short_path(duration_s=180.0)
    expected = engine.simulate(table["time"], table["W_f"], table["A_n"], dt_max_s=0.01)
    outputs = list(engine.OUTPUTS) + [f"{o}_norm" for o in engine.OUTPUTS]
    got = run_fmpy(ncl_fmu.path, {"W_f": table["W_f"], "A_n": table["A_n"]}, outputs, 0.01,
                   time_s=table["time"])
    for j, name in enumerate(engine.OUTPUTS):
        span = engine.scaling.span(name)
        assert np.max(np.abs(got[:, j] - expected[name])) / span <= EQUAL_TOL, name
        norm = engine.scaling.to_norm(name, expected[name])
        assert np.max(np.abs(got[:, len(engine.OUTPUTS) + j] - norm)) <= EQUAL_TOL, name


@pytest.mark.slow
def test_ncl_fmu_equals_engine_simulate_after_the_first_input_change(ncl_fmu, engine):
    """From the first input step on, the FMU's outputs are engine.simulate's, bit for bit.

    Both start from the same polished steady state; during the first plateau the FMU reports
    that state while integrating underneath exactly as engine.simulate does (whose speeds
    may move by an ulp now and then: round-off, HELD_ROUNDOFF_NORM).
    """
    table = _short_path(duration_s=100.0)
    expected = engine.simulate(table["time"], table["W_f"], table["A_n"], dt_max_s=0.01)
    got = run_fmpy(ncl_fmu.path, {"W_f": table["W_f"], "A_n": table["A_n"]},
                   list(engine.OUTPUTS), 0.01, time_s=table["time"])
    moved = table["time"] >= 10.0 - 1e-9
    for j, name in enumerate(engine.OUTPUTS):
        assert np.array_equal(got[moved, j], expected[name][moved]), name
        assert np.all(got[~moved, j] == expected[name][0]), name  # held steady state
        drift = np.max(np.abs(expected[name][~moved] - expected[name][0]))
        assert drift / engine.scaling.span(name) < HELD_ROUNDOFF_NORM, name


def test_ncl_fmu_reads_have_no_side_effects(ncl_fmu):
    """Reading outputs after a step, or at inputs then replaced, changes no later result."""
    table = _short_path(duration_s=14.0)
    names = ["n_HC", "n_LC", "EPR", "T_t4", "F_n"]
    plain = run_fmpy(ncl_fmu.path, {"W_f": table["W_f"], "A_n": table["A_n"]}, names, 0.01,
                     time_s=table["time"])
    rows = []
    with FmuRunner(ncl_fmu.path) as runner:
        runner.initialize({"W_f": table["W_f"][0], "A_n": table["A_n"][0]})
        for k in range(table["time"].size):
            runner.set({"W_f": table["W_f"][k] * 1.01, "A_n": table["A_n"][k]})
            runner.get(names)                       # an input tried and replaced
            runner.set({"W_f": table["W_f"][k], "A_n": table["A_n"][k]})
            rows.append(runner.get(names))
            if k + 1 < table["time"].size:
                runner.step(table["time"][k], table["time"][k + 1] - table["time"][k])
                runner.get(names)                   # at the old inputs, after the step
    assert np.array_equal(np.array(rows), plain)
    assert np.ptp(plain[:, 1]) > 10.0  # the run crosses the input step at 10 s


@pytest.mark.slow
def test_ncl_fmu_sub_steps_a_large_communication_step(ncl_fmu, engine):
    """A 0.5-s communication step is split into 50 steps of dt_max = 0.01 s."""
    table = _short_path("path1", dt_s=0.5)
    fine = _short_path("path1", dt_s=0.01)
    got = run_fmpy(ncl_fmu.path, {"W_f": table["W_f"], "A_n": table["A_n"]}, ["n_HC"], 0.5,
                   time_s=table["time"])
    small = run_fmpy(ncl_fmu.path, {"W_f": fine["W_f"], "A_n": fine["A_n"]}, ["n_HC"], 0.01)
    on_coarse = small[::50, 0]
    err = np.max(np.abs(got[:, 0] - on_coarse)) / engine.scaling.span("n_HC")
    assert err <= 1e-9, err


def test_ncl_constant_inputs_stay_exactly_constant(ncl_fmu):
    n = 200
    got = run_fmpy(ncl_fmu.path, {"W_f": np.full(n, 2.05), "A_n": np.full(n, 0.29)},
                   ["n_HC", "n_LC", "EPR", "T_t4", "F_n"], 0.01)
    assert np.all(got == got[0])


def test_ncl_rolled_back_run_repeats_exactly(ncl_fmu):
    table = _short_path(duration_s=14.0)
    with FmuRunner(ncl_fmu.path) as runner:
        runner.initialize({"W_f": table["W_f"][0], "A_n": table["A_n"][0]})
        for k in range(995):
            runner.set({"W_f": table["W_f"][k], "A_n": table["A_n"][k]})
            runner.step(k * 0.01, 0.01)
        state = runner.get_state()
        runs = []
        for _ in range(2):
            runner.set_state(state)
            rows = []
            for k in range(995, 1250):
                runner.set({"W_f": table["W_f"][k], "A_n": table["A_n"][k]})
                rows.append(runner.get(["n_HC", "n_LC", "F_n"]))
                runner.step(k * 0.01, 0.01)
            runs.append(np.array(rows))
        runner.free_state(state)
    assert np.array_equal(runs[0], runs[1])
    assert np.ptp(runs[0][:, 0]) > 10.0  # the segment crosses the input step at 10 s


def test_ncl_serialized_state_restores_exactly(ncl_fmu):
    table = _short_path(duration_s=11.0)
    with FmuRunner(ncl_fmu.path) as runner:
        runner.initialize({"W_f": table["W_f"][0], "A_n": table["A_n"][0]})
        for k in range(1000):
            runner.set({"W_f": table["W_f"][k], "A_n": table["A_n"][k]})
            runner.step(k * 0.01, 0.01)
        data = runner.fmu.serializeFMUstate(runner.get_state())
        runs = []
        for _ in range(2):
            runner.set_state(runner.fmu.deSerializeFMUstate(data))
            rows = []
            for k in range(1000, 1100):
                runner.set({"W_f": table["W_f"][k], "A_n": table["A_n"][k]})
                runner.step(k * 0.01, 0.01)
                rows.append(runner.get(["n_HC", "T_t4", "F_n"]))
            runs.append(rows)
    assert runs[0] == runs[1]
    assert runs[0][0] != runs[0][-1]
