"""Demo stage 5b: the EME-designed controller in closed loop on the NCL FMU (issue 10).

Designs on the committed control model ``models/control/ncl_local_wf_an_t4.json`` (the
local-method EME with T_t4; the demo's own models have no T_t4 output) the EME gain schedule,
fixed mid-point gains and the NCL oracle schedule, runs ``burst`` and ``epr-step`` with each
on the NCL FMU of stage 5 (the reference law as the controller, fmpy master of
:mod:`..cosim.closed_loop`), and reports the metrics side by side with one overlay figure per
scenario. Then where the schedule is visibly better than fixed gains: the three schedules
designed for the ``open-nozzle`` operating line (the nozzle opens with power; the NCL's local
models change more along it), the 6-s ``step-low`` scenario, EPR overlaid (along the default
line fixed gains are within 5 % of the schedule). About 10 s of the demo (six 10-s and three
6-s closed-loop runs of the NCL FMU and the oracles' 22 engine linearizations). Separate from
the other stages: :func:`closed_loop_study` adds ``run.results["closed_loop"]``,
:func:`closed_loop_section` is the report section.

Why the demo does not identify its own T_t4-output local model: it would simulate the 594-s
local-steps design on the NCL (11.4 s CPU) and identify (1.8 s), twice this stage, and give
the committed model (``tests/control/test_control_model.py`` checks that a fresh
identification equals it); the demo's own models have no T_t4 output, which the T_t4 limit
loop is designed on.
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
#: The comparison with fixed gains where the schedule matters: operating line, scenario,
#: output (docs/control.md, "Measured").
OPEN_NOZZLE = {"line": "open-nozzle", "scenario": "step-low", "output": "EPR"}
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
        metrics, tables = _run_all(run, ctrls, sc)
        out["scenarios"][name] = metrics
        png = _overlay(run, name, sc.output, tables)
        # relative to the report folder: the run is built in a temporary sibling
        out["figures"][name] = f"cosim/{png.name}"
    wide = {s: design(model, schedule=s, engine=engine, line=OPEN_NOZZLE["line"])
            for s in SCHEDULES}
    sc = Scenario(OPEN_NOZZLE["scenario"])
    metrics, tables = _run_all(run, wide, sc)
    png = _overlay(run, f"{OPEN_NOZZLE['line']}_{sc.name}", OPEN_NOZZLE["output"], tables)
    out["open_nozzle"] = {**OPEN_NOZZLE, "metrics": metrics, "figure": f"cosim/{png.name}"}
    run.results["closed_loop"] = out
    return out


def _run_all(run, ctrls, sc):
    """Metrics and tables of scenario *sc* on the NCL FMU with each controller of *ctrls*."""
    metrics, tables = {}, {}
    for sched, c in ctrls.items():
        plant = FmuPlant(run.path("fmus", "NCL.fmu"))
        try:
            res = run_closed_loop(plant, LawController(c, 0.01), sc)
        finally:
            plant.close()
        met = scenario_metrics(res, sc, c)
        met.pop("timing_s", None)
        metrics[sched] = met
        tables[sched] = res["table"]
    return metrics, tables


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
            + "".join(image(run.out / p, f"closed loop {n}") for n, p in cl["figures"].items())
            + _open_nozzle_html(run, cl.get("open_nozzle")))


def _open_nozzle_html(run, wide):
    """The open-nozzle comparison: where the schedule is better than fixed gains."""
    if not wide:
        return ""
    out = wide["output"]
    rows = [[s, m["outputs"][out]["overshoot_percent"], m["outputs"][out]["t95_s"],
             m["outputs"][out]["settling_time_s"], m["outputs"]["n_LC"]["settling_time_s"]]
            for s, m in wide["metrics"].items()]
    os_ = {s: wide["metrics"][s]["outputs"][out]["overshoot_percent"] for s in SCHEDULES}
    return (f"<p>Where the schedule is better than fixed gains: the three schedules designed "
            f"for the {escape(wide['line'])} operating line (the nozzle opens with power; the "
            f"NCL's local models change more along it than along the default line, where "
            f"fixed gains are within 5 % of the schedule), scenario "
            f"{escape(wide['scenario'])}: {escape(out)} overshoot {os_['eme']:.3f} % with "
            f"the EME schedule, {os_['fixed']:.3f} % with fixed gains, {os_['oracle']:.3f} % "
            f"with the oracle (of the commanded change).</p>"
            + table(["schedule", f"{out} overshoot %", f"{out} t95 [s]", f"{out} settling [s]",
                     "n_LC settling [s]"], rows, name_columns=1)
            + image(run.out / wide["figure"], f"closed loop, {wide['line']} line, "
                    f"{wide['scenario']}: {out}"))
