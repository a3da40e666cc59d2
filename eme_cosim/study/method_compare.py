"""Demo, part of stage 4: the two identification methods side by side as control models
(issue 9). The paper's two-step method (this run's path12 models) and the local-model method
(the committed ``models/identified/ncl_local_*.json``, dynamic degree 3: identifying them
needs 594 s of local-steps engine data, too slow for the demo) are checked against the
engine's finite-difference linear models at the grid points and cell midpoints of the run's
steady grid (:func:`.jacobian_check.default_points`): eigenvalue errors per point (the maps)
and their median/worst, A and B entry medians (:func:`.jacobian_check.summarise`)."""

from ..data.locations import models_dir
from ..eme.model import EMEModel
from .figures import plot_eigenvalue_error_maps
from .jacobian_check import compare_point, default_points, summarise

#: The committed local-method models, by alpha.
LOCAL_MODELS = {"n_HC,A_n": "ncl_local_nhc_an.json", "W_f,A_n": "ncl_local_wf_an.json"}


def compare_methods(run, engine, models):
    """Eigenvalue and entry accuracy of both methods' models over the run's grid.

    Parameters
    ----------
    run : DemoRun
        The run (its grid levels, figure folder, figures and results).
    engine : Turbofan
    models : dict
        The run's models by ``(path, alpha)``; the ``path12`` ones are the paper method's.

    Returns
    -------
    dict
        ``{"points": count, "local_models": {alpha: file}, "methods": {alpha: {method:
        summary with "errors" [[W_f_n, A_n_n, max eigenvalue error], ...]}}}``.
    """
    points = default_points(levels=run.settings.grid_levels)
    lins = [engine.linearize(w, a) for w, a, _ in points]
    folder = models_dir() / "identified"
    out = {"points": len(points), "local_models": dict(LOCAL_MODELS), "methods": {}}
    maps = {}
    for alpha, file_name in LOCAL_MODELS.items():
        candidates = {"paper": models[("path12", alpha)],
                      "local": EMEModel.load(folder / file_name)}
        out["methods"][alpha] = {}
        for method, model in candidates.items():
            records = [compare_point(model, lin, engine.scaling) for lin in lins]
            summary = summarise(records)
            summary["errors"] = [[engine.scaling.to_norm("W_f", r["W_f"]),
                                  engine.scaling.to_norm("A_n", r["A_n"]),
                                  max(r["eigenvalue_relative_error"])] for r in records]
            out["methods"][alpha][method] = summary
            maps[(alpha, method)] = summary["errors"]
    run.figures["methods_eig_error"] = plot_eigenvalue_error_maps(
        maps, run.path("figures", "methods_eig_error.png"))
    run.results["method_comparison"] = out
    return out
