"""The main job: the paper's whole study on our engine (``eme-cosim demo``, ``make demo``).

Stages: (1) NCL data, (2) identification, (3) validation / Table 3, (4) linearization and
stability, (5) FMUs and the fmpy harness, (5b) the EME-designed controller in closed loop on
the NCL FMU, (6) the paper's presets on our engine, (7) the HTML
report. Every run recomputes everything into a fresh temporary folder beside the output
directory, renamed to it only when the whole run succeeded: nothing stale is reused, and
nothing the demo did not write is deleted (an existing output folder is replaced only if it
carries the marker of a previous run, :func:`eme_cosim.data.atomic.atomic_dir`).
"""

from ..data.atomic import atomic_dir
from ..engine import load_turbofan
from .closed_loop import closed_loop_study
from .context import DemoRun, DemoSettings
from .fmus import export_and_cosimulate
from .identification import identify_models
from .linearization import linearization_study
from .ncl_data import generate_ncl_data
from .presets import compare_presets
from .report import write_report
from .validation import validate_models


def run_demo(out_dir, fast=False, quiet=False):
    """Run the whole study into *out_dir*.

    Parameters
    ----------
    out_dir : path-like
        Output folder; ``index.html`` and ``metrics.json`` are written at its top. It must
        not exist, be empty, or have been written by a previous demo run.
    fast : bool
        Reduced run (see :class:`DemoSettings`), used by the end-to-end test.
    quiet : bool
        No progress display.

    Returns
    -------
    dict
        The results written to ``metrics.json``.

    Raises
    ------
    eme_cosim.data.atomic.OutputRefused
        If *out_dir* is a non-empty folder without the marker of a previous run (refused
        before anything is computed).
    """
    settings = DemoSettings.create(out_dir, fast=fast, quiet=quiet)
    with atomic_dir(settings.out_dir, "demo") as work_dir:
        return _run_stages(DemoRun(settings, work_dir))


def _run_stages(run):
    """Every stage of the study into ``run.out``; the results."""
    engine = load_turbofan()
    data = run.run_stage(1, "NCL data", generate_ncl_data, engine)
    models = run.run_stage(2, "identification", identify_models, engine, data)
    run.run_stage(3, "validation", validate_models, engine, data, models)
    run.run_stage(4, "linearization", linearization_study, engine, data, models)
    run.run_stage(5, "FMUs and harness", export_and_cosimulate, data, models)
    run.run_stage("5b", "closed loop", closed_loop_study, engine)
    run.run_stage(6, "paper presets", compare_presets, engine, data)
    run.results["timing"] = _timing(run)
    run.run_stage(7, "report", write_report, models)
    run.results["stage_wall_s"] = dict(run.timings_s)
    run.results["settings"] = {"fast": run.settings.fast, "grid_levels": run.settings.grid_levels,
                               "ncl_dt_s": run.settings.ncl_dt_s}
    run.write_json("metrics.json", run.results)
    return run.results


def _timing(run):
    """NCL real-time factor and EME/NCL speed ratios, in-process and as FMUs (path12)."""
    ncl_rtf = run.results["ncl"]["ncl_realtime_factor"]["path12"]
    eme_rtf = run.results["validation"]["eme_realtime_factor"]
    harness = run.results["fmus"]["harness"]["path12"]
    timing = {"ncl_realtime_factor_path12": ncl_rtf}
    for key, rtf in eme_rtf.items():
        if key.endswith("@path12") and key.startswith("path12_"):
            timing[f"in-process speed ratio EME/NCL ({key})"] = rtf / ncl_rtf
    ref_wall = harness["reference"]["wall_s"]
    for name, entry in harness["candidates"].items():
        timing[f"FMU speed ratio {name}/NCL"] = ref_wall / entry["wall_s"]
    return timing
