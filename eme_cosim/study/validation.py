"""Demo stage 3: validate the identified models against the NCL responses (paper Table 3,
Figures 9, 13, 16) in normalised units."""

import time

from ..data.table import write_table
from ..data.variables import ENGINE_INPUTS
from ..eme.metrics import compare_responses
from ..fmu import native_sim
from ..report.plots import plot_response
from .context import TABLE3_CASES
from .identification import case_label
from .paper_reference import TABLE3

OUTPUTS = ("n_HC", "n_LC", "EPR")
INPUTS = ENGINE_INPUTS


def evaluation_path(identification_path):
    """The path a case is scored on in Table 3: its own, noise-free for the noisy case."""
    return "path12" if identification_path == "path12-noise" else identification_path


def validate_models(run, engine, data, models):
    """Table 3 rows (ours beside the paper's), path3 rows, and the response figures.

    Parameters
    ----------
    run : DemoRun
        The demo run (output folder, settings, progress, timings).
    engine : Turbofan
        The NCL engine.
    data : dict
        The NCL data of :func:`~eme_cosim.study.ncl_data.generate_ncl_data`.
    models : dict
        ``{(path, alpha): EMEModel}`` of :func:`~eme_cosim.study.identification.identify_models`.

    Returns
    -------
    dict
        ``{"table3": [row, ...], "path3": [row, ...], "eme_realtime_factor": {...}}``; a row is
        ``{"path", "alpha", "output", "ours": {metrics}, "paper": {sse, rmse, r2} | None}``.
    """
    rows, path3_rows, sims, rtf = [], [], {}, {}
    for path_name, alpha in TABLE3_CASES:
        model = models[(path_name, alpha)]
        for scored_on, target in ((evaluation_path(path_name), rows), ("path3", path3_rows)):
            if scored_on == "path3" and path_name != "path12":
                continue
            start = time.perf_counter()
            sim = native_sim.simulate(model, data["inputs"][scored_on])
            duration_s = sim["time"][-1] - sim["time"][0]
            rtf[f"{case_label(path_name, alpha)}@{scored_on}"] = \
                duration_s / (time.perf_counter() - start)
            write_table(run.path("data", f"{case_label(path_name, alpha)}_on_{scored_on}.csv"),
                        sim)
            sims[(path_name, alpha, scored_on)] = sim
            metrics = compare_responses(data["responses"][scored_on], sim, OUTPUTS,
                                        inputs=INPUTS, scaling=engine.scaling)
            paper = TABLE3.get((path_name, alpha)) if target is rows else None
            for output in OUTPUTS:
                target.append({"path": path_name, "scored_on": scored_on, "alpha": alpha,
                               "output": output, "ours": metrics[output],
                               "paper": _paper_triple(paper, output)})
    _response_figures(run, engine, data, sims)
    result = {"table3": rows, "path3": path3_rows, "eme_realtime_factor": rtf}
    run.results["validation"] = result
    return result


def _paper_triple(paper, output):
    if not paper:
        return None
    sse, rmse, r2 = paper[output]
    return {"sse": sse, "rmse": rmse, "r2": r2}


def _response_figures(run, engine, data, sims):
    """Figure 9 (alpha n_HC,A_n on path12), 13 (W_f,A_n on path12), 16 (both on path3)."""
    scaling = engine.scaling
    figures = {"fig9": ("path12", [("path12", "n_HC,A_n")]),
               "fig13": ("path12", [("path12", "W_f,A_n")]),
               "fig16": ("path3", [("path12", "n_HC,A_n"), ("path12", "W_f,A_n")]),
               "fig14": ("path12", [("path12-noise", "n_HC,A_n")])}
    for key, (scored_on, cases) in figures.items():
        reference = data["responses"][scored_on]
        for output in OUTPUTS:
            candidates = {f"EME alpha=({alpha})" + (" noise" if "noise" in p else ""):
                          scaling.to_norm(output, sims[(p, alpha, scored_on)][output])
                          for p, alpha in cases}
            name = f"{key}_{scored_on}_{output}"
            run.figures[name] = plot_response(reference["time"], output, "NCL",
                                              scaling.to_norm(output, reference[output]),
                                              candidates, run.path("figures", f"{name}.png"))
