"""The FMU conformance table (issue 14; docs/fmu.md "FMU error policy"), for every FMU kind.

The same importer mistakes and edge cases run against the Python EME FMU, the native C EME
FMU (both of the same synthetic model), the envelope family's FMU (flight condition as
inputs) and the NCL FMU, each case in its own process
(``conformance_child.py``), so a crash or a hang fails its test instead of taking pytest
down. Every case asserts the documented status (fmi2Error = 3 for anything refused), the
message naming the problem, and that the process survived to report. Debug logging is off:
the errors reach the importer regardless.
"""

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

CHILD = pathlib.Path(__file__).with_name("conformance_child.py")
CASE_TIMEOUT_S = 180  # "never hangs": one case must finish well within this
OK, ERROR = 0, 3
KINDS = ("python_eme", "native_eme", "family", pytest.param("ncl", marks=pytest.mark.slow))
#: The family FMU's model (``family_fmu_session``).
FAMILY = pathlib.Path(__file__).resolve().parents[2] / "models" / "envelope" / "ncl_nhc_an_family.json"


@pytest.fixture(scope="session")
def native_conformance_fmu(fmu_dir, synthetic_model_path):
    """The native FMU of the synthetic model (the same model as ``synthetic_fmu``)."""
    from eme_cosim.fmu.native_build import build_native_fmu
    return build_native_fmu(synthetic_model_path, fmu_dir / "conformance_native.fmu")


@pytest.fixture(params=KINDS)
def fmu(request):
    """``(kind, path)`` of each FMU kind."""
    kind = request.param
    fixture = {"python_eme": "synthetic_fmu", "native_eme": "native_conformance_fmu",
               "family": "family_fmu_session", "ncl": "ncl_fmu"}[kind]
    return kind, request.getfixturevalue(fixture).path


def run_case(fmu_path, case, tmp_path):
    out = tmp_path / f"{case}.json"
    proc = subprocess.run([sys.executable, str(CHILD), str(fmu_path), case, str(out)],
                          capture_output=True, text=True, timeout=CASE_TIMEOUT_S)
    # the host survived: exit status 0 (a segfault is -11, an abort -6)
    assert proc.returncode == 0, (proc.returncode, proc.stdout[-2000:], proc.stderr[-3000:])
    return json.loads(out.read_text())


def statuses(result, label=None):
    return [status for name, status in result["calls"] if label is None or name == label]


def said(result, *words):
    """One message holds every word (the problem, named)."""
    return any(all(w in m for w in words) for m in result["messages"]), result["messages"]


# ----------------------------------------------------------------- bad value references
def test_unknown_value_reference_get(fmu, tmp_path):
    r = run_case(fmu[1], "get_unknown_vr", tmp_path)
    assert statuses(r, "getReal") == [ERROR, ERROR, OK], r
    assert said(r, "unknown value reference 9999")[0], r
    assert r["finite_after"]


def test_unknown_value_reference_set(fmu, tmp_path):
    r = run_case(fmu[1], "set_unknown_vr", tmp_path)
    assert statuses(r, "setReal") == [ERROR, ERROR], r
    assert said(r, "unknown value reference 9999")[0], r
    assert said(r, "not allowed in error state")[0], r   # the instance is in error now
    assert r["alive"]


def test_set_output(fmu, tmp_path):
    r = run_case(fmu[1], "set_output", tmp_path)
    assert statuses(r, "setReal") == [ERROR], r
    assert said(r, r["variable"], "cannot be set")[0], r
    assert r["alive"]


def test_set_constant(fmu, tmp_path):
    r = run_case(fmu[1], "set_constant", tmp_path)
    assert statuses(r, "setReal") == [ERROR], r
    assert said(r, r["variable"], "cannot be set")[0], r


def test_other_variable_types(fmu, tmp_path):
    r = run_case(fmu[1], "other_types", tmp_path)
    assert statuses(r)[-5:] == [ERROR, ERROR, ERROR, ERROR, OK], r
    assert said(r, "fmi2GetBoolean", "Real variables only")[0], r
    assert said(r, "fmi2GetInteger", "Real variables only")[0], r
    assert r["alive"]


# ----------------------------------------------------------------- states, instantiation
def test_deserialize_junk(fmu, tmp_path):
    r = run_case(fmu[1], "deserialize_junk", tmp_path)
    assert statuses(r, "deSerializeFMUstate") == [ERROR], r
    assert said(r, "fmi2DeSerializeFMUstate")[0], r
    assert r["alive"]


def test_wrong_guid(fmu, tmp_path):
    r = run_case(fmu[1], "wrong_guid", tmp_path)
    assert r["refused"], r
    assert said(r, "GUID", "{00000000-0000-0000-0000-000000000001}")[0], r


