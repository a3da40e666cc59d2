"""Tests of the native C EME FMU (issue 5): build, compliance, equality, bad inputs, C driver.

Every FMU is built once per session into a temporary folder. The references are independent
implementations: :meth:`EMEModel.simulate` (in-process Python), the pythonfmu EME FMU (same
interface, run through fmpy) and libcosimpy (a second importer). The C driver
(``tests/fmu/c_driver/driver.c``) loads the shared library with dlopen, without Python.
"""

import json
import pathlib
import shutil
import subprocess
import sys
import textwrap
import zipfile

import numpy as np
import pytest

from eme_cosim.cosim.runner import FmuRunner, StepRejected
from eme_cosim.data.paths import normalised_path, standard_path
from eme_cosim.data.table import Table
from eme_cosim.eme.model import EMEModel
from eme_cosim.eme.model_file import model_from_dict

from synthetic import write_synthetic_model

HERE = pathlib.Path(__file__).resolve().parent
REPO_ROOT = HERE.parents[1]
PRESETS = REPO_ROOT / "models" / "presets"
PRESET_NAMES = ("paper_nhc_an", "paper_wf_an")
DRIVER_SOURCE = HERE / "c_driver" / "driver.c"

#: Native vs Python (FMU or in-process) on the normalised outputs (issue 5: 1e-10).
EQUAL_TOL = 1e-10
#: Physical outputs: the same, relative to each output's normalisation span.
EQUAL_TOL_PHYS_REL = 1e-10
#: libcosim vs fmpy: the communication step is rounded to whole nanoseconds by libcosim.
IMPORTER_TOL = 1e-12
STEP_S = 0.01
LIBCOSIM_STEPS = 3000


# ------------------------------------------------------------------------------ fixtures
@pytest.fixture(scope="session")
def native_dir(tmp_path_factory):
    """A session folder for the native FMUs."""
    return tmp_path_factory.mktemp("native_fmus")


@pytest.fixture(scope="session")
def native_presets(native_dir):
    """``{preset name: NativeBuildResult}`` of the paper presets (normalised interface)."""
    from eme_cosim.fmu.native_build import build_native_fmu
    return {name: build_native_fmu(PRESETS / f"{name}.json", native_dir / f"{name}.fmu")
            for name in PRESET_NAMES}


@pytest.fixture(scope="session")
def synthetic_wf_path(native_dir):
    """A scaled synthetic model with alpha = (W_f, A_n): physical interface, stays in its
    domain on path12 and path3."""
    return write_synthetic_model(native_dir / "synthetic_wf.json", alpha=("W_f", "A_n"),
                                 name="synthetic_wf")


@pytest.fixture(scope="session")
def native_synthetic(native_dir, synthetic_model_path):
    """Native FMU of the scaled synthetic model with alpha = (n_HC, A_n)."""
    from eme_cosim.fmu.native_build import build_native_fmu
    return build_native_fmu(synthetic_model_path, native_dir / "synthetic.fmu")


@pytest.fixture(scope="session")
def native_synthetic_wf(native_dir, synthetic_wf_path):
    """Native FMU of the synthetic alpha = (W_f, A_n) model."""
    from eme_cosim.fmu.native_build import build_native_fmu
    return build_native_fmu(synthetic_wf_path, native_dir / "synthetic_wf.fmu")


@pytest.fixture(scope="session")
def python_synthetic_wf(native_dir, synthetic_wf_path):
    """pythonfmu EME FMU of the synthetic alpha = (W_f, A_n) model."""
    from eme_cosim.fmu.pythonfmu_build import build_eme_fmu
    return build_eme_fmu(synthetic_wf_path, native_dir / "python_synthetic_wf.fmu")


@pytest.fixture(scope="session")
def c_driver(tmp_path_factory):
    """The compiled C test driver (skips without a C compiler)."""
    from eme_cosim.fmu.native_build import fmi_header_dir
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler (cc/gcc) on PATH: the C driver cannot be built")
    out = tmp_path_factory.mktemp("c_driver") / "driver"
    command = [cc, "-std=c99", "-O2", "-g", "-Wall", "-Wextra", "-Wpedantic", "-Werror",
               f"-I{fmi_header_dir()}", str(DRIVER_SOURCE), "-o", str(out), "-ldl", "-lm"]
    proc = subprocess.run(command, capture_output=True, text=True)
    assert proc.returncode == 0 and not proc.stderr.strip(), proc.stderr
    return out


# ------------------------------------------------------------------------------ helpers
def path_inputs(model, name):
    """``(time, {FMU input name: values})`` of a standard path in the FMU's units."""
    if model.scaling is None:
        time_s, wf, an = normalised_path(name)
        return time_s, {"W_f_norm": wf, "A_n_norm": an}
    table = standard_path(name)
    return np.asarray(table["time"]), {"W_f": np.asarray(table["W_f"]),
                                       "A_n": np.asarray(table["A_n"])}


def reference(model, name):
    """``EMEModel.simulate`` on the path, normalised outputs ``(n, r)``.

    The Python backend: the compiled one runs the same generated C as the FMU, so it would
    not be an independent reference."""
    time_s, inputs = path_inputs(model, name)
    table = Table(time=time_s, **{n: inputs[n if model.scaling is not None else n + "_norm"]
                                  for n in model.inputs})
    out = model.simulate(table, dt_max_s=STEP_S)
    return np.column_stack([model.to_norm(o, out[o]) for o in model.outputs])


