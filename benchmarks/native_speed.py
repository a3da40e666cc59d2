"""Benchmark of the native C EME FMU (issue 5), run inside ``benchmarks/fmu_speed.py``.

``python benchmarks/native_speed.py`` (or ``python benchmarks/fmu_speed.py --native``) builds
the native C FMUs of the paper presets and of every identified model, adds them to
``fmu_speed``'s run, so that the NCL FMU, the pythonfmu EME FMUs and the native EME FMUs are
all measured in one run through fmpy on path12 (set 2 inputs, get 3 outputs, fmi2DoStep per
0.01-s step), then drives each native FMU through the C driver
``tests/fmu/c_driver/driver.c`` (dlopen, no Python; the same calls per step) and prints:

- per native FMU: time per step through fmpy and in the C driver, and the ratios to the
  Python EME FMU of the same model (target >= 5x through fmpy) and to the NCL FMU;
- whether the C driver stays under 1 microsecond per step (target).

Through fmpy the native FMU's time is almost all fmpy's ctypes call cost; the C driver shows
what the model costs.
"""

import logging
import pathlib
import shutil
import subprocess
import sys
import zipfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
DRIVER_SOURCE = ROOT / "tests" / "fmu" / "c_driver" / "driver.c"
STEP_S = 0.01
MAIN_OUTPUTS = ("n_HC", "n_LC", "EPR")
TARGET_VS_PYTHON = 5.0
TARGET_C_NS = 1000.0

LOG = logging.getLogger("native_speed")


def model_files():
    """The paper presets and the identified models, ``{stem: path}``."""
    files = sorted((ROOT / "models" / "presets").glob("paper_*.json"))
    files += sorted((ROOT / "models" / "identified").glob("*.json"))
    return {f.stem: f for f in files}


def build_native_fmus(folder):
    """Native FMUs of :func:`model_files` in *folder*: ``{stem: (NativeBuildResult, model
    path)}``."""
    from eme_cosim.fmu.native_build import build_native_fmu

    return {stem: (build_native_fmu(path, folder / f"native_{stem}.fmu"), path)
            for stem, path in model_files().items()}


def build_driver(folder):
    """Compile the C driver into *folder*; None (with a warning) without a C compiler."""
    from eme_cosim.fmu.native_build import fmi_header_dir

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        LOG.warning("no C compiler: the C driver timing is skipped")
        return None
    driver = folder / "driver"
    subprocess.run([cc, "-std=c99", "-O2", "-Wall", "-Wextra", f"-I{fmi_header_dir()}",
                    str(DRIVER_SOURCE), "-o", str(driver), "-ldl", "-lm"], check=True)
    return driver


def time_c_driver(driver, result, model_path, folder, repeats=20):
    """Nanoseconds per step of a native FMU on path12 in the C driver.

    Parameters
    ----------
    driver : pathlib.Path
        The compiled driver (:func:`build_driver`).
    result : eme_cosim.fmu.native_build.NativeBuildResult
    model_path : pathlib.Path
        Its model file (for the reference the driver checks against).
    folder : pathlib.Path
        Work folder.
    repeats : int
        Whole-path runs timed.

    Returns
    -------
    float
    """
    from eme_cosim.data.paths import standard_path
    from eme_cosim.eme.model import EMEModel
    from eme_cosim.fmu import native_sim

    model = EMEModel.load(model_path)
    table = standard_path("path12", STEP_S)
    time_s = np.asarray(table["time"])
    u = {n: np.asarray(table[n]) for n in model.inputs}
    if model.scaling is None:  # preset: the FMU's inputs are normalised
        from eme_cosim.data.scaling import PAPER_INPUT_RANGES, Normalisation
        paper = Normalisation(PAPER_INPUT_RANGES)
        u = {n: paper.to_norm(n, v) for n, v in u.items()}
    in_names = [n if model.scaling is not None else f"{n}_norm" for n in model.inputs]
    ref_table = {"time": time_s, **{n: u[n] for n in model.inputs}}
    ref = native_sim.simulate(model, ref_table, dt_max_s=STEP_S)   # auto: compiled if possible
    ref_n = np.column_stack([model.to_norm(o, ref[o]) for o in MAIN_OUTPUTS])
    work = folder / f"driver_{result.model_identifier}"
    work.mkdir()
    np.savetxt(work / "in.csv", np.column_stack([time_s] + [u[n] for n in model.inputs]),
               delimiter=",", header="time," + ",".join(in_names), comments="", fmt="%.17g")
    np.savetxt(work / "ref.csv", np.column_stack([time_s, ref_n]), delimiter=",",
               header="time," + ",".join(MAIN_OUTPUTS), comments="", fmt="%.17g")
    with zipfile.ZipFile(result.path) as zf:
        zf.extractall(work / "fmu")
    itf = result.interface
    library = work / "fmu" / "binaries" / "linux64" / f"{result.model_identifier}.so"
    proc = subprocess.run(
        [str(driver), str(library), result.guid, str(work / "in.csv"), str(work / "ref.csv"),
         ",".join(str(itf.by_name(n).value_reference) for n in in_names),
         ",".join(str(itf.by_name(f"{o}_norm").value_reference) for o in MAIN_OUTPUTS),
         "1e-9", str(repeats)], capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"C driver failed on {result.path}: {proc.stdout} {proc.stderr}")
    for line in proc.stdout.splitlines():
        if line.startswith("ns_per_step"):
            return float(line.split()[1])
    raise RuntimeError(f"C driver printed no timing: {proc.stdout}")


