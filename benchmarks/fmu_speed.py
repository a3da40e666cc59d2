"""Speed of the FMUs through fmpy on path12: time per communication step, real-time factor.

Builds (into a temporary folder) the NCL FMU and the pythonfmu EME FMUs of the paper presets
and of every identified model in ``models/identified/``, then drives each one alone through
fmpy on path12 (180 s, communication step 0.01 s, 18 000 steps), setting both inputs, reading
the three main outputs (n_HC, n_LC, EPR, physical or normalised) and calling fmi2DoStep at
every point, exactly as the validation harness does. All FMUs are measured in one run and
the EME/NCL speed ratio is printed per EME FMU. For the EME FMUs it also splits the time per
step into fmi2SetReal, fmi2GetReal and fmi2DoStep, and measures the model arithmetic alone
(``EMEModel.step`` sub-steps and ``EMEModel.output`` in-process) to say how much of the FMU
time is the model and how much the pythonfmu/fmpy call layers.

Usage::

    .venv/bin/python benchmarks/fmu_speed.py [--json results.json] [--fmu extra.fmu ...]

``--fmu`` adds already-built FMUs to the same run (e.g. the native EME FMU); an extension
may also append ``(label, path)`` pairs to :data:`EXTRA_FMUS` before calling :func:`main`.
"""

import argparse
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

#: ``(label, path)`` of further FMUs to measure in the same run (native FMU extension hook).
EXTRA_FMUS = []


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


def model_arithmetic_us(model_path, table, n_probe=3000):
    """Microseconds per step of the EME arithmetic alone (one RK4 step + one output)."""
    from eme_cosim.eme.model import EMEModel

    model = EMEModel.load(model_path)
    # paper presets have no scaling: their inputs are the paper's normalised ones
    scaling = model.scaling or Normalisation(PAPER_INPUT_RANGES)
    u = np.column_stack([scaling.to_norm(name, table[name]) for name in model.inputs])
    x = model.steady_state(u[0])
    clock = time.perf_counter
    start = clock()
    for k in range(n_probe):
        model.output(x, u[k])
        x = model.step(x, u[k], STEP_S)
    return 1e6 * (clock() - start) / n_probe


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
    results = []
    with tempfile.TemporaryDirectory(prefix="fmu_speed_") as tmp:
        entries = build_all(pathlib.Path(tmp))
        entries.append(("pythonfmu floor (no-op)", "floor", build_floor(pathlib.Path(tmp)),
                        None))
        entries += [(label, "extra", pathlib.Path(p), None) for label, p in EXTRA_FMUS]
        entries += [(pathlib.Path(p).stem, "extra", pathlib.Path(p), None) for p in args.fmu]
        for label, kind, path, model in entries:
            row = {"label": label, "kind": kind, **measure(path, table)}
            if model is not None:
                row["us_model_arithmetic"] = model_arithmetic_us(model, table)
            results.append(row)
    ncl = next(r for r in results if r["kind"] == "ncl")
    if "floor" not in [r["kind"] for r in results]:
        raise RuntimeError("the floor FMU is missing from the run")
    print(f"path12: {ncl['steps']} steps of {STEP_S} s through fmpy "
          f"(set 2 inputs, get 3 outputs, fmi2DoStep)\n")
    print(f"{'FMU':28s} {'us/step':>9s} {'RTF':>8s} {'NCL/this':>9s} {'set':>6s} {'get':>6s} "
          f"{'doStep':>7s} {'model':>6s}")
    for r in results:
        r["speedup_vs_ncl"] = ncl["us_per_step"] / r["us_per_step"]
        model = f"{r['us_model_arithmetic']:6.1f}" if "us_model_arithmetic" in r else "     -"
        print(f"{r['label']:28s} {r['us_per_step']:9.1f} {r['realtime_factor']:8.1f} "
              f"{r['speedup_vs_ncl']:9.2f} {r['us_set']:6.1f} {r['us_get']:6.1f} "
              f"{r['us_step']:7.1f} {model}")
    eme = [r for r in results if r["kind"] == "eme"]
    if eme:
        worst = min(r["speedup_vs_ncl"] for r in eme)
        print(f"\nEME FMUs are {worst:.1f}x faster than the NCL FMU or more "
              f"(target {TARGET_RATIO:.0f}x: {'met' if worst >= TARGET_RATIO else 'NOT met'}).")
        floor = next(r for r in results if r["kind"] == "floor")
        print(f"A do-nothing pythonfmu FMU takes {floor['us_per_step']:.1f} us per step (fmpy "
              f"ctypes + pythonfmu C++ -> Python calls): at most "
              f"{ncl['us_per_step'] / floor['us_per_step']:.1f}x the NCL with zero model cost.")
        for r in eme:
            rest = r["us_per_step"] - r["us_model_arithmetic"] - floor["us_per_step"]
            print(f"Where a step of {r['label']} goes: {floor['us_per_step']:.1f} us call "
                  f"layers, {r['us_model_arithmetic']:.1f} us model arithmetic (RK4 + output), "
                  f"{rest:.1f} us slave bookkeeping (input checks, domain check, caching).")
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
