"""The compiled simulation backend (``native_sim.simulate(model, table, backend=...)``).

The reference is the Python backend (:mod:`eme_cosim.eme.integrate`: step-by-step RK4 on
floats, the one-state Horner variant and the closed-form linear variant), an independent
implementation of the same scheme; the compiled one runs the native FMU's generated C.
Every test uses its own cache folder (``EME_COSIM_CACHE``), shared within the session.
"""

import logging
import os
import pathlib
import re
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from eme_cosim import cbuild
from eme_cosim.data.paths import normalised_path, standard_path
from eme_cosim.data.table import Table
from eme_cosim.errors import InputDataError, NativeBackendError, OutOfDomainError
from eme_cosim.eme.model import EMEModel
from eme_cosim.eme.structure import Structure
from eme_cosim.fmu import native_build, native_sim

from tests.eme.conftest import nlc_an_model

REPO_ROOT = pathlib.Path(__file__).resolve().parents[2]
PRESETS = REPO_ROOT / "models" / "presets"
IDENTIFIED = REPO_ROOT / "models" / "identified"

#: Compiled vs Python backend, normalised outputs (round-off of two evaluation orders).
EQUAL_TOL = 1e-12

HAVE_CC = any(shutil.which(c) for c in (os.environ.get("CC") or "", "cc", "gcc") if c)
needs_cc = pytest.mark.skipif(not HAVE_CC, reason="no C compiler (cc/gcc) on PATH")


@pytest.fixture(scope="session")
def session_cache(tmp_path_factory):
    """One cache folder for the session, so each structure compiles once."""
    return tmp_path_factory.mktemp("eme_cosim_cache")


@pytest.fixture(autouse=True)
def isolated_cache(session_cache, monkeypatch):
    """Keep the tests out of the user's cache; forget loaded libraries around each test."""
    monkeypatch.setenv(native_sim.CACHE_ENV, str(session_cache))
    native_sim.clear_loaded()
    yield session_cache
    native_sim.clear_loaded()


def one_state_model():
    """alpha = n_HC with one state and one input: the general float RK4 of the Python
    backend (neither the linear nor the one-state fast path). Stable: W_fe rises with n_HC
    and b > 0."""
    s = Structure(["n_HC"], ["W_f"], ["n_HC", "EPR"], ["n_HC"])
    em = {"W_f": dict(zip(s.em_coefficient_names("W_f", 2), [-0.05, 1.0, 0.1])),
          "EPR": dict(zip(s.em_coefficient_names("EPR", 2), [0.2, 0.6, 0.05]))}
    dynamic = {"k_b11": 0.5, "k_b12": 2.0, "k_d11": 0.02, "k_d12": 0.1}
    return EMEModel(["n_HC"], ["W_f"], ["n_HC", "EPR"], ["n_HC"], 2, em, dynamic,
                    domain={"n_HC": (0.0, 1.0)}, name="one_state")


MODELS = {
    "paper_nhc_an": lambda: EMEModel.load(PRESETS / "paper_nhc_an.json"),
    "paper_wf_an": lambda: EMEModel.load(PRESETS / "paper_wf_an.json"),
    "ncl_nhc_an": lambda: EMEModel.load(IDENTIFIED / "ncl_nhc_an.json"),
    "ncl_wf_an": lambda: EMEModel.load(IDENTIFIED / "ncl_wf_an.json"),
    "synthetic_nlc_an": nlc_an_model,
    "one_state": one_state_model,
}


def path_table(model, name, dt_s=0.01):
    """A standard path in *model*'s input units (physical when it has a scaling)."""
    if model.scaling is not None:
        return standard_path(name, dt_s=dt_s)
    time_s, wf, an = normalised_path(name, dt_s=dt_s)
    columns = {"W_f": wf, "A_n": an}
    return Table(time=time_s, **{u: columns[u] for u in model.inputs})


def normalised(model, result):
    """Outputs of a simulate result in normalised units, ``(N, r)``."""
    return np.column_stack([model.to_norm(o, result[o]) for o in model.outputs])