def test_model_exchange(fmu, tmp_path):
    r = run_case(fmu[1], "model_exchange", tmp_path)
    assert r["refused"], r
    assert said(r, "Co-Simulation only")[0], r


def test_resource_location_missing(fmu, tmp_path):
    kind, path = fmu
    r = run_case(path, "resource_missing", tmp_path)
    if kind == "native_eme":
        assert not r["refused"], r     # the model is compiled in; resources are documentation
    else:
        assert r["refused"], r
        assert said(r, "resource location", "file:///nonexistent/eme-cosim/resources")[0], r


def test_resource_location_non_ascii(fmu, tmp_path):
    r = run_case(fmu[1], "resource_non_ascii", tmp_path)
    assert "J%C3%BCrgen%20%C3%A4%20" in r["location"], r   # what the importer passes
    assert statuses(r) and set(statuses(r)) == {OK}, r
    assert r["finite"]


# ----------------------------------------------------------------- steps
@pytest.mark.parametrize("case, words", [
    ("step_huge", ("1e+300", "needs more than")),
    ("step_negative", ("communicationStepSize is -1",)),
    ("step_zero", ("communicationStepSize is 0",)),
    ("step_nan", ("communicationStepSize is nan",)),
    ("step_inf", ("communicationStepSize is inf",)),
])
def test_bad_step_size(fmu, tmp_path, case, words):
    r = run_case(fmu[1], case, tmp_path)
    assert statuses(r, "doStep") == [ERROR], r
    assert said(r, *words)[0], r
    assert r["alive"]


def test_bad_input_sample(fmu, tmp_path):
    """A rejected input: fmi2Error with the message, the state unchanged, Terminated false,
    LastSuccessfulTime at the start of the rejected step; fmi2SetFMUstate continues."""
    r = run_case(fmu[1], "bad_input_step", tmp_path)
    assert statuses(r, "doStep") == [OK, ERROR, OK], r
    assert statuses(r, "setFMUstate") == [OK], r
    assert said(r, "nan", "not finite")[0], r
    assert r["terminated"] is False
    assert r["last_successful_time"] == 0.01
    assert r["outputs_unchanged"]
    assert r["time_after_restore"] == 0.02


def test_last_successful_time(fmu, tmp_path):
    r = run_case(fmu[1], "last_successful_time", tmp_path)
    assert r["initial"] == 0.0 and r["after_step"] == 0.01, r
    assert r["terminated"] is False


def test_life_cycle_out_of_order(fmu, tmp_path):
    r = run_case(fmu[1], "step_before_init", tmp_path)
    assert statuses(r) == [ERROR, ERROR, OK, OK, OK, OK], r
    assert said(r, "fmi2DoStep", "not allowed in instantiated")[0], r


def test_fmpy_simulate_with_a_bad_sample_fails_loudly(fmu, tmp_path):
    """Never a silently short result: fmpy.simulate_fmu raises, and the reason is printed."""
    r = run_case(fmu[1], "fmpy_simulate_bad_sample", tmp_path)
    assert r["rows"] is None and r["error"] is not None, r
    assert "fmi2DoStep failed with status 3" in r["error"], r
    assert said(r, "nan", "not finite")[0], r


# ----------------------------------------------------------------- parameters
def test_fixed_parameter_after_initialisation(fmu, tmp_path):
    r = run_case(fmu[1], "dt_max_after_init", tmp_path)
    assert statuses(r, "setReal") == [ERROR], r
    assert said(r, "dt_max", "fixed")[0], r
    assert r["unchanged"]


@pytest.mark.parametrize("case", ["dt_max_zero", "dt_max_nan"])
def test_bad_dt_max(fmu, tmp_path, case):
    r = run_case(fmu[1], case, tmp_path)
    assert statuses(r, "setReal") == [ERROR], r
    assert said(r, "dt_max", "rejected", "expected a finite")[0], r
    assert r["dt_max"] == 0.01                  # the default is kept


def test_tiny_dt_max_does_not_hang(fmu, tmp_path):
    r = run_case(fmu[1], "dt_max_tiny", tmp_path)
    assert statuses(r, "setReal") == [OK] and statuses(r, "doStep") == [ERROR], r
    assert said(r, "needs more than", "dt_max = 1e-300")[0], r


def test_coefficient_set_to_inf(fmu, tmp_path):
    kind, path = fmu
    if kind in ("ncl", "family"):
        pytest.skip(f"the {kind} FMU has no tunable coefficients")
    r = run_case(path, "coefficient_inf", tmp_path)
    assert statuses(r, "setReal") == [ERROR], r
    assert said(r, r["variable"], "inf")[0], r
    assert r["unchanged"]


