"""Benchmark: the native C EME FMU against the Python EME FMU and the NCL FMU (issue 5).

``python benchmarks/native_speed.py`` builds, in a temporary folder, the native and the
pythonfmu FMUs of the paper preset alpha = (n_HC, A_n) and the NCL FMU, and prints, in one
run, the time per communication step (0.01 s) on path12:

- each FMU through fmpy (set inputs, fmi2DoStep, get the physical/normalised outputs), with
  the real-time factor,
- the native FMU through the C driver ``tests/fmu/c_driver/driver.c`` (dlopen, no Python),
- the ratios. Targets: native >= 5x faster than the Python EME FMU through fmpy, and
  < 1 microsecond per step in the C driver.

Through fmpy the native FMU's time is mostly fmpy's own per-call cost (ctypes argument
conversion of three FMI calls per step); the C driver shows what the model itself costs.
The NCL FMU is timed on ``--ncl-steps`` steps from 9.5 s, across path12's first input step
(it is slow by design; a whole path would take minutes).
:func:`native_fmu_benchmark` is the reusable part (``benchmarks/fmu_speed.py`` may call it).
"""

import argparse
import logging
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile

import numpy as np

REPO_ROOT = pathlib.Path(__file__).resolve().parents[1]
PRESET = REPO_ROOT / "models" / "presets" / "paper_nhc_an.json"
DRIVER_SOURCE = REPO_ROOT / "tests" / "fmu" / "c_driver" / "driver.c"
STEP_S = 0.01
#: First row of the NCL timing window (9.5 s: half a second before path12's first step).
NCL_WINDOW_START = 950

LOG = logging.getLogger("native_speed")


def time_fmpy(fmu_path, inputs, outputs, n_steps):
    """Seconds per communication step of *fmu_path* through fmpy (set, step, get).

    Parameters
    ----------
    fmu_path : path-like
    inputs : mapping of str to numpy.ndarray
        FMU input name -> values per step.
    outputs : sequence of str
        Outputs read after every step.
    n_steps : int

    Returns
    -------
    float
    """
    from eme_cosim.cosim.runner import FmuRunner

    names = list(inputs)
    with FmuRunner(fmu_path) as runner:
        runner.initialize({n: float(inputs[n][0]) for n in names})
        refs_in = [runner.vr[n] for n in names]
        refs_out = [runner.vr[n] for n in outputs]
        fmu = runner.fmu
        rows = np.column_stack([inputs[n] for n in names]).tolist()
        start = time.perf_counter()
        for k in range(n_steps):
            fmu.setReal(refs_in, rows[k])
            fmu.doStep(k * STEP_S, STEP_S)
            fmu.getReal(refs_out)
        return (time.perf_counter() - start) / n_steps


def time_c_driver(native_result, inputs_norm, reference_norm, outputs, repeats, workdir):
    """Nanoseconds per step of the native FMU in the C driver (None without a compiler).

    Parameters
    ----------
    native_result : eme_cosim.fmu.native_build.NativeBuildResult
    inputs_norm : tuple
        ``(time, W_f_norm, A_n_norm)``.
    reference_norm : numpy.ndarray
        ``(n, r)`` reference outputs for the driver's check.
    outputs : sequence of str
        Output names read every step.
    repeats : int
        Runs of the whole path timed.
    workdir : pathlib.Path

    Returns
    -------
    float or None
    """
    from eme_cosim.fmu.native_build import fmi_header_dir

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        LOG.warning("no C compiler: C driver timing skipped")
        return None
    driver = workdir / "driver"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", f"-I{fmi_header_dir()}",
                    str(DRIVER_SOURCE), "-o", str(driver), "-ldl", "-lm"], check=True)
    time_s, wf, an = inputs_norm
    np.savetxt(workdir / "in.csv", np.column_stack([time_s, wf, an]), delimiter=",",
               header="time,W_f_norm,A_n_norm", comments="", fmt="%.17g")
    np.savetxt(workdir / "ref.csv", np.column_stack([time_s, reference_norm]), delimiter=",",
               header="time," + ",".join(outputs), comments="", fmt="%.17g")
    unzip = workdir / "native"
    with zipfile.ZipFile(native_result.path) as zf:
        zf.extractall(unzip)
    itf = native_result.interface
    library = unzip / "binaries" / "linux64" / f"{native_result.model_identifier}.so"
    proc = subprocess.run(
        [str(driver), str(library), native_result.guid, str(workdir / "in.csv"),
         str(workdir / "ref.csv"),
         ",".join(str(itf.by_name(n).value_reference) for n in ("W_f_norm", "A_n_norm")),
         ",".join(str(itf.by_name(n).value_reference) for n in outputs), "1e-10",
         str(repeats)], capture_output=True, text=True, check=True)
    for line in proc.stdout.splitlines():
        if line.startswith("ns_per_step"):
            return float(line.split()[1])
    raise RuntimeError(f"C driver printed no timing: {proc.stdout}")