def run_fmu(fmu_path, time_s, inputs, outputs, start_values=None):
    """Drive an FMU with fmpy the way ``EMEModel.simulate`` records rows: outputs of row k
    are read after setting the inputs of row k; then the step to row k + 1."""
    names = list(inputs)
    rows = np.empty((len(time_s), len(outputs)))
    with FmuRunner(fmu_path) as runner:
        runner.initialize(start_values or {n: inputs[n][0] for n in names})
        for k in range(len(time_s)):
            runner.set({n: inputs[n][k] for n in names})
            rows[k] = runner.get(outputs)
            if k + 1 < len(time_s):
                runner.step(time_s[k], time_s[k + 1] - time_s[k])
        errors = [m for m in runner.messages if m[0] >= 2]
    assert not errors, errors
    return rows


def norm_outputs(model):
    """FMU names of the normalised model outputs."""
    return [o + "_norm" for o in model.outputs]


# ------------------------------------------------------------------------------ build
def test_every_native_fmu_passes_fmpy_validate(native_presets, native_synthetic):
    from fmpy.validation import validate_fmu
    for result in [*native_presets.values(), native_synthetic]:
        assert validate_fmu(str(result.path)) == [], result.path


def test_builds_clean_with_all_warnings_as_errors(native_presets, native_dir):
    from eme_cosim.fmu.native_build import build_native_fmu
    for result in native_presets.values():
        assert {"-Wall", "-Wextra", "-Wpedantic", "-Werror"} <= set(result.compiler_command)
        assert result.compiler_output == ""
    # the variant without linear outputs drops code paths: it must compile clean too
    lean = build_native_fmu(PRESETS / "paper_wf_an.json", native_dir / "lean.fmu",
                            linear_outputs=False)
    assert lean.compiler_output == ""
    assert not lean.interface.by_role("linear")


def test_compile_error_is_reported_with_compiler_output(tmp_path):
    from eme_cosim.errors import FMUBuildError
    from eme_cosim.fmu.native_build import compile_binary
    (tmp_path / "eme_model.c").write_text("int broken(void) { return }\n")
    (tmp_path / "fmi2_cosim.c").write_text("/* empty */\n")
    with pytest.raises(FMUBuildError, match="error") as info:
        compile_binary(tmp_path, tmp_path / "out.so")
    assert "eme_model.c" in str(info.value)


def test_same_interface_as_the_python_fmu(native_presets, preset_fmus):
    for name in PRESET_NAMES:
        native = native_presets[name].interface.variables
        python = preset_fmus[name].interface.variables
        key = [(v.name, v.value_reference, v.unit, v.description, v.causality,
                v.variability, v.start) for v in native]
        assert key == [(v.name, v.value_reference, v.unit, v.description, v.causality,
                        v.variability, v.start) for v in python]


def test_fmu_layout_sources_and_capabilities(native_presets):
    from fmpy import read_model_description
    result = native_presets["paper_nhc_an"]
    with zipfile.ZipFile(result.path) as zf:
        names = set(zf.namelist())
        source = zf.read("sources/eme_model.c").decode()
        model = json.loads(zf.read("resources/model.json"))
    ident = result.model_identifier
    assert {f"binaries/linux64/{ident}.so", "sources/eme_model.c", "sources/fmi2_cosim.c",
            "sources/eme_model.h", "sources/fmi2Functions.h", "resources/model.json",
            "resources/interface.json", "modelDescription.xml"} <= names
    assert model["name"] == "paper_nhc_an"
    md = read_model_description(str(result.path))
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate and not cs.needsExecutionTool
    assert md.buildConfigurations[0].sourceFileSets[0].sourceFiles == ["eme_model.c",
                                                                       "fmi2_cosim.c"]
    # readable generated code: named coefficient slots with the paper's tables
    assert "K_l00 = 0, /* k_l00 = -0.0031: n_LC_e manifold, constant term" in source
    assert "cf. paper Table 2" in source and "cf. paper Table 4" in source
    assert f'EME_GUID[] = "{result.guid}"' in source


def test_rebuild_is_deterministic(native_presets, tmp_path):
    from eme_cosim.fmu.native_build import build_native_fmu
    first = native_presets["paper_wf_an"]
    again = build_native_fmu(PRESETS / "paper_wf_an.json", tmp_path / "again.fmu")
    assert again.guid == first.guid
    assert again.model_identifier == first.model_identifier


def test_cli_native_export(tmp_path):
    from eme_cosim.cli import main
    out = tmp_path / "cli.fmu"
    assert main(["export", "--model", str(PRESETS / "paper_wf_an.json"), "--native",
                 "--out", str(out)]) == 0
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(out)) == []


def test_fmpy_simulate_with_the_default_experiment(native_presets):
    """fmpy's own driver runs the FMU with its start values: a steady state stays put."""
    from fmpy import simulate_fmu
    result = native_presets["paper_wf_an"]
    out = simulate_fmu(str(result.path), stop_time=5.0, output=["n_HC_norm", "EPR_norm"])
    model = EMEModel.load(PRESETS / "paper_wf_an.json")
    steady = model.equilibrium([0.0, 0.0])  # start values: W_f_norm = A_n_norm = 0
    assert out["time"][-1] == pytest.approx(5.0)
    assert np.all(out["n_HC_norm"] == steady["n_HC"])
    assert np.all(out["EPR_norm"] == steady["EPR"])


