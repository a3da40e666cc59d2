"""The compiled cycle evaluation (engine/compiled_cycle.py + cycle.c.in) gives the Python
reference's results bit for bit: single evaluations (random points over the unknowns, speeds,
inputs and flight conditions, on and off the maps, infeasible ones), whole simulations and the
steady grid; plus its build, cache and fall-back rules."""

import dataclasses
import logging
import os
import re
import shutil

import numpy as np
import pytest

from eme_cosim import cbuild
from eme_cosim.data.paths import standard_path
from eme_cosim.engine import compiled_cycle, compiled_match, load_turbofan
from eme_cosim.engine.solver import InfeasibleIterate
from eme_cosim.engine.turbofan import OUTPUTS, CycleState
from eme_cosim.errors import CompilerError, OutOfDomainError

needs_cc = pytest.mark.skipif(not (os.environ.get("CC") or shutil.which("cc")
                                   or shutil.which("gcc")), reason="no C compiler")

FLIGHTS = (None, {"H": 9000.0, "Ma": 0.7}, {"H": 3000.0, "Ma": 0.3, "dT_ISA": 20.0},
           {"H": 11000.0, "Ma": 0.75, "dT_ISA": -15.0})


def _load_pair():
    c = load_turbofan(cycle="c")
    p = load_turbofan(cycle="python")
    assert (c.cycle, p.cycle) == ("c", "python")
    return c, p


@pytest.fixture(scope="module")
def pair():
    """The same engine twice: compiled and Python (for single evaluations)."""
    return _load_pair()


@pytest.fixture
def fresh_pair():
    """Both engines new: a steady solve warm-starts from the engine's last one, so whole runs
    compare engines with the same history."""
    return _load_pair()


def _bits(value):
    """A comparable form of a float, station, result tuple or mixture (exact values)."""
    if hasattr(value, "__slots__") and hasattr(value, "mix"):
        return (value.W, value.Tt, value.Pt, value.ht, _bits(value.mix))
    if hasattr(value, "__slots__") and hasattr(value, "low"):
        return (value.far, tuple(value.low), tuple(value.high), value.R)
    if isinstance(value, tuple):
        return tuple(_bits(v) for v in value)
    if isinstance(value, float):
        return float(value).hex()
    return value


def _outcome(engine, args):
    """Everything an evaluation yields: residuals, powers, the whole CycleState, or the
    exception's type and message."""
    try:
        res, net_hp, net_lp, _ = engine.evaluate(*args)
    except Exception as exc:        # noqa: BLE001 - the comparison is the point
        return ("error", type(exc), str(exc))
    off = engine.last_off_map()
    try:    # the outputs of the point (compiled: eme_cycle_outputs), before last_cycle
        outputs = {k: _bits(v) for k, v in engine.last_outputs(*args).items()}
    except Exception as exc:        # noqa: BLE001
        outputs = (type(exc), str(exc))
    cyc = engine.last_cycle
    fields = tuple(_bits(getattr(cyc, f.name)) for f in dataclasses.fields(CycleState))
    assert off == (cyc.off_map, cyc.mixer.supercritical)
    return ("ok", tuple(map(_bits, res)), _bits(net_hp), _bits(net_lp), fields, outputs)


def _random_args(engine, rng, steady):
    """A point near a steady solution: R-lines across (and 10 % beyond) the maps, pressure
    ratios and speeds around the solution, inputs across the condition's rectangle."""
    g = engine.fan.map.grid
    span = g.y[-1] - g.y[0]
    x = [rng.uniform(g.y[0] - 0.1 * span, g.y[-1] + 0.1 * span),
         rng.uniform(g.y[0] - 0.1 * span, g.y[-1] + 0.1 * span),
         steady.unknowns[2] * rng.uniform(0.7, 1.3), steady.unknowns[3] * rng.uniform(0.7, 1.3)]
    ranges = engine.input_ranges()
    return (x, rng.uniform(*ranges["W_f"]), rng.uniform(*ranges["A_n"]),
            steady["n_HC"] * rng.uniform(0.85, 1.15), steady["n_LC"] * rng.uniform(0.85, 1.15))


