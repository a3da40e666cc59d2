"""Demo stage 7: ``index.html``, one self-contained report of the whole study, our numbers
beside the paper's. Every number comes from the run's results (also in ``metrics.json``)."""

import pathlib
import platform

from .. import __version__
from ..data.atomic import write_text
from ..eme.show import format_model
from ..report.html import escape, image, number, page, r2_number, table
from .closed_loop import closed_loop_section
from .paper_reference import EM_ERROR_RANGES

PAPER_NOTE = ("Lv et al. 2021, Energies 14, 6277 (CC BY 4.0). The paper's Table 3 labels the "
              "pressure-ratio output pi_C; it is compared with our EPR.")


def _figs(run, prefix, caption):
    return "".join(image(p, f"{caption}: {key}") for key, p in run.figures.items()
                   if key.startswith(prefix))


def _ncl_section(run):
    ncl = run.results["ncl"]
    rows = [["steady points", ncl["steady_points"]], ["max T_t4 [K]", ncl["T_t4_max_K"]],
            ["min fan surge margin [%]", ncl["SM_fan_min_percent"]],
            ["min HPC surge margin [%]", ncl["SM_HPC_min_percent"]]]
    rows += [[f"NCL real-time factor on {p}", v] for p, v in ncl["ncl_realtime_factor"].items()]
    return (table(["quantity", "value"], rows) + _figs(run, "steady_", "Steady grid (paper "
            "Figs. 2-4)") + _figs(run, "path_", "Input path (paper Figs. 8, 15)"))


def _em_section(run, models):
    # the manifold depends on the steady data only, so the path12 model of each alpha shows it
    rows = []
    for label, summary in run.results["identification"].items():
        if not label.startswith("path12_"):
            continue
        alpha = ",".join(summary["alpha"])
        for name, rep in summary["manifold"]["variables"].items():
            paper = EM_ERROR_RANGES.get(alpha, {}).get(name)
            rows.append([alpha, name, rep["error_min"], rep["error_max"], rep["rmse"],
                         "" if paper is None else number(paper[0]),
                         "" if paper is None or paper[1] is None else number(paper[1])])
    tables = "".join(f"<h3>{escape(m.name)}</h3><pre>{escape(format_model(m))}</pre>"
                     for (p, _), m in models.items() if p == "path12")
    return (table(["alpha", "EM of", "error min", "error max", "RMSE", "paper min",
                   "paper max"], rows, name_columns=2)
            + _figs(run, "em_", "EM fit and absolute error (paper Figs. 5-7, 10-12)")
            + "<p>Coefficient tables (layout of the paper's Tables 2, 4, 5, 6):</p>" + tables)


def _table3_section(run):
    val = run.results["validation"]
    rows = []
    for r in val["table3"]:
        ours, paper = r["ours"], r["paper"] or {}
        rows.append([r["path"], r["alpha"], r["output"], ours["sse"], paper.get("sse", ""),
                     ours["rmse"], paper.get("rmse", ""), r2_number(ours["r2"]),
                     paper.get("r2", ""), ours["max_abs"], ours["fit_percent"]])
    path3 = [[r["path"], r["alpha"], r["output"], r["ours"]["sse"], r["ours"]["rmse"],
              r2_number(r["ours"]["r2"]), r["ours"]["max_abs"], r["ours"]["fit_percent"]]
             for r in val["path3"]]
    return ("<p>" + escape(PAPER_NOTE) + " Each case is scored on its identification path "
            "(path12-noise on the noise-free path12), normalised units.</p>"
            + table(["path", "alpha", "output", "SSE", "paper SSE", "RMSE", "paper RMSE", "R²",
                     "paper R²", "max |error|", "fit %"], rows, name_columns=3)
            + "<h3>Off-design validation on path3</h3>"
            + table(["identified on", "alpha", "output", "SSE", "RMSE", "R²", "max |error|",
                     "fit %"], path3, name_columns=3)
            + _figs(run, "fig", "NCL vs EME, absolute error below (paper Figs. 9, 13, 14, 16)"))


def _methods_section(run):
    comp = run.results["method_comparison"]
    rows = []
    for alpha, methods in comp["methods"].items():
        for method, s in methods.items():
            e = s["eigenvalues"]
            rows.append([alpha, method, 100 * e[0]["median"], 100 * e[0]["max"],
                         100 * e[1]["median"], 100 * e[1]["max"],
                         100 * s["all_eigenvalues_within_5pct"],
                         100 * s["entries"]["A"]["median"], 100 * s["entries"]["B"]["median"]])
    files = ", ".join(f"models/identified/{f}" for f in comp["local_models"].values())
    return ("<p>Completed linear models A(alpha), B(alpha) of the paper's two-step method "
            "(this run's path12 models) and of the local-model method (<code>identify "
            f"--method local --dynamic-degree 3</code>, the committed {escape(files)}) against "
            f"the engine's finite-difference linear models at {comp['points']} points (the "
            "steady grid and its cell midpoints), engine-normalised units. Eigenvalues sorted "
            "by real part (1 = fast) and paired by least relative distance; entries below 10 "
            "% of their matrix's largest are left out of the entry medians.</p>"
            + table(["alpha", "method", "eig 1 median [%]", "eig 1 worst [%]",
                     "eig 2 median [%]", "eig 2 worst [%]", "both within 5 % [% of points]",
                     "A median [%]", "B median [%]"], rows, name_columns=2)
            + _figs(run, "methods_", "Worst eigenvalue error over the input rectangle "
                    "(circled: above 5 %)"))


