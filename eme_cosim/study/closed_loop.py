"""Demo stage 5b: the EME-designed controller in closed loop on the NCL FMU (issue 10).

Designs on the committed control model ``models/control/ncl_local_wf_an_t4.json`` (the
local-method EME with T_t4; the demo's own models have no T_t4 output) the EME gain schedule,
fixed mid-point gains and the NCL oracle schedule, runs ``burst`` and ``epr-step`` with each
on the NCL FMU of stage 5 (the reference law as the controller, fmpy master of
:mod:`..cosim.closed_loop`), and reports the metrics side by side with one overlay figure per
scenario. About 10 s of the demo (six 10-s closed-loop runs of the NCL FMU and the oracle's
11 engine linearizations). Separate from the other stages: :func:`closed_loop_study` adds
``run.results["closed_loop"]``, :func:`closed_loop_section` is the report section.
"""

from ..control.design import design, python_control
from ..control.scenarios import Scenario
from ..cosim.closed_loop import FmuPlant, LawController, run_closed_loop, scenario_metrics
from ..data.locations import models_dir
from ..eme.model import EMEModel
from ..errors import ControllerFileError
from ..report.html import escape, image, table

SCENARIOS = ("burst", "epr-step")
SCHEDULES = ("eme", "fixed", "oracle")
CONTROL_MODEL = "ncl_local_wf_an_t4.json"
STYLES = {"eme": "b-", "fixed": "g--", "oracle": "r:"}


def closed_loop_study(run, engine):
    """Design the three schedules, run the scenarios on the NCL FMU, plot and record.

    Parameters
    ----------
    run : DemoRun
        Needs ``fmus/NCL.fmu`` (stage 5).
    engine : Turbofan
        The NCL, for the oracle's linear models.

    Returns
    -------
    dict
        ``{"model", "designs": {schedule: {...}}, "scenarios": {name: {schedule: metrics}},
        "figures": {name: path relative to the report}}`` (also ``run.results["closed_loop"]``), or ``{"skipped":
        reason}`` without python-control (the optional ``control`` extra).
    """
    try:
        python_control()
    except ControllerFileError as exc:
        run.results["closed_loop"] = {"skipped": str(exc)}
        return run.results["closed_loop"]
    path = models_dir() / "control" / CONTROL_MODEL
    model = EMEModel.load(path)
    ctrls = {s: design(model, schedule=s, engine=engine) for s in SCHEDULES}
    out = {"model": f"models/control/{CONTROL_MODEL}",
           "designs": {s: {"min_damping": c.report["min_damping"],
                           "all_stable_on_eme": c.report["all_stable_on_eme"]}
                       for s, c in ctrls.items()},
           "scenarios": {}, "figures": {}}
    for name in SCENARIOS:
        sc = Scenario(name)
        tables = {}
        for sched, c in ctrls.items():
            plant = FmuPlant(run.path("fmus", "NCL.fmu"))
            try:
                res = run_closed_loop(plant, LawController(c, 0.01), sc)
            finally:
                plant.close()
            met = scenario_metrics(res, sc, c)
            met.pop("timing_s", None)
            out["scenarios"].setdefault(name, {})[sched] = met
            tables[sched] = res["table"]
        png = _overlay(run, name, sc.output, tables)
        # relative to the report folder: the run is built in a temporary sibling
        out["figures"][name] = f"cosim/{png.name}"
    run.results["closed_loop"] = out
    return out


def _overlay(run, name, output, tables):
    from ..report.plots import pyplot, save_time_plot

    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 3.2))
    first = next(iter(tables.values()))
    ref = "n_LC_ref" if output == "n_LC" else "EPR_ref"
    ax.plot(first["time"], first[ref], "k-", linewidth=0.8, label="reference")
    for sched, tab in tables.items():
        ax.plot(tab["time"], tab[output], STYLES[sched], linewidth=1.2, label=sched)
    return save_time_plot(plt, fig, ax, output, run.path("cosim", f"closed_loop_{name}.png"))


def closed_loop_section(run):
    """HTML of the closed-loop section (empty note when the stage did not run)."""
    cl = run.results.get("closed_loop")
    if not cl:
        return "<p>Closed loop not run.</p>"
    if "skipped" in cl:
        return f"<p>Closed loop skipped: {escape(cl['skipped'])}</p>"
    rows = []
    for name, per in cl["scenarios"].items():
        for sched, m in per.items():
            n, e = m["outputs"]["n_LC"], m["outputs"]["EPR"]
            rows.append([name, sched, n["t95_s"], n["overshoot_percent"], n["settling_time_s"],
                         n["coupling_percent"], e["t95_s"], e["settling_time_s"],
                         max(n["steady_error_percent"], e["steady_error_percent"]),
                         m["limits"]["T_t4"]["seconds_over"] + m["limits"]["n_HC"]["seconds_over"]])
    damping = ", ".join(f"{s} {d['min_damping']:.3f}" for s, d in cl["designs"].items())
    return (f"<p>Controllers designed on {escape(cl['model'])} (the local-method EME with "
            f"T_t4): the EME gain schedule (LQI at 11 points on n_LC), fixed mid-point gains, "
            f"and the oracle designed on the NCL's own linear models; each on the NCL FMU "
            f"(minimum local damping: {escape(damping)}). Percentages of the commanded change; "
            f"coupling in % of the n_LC range. docs/control.md has the full comparison "
            f"(benchmarks/control_compare.py).</p>"
            + table(["scenario", "schedule", "n_LC t95 [s]", "n_LC overshoot %",
                     "n_LC settling [s]", "n_LC coupling %", "EPR t95 [s]",
                     "EPR settling [s]", "worst steady error %", "s over limits"],
                    rows, name_columns=2)
            + "".join(image(run.out / p, f"closed loop {n}") for n, p in cl["figures"].items()))
