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


def test_ncl_reset_returns_to_the_start_values(ncl_fmu):
    # fmi2Reset: the start values again, and a run after it equals the first run bit for bit
    table = _short_path(duration_s=3.0)
    n = len(table["time"])

    def run(runner):
        runner.initialize({"W_f": table["W_f"][0], "A_n": table["A_n"][0]})
        rows = []
        for k in range(n):
            runner.set({"W_f": table["W_f"][k] + 0.1 * (k > 50), "A_n": table["A_n"][k]})
            runner.step(k * 0.01, 0.01)
            rows.append(runner.get(["n_HC", "n_LC", "F_n"]))
        return np.array(rows)

    with FmuRunner(ncl_fmu.path) as runner:
        first = run(runner)
        assert np.ptp(first[:, 0]) > 1.0
        runner.fmu.reset()
        assert runner.get(["W_f", "A_n"]) == [ncl_fmu.interface.by_name("W_f").start,
                                              ncl_fmu.interface.by_name("A_n").start]
        assert np.array_equal(run(runner), first)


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


# ------------------------------------------------------------------ flight condition
FLIGHT = {"H": 9000.0, "Ma": 0.7, "dT_ISA": 5.0}


def test_ncl_fmu_flight_parameters_in_the_interface(ncl_fmu):
    itf = ncl_fmu.interface
    for name, unit, box in (("H", "m", (0.0, 12000.0)), ("Ma", "1", (0.0, 0.8)),
                            ("dT_ISA", "K", (-30.0, 30.0))):
        v = itf.by_name(name)
        assert (v.causality, v.variability, v.unit, v.start) == ("parameter", "fixed", unit, 0.0)
        assert (v.min, v.max) == box
    # appended: today's variables keep their value references
    assert itf.by_name("W_f").value_reference == 0
    assert [v.name for v in itf.variables[-3:]] == ["H", "Ma", "dT_ISA"]


def _fmu_run_at(path, flight, time, w_f, a_n):
    """The FMU at *flight* over the table: set, read, then step by ``time[k + 1] - time[k]``,
    the very steps ``engine.simulate`` integrates (``np.arange(n) * 0.01`` has steps that
    differ from 0.01 by a few ulps, and an ulp of step size shows at 1e-11 after an input
    jump)."""
    rows = []
    with FmuRunner(path, logging_on=True) as runner:
        runner.initialize({"W_f": w_f[0], "A_n": a_n[0], **flight})
        for k in range(len(time)):
            runner.set({"W_f": w_f[k], "A_n": a_n[k]})
            rows.append(runner.get(["n_HC", "n_LC", "EPR", "F_n", "T_t4"]))
            if k + 1 < len(time):
                runner.step(time[k], time[k + 1] - time[k])
        assert not [m for m in runner.messages if m[0] >= 2], runner.messages
    return np.array(rows)


def test_ncl_fmu_at_a_flight_condition_equals_engine_simulate(ncl_fmu):
    eng = load_turbofan()
    eng.set_flight_condition(FLIGHT)
    f = eng.corrected_fuel_factor()
    n = 60
    time = np.arange(n) * 0.01
    w_f = np.where(time < 0.1, 1.9, 2.2) * f
    a_n = np.full(n, 0.29)
    expected = eng.simulate(time, w_f, a_n, dt_max_s=0.01)
    got = _fmu_run_at(ncl_fmu.path, FLIGHT, time, w_f, a_n)
    for j, name in enumerate(["n_HC", "n_LC", "EPR", "F_n", "T_t4"]):
        # bit for bit: the same start, the same matches and warm starts, the same steps
        assert np.array_equal(got[:, j], expected[name]), name
    assert np.ptp(got[:, 0]) > 100.0        # the fuel step at 0.1 s moved the HP spool
    # and it is not the SLS engine
    assert got[-1, 3] < 0.5 * load_turbofan().steady_state(2.2, 0.29)["F_n"]


def test_ncl_fmu_input_guard_follows_the_flight_condition(ncl_fmu):
    """At 12 km, Ma 0.5 the paper's rectangle is W_f 0.33..0.50 kg/s physical (corrected
    1.59..2.39 kg/s); the low SLS limit 0.3 kg/s is a corrected 1.44 kg/s: the FMU accepts
    0.25 kg/s there (corrected 1.20, inside the engine's limits) as the engine does, and
    refuses 1.0 kg/s (corrected 4.8 > 4.0 kg/s), naming the limits at the condition."""
    from eme_cosim.cosim.runner import FmuRunner, StepRejected
    flight = {"H": 12000.0, "Ma": 0.5}
    eng = load_turbofan()
    eng.set_flight_condition(flight)
    assert 0.2 < eng.corrected_fuel_factor() < 0.21
    v = ncl_fmu.interface.by_name("W_f")
    assert v.min < 0.25 and v.max > 4.0     # the widest limits over the envelope
    n = 30
    time = np.arange(n) * 0.01
    w_f = np.where(time < 0.1, 0.30, 0.25)
    got = _fmu_run_at(ncl_fmu.path, flight, time, w_f, np.full(n, 0.29))
    expected = eng.simulate(time, w_f, np.full(n, 0.29), dt_max_s=0.01)
    assert np.array_equal(got[:, 0], expected["n_HC"])
    with FmuRunner(ncl_fmu.path, logging_on=True) as runner:
        runner.initialize({"W_f": 0.3, "A_n": 0.29, **flight})
        runner.set({"W_f": 1.0})
        with pytest.raises(StepRejected) as info:
            runner.step(0.0, 0.01)
        text = " ".join(m for _, m in info.value.messages)
        assert "W_f" in text and "0.804" in text, text