@needs_cc
@pytest.mark.parametrize("flight", FLIGHTS, ids=["SLS", "9km", "3km_hot", "11km_cold"])
def test_random_points_bit_equal(pair, flight):
    c, p = pair
    c.set_flight_condition(flight)
    p.set_flight_condition(flight)
    rng = np.random.default_rng(17)
    steady = p.steady_state(*(np.mean(r) for r in p.input_ranges().values()))
    kinds = {}
    python_fallbacks = 0
    for _ in range(1500):
        args = _random_args(p, rng, steady)
        a, b = _outcome(c, args), _outcome(p, args)
        assert a == b, args
        if a[0] == "error":
            kind = a[1].__name__
        else:
            kind = "off map" if any(c.last_cycle.off_map) else "ok"
            # a 2-tuple marks the C's own result: a C refusing every point would pass the
            # comparison above through the Python fallback
            python_fallbacks += len(c._last_parts) != 2
        kinds[kind] = kinds.get(kind, 0) + 1
    # the sample reaches inside and beyond the maps, and failing points
    assert kinds.get("ok", 0) > 300 and kinds.get("off map", 0) > 100, kinds
    assert python_fallbacks == 0, (python_fallbacks, kinds)
    assert sum(v for k, v in kinds.items() if k not in ("ok", "off map")) > 20, kinds


@needs_cc
def test_steady_unknowns_and_map_edges_bit_equal(pair):
    """On every steady point of the 10 x 10 grid, and there with R-lines at and just beyond
    each map edge (the bounded extrapolation)."""
    c, p = pair
    c.set_flight_condition(None)
    p.set_flight_condition(None)
    y = p.fan.map.grid.y
    for w in np.linspace(*p.input_ranges()["W_f"], 10):
        for a in np.linspace(*p.input_ranges()["A_n"], 10):
            op = p.steady_state(float(w), float(a))
            base = (list(op.unknowns[:4]), float(w), float(a), op["n_HC"], op["n_LC"])
            assert _outcome(c, base) == _outcome(p, base)
            for rl in (y[0], y[-1], y[0] - 1e-9, y[-1] + 1e-9, y[0] - 0.3, y[-1] + 0.3):
                for k in (0, 1):
                    x = list(base[0])
                    x[k] = rl
                    args = (x,) + base[1:]
                    assert _outcome(c, args) == _outcome(p, args), args


@needs_cc
def test_infeasible_iterates_raise_the_python_exception(pair):
    """The C refuses the point (non-zero status) and the engine raises what the Python raises:
    InfeasibleIterate for a non-positive bypass flow or turbine PR, OutOfDomainError for a
    temperature beyond the gas tables, ValueError/ZeroDivisionError for IEEE trouble."""
    c, p = pair
    c.set_flight_condition(None)
    p.set_flight_condition(None)
    op = p.steady_state(2.0, 0.29)
    x = list(op.unknowns[:4])
    n = (op["n_HC"], op["n_LC"])
    cases = {
        "bypass": ([0.9, 2.6, x[2], x[3]], 2.0, 0.29, n[0] * 1.2, n[1] * 0.8),
        "pr": ([x[0], x[1], 0.1, x[3]], 2.0, 0.29, *n),
        "temperature": (x, 40.0, 0.29, *n),
        "zero speed": (x, 2.0, 0.29, 0.0, n[1]),
        "nan": ([float("nan")] + x[1:], 2.0, 0.29, *n),
        "zero area": (x, 2.0, 0.0, *n),
    }
    raised = {}
    for name, args in cases.items():
        a, b = _outcome(c, args), _outcome(p, args)
        assert a == b, name
        status = c._compiled.fn(c._compiled.address, *args[0], *args[1:], c._compiled.spare)
        if a[0] == "error":
            assert status != 0, name
            raised[name] = a[1]
    assert raised["bypass"] is InfeasibleIterate and raised["pr"] is InfeasibleIterate
    assert issubclass(raised["temperature"], OutOfDomainError)
    assert len(raised) >= 4, raised


