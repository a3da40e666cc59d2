"""The paper presets: every coefficient equals the paper's Tables 2, 4, 5, 6.

The expected values are transcribed here column by column, independently of the generator
script, as printed in the paper (Table 5's k20..k40 rows of n_LCe and EPR_e by column, i.e.
with the shifted labels fixed).
"""

import numpy as np
import pytest

from tests.eme.conftest import grid

ROWS = ["00", "01", "02", "03", "04", "10", "11", "12", "13", "20", "21", "22", "30", "31", "40"]

TABLE2 = {  # column per EM: n_LCe, W_fe, EPR_e
    ("n_LC", "l"): "-0.0031 0.0952 0.0029 0.1822 -0.0662 0.1586 1.1210 -0.2957 -0.0700 "
                   "2.0277 -2.0877 0.2379 -1.9790 1.1385 0.5497",
    ("W_f", "f"): "-0.0278 0.1859 -0.4295 0.4005 -0.1310 1.0829 0.4523 -0.2919 -0.1283 "
                  "1.6503 -2.8265 0.8793 -1.5050 1.4396 0.2737",
    ("EPR", "p"): "0.1875 0.0355 -0.5316 0.4544 -0.1465 0.8436 0.2797 -0.0796 -0.2328 "
                  "1.6111 -3.1073 0.9245 -1.6747 1.7264 0.2624",
}
TABLE4 = ("k_a21 -0.2362 k_a22 1.5140 k_a23 -2.1259 k_b11 0.0148 k_b12 0.0023 k_b13 1.7453 "
          "k_a41 -1.4657 k_a42 0.2270 k_a43 -2.0621 k_b31 -0.1033 k_b32 -0.0175 k_b33 1.3592 "
          "k_c21 -0.0875 k_c22 -0.0401 k_c23 -0.9159 k_d11 0.0749 k_d12 -0.0227 k_d13 0.3058")
TABLE5 = {
    ("n_HC", "h"): "0.0047 0.0261 -0.0989 0.0896 -0.0207 1.0655 -1.0625 1.2794 -0.3306 "
                   "-1.1696 1.9950 -0.7915 1.0608 -0.7422 -0.3170",
    ("n_LC", "l"): "0.0044 0.0832 -0.0001 0.1935 -0.0678 0.2134 0.2511 0.6322 -0.2856 "
                   "0.8536 0.0144 -0.4243 -0.9268 0.0930 0.3604",
    ("EPR", "p"): "0.2207 -0.2133 0.0389 -0.0500 0.0054 0.6443 0.5970 -0.7356 0.1915 "
                  "0.5171 -1.2565 0.5088 -0.5161 0.4477 0.1315",
}
TABLE6 = ("k_a11 0.5015 k_a12 -0.0845 k_a13 -2.2704 k_a21 0.6230 k_a22 2.2073 k_a23 -2.6501 "
          "k_a31 3.7503 k_a32 1.0956 k_a33 -1.4782 k_a41 -4.2386 k_a42 0.9056 k_a43 -2.0944 "
          "k_c11 -0.5078 k_c12 -0.1344 k_c13 0.3204 k_c21 0.0782 k_c22 -0.7508 k_c23 0.9199")


def _pairs(text):
    words = text.split()
    return {words[i]: float(words[i + 1]) for i in range(0, len(words), 2)}


@pytest.mark.parametrize("preset, em_table, dyn_table, alpha", [
    ("preset_nhc", TABLE2, TABLE4, ("n_HC", "A_n")),
    ("preset_wf", TABLE5, TABLE6, ("W_f", "A_n")),
])
def test_every_coefficient_matches_the_paper(request, preset, em_table, dyn_table, alpha):
    model = request.getfixturevalue(preset)
    assert model.alpha == alpha
    assert model.scaling is None
    assert model.em_order == 4
    assert set(model.em_coefficients) == {var for var, _ in em_table}
    for (var, letter), column in em_table.items():
        expected = {f"k_{letter}{r}": float(v) for r, v in zip(ROWS, column.split())}
        assert model.em_coefficients[var] == expected
    assert model.dynamic_coefficients == _pairs(dyn_table)


def test_presets_record_provenance_and_the_table5_fix(preset_nhc, preset_wf):
    assert preset_nhc.provenance["tables"] == ["Table 2", "Table 4"]
    assert preset_wf.provenance["tables"] == ["Table 5", "Table 6"]
    assert "shifted" in preset_wf.provenance["note"]
    assert "Energies 14, 6277" in preset_wf.provenance["source"]


@pytest.mark.parametrize("preset", ["preset_nhc", "preset_wf"])
def test_presets_are_stable_over_the_unit_square(request, preset):
    """Paper Figures 17-18: every eigenvalue of the completed A(alpha) has a negative real
    part; checked on a 21 x 21 grid of the whole domain, not just the steady points."""
    model = request.getfixturevalue(preset)
    worst = max(np.max(model.linearize(a).eigenvalues.real) for a in grid(21))
    assert worst < -0.1


@pytest.mark.parametrize("preset", ["preset_nhc", "preset_wf"])
def test_constant_input_stays_on_the_manifold(request, preset):
    from eme_cosim.data.table import Table
    model = request.getfixturevalue(preset)
    t = np.arange(0, 5.0, 0.01)
    table = Table(time=t, W_f=np.full(t.size, 0.4), A_n=np.full(t.size, 0.7))
    result = model.simulate(table)
    for name in model.outputs:
        assert np.ptp(result[name]) < 1e-12, name