@pytest.mark.parametrize("flight, word", [
    ({"H": 12000.0, "Ma": 0.1}, "ceiling and floor"),
    ({"H": 11000.0, "Ma": 0.6, "dT_ISA": -25.0}, "200 K"),
])
def test_ncl_fmu_bad_flight_condition_is_an_initialisation_error(ncl_fmu, flight, word):
    from eme_cosim.cosim.runner import FmuRunner, StepRejected
    with FmuRunner(ncl_fmu.path, logging_on=True) as runner:
        with pytest.raises(StepRejected) as info:
            runner.initialize({"W_f": 0.4, "A_n": 0.29, **flight})
        assert info.value.function == "fmi2ExitInitializationMode"
        assert any(word in text for _, text in info.value.messages), info.value.messages


def test_ncl_fmu_flight_parameter_refuses_nan_and_changes_after_init(ncl_fmu):
    from eme_cosim.cosim.runner import FmuRunner, StepRejected
    with FmuRunner(ncl_fmu.path, logging_on=True) as runner:
        runner._call("fmi2SetupExperiment", lambda: runner.fmu.setupExperiment(startTime=0.0))
        runner._call("fmi2EnterInitializationMode", runner.fmu.enterInitializationMode)
        with pytest.raises(StepRejected, match="finite"):
            runner.set({"Ma": float("nan")})
    with FmuRunner(ncl_fmu.path, logging_on=True) as runner:
        runner.initialize({"W_f": 2.0, "A_n": 0.29})
        with pytest.raises(StepRejected, match="fixed"):
            runner.set({"H": 3000.0})


@pytest.fixture(scope="module")
def ncl_flight_fmu(fmu_dir):
    from eme_cosim.fmu.pythonfmu_build import build_ncl_fmu
    return build_ncl_fmu(fmu_dir / "NCL_flight.fmu", dt_s=0.01, flight_inputs=True)


def test_ncl_fmu_flight_inputs_follow_a_climb(ncl_flight_fmu):
    """Exported with --flight-inputs: H, Ma, dT_ISA are inputs; a climb step by step equals
    the in-process simulator given the same condition at the start of every step."""
    from eme_cosim.cosim.runner import FmuRunner, StepRejected
    assert validate(ncl_flight_fmu.path) == []
    v = ncl_flight_fmu.interface.by_name("H")
    assert (v.causality, v.variability) == ("input", "continuous")
    eng = load_turbofan()
    n = 40
    heights = np.linspace(3000.0, 3400.0, n)
    fuel = np.full(n, 1.4)
    sim = eng.transient(1.4, 0.29, flight={"H": 3000.0, "Ma": 0.5})
    expected = []
    for k in range(n):
        sim.set_flight_condition({"H": heights[k], "Ma": 0.5})
        sim.step(fuel[k], 0.29, 0.01)
        expected.append(sim.outputs["F_n"])
    with FmuRunner(ncl_flight_fmu.path, logging_on=True) as runner:
        runner.initialize({"W_f": 1.4, "A_n": 0.29, "H": 3000.0, "Ma": 0.5})
        got = []
        for k in range(n):
            runner.set({"H": heights[k], "W_f": fuel[k]})
            runner.step(0.01 * k, 0.01)
            got.append(runner.get(["F_n"])[0])
        assert np.array_equal(got, expected)
        assert got[-1] < got[0]                       # thinner air, less thrust
        # leaving the envelope mid-run: fmi2Error (docs/fmu.md "FMU error policy"), the state
        # restored to the start of the step, so fmi2SetFMUstate continues exactly
        saved = runner.get_state()
        runner.set({"Ma": 0.9})
        with pytest.raises(StepRejected, match="Ma"):
            runner.step(0.4, 0.01)
        runner.set_state(saved)
        runner.free_state(saved)
        runner.step(0.4, 0.01)
        sim.step(fuel[-1], 0.29, 0.01)
        assert runner.get(["F_n"]) == [sim.outputs["F_n"]]


def _climb_rows(n=30):
    """A short climb with a fuel step: H, Ma, W_f per communication point (0.01 s)."""
    heights = np.linspace(3000.0, 3600.0, n)
    machs = np.linspace(0.5, 0.56, n)
    fuel = np.where(np.arange(n) < 10, 1.4, 1.55)
    return heights, machs, fuel