def _sim_equal(c, p, name, rows=None):
    path = standard_path(name)
    cols = [np.asarray(path[k][:rows]) for k in ("time", "W_f", "A_n")]
    a, b = c.simulate(*cols), p.simulate(*cols)
    assert list(a) == list(b)
    for k in a:
        assert np.array_equal(np.asarray(a[k]), np.asarray(b[k])), (name, k)
    return a


@needs_cc
def test_path12_bit_equal(fresh_pair):
    table = _sim_equal(*fresh_pair, "path12")
    assert len(table["time"]) == 18001


@needs_cc
@pytest.mark.slow
@pytest.mark.parametrize("name", ["path12-noise", "path3"])
def test_whole_paths_bit_equal(fresh_pair, name):
    _sim_equal(*fresh_pair, name)


@needs_cc
def test_flight_condition_path_and_steady_grid_bit_equal(fresh_pair):
    c, p = fresh_pair
    for eng in fresh_pair:
        eng.set_flight_condition({"H": 9000.0, "Ma": 0.7})
    path = standard_path("path12")
    f = p.corrected_fuel_factor()
    rows = slice(0, 3001)
    cols = (path["time"][rows], np.asarray(path["W_f"][rows]) * f, path["A_n"][rows])
    a, b = c.simulate(*cols), p.simulate(*cols)
    for k in a:
        assert np.array_equal(np.asarray(a[k]), np.asarray(b[k])), k
    for w in np.linspace(*p.input_ranges()["W_f"], 5):
        for an in np.linspace(*p.input_ranges()["A_n"], 5):
            oc, op = c.steady_state(float(w), float(an)), p.steady_state(float(w), float(an))
            assert [oc[k] for k in OUTPUTS] == [op[k] for k in OUTPUTS]
            assert oc.unknowns == op.unknowns and oc.iterations == op.iterations


@needs_cc
def test_state_get_set_repeats_exactly(fresh_pair):
    c, _ = fresh_pair
    sim = c.transient(2.0, 0.29)
    for k in range(50):
        sim.step(2.0 + 0.01 * k, 0.29, 0.01)
    state = sim.get_state()
    first = []
    for k in range(40):
        sim.step(2.5 - 0.02 * k, 0.29 + 0.001 * k, 0.01)
        first.append(sim.outputs)
    sim.set_state(state)
    again = []
    for k in range(40):
        sim.step(2.5 - 0.02 * k, 0.29 + 0.001 * k, 0.01)
        again.append(sim.outputs)
    assert first == again
    # and the same as the Python backend's run from its own state
    ref = fresh_pair[1].transient(2.0, 0.29)
    for k in range(50):
        ref.step(2.0 + 0.01 * k, 0.29, 0.01)
    assert repr(ref.get_state()) == repr(state)
    python = []
    for k in range(40):
        ref.step(2.5 - 0.02 * k, 0.29 + 0.001 * k, 0.01)
        python.append(ref.outputs)
    assert python == first


# ------------------------------------------------------------------ the compiled match
def _step_run(engine, rows, spy=None, after_set=None):
    """path12's first *rows* rows stepped by hand, outputs read every row (reads match at
    the new inputs, the pending read is committed by the next step); *after_set* is called on
    the simulator once (after the 100th row) to meddle with it. Returns the outputs, the
    counters and the final state."""
    path = standard_path("path12")
    wf, an = (np.asarray(path[k][:rows]).tolist() for k in ("W_f", "A_n"))
    sim = engine.transient(wf[0], an[0])
    rows_out = [sim.outputs]
    for i in range(1, rows):
        sim.step(wf[i - 1], an[i - 1], 0.01)
        sim.set_inputs(wf[i], an[i])
        rows_out.append(sim.outputs)
        if i == 100 and after_set is not None:
            after_set(sim)
    return (rows_out, (sim.solver.evaluations, sim.solver.jacobians, sim.matches),
            repr(sim.get_state()))


@pytest.fixture
def c_share(monkeypatch):
    """Counts the matches the C served and those it left to the Python."""
    counts = {"c": 0, "python": 0}
    original = compiled_match.CompiledMatch.match

    def counted(self, *args):
        got = original(self, *args)
        counts["c" if got is not None else "python"] += 1
        return got

    monkeypatch.setattr(compiled_match.CompiledMatch, "match", counted)
    return counts


