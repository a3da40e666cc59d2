"""Demo stage 5: export the NCL and EME models as FMUs, check them with fmpy's validator, and
run the fmpy side-by-side harness on path12 and path3."""

import logging
import pathlib

from ..cosim.report import write_report
from ..cosim.sidebyside import run_side_by_side
from ..errors import FMUBuildError
from ..fmu.pythonfmu_build import build_eme_fmu, build_ncl_fmu, validate
from .identification import case_label

LOG = logging.getLogger(__name__)

HARNESS_PATHS = ("path12", "path3")


def _native_builder():
    """The native C FMU builder, or None (with the reason) where no C compiler exists."""
    from ..fmu.native_build import build_native_fmu, find_compiler
    try:
        find_compiler()
    except FMUBuildError as exc:
        return None, str(exc)
    return build_native_fmu, None


def export_and_cosimulate(run, data, models):
    """Build every FMU, validate it, and run the harness.

    Parameters
    ----------
    run : DemoRun
        The demo run (output folder, settings, progress, timings).
    data : dict
        The NCL data of :func:`~eme_cosim.study.ncl_data.generate_ncl_data`.
    models : dict
        ``{(path, alpha): EMEModel}`` of :func:`~eme_cosim.study.identification.identify_models`.

    Returns
    -------
    dict
        ``{"fmus": {name: {"file", "validator_problems"}}, "native_skipped": str | None,
        "harness": {path: metrics}}``.
    """
    fmus = {"NCL": build_ncl_fmu(run.path("fmus", "NCL.fmu"), dt_s=run.settings.ncl_dt_s)}
    candidates = []
    native, native_skipped = _native_builder()
    for alpha in ("n_HC,A_n", "W_f,A_n"):
        label = case_label("path12", alpha)
        model_file = run.path("models", f"{label}.json")
        name = f"EME_{label}"
        fmus[name] = build_eme_fmu(model_file, run.path("fmus", f"{name}.fmu"))
        candidates.append(run.path("fmus", f"{name}.fmu"))
        if native is not None:
            fmus[f"{name}_native"] = native(model_file, run.path("fmus", f"{name}_native.fmu"))
            candidates.append(run.path("fmus", f"{name}_native.fmu"))
    summary = {"fmus": {}, "native_skipped": native_skipped, "harness": {}}
    for name in fmus:
        path = run.path("fmus", f"{name}.fmu")
        summary["fmus"][name] = {"file": f"fmus/{path.name}", "validator_problems":
                                 validate(path)}
    for path_name in HARNESS_PATHS:
        table = data["inputs"][path_name]
        # the linear-model outputs cost a linearization per read and are not compared: leave
        # them out so the FMU timings measure the engine outputs only
        with run.progress(len(table["time"]), f"harness {path_name}") as bar:
            result = run_side_by_side(run.path("fmus", "NCL.fmu"), candidates, table,
                                      step_s=0.01, progress=bar, record_linear=False)
        # the run folder is renamed to --out at the end: record where the FMUs will be
        for fmu_run in [result.reference, *result.candidates]:
            fmu_run.fmu = str(run.settings.out_dir / "fmus" / pathlib.Path(fmu_run.fmu).name)
        summary["harness"][path_name] = write_report(
            result, run.path("cosim", path_name), title=f"FMU side-by-side validation, "
                                                        f"{path_name}")
    run.results["fmus"] = summary
    return summary
