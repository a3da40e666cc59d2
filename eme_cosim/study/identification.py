"""Demo stage 2: identify the EME models of the paper's Table 3 cases from the NCL data
(EM fits: Figures 5-7 and 10-12; coefficient tables: Tables 2, 4, 5, 6)."""

import numpy as np

from .. import __version__
from ..data.provenance import identification_provenance
from ..eme.identify import DEFAULT_INPUTS, DEFAULT_OUTPUTS, DEFAULT_STATES, identify
from .context import TABLE3_CASES
from .figures import plot_em_fit


def case_label(path_name, alpha):
    """File-name friendly label of a Table 3 case, e.g. ``path12_nHC-An``.

    Parameters
    ----------
    path_name : str
        The identification path (``path12`` ...).
    alpha : sequence of str
        The scheduling variables.
    """
    return f"{path_name}_{alpha.replace('_', '').replace(',', '-')}"


def identify_models(run, engine, data):
    """Identify every Table 3 case; models in ``models/``, EM figures in ``figures/``.

    Parameters
    ----------
    run : DemoRun
        The demo run (output folder, settings, progress, timings).
    engine : Turbofan
        The NCL engine.
    data : dict
        The NCL data of :func:`~eme_cosim.study.ncl_data.generate_ncl_data`.

    Returns
    -------
    dict
        ``{(path, alpha): EMEModel}``.
    """
    models = {}
    steady_file = run.path("data", "steady.csv")
    # the model's own variables only: a model file refuses units of variables it does not have
    units = {name: engine.UNITS[name] for name in DEFAULT_STATES + DEFAULT_INPUTS + DEFAULT_OUTPUTS}
    for path_name, alpha in TABLE3_CASES:
        dynamic_file = run.path("data", f"{path_name}_ncl.csv")
        provenance = identification_provenance(
            f"eme-cosim {__version__} demo", steady_file, [dynamic_file],
            settings={"alpha": alpha.split(",")}, names=lambda p: p.name)
        model = identify(data["steady"], [data["responses"][path_name]], alpha.split(","),
                         units=units, provenance=provenance,
                         name=f"EME alpha=({alpha}) from {path_name}")
        label = case_label(path_name, alpha)
        model.save(run.path("models", f"{label}.json"))
        models[(path_name, alpha)] = model
    run.results["identification"] = {
        case_label(*case): _manifold_summary(model) for case, model in models.items()}
    for alpha in ("n_HC,A_n", "W_f,A_n"):
        _em_figures(run, models[("path12", alpha)], data["steady"])
    return models


def _manifold_summary(model):
    report = model.fit["manifold"]
    return {"alpha": list(model.alpha), "em_order": model.em_order, "manifold": report,
            "dynamics": model.fit.get("dynamics", {}), "stability": model.fit["stability"]}


def steady_manifold_errors(model, steady):
    """EM fit of every non-alpha variable at the steady points (normalised units).

    Parameters
    ----------
    model : EMEModel
        An identified model.
    steady : Table
        The steady points (physical units).

    Returns
    -------
    tuple
        ``(alpha_n (N, m), {name: (data_n, fitted_n)})``.
    """
    alpha_n = np.column_stack([model.to_norm(a, steady[a]) for a in model.alpha])
    fitted = {}
    equilibria = [model.equilibrium(a) for a in alpha_n]
    for name in model.variables:
        if name in model.alpha:
            continue
        data_n = model.to_norm(name, steady[name])
        fitted[name] = (data_n, np.array([eq[name] for eq in equilibria]))
    return alpha_n, fitted


def _em_figures(run, model, steady):
    alpha_n, fitted = steady_manifold_errors(model, steady)
    tag = ",".join(model.alpha)
    for name, (data_n, fit_n) in fitted.items():
        key = f"em_{tag.replace(',', '_')}_{name}"
        run.figures[key] = plot_em_fit(alpha_n[:, 0], alpha_n[:, 1], data_n, fit_n,
                                       model.alpha, name, run.path("figures", f"{key}.png"))