@needs_cc
def test_match_in_c_gives_the_python_outputs_counts_and_state(fresh_pair, c_share):
    c, p = fresh_pair
    got, want = _step_run(c, 6001), _step_run(p, 6001)
    assert got[0] == want[0]
    assert got[1] == want[1]        # residual evaluations, fresh Jacobians, matches
    assert got[2] == want[2]        # get_state: solver warm start, predictor, pending read
    # the C did the matches (all but the start's, which takes a fresh Jacobian)
    assert c_share["python"] <= 2 and c_share["c"] >= 6000


@needs_cc
@pytest.mark.parametrize("how", ["iteration_limit", "every_7th", "set_state"])
def test_c_refusal_mid_run_gives_the_python_results(fresh_pair, c_share, monkeypatch, how):
    """The C leaves a match to the Python mid-way (after evaluating: the iteration limit in
    the C set to 1, so every match needing two Broyden steps is refused after its first), or
    before (every 7th call refused), or the state is set behind its back (set_state): the
    Python runs the match from the same state and the run equals the pure-Python one."""
    c, p = fresh_pair
    after_set = None
    if how == "iteration_limit":
        def after_set(sim):
            sim._cmatch.params[1] = 1.0
    elif how == "every_7th":
        original = compiled_match.CompiledMatch.match
        calls = [0]

        def refuse(self, *args):
            calls[0] += 1
            return None if calls[0] % 7 == 0 else original(self, *args)

        monkeypatch.setattr(compiled_match.CompiledMatch, "match", refuse)
    else:
        def after_set(sim):
            sim.set_state(sim.get_state())
    got = _step_run(c, 1501, after_set=after_set)
    want = _step_run(p, 1501, after_set=after_set if how == "set_state" else None)
    assert got == want
    if how == "iteration_limit":
        assert c_share["python"] > 20 and c_share["c"] > 1000


# ------------------------------------------------------------------ build, cache, fall-back
@pytest.fixture
def no_compiler(monkeypatch, tmp_path):
    """No compiler anywhere: CC names a missing program and PATH holds none."""
    empty = tmp_path / "empty-bin"
    empty.mkdir()
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    monkeypatch.setenv("PATH", str(empty))
    compiled_cycle.clear_loaded()
    yield
    compiled_cycle.clear_loaded()


def test_auto_falls_back_to_python_without_a_compiler(no_compiler, caplog):
    with caplog.at_level(logging.DEBUG, logger="eme_cosim.engine.compiled_cycle"):
        engine = load_turbofan()
    assert engine.cycle == "python"
    assert any("no C compiler found" in r.getMessage() for r in caplog.records)
    op = engine.steady_state(2.0, 0.29)
    assert 12000 < op["n_HC"] < 14000


def test_c_without_a_compiler_names_the_compilers_tried(no_compiler, tmp_path):
    with pytest.raises(CompilerError, match="no C compiler found") as info:
        load_turbofan(cycle="c")
    assert str(tmp_path / "no-such-cc") in str(info.value)


def test_unknown_backend_is_refused():
    with pytest.raises(OutOfDomainError, match="cycle backend is 'fortran'"):
        load_turbofan(cycle="fortran")


@needs_cc
def test_compile_failure_is_an_error_under_c_and_a_fall_back_under_auto(monkeypatch, tmp_path):
    fake = tmp_path / "broken-cc"
    fake.write_text("#!/bin/sh\necho 'broken-cc: internal error 42' >&2\nexit 3\n")
    fake.chmod(0o755)
    monkeypatch.setenv("CC", str(fake))
    monkeypatch.setenv(cbuild.CACHE_ENV, str(tmp_path / "cache"))
    compiled_cycle.clear_loaded()
    try:
        with pytest.raises(CompilerError, match="exit status 3") as info:
            load_turbofan(cycle="c")
        assert "internal error 42" in str(info.value) and str(fake) in str(info.value)
        assert load_turbofan().cycle == "python"
        assert not list((tmp_path / "cache").rglob("*.so"))
        assert not list((tmp_path / "cache").rglob("*.part"))
    finally:
        compiled_cycle.clear_loaded()


