"""Demo stage 4: completed linearization, eigenvalues over the steady points (paper Figures
17-18) and the dense domain grid, and the comparison with the NCL's finite-difference
Jacobians (Property 1 checked against ground truth)."""

import numpy as np

from ..eme.stability import stability_report
from .figures import plot_eigenvalue_real_parts
from .jacobian_check import rescaler
from .method_compare import compare_methods

#: Matrix entries compared between the EME and NCL linearizations (EPR is the only output
#: that is not a state).
COMPARED_OUTPUT = "EPR"


def linearization_study(run, engine, data, models):
    """Eigenvalue surveys of the path12 models and the EME-vs-NCL Jacobian table.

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
        ``{alpha: {"steady_real_parts", "steady_worst_real", "dense_worst_real", ...,
        "jacobians": [point, ...]}}``.
    """
    steady = data["steady"]
    points = _jacobian_points(steady, run.settings.jacobian_points)
    ncl_lin = [engine.linearize(float(steady["W_f"][i]), float(steady["A_n"][i]))
               for i in points]
    result = {}
    for alpha in ("n_HC,A_n", "W_f,A_n"):
        model = models[("path12", alpha)]
        alpha_n = np.column_stack([model.to_norm(a, steady[a]) for a in model.alpha])
        real_parts = np.array([np.sort(model.linearize(a).eigenvalues.real)
                               for a in alpha_n])
        report = stability_report(model)
        tag = alpha.replace(",", "_")
        run.figures[f"eig_{tag}"] = plot_eigenvalue_real_parts(
            real_parts, f"alpha=({alpha})", run.path("figures", f"eig_{tag}.png"))
        result[alpha] = {"steady_max_real": float(real_parts.max()),
                         "steady_min_real": float(real_parts.min()),
                         "dense_worst_real": report["dense_worst_real"],
                         "dense_worst_alpha": report["dense_worst_alpha"],
                         "dense_points": report["dense_points"],
                         "stable": report["stable"],
                         "jacobians": [_compare(model, engine, lin) for lin in ncl_lin]}
    run.results["linearization"] = result
    compare_methods(run, engine, models)
    return result


def _jacobian_points(steady, count):
    """Indices of *count* steady points spread over the grid (corners and centre first)."""
    n = len(steady["W_f"])
    candidates = [0, n - 1, n // 2, (n - 1) // 3, 2 * (n - 1) // 3]
    return sorted(set(candidates[:max(1, count)]))


def _compare(model, engine, ncl):
    """Entries and eigenvalues of the EME and NCL linear models at one steady point."""
    op = ncl["point"]
    values = {name: op[name] if name in op else op.inputs[name]
              for name in model.states + model.inputs}
    alpha_n = np.array([model.to_norm(a, values[a]) for a in model.alpha])
    eme = model.linearize(alpha_n)
    row = ncl["outputs"].index(COMPARED_OUTPUT)
    eme_row = list(eme.outputs).index(COMPARED_OUTPUT)
    to_engine = rescaler(model.scaling, engine.scaling)
    states, inputs, epr = model.states, model.inputs, [COMPARED_OUTPUT]
    pairs = {"A": (to_engine(eme.A, states, states), ncl["A_norm"]),
             "B": (to_engine(eme.B, states, inputs), ncl["B_norm"]),
             "C_EPR": (to_engine(eme.C[[eme_row]], epr, states)[0], ncl["C_norm"][row]),
             "D_EPR": (to_engine(eme.D[[eme_row]], epr, inputs)[0], ncl["D_norm"][row])}
    rel = {name: float(np.max(np.abs(e - n)) / max(np.max(np.abs(n)), 1e-12))
           for name, (e, n) in pairs.items()}
    return {"W_f": float(op.inputs["W_f"]), "A_n": float(op.inputs["A_n"]),
            "alpha_n": alpha_n.tolist(),
            "eme": {k: np.asarray(e).tolist() for k, (e, _) in pairs.items()},
            "ncl": {k: np.asarray(n).tolist() for k, (_, n) in pairs.items()},
            "relative_error": rel,
            "eig_eme": sorted(eme.eigenvalues.real.tolist()),
            "eig_ncl": sorted(np.asarray(ncl["eigenvalues"]).real.tolist())}
