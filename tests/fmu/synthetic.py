"""A small synthetic EME model file for FMU tests that must not wait for identification.

alpha = (n_HC, A_n), states (n_HC, n_LC), inputs (W_f, A_n), outputs (n_HC, n_LC, EPR), a
second-order manifold with ``W_f_e`` increasing in ``n_HC`` (so the steady state exists and is
unique) and stable dynamics (completed ``A`` has eigenvalues -1.8 and -3 at every alpha).
"""

import json

from eme_cosim.data.scaling import PAPER_INPUT_RANGES
from eme_cosim.eme.structure import Structure

STATES = ["n_HC", "n_LC"]
INPUTS = ["W_f", "A_n"]
OUTPUTS = ["n_HC", "n_LC", "EPR"]

#: Illustrative physical ranges of the outputs (not our engine's).
OUTPUT_RANGES = {"n_HC": [9000.0, 12000.0], "n_LC": [6000.0, 9500.0], "EPR": [1.8, 3.2]}

#: Manifold coefficients (alpha = n_HC, A_n), paper names; unlisted ones are zero.
EM = {
    "n_LC": {"k_l00": 0.05, "k_l10": 0.8, "k_l01": 0.15, "k_l20": 0.02},
    "W_f": {"k_f10": 0.9, "k_f01": 0.1, "k_f20": 0.05, "k_f11": -0.05},
    "EPR": {"k_p00": 0.1, "k_p10": 0.7, "k_p01": -0.3, "k_p02": 0.05},
}

#: Identified entries of [A B] and [C D] (constant over alpha), by (letter, q). a11 is
#: identified only with alpha = (W_f, A_n) (n_HC free): -1.8 makes that variant stable too
#: (eigenvalues -1.8 and -3; a zero a11 left a pure integrator, which simulate refuses).
ENTRIES = {("a", 1): -1.8, ("a", 2): 0.0, ("b", 1): 2.0, ("a", 4): -3.0, ("b", 3): 1.0,
           ("c", 2): 0.3, ("d", 1): 0.2}


def synthetic_model_dict(scaled=True, alpha=("n_HC", "A_n"), name="synthetic"):
    """The model file content (see the module docstring)."""
    s = Structure(STATES, INPUTS, OUTPUTS, list(alpha))
    em = {}
    for var in s.em_vars:
        names = s.em_coefficient_names(var, 2)
        given = EM.get(var, {})
        em[var] = {n: float(given.get(n, 0.0)) for n in names}
    g_names, h_names = s.dynamic_names_grid()
    dyn = {}
    for block in (g_names, h_names):
        for row in block:
            for entry in row:
                # entry = [k_xq1, k_xq2, k_xq3]; constant term last
                letter, q = entry[0][2], int(entry[0][3:-1].replace("_", ""))
                for t, coeff in enumerate(entry):
                    dyn[coeff] = ENTRIES.get((letter, q), 0.0) if t == len(entry) - 1 else 0.0
    units = {"W_f": "kg/s", "A_n": "m2", "n_HC": "rpm", "n_LC": "rpm", "EPR": "1"}
    scaling = None
    if scaled:
        scaling = {**{k: list(v) for k, v in PAPER_INPUT_RANGES.items()}, **OUTPUT_RANGES}
    return {"format": "eme-cosim-model", "format_version": 1, "name": name,
            "states": STATES, "inputs": INPUTS, "outputs": OUTPUTS, "alpha": list(alpha),
            "units": units, "scaling": scaling, "em_order": 2, "em_coefficients": em,
            "dynamic_coefficients": dyn, "domain": {a: [0.0, 1.0] for a in alpha},
            "steady_alpha": [], "fit": {}, "provenance": {"source": "tests/fmu/synthetic.py"}}


def write_synthetic_model(path, **kwargs):
    """Write :func:`synthetic_model_dict` to *path*; returns *path*."""
    with open(path, "w") as handle:
        json.dump(synthetic_model_dict(**kwargs), handle, indent=1)
    return path