@needs_cc
def test_cache_is_reused_and_rebuilt_when_the_source_changes(monkeypatch, tmp_path):
    cache = tmp_path / "cache"
    monkeypatch.setenv(cbuild.CACHE_ENV, str(cache))
    compiled_cycle.clear_loaded()
    try:
        compiled_cycle.load_library()
        libs = sorted((cache / compiled_cycle.CACHE_SUBDIR).glob("ncl_cycle_*.so"))
        assert len(libs) == 1
        # a new process (forgetting what is loaded) loads the cached file, compiling nothing
        compiled_cycle.clear_loaded()

        def no_compile(*args, **kwargs):
            raise AssertionError("compiled again")
        monkeypatch.setattr(cbuild, "run_compiler", no_compile)
        compiled_cycle.load_library()
        monkeypatch.undo()
        monkeypatch.setenv(cbuild.CACHE_ENV, str(cache))
        # a changed template (here: one comment more) is a new library
        changed = tmp_path / "cycle.c.in"
        changed.write_text(compiled_cycle.SOURCE.read_text() + "\n/* changed */\n")
        monkeypatch.setattr(compiled_cycle, "SOURCE", changed)
        compiled_cycle.clear_loaded()
        engine = load_turbofan(cycle="c")
        after = sorted((cache / compiled_cycle.CACHE_SUBDIR).glob("ncl_cycle_*.so"))
        assert len(after) == 2 and libs[0] in after
        assert engine.steady_state(2.0, 0.29)["n_HC"] == \
            load_turbofan(cycle="python").steady_state(2.0, 0.29)["n_HC"]
    finally:
        compiled_cycle.clear_loaded()


def test_source_holds_no_unfilled_placeholder_and_every_constant():
    src = compiled_cycle.c_source()
    assert "@" not in src
    from eme_cosim.engine import thermo
    assert f"#define T_MAX_K {thermo.T_MAX_K!r}" in src
    assert f"#define THERMO_TOL_K {thermo.THERMO_TOL_K!r}" in src
    assert "typedef struct {" in src and "} cycle_cfg;" in src


def test_newton_start_guesses_come_from_the_python_constants():
    """The C holds no model numbers: the Newton starts (impulse Mach, combustor exit
    temperature) are the Python's named constants, not literals copied into the template."""
    from eme_cosim.engine import flow
    from eme_cosim.engine.components import combustor
    src = compiled_cycle.c_source()
    assert f"#define MACH_IMPULSE_START {flow.MACH_IMPULSE_START!r}" in src
    assert f"#define TT_START_RISE_K_PER_FAR {combustor.TT_START_RISE_K_PER_FAR!r}" in src
    template = compiled_cycle.SOURCE.read_text()
    assert "v < MACH_IMPULSE_START ? v : MACH_IMPULSE_START" in template
    assert "st3.Tt + far * TT_START_RISE_K_PER_FAR" in template
    assert not re.search(r"\b0\.9\b|4\.0e4", template)


@needs_cc
def test_copies_and_pickles_keep_the_compiled_cycle(fresh_pair):
    """A Turbofan deep-copies and pickles (the batch steady grid copies a pristine engine);
    the copy has its own compiled evaluation and buffers and gives the same bits."""
    import copy
    import pickle

    c, p = fresh_pair
    op = c.steady_state(2.0, 0.29)
    assert p.steady_state(2.0, 0.29).unknowns == op.unknowns    # the same history
    args = (list(op.unknowns[:4]), 2.0, 0.29, op["n_HC"], op["n_LC"])
    for clone in (copy.deepcopy(c), pickle.loads(pickle.dumps(c))):
        assert clone.cycle == "c" and clone._compiled is not c._compiled
        assert clone._compiled.last is not c._compiled.last
        assert clone.last_cycle.key == c.last_cycle.key
        reference = copy.deepcopy(p)
        assert clone.steady_state(2.2, 0.3).unknowns == reference.steady_state(2.2, 0.3).unknowns
        assert _outcome(clone, args) == _outcome(reference, args)


