"""Speed of the FMUs through fmpy on path12: time per communication step, real-time factor.

Builds (into a temporary folder) the NCL FMU and the pythonfmu EME FMUs of the paper presets
and of every identified model in ``models/identified/``, then drives each one alone through
fmpy on path12 (180 s, communication step 0.01 s, 18 000 steps), setting both inputs, reading
the three main outputs (n_HC, n_LC, EPR, physical or normalised) and calling fmi2DoStep at
every point, exactly as the validation harness does. All FMUs are measured in one run and
the EME/NCL speed ratio is printed per EME FMU.

path12 holds its inputs between steps (17 plateaus), which lets an EME model scheduled on
inputs only use its held-input constants (``fmu_src/eme_slave.py``). So every FMU is also run
on a "varying" copy of path12 whose fuel flow carries a 1e-9 relative dither, so that the
inputs change at every step (the general RK4 kernel on every step: the worst case).

For the EME FMUs it also splits the time per step into fmi2SetReal, fmi2GetReal and
fmi2DoStep, and into parts:

- kernel: ``EMEModel.step_floats`` and ``EMEModel.output_floats`` in-process, what the slave
  computes at every step when the inputs change;
- slave: the slave class driven directly in this process (``set_real``, ``get_real``,
  ``do_step``, no FMI layer), on path12 and on the varying path; on the varying path, slave
  minus kernel is the bookkeeping (input and domain checks, normalisation, output caching);
- call layers: the FMU through fmpy minus the slave driven directly (fmpy's ctypes calls and
  pythonfmu's C++ -> Python calls); the do-nothing pythonfmu FMU measures the same floor.

Usage::

    .venv/bin/python benchmarks/fmu_speed.py [--json results.json] [--fmu extra.fmu ...]

``--fmu`` adds already-built FMUs to the same run (e.g. the native EME FMU); an extension
may also append ``(label, path)`` pairs to :data:`EXTRA_FMUS` before calling :func:`main`.
"""

import argparse
import importlib
import json
import logging
import pathlib
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from eme_cosim.cosim.runner import FmuRunner  # noqa: E402
from eme_cosim.data.paths import standard_path  # noqa: E402
from eme_cosim.data.scaling import Normalisation, PAPER_INPUT_RANGES  # noqa: E402

LOG = logging.getLogger("fmu_speed")
STEP_S = 0.01
MAIN_OUTPUTS = ("n_HC", "n_LC", "EPR")
TARGET_RATIO = 20.0
#: Relative fuel-flow dither of the varying path: inputs differ at every step, and by far
#: less than any tolerance, so the trajectory is path12's.
DITHER = 1e-9
#: Repeats of the in-process measurements (kernel, slave), of which the fastest counts.
REPEATS = 3

#: ``(label, path)`` of further FMUs to measure in the same run (native FMU extension hook).
EXTRA_FMUS = []


def varying(table):
    """*table* with the fuel flow dithered by :data:`DITHER` on every other row."""
    out = dict(table)
    wf = np.asarray(table["W_f"], dtype=float)
    out["W_f"] = wf * (1.0 + DITHER * (np.arange(len(wf)) % 2))
    return out


def _io_names(runner):
    """The FMU's input names and main output names (physical when it has them)."""
    normalised = "W_f_norm" in runner.inputs
    inputs = ["W_f_norm", "A_n_norm"] if normalised else ["W_f", "A_n"]
    outputs = [o if o in runner.outputs else f"{o}_norm" for o in MAIN_OUTPUTS]
    return inputs, outputs, normalised


