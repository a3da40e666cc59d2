"""Demo stage 6: how much our engine resembles the paper's — the published manifolds
(Tables 2 and 5) evaluated on our steady grid, in normalised units."""

import numpy as np

from ..data.locations import models_dir
from ..eme.metrics import max_abs, rmse
from ..eme.model import EMEModel

PRESETS = {"n_HC,A_n": "paper_nhc_an.json", "W_f,A_n": "paper_wf_an.json"}


def compare_presets(run, engine, data):
    """Max abs and RMSE of (paper EM - our steady value) for every manifold quantity.

    Our steady points are normalised with the engine's normalisation (the paper's input
    ranges, our output ranges), the paper's normalisation being the same construction on its
    engine; the scheduling variables of our points are fed to the paper's polynomials.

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
        ``{alpha: {"preset": file, "quantities": {name: {"max_abs", "rmse"}}}}``.
    """
    steady = data["steady"]
    scaling = engine.scaling
    result = {}
    for alpha, file_name in PRESETS.items():
        preset = EMEModel.load(models_dir() / "presets" / file_name)
        alpha_n = np.column_stack([scaling.to_norm(a, steady[a]) for a in preset.alpha])
        equilibria = [preset.equilibrium(a) for a in alpha_n]
        quantities = {}
        for name in preset.variables:
            if name in preset.alpha:
                continue
            ours = scaling.to_norm(name, steady[name])
            theirs = np.array([eq[name] for eq in equilibria])
            quantities[name] = {"max_abs": max_abs(ours, theirs), "rmse": rmse(ours, theirs)}
        result[alpha] = {"preset": file_name, "quantities": quantities}
    run.results["presets"] = result
    return result