def _in_process_climb(heights, machs, fuel, reads=True):
    """The in-process simulator on the FMU's convention: at every point the condition and
    the inputs are set, the outputs read, then the step taken with both held."""
    sim = load_turbofan().transient(fuel[0], 0.29, flight={"H": heights[0], "Ma": machs[0]})
    rows = []
    for k in range(len(heights)):
        sim.set_flight_condition({"H": heights[k], "Ma": machs[k]})
        sim.set_inputs(fuel[k], 0.29)
        out = sim.outputs
        rows.append([out[n] for n in ("n_HC", "n_LC", "EPR", "F_n", "T_t4")])
        sim.step(fuel[k], 0.29, 0.01)
    return np.array(rows)


def test_ncl_fmu_outputs_read_after_setting_a_flight_condition_reflect_it(ncl_flight_fmu):
    """Direct feedthrough: outputs read after the inputs of a point are set reflect ALL of
    them, the flight condition as W_f and A_n (issue 11: the FMU read EPR at the new inputs
    and the condition of the previous step, up to 0.18 off on a 20-s climb)."""
    heights, machs, fuel = _climb_rows()
    expected = _in_process_climb(heights, machs, fuel)
    with FmuRunner(ncl_flight_fmu.path, logging_on=True) as runner:
        runner.initialize({"W_f": fuel[0], "A_n": 0.29, "H": heights[0], "Ma": machs[0]})
        rows = []
        for k in range(len(heights)):
            runner.set({"H": heights[k], "Ma": machs[k], "W_f": fuel[k]})
            rows.append(runner.get(["n_HC", "n_LC", "EPR", "F_n", "T_t4"]))
            runner.step(0.01 * k, 0.01)
        assert not [m for m in runner.messages if m[0] >= 2], runner.messages
    got = np.array(rows)
    for j, name in enumerate(["n_HC", "n_LC", "EPR", "F_n", "T_t4"]):
        assert np.array_equal(got[:, j], expected[:, j]), name
    assert got[9, 3] < got[0, 3] and np.ptp(got[:, 0]) > 50.0   # climbed, then the fuel step


def test_ncl_fmu_flight_reads_have_no_side_effects_and_states_repeat(ncl_flight_fmu):
    """A condition tried, read and set back before the step changes nothing; a state saved
    between a read at a new condition and the step (also serialised) repeats exactly."""
    heights, machs, fuel = _climb_rows()
    expected = _in_process_climb(heights, machs, fuel)
    names = ["n_HC", "n_LC", "EPR", "F_n", "T_t4"]
    with FmuRunner(ncl_flight_fmu.path, logging_on=True) as runner:
        runner.initialize({"W_f": fuel[0], "A_n": 0.29, "H": heights[0], "Ma": machs[0]})
        rows = []
        for k in range(len(heights)):
            runner.set({"H": heights[k] + 800.0, "Ma": machs[k] + 0.05, "W_f": fuel[k] * 0.9})
            runner.get(names)                           # a condition tried and replaced
            runner.set({"H": heights[k - 1] if k else heights[0],
                        "Ma": machs[k - 1] if k else machs[0], "W_f": fuel[k]})
            runner.get(names)                           # back at the old condition
            runner.set({"H": heights[k], "Ma": machs[k]})
            rows.append(runner.get(names))
            if k == 20:     # saved with the read's condition applied, once serialised
                saved = runner.get_state()
                data = runner.fmu.serializeFMUstate(saved)
                repeats = []
                for state in (saved, runner.fmu.deSerializeFMUstate(data), saved):
                    runner.set_state(state)
                    runner.step(0.01 * k, 0.01)
                    repeats.append(runner.get(names))
                runner.free_state(saved)
                assert repeats[0] == repeats[1] == repeats[2]
                continue
            runner.step(0.01 * k, 0.01)
            runner.get(names)                           # after the step
    assert np.array_equal(np.array(rows), expected)


def test_ncl_fmu_initialisation_mode_outputs_follow_the_flight_inputs(ncl_flight_fmu):
    """In initialization mode the outputs are the steady state of the inputs and flight
    condition set so far, also after the condition changes there; after it, the first read
    at a new condition is that condition's, not the held initial outputs."""
    eng = load_turbofan()
    names = ["n_HC", "EPR", "F_n"]
    with FmuRunner(ncl_flight_fmu.path, logging_on=True) as runner:
        runner._call("fmi2SetupExperiment", lambda: runner.fmu.setupExperiment(startTime=0.0))
        runner._call("fmi2EnterInitializationMode", runner.fmu.enterInitializationMode)
        for h in (3000.0, 5000.0):   # the FMU's engine and this one solve the same sequence
            runner.set({"W_f": 1.2, "A_n": 0.29, "H": h, "Ma": 0.5})
            sim = eng.transient(1.2, 0.29, flight={"H": h, "Ma": 0.5})
            assert runner.get(names) == [sim.outputs[n] for n in names], h
        runner._call("fmi2ExitInitializationMode", runner.fmu.exitInitializationMode)
        held = runner.get(names)
        runner.set({"H": 5200.0})
        moved = runner.get(names)
    assert held == [sim.outputs[n] for n in names]
    sim.set_flight_condition({"H": 5200.0, "Ma": 0.5})
    assert moved == [sim.outputs[n] for n in names] and moved[2] != held[2]