def test_no_python_at_run_time(native_presets):
    nm, ldd = shutil.which("nm"), shutil.which("ldd")
    if nm is None or ldd is None:
        pytest.skip("nm/ldd (binutils, libc-bin) missing: cannot inspect the shared library")
    result = native_presets["paper_nhc_an"]
    with zipfile.ZipFile(result.path) as zf:
        data = zf.read(f"binaries/linux64/{result.model_identifier}.so")
    lib = pathlib.Path(result.path).with_suffix(".so")
    lib.write_bytes(data)
    deps = subprocess.run([ldd, str(lib)], capture_output=True, text=True, check=True).stdout
    assert "python" not in deps.lower()
    undefined = subprocess.run([nm, "-D", "--undefined-only", str(lib)], capture_output=True,
                               text=True, check=True).stdout
    symbols = [line.split()[-1] for line in undefined.splitlines() if line.strip()]
    assert not [s for s in symbols if s.startswith("Py") or s.startswith("_Py")], symbols
    assert all("GLIBC" in s or s.startswith(("_ITM", "__gmon", "__cxa")) for s in symbols), \
        symbols
    defined = subprocess.run([nm, "-D", "--defined-only", str(lib)], capture_output=True,
                             text=True, check=True).stdout
    exported = [line.split()[-1] for line in defined.splitlines() if line.strip()]
    assert exported and all(s.startswith("fmi2") for s in exported), exported
    assert {"fmi2DoStep", "fmi2SerializeFMUstate", "fmi2Reset"} <= set(exported)


# ------------------------------------------------------------------------------ equality
@pytest.mark.parametrize("name", PRESET_NAMES)
@pytest.mark.parametrize("path", ["path12", "path3"])
def test_preset_equals_eme_simulate(native_presets, name, path):
    model = EMEModel.load(PRESETS / f"{name}.json")
    time_s, inputs = path_inputs(model, path)
    got = run_fmu(native_presets[name].path, time_s, inputs, norm_outputs(model))
    assert np.max(np.abs(got - reference(model, path))) <= EQUAL_TOL


@pytest.mark.parametrize("path", ["path12", "path3"])
def test_physical_interface_equals_eme_simulate(native_synthetic_wf, synthetic_wf_path, path):
    model = EMEModel.load(synthetic_wf_path)
    time_s, inputs = path_inputs(model, path)
    outputs = list(model.outputs) + norm_outputs(model)
    got = run_fmu(native_synthetic_wf.path, time_s, inputs, outputs)
    ref_n = reference(model, path)
    r = len(model.outputs)
    assert np.max(np.abs(got[:, r:] - ref_n)) <= EQUAL_TOL
    spans = np.array([model.scaling.span(o) for o in model.outputs])
    ref_phys = np.column_stack([model.to_phys(o, ref_n[:, j])
                                for j, o in enumerate(model.outputs)])
    assert np.max(np.abs(got[:, :r] - ref_phys) / spans) <= EQUAL_TOL_PHYS_REL


IDENTIFIED = sorted((REPO_ROOT / "models" / "identified").glob("*.json"))


@pytest.mark.skipif(not IDENTIFIED, reason="no identified model in models/identified/")
@pytest.mark.parametrize("model_path", IDENTIFIED, ids=[p.stem for p in IDENTIFIED])
def test_identified_model_equals_eme_simulate(model_path, native_dir):
    """The committed identified models (physical scaling from the NCL data) on path12."""
    from eme_cosim.fmu.native_build import build_native_fmu
    result = build_native_fmu(model_path, native_dir / f"identified_{model_path.stem}.fmu")
    model = EMEModel.load(model_path)
    time_s, inputs = path_inputs(model, "path12")
    got = run_fmu(result.path, time_s, inputs, norm_outputs(model))
    assert np.max(np.abs(got - reference(model, "path12"))) <= EQUAL_TOL


def test_equals_the_eme_cosim_simulate_command(native_synthetic_wf, synthetic_wf_path,
                                               tmp_path):
    """The command-line chain: ``eme-cosim paths`` -> ``eme-cosim simulate`` vs the FMU."""
    from eme_cosim.cli import main
    from eme_cosim.data.table import read_table
    path_csv, result_csv = tmp_path / "path3.csv", tmp_path / "simulated.csv"
    assert main(["paths", "path3", "--out", str(path_csv)]) == 0
    assert main(["simulate", "--model", str(synthetic_wf_path), "--input", str(path_csv),
                 "--out", str(result_csv), "--dt-max", repr(STEP_S)]) == 0
    inputs, simulated = read_table(path_csv), read_table(result_csv)
    model = EMEModel.load(synthetic_wf_path)
    got = run_fmu(native_synthetic_wf.path, np.asarray(inputs["time"]),
                  {n: np.asarray(inputs[n]) for n in model.inputs}, list(model.outputs))
    for j, name in enumerate(model.outputs):
        error = np.abs(got[:, j] - np.asarray(simulated[name])) / model.scaling.span(name)
        assert np.max(error) <= EQUAL_TOL_PHYS_REL, name


def test_newton_steady_state_with_physical_interface(native_synthetic, synthetic_model_path):
    """alpha = (n_HC, A_n): initialisation root-finds n_HC; path3 stays in the domain."""
    model = EMEModel.load(synthetic_model_path)
    time_s, inputs = path_inputs(model, "path3")
    got = run_fmu(native_synthetic.path, time_s, inputs, norm_outputs(model))
    assert np.max(np.abs(got - reference(model, "path3"))) <= EQUAL_TOL