# ------------------------------------------------------------------------------ equality
@needs_cc
@pytest.mark.parametrize("path", ["path12", "path3"])
@pytest.mark.parametrize("name", sorted(MODELS))
def test_native_equals_python(name, path):
    model = MODELS[name]()
    table = path_table(model, path)
    python = model.simulate(table)
    native = native_sim.simulate(model, table, backend="native")
    assert list(native) == list(python)
    assert np.array_equal(native["time"], python["time"])
    for u in model.inputs:
        assert np.array_equal(native[u], python[u])
    diff = np.max(np.abs(normalised(model, native) - normalised(model, python)))
    assert diff <= EQUAL_TOL, f"{name} on {path}: compiled vs Python differ by {diff:.3g}"


@needs_cc
@pytest.mark.parametrize("name", ["paper_nhc_an", "paper_wf_an", "one_state"])
def test_native_equals_python_with_sub_steps(name):
    """Rows of 0.05 s with dt_max 0.0125 s: four RK4 sub-steps per row."""
    model = MODELS[name]()
    table = path_table(model, "path12", dt_s=0.05)
    python = model.simulate(table, dt_max_s=0.0125)
    native = native_sim.simulate(model, table, dt_max_s=0.0125, backend="native")
    one_step = native_sim.simulate(model, table, dt_max_s=0.05, backend="native")
    diff = np.max(np.abs(normalised(model, native) - normalised(model, python)))
    assert diff <= EQUAL_TOL
    # the sub-steps are really taken: one RK4 step per row gives another answer
    assert np.max(np.abs(normalised(model, one_step) - normalised(model, native))) > 1e-8


@needs_cc
def test_auto_uses_the_compiled_backend(caplog):
    model = MODELS["paper_nhc_an"]()
    table = path_table(model, "path1")
    with caplog.at_level(logging.DEBUG, logger="eme_cosim"):
        auto = native_sim.simulate(model, table)
    assert not [r for r in caplog.records if "using the Python backend" in r.getMessage()]
    assert len(native_sim._LOADED) == 1
    native = native_sim.simulate(model, table, backend="native")
    for o in model.outputs:
        assert np.array_equal(auto[o], native[o])


# ------------------------------------------------------------------------------ checks
def _unstable_wf_model():
    """paper_wf_an with both diagonal entries of A at +50 1/s: diverges on any move."""
    base = MODELS["paper_wf_an"]()
    dynamic = dict(base.dynamic_coefficients, k_a13=50.0, k_a43=50.0)
    return EMEModel(base.states, base.inputs, base.outputs, base.alpha, base.em_order,
                    base.em_coefficients, dynamic, base.domain, name="unstable_wf")


def _unstable_one_state_model():
    """:func:`one_state_model` with b < 0: n_HC runs away (finite-time blow-up)."""
    base = one_state_model()
    dynamic = dict(base.dynamic_coefficients, k_b11=0.0, k_b12=-50.0)
    return EMEModel(base.states, base.inputs, base.outputs, base.alpha, base.em_order,
                    base.em_coefficients, dynamic, base.domain, name="unstable_one_state")


def _divergence_time(message):
    match = re.search(r"diverged at row [0-9]+ \(t=([0-9.e+-]+) s\)", message)
    assert match, message
    return float(match.group(1))


@needs_cc
@pytest.mark.parametrize("make, exact", [(_unstable_one_state_model, True),
                                         (_unstable_wf_model, False)],
                         ids=["one_state", "wf_an"])
def test_divergence_is_the_same_error(make, exact):
    """The same OutOfDomainError (the model is unstable: allowed explicitly). Step-by-step
    RK4 on both sides leaves the divergence band at the same row; the Python backend's
    closed-form linear path (alpha = inputs only) forms other intermediate values, so it may
    do so a few rows apart."""
    model = make()
    table = path_table(model, "path1")
    messages = []
    for backend in ("python", "native"):
        with pytest.raises(OutOfDomainError, match="the model diverged") as info:
            native_sim.simulate(model, table, backend=backend, allow_unstable=True)
        messages.append(str(info.value))
    if exact:
        assert messages[0] == messages[1]
    else:
        times = [_divergence_time(m) for m in messages]
        assert abs(times[0] - times[1]) <= 0.5, messages
        assert re.sub(r"t=\S+", "", messages[0]) == re.sub(r"t=\S+", "", messages[1])