def measure(fmu_path, table):
    """Drive one FMU over *table*; wall time per call kind [s] and per step [us]."""
    scaling = Normalisation(PAPER_INPUT_RANGES)
    with FmuRunner(fmu_path, logging_on=False) as runner:
        inputs, outputs, normalised = _io_names(runner)
        wf, an = np.asarray(table["W_f"]), np.asarray(table["A_n"])
        if normalised:
            wf, an = scaling.to_norm("W_f", wf), scaling.to_norm("A_n", an)
        fmu, vr = runner.fmu, runner.vr
        in_refs = [vr[n] for n in inputs]
        out_refs = [vr[n] for n in outputs]
        runner.initialize({inputs[0]: wf[0], inputs[1]: an[0]})
        n = len(wf) - 1
        t_set = t_get = t_step = 0.0
        clock = time.perf_counter
        start = clock()
        for k in range(n):
            t0 = clock()
            fmu.setReal(in_refs, [float(wf[k]), float(an[k])])
            t1 = clock()
            fmu.getReal(out_refs)
            t2 = clock()
            fmu.doStep(k * STEP_S, STEP_S)
            t3 = clock()
            t_set += t1 - t0
            t_get += t2 - t1
            t_step += t3 - t2
        total = clock() - start
    duration = n * STEP_S
    return {"fmu": str(fmu_path), "steps": n, "wall_s": total,
            "us_per_step": 1e6 * total / n, "realtime_factor": duration / total,
            "us_set": 1e6 * t_set / n, "us_get": 1e6 * t_get / n, "us_step": 1e6 * t_step / n}


def model_arithmetic_us(model_path, table, n_probe=6000):
    """Microseconds per step of the EME arithmetic alone: one RK4 step and one output on
    plain floats, as the slave calls them (``step_floats``, ``output_floats``)."""
    from eme_cosim.eme.model import EMEModel

    model = EMEModel.load(model_path)
    # paper presets have no scaling: their inputs are the paper's normalised ones
    scaling = model.scaling or Normalisation(PAPER_INPUT_RANGES)
    u = np.column_stack([scaling.to_norm(name, table[name]) for name in model.inputs]).tolist()
    x = model.steady_state(u[0]).tolist()
    step, output = model.step_floats, model.output_floats
    clock = time.perf_counter
    start = clock()
    for k in range(n_probe):
        output(x, u[k])
        x = step(x, u[k], STEP_S)
    return 1e6 * (clock() - start) / n_probe


def slave_direct_us(fmu_path, table, n_probe=6000):
    """Microseconds per step of the FMU's slave class driven in this process, no FMI layer.

    The slave is instantiated from the FMU's own extracted resources, as pythonfmu does, and
    gets the harness's calls per step: ``set_real`` (2 inputs), ``get_real`` (3 outputs),
    ``do_step``.
    """
    from fmpy import extract, read_model_description

    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    names = [v.name for v in md.modelVariables]
    normalised = "W_f_norm" in names
    inputs = ["W_f_norm", "A_n_norm"] if normalised else ["W_f", "A_n"]
    outputs = [o if o in names else f"{o}_norm" for o in MAIN_OUTPUTS]
    wf, an = np.asarray(table["W_f"]), np.asarray(table["A_n"])
    if normalised:
        scaling = Normalisation(PAPER_INPUT_RANGES)
        wf, an = scaling.to_norm("W_f", wf), scaling.to_norm("A_n", an)
    rows = np.column_stack([wf, an]).tolist()
    with tempfile.TemporaryDirectory(prefix="fmu_direct_") as tmp:
        resources = pathlib.Path(extract(str(fmu_path), unzipdir=tmp)) / "resources"
        module_name = (resources / "slavemodule.txt").read_text().strip()
        path_before = list(sys.path)
        sys.path.insert(0, str(resources))
        try:
            module = importlib.import_module(module_name)
            slave_cls = next(obj for obj in vars(module).values() if isinstance(obj, type)
                             and obj.__module__ == module_name)
            slave = slave_cls(instance_name="direct", resources=str(resources))
        finally:
            sys.path[:] = path_before
        in_refs, out_refs = [vr[n] for n in inputs], [vr[n] for n in outputs]
        slave.setup_experiment(0.0)
        slave.enter_initialization_mode()
        slave.set_real(in_refs, rows[0])
        slave.exit_initialization_mode()
        n = min(n_probe, len(rows) - 1)
        clock = time.perf_counter
        start = clock()
        for k in range(n):
            slave.set_real(in_refs, rows[k])
            slave.get_real(out_refs)
            if not slave.do_step(k * STEP_S, STEP_S):
                raise RuntimeError(f"{fmu_path}: direct step {k} rejected: "
                                   f"{[m.msg for m in slave.log_queue]}")
        return 1e6 * (clock() - start) / n