# ----------------------------------------------------------------- values over the run
def test_initialisation_mode_outputs_follow_the_inputs(fmu, tmp_path):
    """Outputs read in initialization mode are the steady state of the inputs set there:
    equal to those after fmi2ExitInitializationMode, which stay put while the inputs are
    held, and not those of the start values."""
    r = run_case(fmu[1], "init_mode_outputs", tmp_path)
    assert set(statuses(r)) == {OK}, r
    names = r["outputs"]
    at_start, in_init = np.array(r["at_start"]), np.array(r["in_init"])
    after_exit, after_steps = np.array(r["after_exit"]), np.array(r["after_steps"])
    spool = names.index("n_HC")
    assert in_init[spool] > at_start[spool] * 1.001, (at_start[spool], in_init[spool])
    np.testing.assert_allclose(in_init, after_exit, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(after_steps, after_exit, rtol=1e-9, atol=1e-9)


def test_reset_then_rerun(fmu, tmp_path):
    r = run_case(fmu[1], "reset_rerun", tmp_path)
    assert statuses(r, "reset") == [OK], r
    assert r["equal"] and r["rows"] == 30


def test_two_instances(fmu, tmp_path):
    r = run_case(fmu[1], "two_instances", tmp_path)
    assert set(statuses(r)) == {OK}, r
    assert r["equal"]


def test_input_min_max_are_the_accepted_range(fmu, tmp_path):
    """modelDescription min/max of every input are exactly where the FMU's input range
    starts refusing (the NCL's solver may still fail inside, far from its operating range:
    that is another message). The NCL's fuel-flow range scales with the flight condition, so
    it declares the widest range over the envelope; at the default condition (SLS) it
    refuses, by the same rule, what lies outside the engine's limits there
    (``engine.turbofan.input_limits_at``). The family FMU's likewise
    (``fmu.interface.flight_input_limits``: before, it declared no min/max for W_f, A_n)."""
    from eme_cosim.engine.turbofan import input_limits_at

    kind, path = fmu
    r = run_case(path, "input_limits", tmp_path)
    # the family FMU's flight inputs: their own refusals are tests/fmu/test_flight_fmu.py's
    tried = [t for t in r["tried"] if t["input"] in ("W_f", "A_n")]
    assert len(tried) == 8, r
    here = input_limits_at() if kind == "ncl" else {}
    if kind == "family":    # likewise the family's: its corrected range, at SLS as it is
        from eme_cosim.eme.family import EMEFamily
        from eme_cosim.fmu.interface import eme_input_limits
        here = eme_input_limits(EMEFamily.load(FAMILY).template)
    for k, t in enumerate(tried):
        outside = k % 4 >= 2
        if t["input"] in here:     # declared range is wider: the condition's range decides
            low, high = here[t["input"]]
            outside = outside or not low <= t["value"] <= high
        assert t["range_refused"] == outside, t
        if outside:
            assert t["status"] == ERROR, t
        elif kind != "ncl":
            assert t["status"] == OK, t
    assert statuses(r, "setFMUstate") == [OK] * len(r["tried"]), r


def test_host_python_without_numpy(fmu, tmp_path):
    """A pythonfmu FMU in a Python lacking numpy: fmi2Instantiate fails cleanly with a
    message naming the package (the native FMU needs no Python at all)."""
    kind, path = fmu
    r = run_case(path, "missing_package", tmp_path)
    if kind == "native_eme":
        assert not r["refused"], r
        return
    assert r["refused"], r
    assert said(r, "needs the Python package 'numpy'")[0], r


def test_host_python_without_scipy_runs_every_fmu(fmu, tmp_path):
    """No FMU needs scipy: the NCL FMU was refused in a Python without it (its map slopes
    came from scipy's PchipInterpolator); it now instantiates there like the others."""
    kind, path = fmu
    r = run_case(path, "without_scipy", tmp_path)
    assert not r["refused"], r


# ----------------------------------------------------------------- debug logging
def test_debug_logging_categories_are_checked(fmu, tmp_path):
    """fmi2SetDebugLogging accepts exactly the modelDescription's LogCategories (the one
    check in fmi2_guard.h, for the native FMU and the guard layer of the Python FMUs alike):
    an unknown category is fmi2Error with a message naming it and every allowed one, and the
    instance goes on (the phase is unchanged)."""
    r = run_case(fmu[1], "debug_categories", tmp_path)
    assert statuses(r, "setDebugLogging") == [OK, ERROR, OK], r
    assert said(r, "fmi2SetDebugLogging", "unknown log category 'logBogus'",
                "expected one of " + ", ".join(r["declared"]))[0], r
    assert statuses(r, "doStep") == [OK], r


# ----------------------------------------------------------------- a plain C host
HOST_SOURCE = pathlib.Path(__file__).with_name("c_driver") / "python_host.c"
HOST_RUNS = 5  # pythonfmu 0.7 without the guard layer aborted every one of them at exit


THREAD_HOST_SOURCE = HOST_SOURCE.with_name("thread_host.c")
THREAD_ROUNDS = 4  # rounds of two threads in one process; the first one loads pythonfmu


def compile_host(tmp_path_factory, source, *flags):
    """*source* compiled into a C host, with the shared libpython it needs preloaded:
    ``(host, libpython)``; skips without a shared libpython or a C compiler."""
    import shutil
    import sysconfig

    from eme_cosim.fmu.native_build import fmi_header_dir

    libpython = pathlib.Path(sysconfig.get_config_var("LIBDIR") or "",
                             sysconfig.get_config_var("INSTSONAME") or "")
    cc = shutil.which("cc") or shutil.which("gcc")
    if not libpython.is_file() or cc is None:
        pytest.skip(f"needs a shared libpython ({libpython}) and a C compiler")
    out = tmp_path_factory.mktemp("host") / source.stem
    subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Werror", f"-I{fmi_header_dir()}",
                    str(source), *flags, "-o", str(out)], check=True, capture_output=True)
    return out, libpython