@needs_cc
def test_domain_policy_is_the_same(caplog):
    """5 % outside the domain: one identical warning; 20 % outside: the same error (the
    input rule refuses the row before anything is integrated)."""
    time_s = np.arange(0.0, 3.0, 0.01)
    slightly = Table(time=time_s, W_f=np.where(time_s < 1.0, 0.5, 1.05), A_n=0.5 + 0 * time_s)
    far = Table(time=time_s, W_f=np.where(time_s < 1.0, 0.5, 1.2), A_n=0.5 + 0 * time_s)
    warnings, errors = [], []
    for backend in ("python", "native"):
        model = MODELS["paper_wf_an"]()  # fresh: the warning is given once per model
        caplog.clear()
        with caplog.at_level(logging.WARNING, logger="eme_cosim.eme.model"):
            native_sim.simulate(model, slightly, backend=backend)
        warnings.append([r.getMessage() for r in caplog.records])
        with pytest.raises(OutOfDomainError) as info:
            native_sim.simulate(model, far, backend=backend)
        errors.append(str(info.value))
    assert len(warnings[0]) == 1 and "outside the identified domain" in warnings[0][0]
    assert warnings[0] == warnings[1]
    assert errors[0] == errors[1] and "outside the allowed range" in errors[0]


def test_bad_backend_name():
    model = MODELS["paper_wf_an"]()
    with pytest.raises(InputDataError, match=r"backend is 'C'; expected one of 'auto'"):
        native_sim.simulate(model, path_table(model, "path1"), backend="C")


# ------------------------------------------------------------------------------ fallback
def test_without_a_compiler_auto_falls_back_and_native_fails(tmp_path, monkeypatch, caplog):
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))        # no cc, no gcc
    model = MODELS["paper_nhc_an"]()
    table = path_table(model, "path1")
    with caplog.at_level(logging.DEBUG, logger="eme_cosim.fmu.native_sim"):
        auto = native_sim.simulate(model, table)
    why = [r.getMessage() for r in caplog.records if r.levelno == logging.DEBUG]
    assert any("no C compiler found" in m and "using the Python backend" in m for m in why)
    python = model.simulate(table)
    for o in model.outputs:
        assert np.array_equal(auto[o], python[o])
    with pytest.raises(NativeBackendError, match="no C compiler found"):
        native_sim.simulate(model, table, backend="native")
    assert issubclass(NativeBackendError, native_build.FMUBuildError)


def test_compiler_failure_names_the_compiler_output(tmp_path, monkeypatch, caplog):
    fake = tmp_path / "broken-cc"
    fake.write_text("#!/bin/sh\necho 'broken-cc: internal error 42' >&2\nexit 3\n")
    fake.chmod(0o755)
    monkeypatch.setenv("CC", str(fake))
    monkeypatch.setenv(native_sim.CACHE_ENV, str(tmp_path / "cache"))
    model = MODELS["paper_wf_an"]()
    table = path_table(model, "path1")
    with pytest.raises(NativeBackendError, match="exit status 3") as info:
        native_sim.simulate(model, table, backend="native")
    assert "broken-cc: internal error 42" in str(info.value)
    assert not list((tmp_path / "cache").rglob("*.so"))      # nothing half-written left
    assert not list((tmp_path / "cache").rglob("*.part"))
    with caplog.at_level(logging.DEBUG, logger="eme_cosim.fmu.native_sim"):
        auto = native_sim.simulate(model, table)                          # falls back
    assert any("internal error 42" in r.getMessage() for r in caplog.records)
    python = model.simulate(table)
    for o in model.outputs:
        assert np.array_equal(auto[o], python[o])