def two_state_alpha_model():
    """alpha = (n_HC, n_LC): both scheduling variables are states, so the steady state is a
    2-D Newton solve of ``W_fe = W_f, A_ne = A_n`` (a choice the paper does not make)."""
    from eme_cosim.eme.structure import Structure
    s = Structure(["n_HC", "n_LC"], ["W_f", "A_n"], ["n_HC", "n_LC", "EPR"], ["n_HC", "n_LC"])
    em = {v: {n: 0.0 for n in s.em_coefficient_names(v, 2)} for v in s.em_vars}
    em["W_f"].update({"k_f10": 0.9, "k_f01": 0.1, "k_f20": 0.05})
    em["A_n"].update({"k_a10": -0.3, "k_a01": 1.2, "k_a00": 0.05})
    em["EPR"].update({"k_p00": 0.1, "k_p10": 0.7, "k_p01": -0.3, "k_p02": 0.05})
    dyn = {n: 0.0 for n in s.dynamic_names()}
    dyn.update({"k_b13": 1.5, "k_b23": 0.3, "k_b33": 0.2, "k_b43": 1.0, "k_d13": 0.2,
                "k_d23": 0.1})
    return {"format": "eme-cosim-model", "format_version": 1, "name": "two_state_alpha",
            "states": list(s.states), "inputs": list(s.inputs), "outputs": list(s.outputs),
            "alpha": list(s.alpha), "units": {v: "1" for v in s.z_names + s.output_only},
            "scaling": None, "em_order": 2, "em_coefficients": em, "dynamic_coefficients": dyn,
            "domain": {"n_HC": [0.0, 1.0], "n_LC": [0.0, 1.0]}, "steady_alpha": [],
            "fit": {}, "provenance": {"source": "tests/fmu/test_native_fmu.py"}}