def native_fmu_benchmark(workdir, ncl_steps=300, driver_repeats=20):
    """Time the native, Python EME and NCL FMUs on path12 in one run.

    Parameters
    ----------
    workdir : path-like
        Folder for the FMUs and the driver.
    ncl_steps : int
        Steps of the NCL FMU timed (0: skip the NCL FMU).
    driver_repeats : int
        Whole-path runs timed in the C driver.

    Returns
    -------
    dict
        ``{"native_fmpy_s", "python_fmpy_s", "ncl_fmpy_s", "native_c_ns", ...}`` per step.
    """
    from eme_cosim.data.paths import normalised_path, standard_path
    from eme_cosim.data.table import Table
    from eme_cosim.eme.model import EMEModel
    from eme_cosim.fmu.native_build import build_native_fmu
    from eme_cosim.fmu.pythonfmu_build import build_eme_fmu, build_ncl_fmu

    workdir = pathlib.Path(workdir)
    model = EMEModel.load(PRESET)
    native = build_native_fmu(PRESET, workdir / "native.fmu")
    python = build_eme_fmu(PRESET, workdir / "python.fmu")
    time_s, wf, an = normalised_path("path12")
    n_steps = len(time_s) - 1
    inputs = {"W_f_norm": wf, "A_n_norm": an}
    outputs = [o + "_norm" for o in model.outputs]
    results = {"steps": n_steps}
    results["native_fmpy_s"] = time_fmpy(native.path, inputs, outputs, n_steps)
    results["python_fmpy_s"] = time_fmpy(python.path, inputs, outputs, n_steps)
    ref = model.simulate(Table(time=time_s, W_f=wf, A_n=an), dt_max_s=STEP_S)
    results["native_c_ns"] = time_c_driver(
        native, (time_s, wf, an), np.column_stack([ref[o] for o in model.outputs]), outputs,
        driver_repeats, workdir)
    results["ncl_fmpy_s"] = None
    if ncl_steps > 0:
        try:
            ncl = build_ncl_fmu(workdir / "ncl.fmu", dt_s=STEP_S)
        except Exception as exc:  # noqa: BLE001 - report and go on without the NCL
            LOG.warning("NCL FMU not built (%s): its timing is skipped", exc)
        else:
            # a window across the first input step of path12 (9.5 s .. ): the NCL solver
            # works hardest in transients, a plateau alone would flatter it
            path = standard_path("path12")
            first = NCL_WINDOW_START
            results["ncl_fmpy_s"] = time_fmpy(
                ncl.path, {"W_f": np.asarray(path["W_f"])[first:],
                           "A_n": np.asarray(path["A_n"])[first:]},
                ["n_HC", "n_LC", "EPR"], min(ncl_steps, n_steps - first))
    return results


def report(results):
    """Lines of text for :func:`native_fmu_benchmark` results."""
    us = 1e6
    native, python, ncl = (results["native_fmpy_s"], results["python_fmpy_s"],
                           results["ncl_fmpy_s"])
    lines = [f"path12, {results['steps']} steps of {STEP_S} s (per communication step):",
             f"  native C EME FMU, fmpy      {native * us:9.2f} us  "
             f"(real-time factor {STEP_S / native:,.0f})",
             f"  Python EME FMU, fmpy        {python * us:9.2f} us  "
             f"(real-time factor {STEP_S / python:,.0f})"]
    if ncl is not None:
        lines.append(f"  NCL FMU, fmpy               {ncl * us:9.2f} us  "
                     f"(real-time factor {STEP_S / ncl:,.1f})")
    c_ns = results["native_c_ns"]
    if c_ns is not None:
        lines.append(f"  native C EME FMU, C driver  {c_ns / 1000:9.3f} us  "
                     f"(target < 1 us: {'met' if c_ns < 1000 else 'NOT met'})")
    ratio = python / native
    lines.append(f"  native vs Python EME FMU through fmpy: {ratio:.1f}x faster "
                 f"(target >= 5x: {'met' if ratio >= 5 else 'NOT met'})")
    if ncl is not None:
        lines.append(f"  native vs NCL FMU through fmpy: {ncl / native:,.0f}x faster")
    if c_ns is not None:
        lines.append(f"  fmpy overhead on the native FMU: {native * 1e9 / c_ns:.0f}x the C "
                     f"driver's time (ctypes calls, not the model)")
    return lines


def main(argv=None):
    """Run the benchmark and print the results."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ncl-steps", type=int, default=300,
                        help="NCL FMU steps to time (0: skip; default 300)")
    parser.add_argument("--repeats", type=int, default=20,
                        help="whole-path runs in the C driver (default 20)")
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    with tempfile.TemporaryDirectory(prefix="native_speed_") as tmp:
        results = native_fmu_benchmark(tmp, ncl_steps=args.ncl_steps,
                                       driver_repeats=args.repeats)
    for line in report(results):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