# ------------------------------------------------------------------------------ cache
@needs_cc
def test_cache_is_reused_across_processes_and_models(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    monkeypatch.setenv(native_sim.CACHE_ENV, str(cache))
    preset = MODELS["paper_nhc_an"]()
    first = native_sim.simulator_for(preset)
    assert first.compiled
    libraries = list((cache / native_sim.CACHE_SUBDIR).glob("eme_batch_*.so"))
    assert libraries == [first.path]

    # a new process (simulated by forgetting what is loaded) must not compile again
    native_sim.clear_loaded()

    def no_compiler(*args, **kwargs):
        raise AssertionError("the cached library was compiled again")

    monkeypatch.setattr(cbuild, "run_compiler", no_compiler)   # the one compile step
    again = native_sim.simulator_for(preset)
    assert not again.compiled and again.path == first.path
    # another model of the same structure (other coefficients, physical scaling) shares it
    identified = MODELS["ncl_nhc_an"]()
    assert native_sim.simulator_for(identified) is again
    table = path_table(identified, "path12")
    native = native_sim.simulate(identified, table, backend="native")
    diff = np.max(np.abs(normalised(identified, native)
                         - normalised(identified, identified.simulate(table))))
    assert diff <= EQUAL_TOL
    # a different structure needs its own library: with the compiler gone, that fails
    with pytest.raises(AssertionError, match="compiled again"):
        native_sim.simulator_for(MODELS["paper_wf_an"]())


def test_cache_folder_defaults(monkeypatch, tmp_path):
    monkeypatch.delenv(native_sim.CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert native_sim.cache_dir() == tmp_path / "xdg" / "eme-cosim"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert native_sim.cache_dir() == tmp_path / "home" / ".cache" / "eme-cosim"


@needs_cc
def test_concurrent_processes_share_one_cache(tmp_path):
    """Two processes compiling into an empty cache at once both succeed (atomic rename)."""
    cache = tmp_path / "cache"
    script = textwrap.dedent(f"""
        import sys
        import numpy as np
        from eme_cosim.data.paths import normalised_path
        from eme_cosim.data.table import Table
        from eme_cosim.eme.model import EMEModel
        from eme_cosim.fmu import native_sim
        model = EMEModel.load({str(PRESETS / "paper_nhc_an.json")!r})
        t, wf, an = normalised_path("path12")
        out = native_sim.simulate(model, Table(time=t, W_f=wf, A_n=an), backend="native")
        np.save(sys.argv[1], np.column_stack([out[o] for o in model.outputs]))
    """)
    env = dict(os.environ, **{native_sim.CACHE_ENV: str(cache)})
    procs = [subprocess.Popen([sys.executable, "-c", script, str(tmp_path / f"r{k}.npy")],
                              cwd=REPO_ROOT, env=env, stderr=subprocess.PIPE, text=True)
             for k in range(2)]
    for proc in procs:
        _, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, err
    r0, r1 = np.load(tmp_path / "r0.npy"), np.load(tmp_path / "r1.npy")
    assert np.array_equal(r0, r1)
    assert len(list((cache / native_sim.CACHE_SUBDIR).glob("eme_batch_*.so"))) == 1
    assert not list(cache.rglob("*.part"))


# ------------------------------------------------------------------------------ library
@needs_cc
@pytest.mark.skipif(not shutil.which("nm"), reason="nm (binutils) not available")
def test_library_exports_only_the_batch_entry_points():
    simulator = native_sim.simulator_for(MODELS["paper_nhc_an"]())
    listing = subprocess.run(["nm", "-D", "--defined-only", str(simulator.path)],
                             capture_output=True, text=True, check=True).stdout
    exported = {line.split()[-1] for line in listing.splitlines() if line.strip()}
    assert exported == {"eme_batch_info", "eme_simulate_path"}


@needs_cc
def test_mismatched_library_is_refused(tmp_path):
    """A library of another structure under the cached name is not used blindly."""
    wf = native_sim.simulator_for(MODELS["paper_wf_an"]())
    one = native_sim.simulator_for(one_state_model())
    with pytest.raises(NativeBackendError, match="expected ABI 1"):
        native_sim.CompiledSimulator(wf.path, one.slot_names, one.sizes, compiled=False)


# ------------------------------------------------------------------------------ CLI
@needs_cc
def test_cli_backend_option(tmp_path):
    from eme_cosim.cli import main
    from eme_cosim.data.table import read_table, write_table

    model_path = IDENTIFIED / "ncl_nhc_an.json"
    inp = tmp_path / "path3.csv"
    write_table(inp, standard_path("path3"))
    results = {}
    for backend in ("python", "native", "auto"):
        out = tmp_path / f"{backend}.csv"
        assert main(["simulate", "--model", str(model_path), "--input", str(inp), "--out",
                     str(out), "--backend", backend]) == 0
        results[backend] = read_table(out)
    model = EMEModel.load(model_path)
    for backend in ("native", "auto"):
        diff = np.max(np.abs(normalised(model, results[backend])
                             - normalised(model, results["python"])))
        assert diff <= EQUAL_TOL