def test_two_scheduling_states_use_a_2d_newton(tmp_path):
    from eme_cosim.fmu.native_build import build_native_fmu
    path = tmp_path / "two_state_alpha.json"
    path.write_text(json.dumps(two_state_alpha_model()))
    result = build_native_fmu(path, tmp_path / "two_state_alpha.fmu")
    model = EMEModel.load(path)
    time_s, inputs = path_inputs(model, "path3")
    outputs = norm_outputs(model) + ["A_1_1", "B_2_2", "D_3_2"]
    got = run_fmu(result.path, time_s, inputs, outputs)
    assert np.max(np.abs(got[:, :3] - reference(model, "path3"))) <= EQUAL_TOL
    # the completed linear model at the last alpha equals EMEModel.linearize there
    lin = model.linearize(got[-1, :2])
    assert got[-1, 3:] == pytest.approx([lin.A[0, 0], lin.B[1, 1], lin.D[2, 1]], abs=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("name", PRESET_NAMES)
@pytest.mark.parametrize("path", ["path12", "path3"])
def test_preset_equals_python_fmu_on_every_output(native_presets, preset_fmus, name, path):
    model = EMEModel.load(PRESETS / f"{name}.json")
    time_s, inputs = path_inputs(model, path)
    outputs = native_presets[name].interface.output_names  # outputs, alpha, A, B, C, D
    native = run_fmu(native_presets[name].path, time_s, inputs, outputs)
    python = run_fmu(preset_fmus[name].path, time_s, inputs, outputs)
    assert np.max(np.abs(native - python)) <= EQUAL_TOL


@pytest.mark.slow
def test_physical_interface_equals_python_fmu(native_synthetic_wf, python_synthetic_wf,
                                              synthetic_wf_path):
    model = EMEModel.load(synthetic_wf_path)
    time_s, inputs = path_inputs(model, "path3")
    outputs = [n for n in native_synthetic_wf.interface.output_names
               if n not in model.outputs]  # normalised: one tolerance for all
    native = run_fmu(native_synthetic_wf.path, time_s, inputs, outputs)
    python = run_fmu(python_synthetic_wf.path, time_s, inputs, outputs)
    assert np.max(np.abs(native - python)) <= EQUAL_TOL


@pytest.mark.slow
def test_libcosimpy_gives_the_same_results_as_fmpy(native_presets):
    from eme_cosim.cosim.libcosim_runner import run_libcosim
    result = native_presets["paper_nhc_an"]
    model = EMEModel.load(PRESETS / "paper_nhc_an.json")
    _, inputs = path_inputs(model, "path12")
    inputs = {n: v[:LIBCOSIM_STEPS] for n, v in inputs.items()}
    outputs = result.interface.output_names
    via_libcosim = run_libcosim(result.path, inputs, outputs, STEP_S, LIBCOSIM_STEPS)
    rows = []
    with FmuRunner(result.path) as runner:  # libcosim's order: set inputs, step, read
        runner.initialize({n: v[0] for n, v in inputs.items()})
        for k in range(LIBCOSIM_STEPS):
            runner.set({n: v[k] for n, v in inputs.items()})
            runner.step(k * STEP_S, STEP_S)
            rows.append(runner.get(outputs))
    assert np.max(np.abs(via_libcosim - np.array(rows))) <= IMPORTER_TOL


# ------------------------------------------------------------------------------ behaviour
def test_constant_inputs_stay_constant(native_presets):
    for name, tol in (("paper_wf_an", 0.0), ("paper_nhc_an", 1e-12)):
        model = EMEModel.load(PRESETS / f"{name}.json")
        time_s = np.arange(2001) * STEP_S
        inputs = {"W_f_norm": np.full(time_s.size, 0.37), "A_n_norm": np.full(time_s.size, 0.61)}
        got = run_fmu(native_presets[name].path, time_s, inputs, norm_outputs(model))
        assert np.max(np.abs(got - got[0])) <= tol, name


def test_large_communication_step_is_sub_stepped(native_presets):
    """A 0.1 s step with dt_max = 0.01 s is ten RK4 steps of 0.01 s, as the Python model."""
    model = EMEModel.load(PRESETS / "paper_nhc_an.json")
    time_s, wf, an = normalised_path("path1", dt_s=0.1)
    got = run_fmu(native_presets["paper_nhc_an"].path, time_s,
                  {"W_f_norm": wf, "A_n_norm": an}, norm_outputs(model))
    ref = model.simulate(Table(time=time_s, W_f=wf, A_n=an), dt_max_s=0.01)
    want = np.column_stack([ref[o] for o in model.outputs])
    assert np.max(np.abs(got - want)) <= EQUAL_TOL


def test_tuned_coefficient_changes_the_model(native_presets):
    data = json.loads((PRESETS / "paper_nhc_an.json").read_text())
    data["dynamic_coefficients"]["k_a43"] = -3.0
    tuned = model_from_dict(data)
    time_s, inputs = path_inputs(tuned, "path1")
    time_s, inputs = time_s[:3001], {n: v[:3001] for n, v in inputs.items()}
    got = run_fmu(native_presets["paper_nhc_an"].path, time_s, inputs, norm_outputs(tuned),
                  start_values={"k_a43": -3.0, **{n: v[0] for n, v in inputs.items()}})
    ref = tuned.simulate(Table(time=time_s, W_f=inputs["W_f_norm"], A_n=inputs["A_n_norm"]),
                         dt_max_s=STEP_S)
    want = np.column_stack([ref[o] for o in tuned.outputs])
    assert np.max(np.abs(got - want)) <= EQUAL_TOL
    untuned = run_fmu(native_presets["paper_nhc_an"].path, time_s, inputs, norm_outputs(tuned))
    assert np.max(np.abs(untuned - want)) > 1e-4  # the coefficient matters


def test_state_rollback_serialisation_and_reset(native_presets):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    path = native_presets["paper_nhc_an"].path
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzip = extract(str(path))
    _, wf, an = normalised_path("path12")
    ins, outs = [vr["W_f_norm"], vr["A_n_norm"]], [vr["n_HC_norm"], vr["EPR_norm"],
                                                    vr["A_1_1"]]

    def make(name):
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.setReal(ins, [wf[0], an[0]])
        fmu.exitInitializationMode()
        return fmu

    def run(fmu, first, last):
        rows = []
        for k in range(first, last):
            fmu.setReal(ins, [wf[k], an[k]])
            fmu.doStep(k * STEP_S, STEP_S)
            rows.append(fmu.getReal(outs))
        return np.array(rows)

    a, b = make("a"), make("b")
    try:
        run(a, 0, 1500)
        state = a.getFMUstate()
        blob = a.serializeFMUstate(state)
        first = run(a, 1500, 2500)
        a.setFMUstate(state)  # roll back
        assert np.array_equal(run(a, 1500, 2500), first)
        a.freeFMUstate(state)
        restored = b.deSerializeFMUstate(blob)  # into another instance
        b.setFMUstate(restored)
        b.freeFMUstate(restored)
        assert np.array_equal(run(b, 1500, 2500), first)
        a.reset()
        a.setupExperiment(startTime=0.0)
        a.enterInitializationMode()
        a.setReal(ins, [wf[0], an[0]])
        a.exitInitializationMode()
        fresh = make("c")
        try:
            assert np.array_equal(run(a, 0, 500), run(fresh, 0, 500))
        finally:
            fresh.terminate()
            fresh.freeInstance()
    finally:
        for fmu in (a, b):
            fmu.terminate()
            fmu.freeInstance()
        shutil.rmtree(unzip, ignore_errors=True)


class _StateFixture:
    """Two instances of a preset native FMU with fmpy, a serialised state of the first after
    300 steps, and what 100 more steps from it give (the reference of a good restore)."""

    def __init__(self, path):
        self.runners = [FmuRunner(path, "a"), FmuRunner(path, "b")]
        vr = self.runners[0].vr
        self.ins = [vr["W_f_norm"], vr["A_n_norm"]]
        self.outs = [vr["n_HC_norm"], vr["EPR_norm"], vr["A_1_1"]]
        _, self.wf, self.an = normalised_path("path12")
        for runner in self.runners:
            runner.initialize({"W_f_norm": self.wf[0], "A_n_norm": self.an[0]})
        self.a, self.b = (runner.fmu for runner in self.runners)
        self.messages = self.runners[1].messages
        self.at_capture = self.run(self.a, 0, 300)[-1]  # n_HC_norm (a state), EPR_norm, A_1_1
        state = self.a.getFMUstate()
        self.blob = bytes(self.a.serializeFMUstate(state))
        self.a.freeFMUstate(state)
        self.want = self.restore_and_run(self.blob)

    def run(self, fmu, first, last):
        rows = []
        for k in range(first, last):
            fmu.setReal(self.ins, [self.wf[k], self.an[k]])
            fmu.doStep(k * STEP_S, STEP_S)
            rows.append(fmu.getReal(self.outs))
        return np.array(rows)

    def restore_and_run(self, blob, fmu=None):
        fmu = fmu or self.b
        state = fmu.deSerializeFMUstate(blob)
        try:
            fmu.setFMUstate(state)
        finally:
            fmu.freeFMUstate(state)
        return self.run(fmu, 300, 400)

    def close(self):
        for runner in self.runners:
            runner.close()


@pytest.fixture
def state_fixture(native_presets):
    fixture = _StateFixture(native_presets["paper_nhc_an"].path)
    yield fixture
    fixture.close()


def _refused(fixture, blob):
    """True if fmi2DeSerializeFMUstate refuses *blob* (fmi2Error) or fmi2SetFMUstate
    refuses the state it gave."""
    from fmpy.fmi1 import FMICallException
    try:
        state = fixture.b.deSerializeFMUstate(blob)
    except FMICallException:
        return True
    try:
        fixture.b.setFMUstate(state)
    except FMICallException:
        return True
    finally:
        fixture.b.freeFMUstate(state)
    return False


def test_every_one_byte_corruption_of_a_serialised_state_is_refused(state_fixture):
    """Issue 15: 40 of 4,186 one-byte corruptions were accepted (outputs ~1e307). Every byte
    of the serialised state, flipped in two ways, must be refused, with a message, and the
    instance must stay usable."""
    f = state_fixture
    accepted = []
    for i in range(len(f.blob)):
        for mask in (0x01, 0xFF):
            bad = bytearray(f.blob)
            bad[i] ^= mask
            if not _refused(f, bytes(bad)):
                accepted.append((i, mask))
    assert accepted == [], f"{len(accepted)} of {2 * len(f.blob)} corruptions accepted"
    errors = [m for s, m in f.messages if s == 3]
    assert len(errors) >= 2 * len(f.blob)
    assert all(m.startswith("eme-cosim FMU b: fmi2DeSerializeFMUstate: ") for m in errors)
    assert any("checksum" in m for m in errors)
    # the instance refused them all and is still usable: a good state restores exactly
    assert np.array_equal(f.restore_and_run(f.blob), f.want)


def test_truncated_or_extended_serialised_state_is_refused(state_fixture):
    f = state_fixture
    for blob in (f.blob[:-1], f.blob + b"\0", b"", f.blob[:64]):
        assert _refused(f, blob)
    assert np.array_equal(f.restore_and_run(f.blob), f.want)


def _fnv1a64(data):
    """FNV-1a 64 of *data*: the checksum trailer of a native FMU state (fmi2_cosim.c)."""
    h = 14695981039346656037
    for byte in data:
        h = ((h ^ byte) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def _resealed(blob, old, new):
    """*blob* with every occurrence of the bytes *old* replaced by *new* and a valid
    checksum again (what a deliberate edit, not a random corruption, looks like)."""
    assert blob.count(old) >= 1
    body = blob[:-8].replace(old, new)
    return body + _fnv1a64(body).to_bytes(8, "little")


def test_checksum_is_the_documented_fnv1a_trailer(state_fixture):
    f = state_fixture
    assert int.from_bytes(f.blob[-8:], "little") == _fnv1a64(f.blob[:-8])
    assert np.array_equal(f.restore_and_run(_resealed(f.blob, b"", b"")), f.want)


def test_resealed_state_with_values_the_model_never_holds_is_refused(state_fixture):
    """A correct checksum is not enough: restored values are checked for range."""
    import struct
    f = state_fixture
    model = EMEModel.load(PRESETS / "paper_nhc_an.json")
    k_l10 = struct.pack("<d", model.em_coefficients["n_LC"]["k_l10"])
    n_hc = struct.pack("<d", f.at_capture[0])
    guid = f.blob[8:8 + 38]
    assert guid.startswith(b"{") and guid.endswith(b"}")
    cases = {
        "coefficient": (k_l10, struct.pack("<d", float("nan")), "expected a finite number"),
        "state_inf": (n_hc, struct.pack("<d", float("inf")), "state[0] is inf"),
        "state_far": (n_hc, struct.pack("<d", 1e307), "outside the identified domain"),
        "dt_max": (struct.pack("<d", STEP_S), struct.pack("<d", -1.0), "dt_max is -1 s"),
        "guid": (guid, b"{" + b"0" * 36 + b"}", "belongs to GUID"),
        "version": (f.blob[:8], f.blob[:4] + (1).to_bytes(4, "little"), "version 1"),
    }
    for name, (old, new, words) in cases.items():
        before = len(f.messages)
        assert _refused(f, _resealed(f.blob, old, new)), name
        texts = [m for s, m in f.messages[before:] if s == 3]
        assert texts and words in texts[0], (name, texts)
    assert np.array_equal(f.restore_and_run(f.blob), f.want)


def test_two_instances_interleaved_equal_separate_runs(native_presets):
    path = native_presets["paper_nhc_an"].path
    model = EMEModel.load(PRESETS / "paper_nhc_an.json")
    outs = norm_outputs(model)
    _, wf, an = normalised_path("path3")
    n = 2000
    with FmuRunner(path, "one") as one, FmuRunner(path, "two") as two:
        one.initialize({"W_f_norm": wf[0], "A_n_norm": an[0]})
        two.initialize({"W_f_norm": 1 - wf[0], "A_n_norm": 1 - an[0]})
        rows_one, rows_two = [], []
        for k in range(n):
            one.set({"W_f_norm": wf[k], "A_n_norm": an[k]})
            two.set({"W_f_norm": 1 - wf[k], "A_n_norm": 1 - an[k]})
            one.step(k * STEP_S, STEP_S)
            two.step(k * STEP_S, STEP_S)
            rows_one.append(one.get(outs))
            rows_two.append(two.get(outs))
    with FmuRunner(path, "alone") as alone:
        alone.initialize({"W_f_norm": 1 - wf[0], "A_n_norm": 1 - an[0]})
        rows = []
        for k in range(n):
            alone.set({"W_f_norm": 1 - wf[k], "A_n_norm": 1 - an[k]})
            alone.step(k * STEP_S, STEP_S)
            rows.append(alone.get(outs))
    assert np.array_equal(np.array(rows_two), np.array(rows))
    assert not np.array_equal(np.array(rows_one), np.array(rows))


# ------------------------------------------------------------------------------ bad inputs
PROBE_SCRIPT = textwrap.dedent('''
    """Bad-input probes of a native FMU, in their own process (the host must survive)."""
    import json, math, sys
    from eme_cosim.cosim.runner import FmuRunner, StepRejected

    fmu, w_low, w_high = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
    span = w_high - w_low
    results = {}

    def probe(name, w_f, a_n=0.29, at_init=False):
        runner = FmuRunner(fmu, instance_name=name)
        entry = {"status": None, "messages": []}
        try:
            if at_init:
                runner.initialize({"W_f": w_f, "A_n": a_n})
            else:
                runner.initialize({"W_f": 2.0, "A_n": 0.29})
                runner.step(0.0, 0.01)
                before = runner.get(["n_HC", "EPR"])
                runner.set({"W_f": w_f, "A_n": a_n})
                runner.step(0.01, 0.01)
            entry["status"] = 0
        except StepRejected as exc:
            entry["status"] = exc.status
            entry["function"] = exc.function
            if not at_init:
                after = runner.get(["n_HC", "EPR"])
                entry["outputs_unchanged"] = after == before
                entry["outputs_finite"] = all(math.isfinite(v) for v in after)
                try:
                    runner.step(0.02, 0.01)
                    entry["step_after_error"] = "accepted"
                except StepRejected as again:
                    entry["step_after_error"] = again.status
                runner.fmu.reset()  # fmi2Reset makes the instance usable again
                runner.initialize({"W_f": 2.0, "A_n": 0.29})
                runner.step(0.0, 0.01)
                entry["after_reset"] = runner.get(["n_HC"])[0]
        entry["messages"] = [[s, t] for s, t in runner.messages]
        runner.close()
        results[name] = entry

    # a second instance runs throughout and must keep working
    witness = FmuRunner(fmu, instance_name="witness")
    witness.initialize({"W_f": 2.0, "A_n": 0.29})
    witness.step(0.0, 0.01)
    probe("nan", float("nan"))
    probe("inf", 2.0, a_n=float("inf"))
    probe("negative", -1.0)
    probe("far", 10.0)
    probe("slightly_outside", w_high + 0.05 * span)
    probe("nan_at_init", float("nan"), at_init=True)
    for k in range(1, 200):
        witness.step(k * 0.01, 0.01)
    results["witness"] = {"n_HC": witness.get(["n_HC"])[0],
                          "errors": [m for m in witness.messages if m[0] >= 2]}
    witness.close()

    # garbage FMU state and a bad coefficient are refused without a crash
    runner = FmuRunner(fmu, instance_name="garbage")
    runner.initialize({"W_f": 2.0, "A_n": 0.29})
    try:
        runner.fmu.deSerializeFMUstate(b"not a state")
        results["garbage_state"] = "accepted"
    except Exception as exc:  # fmpy raises FMICallException
        results["garbage_state"] = type(exc).__name__
    runner.close()
    runner = FmuRunner(fmu, instance_name="coefficient")
    try:
        runner.set({"k_l00": float("nan")})
        results["nan_coefficient"] = "accepted"
    except StepRejected as exc:
        results["nan_coefficient"] = exc.status
    results["nan_coefficient_messages"] = [t for _, t in runner.messages]
    runner.close()
    print(json.dumps(results))
''')


def test_bad_inputs_in_a_subprocess(native_synthetic_wf, synthetic_wf_path, tmp_path):
    model = EMEModel.load(synthetic_wf_path)
    w_low, w_high = model.scaling.ranges["W_f"]
    script = tmp_path / "probe.py"
    script.write_text(PROBE_SCRIPT)
    proc = subprocess.run([sys.executable, str(script), str(native_synthetic_wf.path),
                           repr(w_low), repr(w_high)], capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr[-3000:]
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    error = 3
    for name, words in (("nan", ["W_f", "nan", "not finite", "kg/s", "["]),
                        ("inf", ["A_n", "inf", "not finite", "m2"]),
                        ("negative", ["W_f = -1", "negative", "kg/s"]),
                        ("far", ["W_f = 10", "outside the allowed range", "kg/s"])):
        entry = res[name]
        assert entry["status"] == error and entry["function"] == "fmi2DoStep", entry
        texts = [t for s, t in entry["messages"] if s == error]
        assert texts and all(t.startswith(f"eme-cosim FMU {name}:") for t in texts)
        assert any(all(w in t for w in words) for t in texts), (name, texts)
        assert entry["outputs_unchanged"] and entry["outputs_finite"]
        assert entry["step_after_error"] == error  # error state until reset
        assert np.isfinite(entry["after_reset"])
    slightly = res["slightly_outside"]
    assert slightly["status"] == 0
    warnings = [t for s, t in slightly["messages"] if s == 1]
    assert any("outside the identified range" in t and "extrapolating" in t for t in warnings)
    init = res["nan_at_init"]
    assert init["status"] == error and init["function"] == "fmi2ExitInitializationMode"
    assert any("W_f" in t and "not finite" in t for s, t in init["messages"] if s == error)
    assert res["witness"]["errors"] == [] and np.isfinite(res["witness"]["n_HC"])
    assert res["garbage_state"] != "accepted"
    assert res["nan_coefficient"] == error
    assert any("k_l00" in t for t in res["nan_coefficient_messages"])


def test_scheduling_variable_far_outside_the_domain_is_rejected(native_synthetic):
    """alpha = (n_HC, A_n): a deceleration to W_f = 0 drives n_HC below the margin."""
    model_inputs = {"W_f": 2.4060, "A_n": 0.3144}
    with FmuRunner(native_synthetic.path, "domain") as runner:
        runner.initialize(model_inputs)
        runner.set({"W_f": 1.5906, "A_n": 0.3144})
        with pytest.raises(StepRejected) as info:
            for k in range(20000):
                runner.step(k * STEP_S, STEP_S)
        assert info.value.status == 3
        texts = " ".join(t for _, t in info.value.messages)
        assert "scheduling variables" in texts and "identified domain" in texts
        assert "allowed at most 0.1" in texts


# ------------------------------------------------------------------------------ C level
def _driver_files(tmp_path, result, name):
    model = EMEModel.load(PRESETS / f"{name}.json")
    time_s, inputs = path_inputs(model, "path12")
    ref = reference(model, "path12")
    inputs_csv, ref_csv = tmp_path / "inputs.csv", tmp_path / "reference.csv"
    np.savetxt(inputs_csv, np.column_stack([time_s, inputs["W_f_norm"], inputs["A_n_norm"]]),
               delimiter=",", header="time,W_f_norm,A_n_norm", comments="", fmt="%.17g")
    np.savetxt(ref_csv, np.column_stack([time_s, ref]), delimiter=",",
               header="time," + ",".join(norm_outputs(model)), comments="", fmt="%.17g")
    unzip = tmp_path / "unzipped"
    with zipfile.ZipFile(result.path) as zf:
        zf.extractall(unzip)
    library = unzip / "binaries" / "linux64" / f"{result.model_identifier}.so"
    itf = result.interface
    in_vrs = ",".join(str(itf.by_name(n).value_reference) for n in ("W_f_norm", "A_n_norm"))
    out_vrs = ",".join(str(itf.by_name(n).value_reference) for n in norm_outputs(model))
    return [str(library), result.guid, str(inputs_csv), str(ref_csv), in_vrs, out_vrs,
            repr(EQUAL_TOL)]


def test_c_driver_runs_path12_without_python(c_driver, native_presets, tmp_path):
    args = _driver_files(tmp_path, native_presets["paper_nhc_an"], "paper_nhc_an")
    proc = subprocess.run([str(c_driver), *args], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = dict(line.split(" ", 1) for line in proc.stdout.splitlines())
    assert float(lines["max_abs_diff"]) <= EQUAL_TOL
    assert lines["state_roundtrip"] == "ok" and lines["reset"] == "ok"
    verdict, size = lines["state_corruption"].split()
    assert verdict == "ok" and int(size) > 800  # every byte of the serialised state


@pytest.mark.slow
def test_c_driver_under_valgrind_has_no_errors_or_leaks(c_driver, native_presets, tmp_path):
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed (Makefile system-deps installs it): the "
                    "memory check of the native FMU did not run")
    args = _driver_files(tmp_path, native_presets["paper_nhc_an"], "paper_nhc_an")
    proc = subprocess.run([valgrind, "--leak-check=full", "--show-leak-kinds=definite,indirect",
                           "--errors-for-leak-kinds=definite,indirect", "--error-exitcode=1",
                           str(c_driver), *args], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "ERROR SUMMARY: 0 errors" in proc.stderr
    assert "state_corruption ok" in proc.stdout  # the refusal paths ran under valgrind


@pytest.mark.slow
def test_fmpy_compile_rebuilds_from_sources(native_presets, tmp_path):
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed: fmpy compile cannot run")
    from fmu_fixtures import fmpy_compile_sources_only

    result = native_presets["paper_wf_an"]
    stripped = fmpy_compile_sources_only(result.path, tmp_path / "sources_only.fmu")
    with zipfile.ZipFile(stripped) as zf:
        assert f"binaries/linux64/{result.model_identifier}.so" in zf.namelist()
    model = EMEModel.load(PRESETS / "paper_wf_an.json")
    time_s, inputs = path_inputs(model, "path3")
    rebuilt = run_fmu(stripped, time_s, inputs, result.interface.output_names)
    original = run_fmu(result.path, time_s, inputs, result.interface.output_names)
    assert np.max(np.abs(rebuilt - original)) <= EQUAL_TOL