#: A pythonfmu slave that does nothing: its time per step is the FMI call layers' floor.
FLOOR_SLAVE = """
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class FloorSlave(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.W_f = self.A_n = 0.0
        self.n_HC = self.n_LC = self.EPR = 0.0
        for name in ("W_f", "A_n"):
            self.register_variable(Real(name, causality=Fmi2Causality.input))
        for name in ("n_HC", "n_LC", "EPR"):
            self.register_variable(Real(name, causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        return True
"""


def build_floor(folder):
    """The do-nothing pythonfmu FMU (same 2 inputs and 3 outputs as the EME FMUs)."""
    from pythonfmu.builder import FmuBuilder

    script = folder / "floor_slave.py"
    script.write_text(FLOOR_SLAVE)
    return pathlib.Path(FmuBuilder.build_FMU(script, dest=folder / "FloorSlave.fmu"))


def build_all(folder):
    """Build the NCL FMU and every EME FMU; ``[(label, kind, fmu, model file or None)]``."""
    from eme_cosim.fmu.pythonfmu_build import build_eme_fmu, build_ncl_fmu

    entries = [("NCL", "ncl", build_ncl_fmu(folder / "NCL.fmu").path, None)]
    models = sorted((ROOT / "models" / "presets").glob("paper_*.json"))
    models += sorted((ROOT / "models" / "identified").glob("*.json"))
    for model in models:
        result = build_eme_fmu(model, folder / f"{model.stem}.fmu")
        entries.append((f"EME {model.stem}", "eme", result.path, model))
    return entries


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--json", help="write the results to this JSON file")
    parser.add_argument("--fmu", action="append", default=[],
                        help="an already-built FMU to measure as well")
    args = parser.parse_args(argv)
    table = standard_path("path12", STEP_S)
    table_varying = varying(table)
    results = []
    with tempfile.TemporaryDirectory(prefix="fmu_speed_") as tmp:
        entries = build_all(pathlib.Path(tmp))
        entries.append(("pythonfmu floor (no-op)", "floor", build_floor(pathlib.Path(tmp)),
                        None))
        entries += [(label, "extra", pathlib.Path(p), None) for label, p in EXTRA_FMUS]
        entries += [(pathlib.Path(p).stem, "extra", pathlib.Path(p), None) for p in args.fmu]
        for label, kind, path, model in entries:
            row = {"label": label, "kind": kind, **measure(path, table)}
            row["us_per_step_varying"] = measure(path, table_varying)["us_per_step"]
            if model is not None:
                # in-process parts: the best of REPEATS (the machine is shared)
                row["us_model_arithmetic"] = min(model_arithmetic_us(model, table_varying)
                                                 for _ in range(REPEATS))
                row["us_slave_direct"] = min(slave_direct_us(path, table)
                                             for _ in range(REPEATS))
                row["us_slave_direct_varying"] = min(slave_direct_us(path, table_varying)
                                                     for _ in range(REPEATS))
            results.append(row)
    ncl = next(r for r in results if r["kind"] == "ncl")
    if "floor" not in [r["kind"] for r in results]:
        raise RuntimeError("the floor FMU is missing from the run")
    print(f"path12: {ncl['steps']} steps of {STEP_S} s through fmpy (set 2 inputs, get 3 "
          f"outputs, fmi2DoStep); 'varying': the same with inputs changing at every step\n")
    print(f"{'FMU':26s} {'us/step':>8s} {'RTF':>7s} {'NCL/this':>8s} {'varying':>8s} "
          f"{'NCL/this':>8s} {'set':>5s} {'get':>5s} {'doStep':>6s} {'kernel':>6s} "
          f"{'slave':>6s} {'slave,v':>7s}")

    def cell(r, key, width):
        return f"{r[key]:{width}.1f}" if key in r else " " * (width - 1) + "-"

    for r in results:
        r["speedup_vs_ncl"] = ncl["us_per_step"] / r["us_per_step"]
        r["speedup_vs_ncl_varying"] = ncl["us_per_step_varying"] / r["us_per_step_varying"]
        print(f"{r['label']:26s} {r['us_per_step']:8.1f} {r['realtime_factor']:7.1f} "
              f"{r['speedup_vs_ncl']:8.2f} {r['us_per_step_varying']:8.1f} "
              f"{r['speedup_vs_ncl_varying']:8.2f} {r['us_set']:5.1f} {r['us_get']:5.1f} "
              f"{r['us_step']:6.1f} {cell(r, 'us_model_arithmetic', 6)} "
              f"{cell(r, 'us_slave_direct', 6)} {cell(r, 'us_slave_direct_varying', 7)}")
    eme = [r for r in results if r["kind"] == "eme"]
    if eme:
        worst = min(r["speedup_vs_ncl"] for r in eme)
        worst_varying = min(r["speedup_vs_ncl_varying"] for r in eme)
        met = min(worst, worst_varying) >= TARGET_RATIO
        print(f"\nEME FMUs are {worst:.1f}x faster than the NCL FMU or more on path12, "
              f"{worst_varying:.1f}x or more with inputs changing at every step "
              f"(target {TARGET_RATIO:.0f}x: {'met' if met else 'NOT met'}).")
        floor = next(r for r in results if r["kind"] == "floor")
        print(f"A do-nothing pythonfmu FMU takes {floor['us_per_step']:.1f} us per step (fmpy "
              f"ctypes + pythonfmu C++ -> Python calls): at most "
              f"{ncl['us_per_step'] / floor['us_per_step']:.1f}x the NCL with zero model cost; "
              f"{TARGET_RATIO:.0f}x leaves "
              f"{ncl['us_per_step'] / TARGET_RATIO - floor['us_per_step']:.1f} us per step "
              f"for the slave and the model.")
        for r in eme:
            layers = r["us_per_step"] - r["us_slave_direct"]
            bookkeeping = r["us_slave_direct_varying"] - r["us_model_arithmetic"]
            print(f"Where a step of {r['label']} goes: {layers:.1f} us call layers (floor "
                  f"{floor['us_per_step']:.1f}) + {r['us_slave_direct']:.1f} us in the slave "
                  f"on path12; with varying inputs {r['us_slave_direct_varying']:.1f} us in "
                  f"the slave = {r['us_model_arithmetic']:.1f} us model kernel (RK4 + "
                  f"output) + {bookkeeping:.1f} us bookkeeping (input and domain checks, "
                  f"normalisation, output caching).")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(results, indent=1))
    return results