@pytest.fixture(scope="session")
def python_host(tmp_path_factory):
    """The C host ``c_driver/python_host.c``, compiled."""
    return compile_host(tmp_path_factory, HOST_SOURCE)


@pytest.fixture(scope="session")
def thread_host(tmp_path_factory):
    """The two-thread C host ``c_driver/thread_host.c``, compiled (``-rdynamic``: its own
    ``dlopen`` counts and delays the guard layer's load of pythonfmu's library)."""
    return compile_host(tmp_path_factory, THREAD_HOST_SOURCE, "-rdynamic", "-pthread", "-ldl")


def extracted_guarded_library(built, folder):
    """*built* (a BuildResult) extracted into *folder*: the guard layer's library."""
    import zipfile

    with zipfile.ZipFile(built.path) as zf:
        zf.extractall(folder)
    return folder / "binaries" / "linux64" / f"{built.interface.model_identifier}.so"


def host_environment(libpython):
    """The environment of a C host of a pythonfmu FMU: libpython preloaded, numpy's
    site-packages on PYTHONPATH."""
    import os

    import numpy

    return dict(os.environ, LD_PRELOAD=str(libpython),
                PYTHONPATH=str(pathlib.Path(numpy.__file__).resolve().parents[1]))


@pytest.mark.parametrize("kind", ["python_eme", "ncl"])
def test_c_host_with_libpython_exits_cleanly(python_host, kind, request, tmp_path):
    """A C host that returns from main after fmi2FreeInstance exits with status 0, every
    time (the guard layer releases pythonfmu's interpreter holder before its exit-time
    destructor would read freed memory). The NCL FMU crashed in about 6 of 10 runs, in
    scipy's clean-up during Py_Finalize (docs/pythonfmu_defects.md, item 7); its engine
    now needs no scipy (numpy PCHIP slopes), and exits cleanly too."""
    host, libpython = python_host
    built = request.getfixturevalue({"python_eme": "synthetic_fmu", "ncl": "ncl_fmu"}[kind])
    library = extracted_guarded_library(built, tmp_path)
    env = host_environment(libpython)
    for _ in range(HOST_RUNS):
        proc = subprocess.run([str(host), str(library), built.guid,
                               (tmp_path / "resources").as_uri()],
                              capture_output=True, text=True, timeout=CASE_TIMEOUT_S, env=env)
        assert proc.returncode == 0, (proc.returncode, proc.stdout, proc.stderr[-2000:])
        assert "host done ok" in proc.stdout


@pytest.mark.parametrize("kind", ["python_eme", pytest.param("ncl", marks=pytest.mark.slow)])
def test_two_threads_instantiating_at_once_load_pythonfmu_once(thread_host, kind, request,
                                                               tmp_path):
    """Two threads of a C host, released by one barrier, instantiate the same pythonfmu FMU
    at the same moment, then run and free their instances, four rounds per process: the
    guard layer loads pythonfmu's library once (its one-time load was an unguarded check of
    a global: with the load held 0.1 s both threads loaded it, registered the exit handler
    twice and wrote the shared function table at once, "loads 2"), and every call of both
    threads returns OK."""
    host, libpython = thread_host
    built = request.getfixturevalue({"python_eme": "synthetic_fmu", "ncl": "ncl_fmu"}[kind])
    library = extracted_guarded_library(built, tmp_path)
    proc = subprocess.run([str(host), str(library), built.guid,
                           (tmp_path / "resources").as_uri(), str(THREAD_ROUNDS)],
                          capture_output=True, text=True, timeout=CASE_TIMEOUT_S,
                          env=host_environment(libpython))
    assert "loads 1\n" in proc.stdout, (proc.stdout, proc.stderr[-2000:])
    assert "threads done ok" in proc.stdout, (proc.stdout, proc.stderr[-2000:])
    assert proc.returncode == 0, (proc.returncode, proc.stdout, proc.stderr[-2000:])