def report_native(results, natives, folder, repeats=20):
    """Print the native FMUs' comparison after ``fmu_speed.main`` measured everything.

    Parameters
    ----------
    results : list of dict
        ``fmu_speed.main``'s rows (labels ``NCL``, ``EME <stem>``, ``native <stem>``).
    natives : mapping
        :func:`build_native_fmus`'s result.
    folder : pathlib.Path
        Work folder for the C driver.
    repeats : int
        Whole-path runs per native FMU in the C driver.

    Returns
    -------
    list of dict
        One row per native FMU with the times and ratios.
    """
    rows = {r["label"]: r for r in results}
    ncl = rows.get("NCL")
    driver = build_driver(folder)
    summary = []
    print(f"\nNative C EME FMU (issue 5): path12, per 0.01-s step; targets >= "
          f"{TARGET_VS_PYTHON:.0f}x the Python EME FMU through fmpy, < 1 us in C")
    print(f"{'model':22s} {'fmpy us':>8s} {'C us':>7s} {'vs Python':>10s} {'vs NCL':>8s}")
    for stem, (result, model_path) in natives.items():
        native = rows[f"native {stem}"]
        python = rows.get(f"EME {stem}")
        c_ns = time_c_driver(driver, result, model_path, folder, repeats) if driver else None
        ratio = python["us_per_step"] / native["us_per_step"] if python else None
        vs_ncl = ncl["us_per_step"] / native["us_per_step"] if ncl else None
        summary.append({"model": stem, "fmpy_us": native["us_per_step"],
                        "c_driver_ns": c_ns, "vs_python": ratio, "vs_ncl": vs_ncl})
        print(f"{stem:22s} {native['us_per_step']:8.2f} "
              f"{(c_ns / 1000 if c_ns else float('nan')):7.3f} "
              f"{(ratio or float('nan')):9.1f}x {(vs_ncl or float('nan')):7.0f}x")
    ratios = [s["vs_python"] for s in summary if s["vs_python"]]
    c_times = [s["c_driver_ns"] for s in summary if s["c_driver_ns"]]
    if ratios:
        print(f"native vs Python EME FMU through fmpy: at least {min(ratios):.1f}x "
              f"({'met' if min(ratios) >= TARGET_VS_PYTHON else 'NOT met'})")
    if c_times:
        print(f"C driver: at most {max(c_times):.0f} ns per step "
              f"({'met' if max(c_times) < TARGET_C_NS else 'NOT met'}); through fmpy the "
              f"rest is fmpy's ctypes call layer")
    return summary


def main(argv=None):
    """Run ``fmu_speed`` with the native FMUs added, then the C driver (one run)."""
    sys.path.insert(0, str(ROOT / "benchmarks"))
    import fmu_speed

    return fmu_speed.native_fmu_speed(argv)


if __name__ == "__main__":
    logging.basicConfig(level=logging.WARNING)
    main(sys.argv[1:])