# --- native C EME FMU (issue 5; maintained with eme_cosim/fmu/native_build.py) -------------
def native_fmu_speed(argv=None):
    """:func:`main` with the native C EME FMUs added, then their C-driver timing, in one run.

    The native FMUs of the presets and identified models join :data:`EXTRA_FMUS`, so the NCL,
    pythonfmu EME and native EME FMUs are all measured by :func:`main`; then each native FMU
    also runs in ``tests/fmu/c_driver/driver.c`` (dlopen, no Python) and
    ``benchmarks/native_speed.py`` prints the ratios (targets: >= 5x the Python EME FMU through
    fmpy, < 1 us per step in C). Run with ``python benchmarks/fmu_speed.py --native``.
    """
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import native_speed

    with tempfile.TemporaryDirectory(prefix="native_speed_") as tmp:
        natives = native_speed.build_native_fmus(pathlib.Path(tmp))
        EXTRA_FMUS.extend((f"native {stem}", result.path)
                          for stem, (result, _) in natives.items())
        results = main(argv)
        native_speed.report_native(results, natives, pathlib.Path(tmp))
    return results
# --- end of the native C EME FMU section ---------------------------------------------------


if __name__ == "__main__":
    logging.basicConfig(level=logging.WARNING)
    if "--native" in sys.argv[1:]:  # native C EME FMU section above (issue 5)
        native_fmu_speed([a for a in sys.argv[1:] if a != "--native"])
    else:
        main()