def _linearization_section(run):
    lin = run.results["linearization"]
    rows = [[alpha, r["steady_min_real"], r["steady_max_real"], r["dense_worst_real"],
             r["dense_points"], "yes" if r["stable"] else "NO"] for alpha, r in lin.items()]
    jac = []
    for alpha, r in lin.items():
        for p in r["jacobians"]:
            rel = p["relative_error"]
            jac.append([alpha, p["W_f"], p["A_n"], rel["A"], rel["B"], rel["C_EPR"],
                        rel["D_EPR"], ", ".join(number(v) for v in p["eig_eme"]),
                        ", ".join(number(v) for v in p["eig_ncl"])])
    return (table(["alpha", "min Re(λ) steady", "max Re(λ) steady", "worst Re(λ) dense grid",
                   "dense points", "stable"], rows)
            + "<p>The paper reports negative real parts at all 100 steady points for both "
              "models (Figs. 17-18).</p>"
            + _figs(run, "eig_", "Real parts of the eigenvalues of A(alpha) (paper Figs. 17-18)")
            + "<h3>EME linearization vs NCL finite-difference Jacobians</h3>"
            + table(["alpha", "W_f [kg/s]", "A_n [m²]", "rel. err A", "rel. err B",
                     "rel. err C(EPR)", "rel. err D(EPR)", "eig EME [1/s]", "eig NCL [1/s]"],
                    jac))


def _fmu_section(run):
    fm = run.results["fmus"]
    rows = [[name, f["file"], "none" if not f["validator_problems"]
             else "; ".join(f["validator_problems"])] for name, f in fm["fmus"].items()]
    note = ("" if fm["native_skipped"] is None
            else f"<p>Native FMUs skipped: {escape(fm['native_skipped'])}</p>")
    parts = [table(["FMU", "file", "fmpy validator problems"], rows, name_columns=3), note]
    for path_name, metrics in fm["harness"].items():
        mrows, trows = [], [["NCL (reference)", metrics["reference"]["wall_s"],
                             metrics["reference"]["realtime_factor"]]]
        for cand, entry in metrics["candidates"].items():
            trows.append([cand, entry["wall_s"], entry["realtime_factor"]])
            for out, m in entry["outputs"].items():
                mrows.append([cand, out, m["sse"], m["rmse"], r2_number(m["r2"]), m["max_abs"],
                              m["fit_percent"]])
        parts.append(f"<h3>Harness on {escape(path_name)}</h3>"
                     + table(["candidate", "output", "SSE", "RMSE", "R²", "max |error|", "fit %"],
                             mrows, name_columns=2)
                     + table(["FMU", "wall time [s]", "real-time factor"], trows))
        folder = run.path("cosim", path_name)
        parts.append("".join(image(p, f"harness {path_name}: {p.stem}")
                             for p in sorted(folder.glob("*.png"))))
    return "".join(parts)


def _presets_section(run):
    rows = [[alpha, name, q["max_abs"], q["rmse"]] for alpha, r in run.results["presets"].items()
            for name, q in r["quantities"].items()]
    return ("<p>The paper's published manifolds (Tables 2 and 5) evaluated at our steady "
            "points, against our steady values, normalised units: how much our engine "
            "resembles the paper's.</p>"
            + table(["alpha", "quantity", "max |paper - ours|", "RMSE"], rows, name_columns=2))


def _timing_section(run):
    t = run.results["timing"]
    rows = [[k, v] for k, v in t.items() if not isinstance(v, dict)]
    rows += [[f"stage: {k}", v] for k, v in run.timings_s.items()]
    return table(["quantity", "value"], rows)


def _settings_section(run):
    import fmpy
    import matplotlib
    import numpy
    import scipy
    s = run.settings
    rows = [["eme-cosim", __version__], ["python", platform.python_version()],
            ["numpy", numpy.__version__], ["scipy", scipy.__version__],
            ["matplotlib", matplotlib.__version__], ["fmpy", fmpy.__version__],
            ["platform", platform.platform()], ["fast run", str(s.fast)],
            ["steady grid", f"{s.grid_levels} x {s.grid_levels}"],
            ["NCL internal step [s]", s.ncl_dt_s], ["Jacobian points", s.jacobian_points]]
    return table(["item", "value"], rows, name_columns=2)


def write_report(run, models):
    """Write ``index.html`` into the run's output folder; returns its path.

    Parameters
    ----------
    run : DemoRun
        The demo run (output folder, settings, progress, timings).
    models : dict
        ``{(path, alpha): EMEModel}`` of :func:`~eme_cosim.study.identification.identify_models`.
    """
    sections = [
        ("1. NCL engine: steady grid and paths", _ncl_section(run)),
        ("2. Equilibrium manifolds (Step 1)", _em_section(run, models)),
        ("3. Validation: Table 3, ours beside the paper's", _table3_section(run)),
        ("3b. Control-oriented accuracy: paper vs local method", _methods_section(run)),
        ("4. Linearization and stability", _linearization_section(run)),
        ("5. FMUs and the fmpy side-by-side harness", _fmu_section(run)),
        ("5b. Closed loop: the EME-designed controller on the NCL", closed_loop_section(run)),
        ("6. The paper's manifolds on our engine", _presets_section(run)),
        ("7. Timing", _timing_section(run)),
        ("8. Versions and settings", _settings_section(run)),
    ]
    path = pathlib.Path(run.out) / "index.html"
    write_text(path, page("eme-cosim demo: the paper's study on our engine", sections))
    return path