@needs_cc
def test_inputs_ctypes_cannot_take_go_to_the_python_reference(pair):
    """numpy integers are no floats for ctypes: the Python reference evaluates them."""
    c, p = pair
    c.set_flight_condition(None)
    p.set_flight_condition(None)
    x = list(p.steady_state(2.0, 0.29).unknowns[:4])
    args = (x, np.int64(2), 0.29, 13000, np.int64(9000))
    assert _outcome(c, args) == _outcome(p, args)


@needs_cc
@pytest.mark.parametrize("w_f_end", [0.5, 1.0])
def test_match_leaving_the_maps_raises_the_python_error(fresh_pair, w_f_end):
    """A match converged off the maps is left by the C to the Python, which raises: the same
    exception, message, counters and state after it as with the Python backend."""
    outcome = []
    for eng in fresh_pair:
        w_hi, a_hi = eng.input_ranges()["W_f"][1], eng.input_ranges()["A_n"][1]
        sim = eng.transient(w_hi, a_hi)
        with pytest.raises(OutOfDomainError, match="map") as err:
            sim.step(w_f_end, a_hi, 1.0)
        outcome.append((str(err.value), sim.solver.evaluations, sim.solver.jacobians,
                        sim.matches, repr(sim.get_state())))
    assert outcome[0] == outcome[1]


def _unrepresentable_engines():
    """Engines the compiled cycle cannot take: two fuels, or an engine face not of dry air."""
    import copy
    from eme_cosim.engine import thermo
    from eme_cosim.engine.station import Station
    two_fuels = copy.copy(load_turbofan(cycle="python"))
    two_fuels.mixer = copy.copy(two_fuels.mixer)
    two_fuels.mixer.fuel = thermo.Fuel("other", 2.0, -1.0e6)
    wet_face = copy.copy(load_turbofan(cycle="python"))
    st2 = wet_face.st2_ref
    wet_face.st2_ref = Station(st2.W, st2.Tt, st2.Pt, st2.ht, thermo.mixture(0.01))
    return {"fuels": (two_fuels, "mixer fuel is Fuel('other'"),
            "face": (wet_face, "engine face (station 2) fuel-air ratio is 0.01")}


@needs_cc
@pytest.mark.parametrize("case", ["fuels", "face"])
def test_an_unrepresentable_engine_is_an_error_under_c_and_python_under_auto(case, caplog):
    engine, message = _unrepresentable_engines()[case]
    with pytest.raises(OutOfDomainError, match="compiled NCL cycle") as info:
        compiled_cycle.attach(engine, "c")
    assert message in str(info.value) and "expected" in str(info.value)
    with caplog.at_level(logging.DEBUG, logger="eme_cosim.engine.compiled_cycle"):
        assert compiled_cycle.attach(engine, "auto") is None
    assert any(message in r.getMessage() and "using the Python cycle" in r.getMessage()
               for r in caplog.records)


@needs_cc
def test_a_truncated_cached_cycle_library_is_rebuilt(monkeypatch, tmp_path):
    """A cut-off cached library does not load: it is built again once, not remembered as a
    failure that leaves ``cycle="c"`` failing and "auto" on Python for the process."""
    cache = tmp_path / "cache"
    monkeypatch.setenv(cbuild.CACHE_ENV, str(cache))
    compiled_cycle.clear_loaded()
    try:
        # built but not loaded here: truncating a library this process maps would kill it
        cbuild.cached_library("ncl_cycle", compiled_cycle.c_source(), cbuild.find_compiler(),
                              extra_flags=compiled_cycle.EXTRA_CFLAGS, libs=compiled_cycle.LIBS,
                              subdir=compiled_cycle.CACHE_SUBDIR, load=lambda path: None)
        (lib,) = (cache / compiled_cycle.CACHE_SUBDIR).glob("ncl_cycle_*.so")
        size = lib.stat().st_size
        with open(lib, "r+b") as fh:
            fh.truncate(100)
        compiled_cycle.clear_loaded()       # a new process
        assert load_turbofan().cycle == "c"
        assert lib.stat().st_size == size
    finally:
        compiled_cycle.clear_loaded()


