"""Write the paper's published EME models as model files (run from the repository root).

``python models/presets/generate_presets.py`` writes ``paper_nhc_an.json`` (Tables 2 + 4,
alpha = n_HC, A_n) and ``paper_wf_an.json`` (Tables 5 + 6, alpha = W_f, A_n) beside this
script. Coefficients are transcribed from Lv et al. 2021 (Energies 14, 6277, CC BY 4.0) in the
tables' row order ``k_00, k_01, ..., k_04, k_10, ..., k_13, k_20, k_21, k_22, k_30, k_31,
k_40``. Table 5 prints the labels of rows k20..k40 of its n_LCe and EPR_e columns shifted
(``k_p20``... beside the n_LCe values, ``k_f20``... beside the EPR_e values); the values are
taken by column, which is what the paper's own text and Figures 11-12 imply.

The paper's data are normalised to 0..1 (Section 3.1), so the presets use scaling ``none`` and
the domain is the unit square. The paper does not publish its steady points in alpha, so the
default linearization grid ``steady_alpha`` is the 10 x 10 grid of multiples of 1/9 (for
alpha = W_f, A_n that is the paper's own input grid of Figure 1).
"""

import pathlib
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from eme_cosim.eme.model import EMEModel  # noqa: E402
from eme_cosim.eme.polynomial import coefficient_names  # noqa: E402

STATES = ["n_HC", "n_LC"]
INPUTS = ["W_f", "A_n"]
OUTPUTS = ["n_HC", "n_LC", "EPR"]

#: Table 2, alpha = (n_HC, A_n): columns n_LCe, W_fe, EPR_e.
TABLE2 = {
    "n_LC": [-0.0031, 0.0952, 0.0029, 0.1822, -0.0662, 0.1586, 1.1210, -0.2957, -0.0700,
             2.0277, -2.0877, 0.2379, -1.9790, 1.1385, 0.5497],
    "W_f": [-0.0278, 0.1859, -0.4295, 0.4005, -0.1310, 1.0829, 0.4523, -0.2919, -0.1283,
            1.6503, -2.8265, 0.8793, -1.5050, 1.4396, 0.2737],
    "EPR": [0.1875, 0.0355, -0.5316, 0.4544, -0.1465, 0.8436, 0.2797, -0.0796, -0.2328,
            1.6111, -3.1073, 0.9245, -1.6747, 1.7264, 0.2624],
}

#: Table 4, alpha = (n_HC, A_n): Eq. 13.
TABLE4 = {
    "k_a21": -0.2362, "k_a22": 1.5140, "k_a23": -2.1259,
    "k_b11": 0.0148, "k_b12": 0.0023, "k_b13": 1.7453,
    "k_a41": -1.4657, "k_a42": 0.2270, "k_a43": -2.0621,
    "k_b31": -0.1033, "k_b32": -0.0175, "k_b33": 1.3592,
    "k_c21": -0.0875, "k_c22": -0.0401, "k_c23": -0.9159,
    "k_d11": 0.0749, "k_d12": -0.0227, "k_d13": 0.3058,
}

#: Table 5, alpha = (W_f, A_n): columns n_HCe, n_LCe, EPR_e (row labels k20..k40 fixed).
TABLE5 = {
    "n_HC": [0.0047, 0.0261, -0.0989, 0.0896, -0.0207, 1.0655, -1.0625, 1.2794, -0.3306,
             -1.1696, 1.9950, -0.7915, 1.0608, -0.7422, -0.3170],
    "n_LC": [0.0044, 0.0832, -0.0001, 0.1935, -0.0678, 0.2134, 0.2511, 0.6322, -0.2856,
             0.8536, 0.0144, -0.4243, -0.9268, 0.0930, 0.3604],
    "EPR": [0.2207, -0.2133, 0.0389, -0.0500, 0.0054, 0.6443, 0.5970, -0.7356, 0.1915,
            0.5171, -1.2565, 0.5088, -0.5161, 0.4477, 0.1315],
}

#: Table 6, alpha = (W_f, A_n): Eq. 16.
TABLE6 = {
    "k_a11": 0.5015, "k_a12": -0.0845, "k_a13": -2.2704,
    "k_a21": 0.6230, "k_a22": 2.2073, "k_a23": -2.6501,
    "k_a31": 3.7503, "k_a32": 1.0956, "k_a33": -1.4782,
    "k_a41": -4.2386, "k_a42": 0.9056, "k_a43": -2.0944,
    "k_c11": -0.5078, "k_c12": -0.1344, "k_c13": 0.3204,
    "k_c21": 0.0782, "k_c22": -0.7508, "k_c23": 0.9199,
}

GRID = [[i / 9.0, j / 9.0] for i in range(10) for j in range(10)]


def _em(table):
    return {var: dict(zip(coefficient_names(var, 2, 4), values))
            for var, values in table.items()}


def build(alpha, em_table, dyn_table, tables, note):
    """The preset :class:`EMEModel` for one scheduling choice."""
    provenance = {
        "source": "Lv et al. 2021, Control-Oriented Modeling for Nonlinear MIMO Turbofan "
                  "Engine Based on Equilibrium Manifold Expansion Model, Energies 14, 6277 "
                  "(CC BY 4.0)",
        "tables": tables,
        "note": note,
        "units": "the paper's normalised units (0..1 over its steady data); scaling none",
        "steady_alpha": "10 x 10 grid of multiples of 1/9 over the unit alpha square",
        "generator": "models/presets/generate_presets.py",
    }
    return EMEModel(states=STATES, inputs=INPUTS, outputs=OUTPUTS, alpha=alpha, em_order=4,
                    em_coefficients=_em(em_table), dynamic_coefficients=dyn_table,
                    domain={a: [0.0, 1.0] for a in alpha}, scaling=None, steady_alpha=GRID,
                    provenance=provenance,
                    name="paper_" + "_".join(a.replace("_", "").lower() for a in alpha))


def main():
    """Write both presets beside this script."""
    here = pathlib.Path(__file__).resolve().parent
    build(["n_HC", "A_n"], TABLE2, TABLE4, ["Table 2", "Table 4"],
          "transcribed as printed").save(here / "paper_nhc_an.json")
    build(["W_f", "A_n"], TABLE5, TABLE6, ["Table 5", "Table 6"],
          "Table 5 rows k20..k40: printed labels of the n_LCe and EPR_e columns are shifted "
          "(k_p20.. / k_f20..); values taken by column as n_LCe k_l20..k_l40 and EPR_e "
          "k_p20..k_p40").save(here / "paper_wf_an.json")


if __name__ == "__main__":
    main()