def _meddle_data(engine):
    """Changes of a live engine's data, one of each kind the compiled cycle copies."""
    engine.burner.efficiency = 0.985                 # a component scalar
    engine.hpc.s_eff = engine.hpc.s_eff * 0.99       # a sized map scalar
    engine.fan.map.rline_stall = 2.05                # a map's own value
    engine.mixer.area_bypass_m2 = engine.mixer.area_bypass_m2 * 1.02


@needs_cc
def test_a_change_of_a_live_engines_data_reaches_the_compiled_cycle(fresh_pair):
    """The C holds a copy of the component data; a change on a live engine renews it
    (.watched), so the compiled engine equals the Python one on the changed data, bit for
    bit (before, it kept evaluating the data of the engine as built)."""
    c, p = fresh_pair
    before = c.steady_state(2.0, 0.29)
    for eng in fresh_pair:
        eng.steady_state(2.0, 0.29)       # a kept last evaluation, a warm start
        _meddle_data(eng)
    got, want = c.steady_state(2.0, 0.29), p.steady_state(2.0, 0.29)
    assert c.cycle == "c"
    assert [_bits(got[k]) for k in OUTPUTS] == [_bits(want[k]) for k in OUTPUTS]
    assert got["n_HC"] != before["n_HC"] and got["SM_fan"] != before["SM_fan"]
    # the kept evaluation of the same point is not reused across the change
    x = list(got.unknowns[:4])
    c.evaluate(x, 2.0, 0.29, got["n_HC"], got["n_LC"])
    c.burner.efficiency = 0.97
    p.burner.efficiency = 0.97
    assert _bits(c.last_outputs(x, 2.0, 0.29, got["n_HC"], got["n_LC"])) == \
        _bits(p.last_outputs(x, 2.0, 0.29, got["n_HC"], got["n_LC"]))
    _sim_equal(c, p, "path12", rows=2001)


def test_map_tables_cannot_be_changed_in_place():
    """A grid's axes and coefficients are tuples: an in-place change, which no watcher
    could see, is refused; replacing them is a counted change."""
    engine = load_turbofan(cycle="python")
    grid = engine.fan.map.grid
    with pytest.raises(TypeError):
        grid.x[0] = 0.0
    with pytest.raises(TypeError):
        grid._cell_tables[0][0] = grid._cell_tables[0][1]
    seen = engine._data_version.n
    grid.bounds = grid.bounds
    assert engine._data_version.n == seen + 1


@needs_cc
def test_a_change_of_the_live_transient_solvers_settings_reaches_the_compiled_match(
        fresh_pair, c_share):
    """The compiled match copies the solver's tolerance, iteration limit and step limits;
    changed on a live simulator mid-run, they are taken again: the run (20 s of path12,
    through its first jump) equals the pure-Python one with the same change, and the C
    still serves the matches. With the settings of the simulator as built the C made
    2349 residual evaluations against the Python's 2169."""
    def loosen(sim):
        sim.solver.tol = 1e-6
        sim.solver.max_step[0] = 0.2
        sim.solver.max_iter = 40

    c, p = fresh_pair
    got, want = _step_run(c, 2001, after_set=loosen), _step_run(p, 2001, after_set=loosen)
    assert got == want
    plain = _step_run(load_turbofan(cycle="python"), 2001)
    assert plain[1] != want[1]          # the change did change the run
    assert c_share["c"] >= 1900


def test_copies_count_their_own_changes():
    """A deep copy or pickle of an engine watches its own data, not the original's."""
    import copy
    import pickle
    engine = load_turbofan(cycle="python")
    for other in (copy.deepcopy(engine), pickle.loads(pickle.dumps(engine))):
        before = engine._data_version.n, other._data_version.n
        other.burner.efficiency = 0.97
        assert (engine._data_version.n, other._data_version.n) == (before[0], before[1] + 1)
        assert other.burner._data_version is other._data_version
