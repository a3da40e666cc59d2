"""Single-spool turbojet from the same components vs NASA pyCycle's published benchmark.

Reference: OpenMDAO/pyCycle ``example_cycles/tests/benchmark_simple_turbojet.py`` (inputs
from ``example_cycles/simple_turbojet.py``): SLS, Fn 11800 lbf, T4 2370 degR, compressor PR
13.5 eff 0.83 (AXI5), turbine eff 0.86 (LPT2269), burner dP/P 0.03, CD nozzle Cv 0.99,
Nmech 8070 rpm; off-design at Fn 11000 lbf. English units are converted here, at the edge.
"""

import pytest

from eme_cosim.engine.turbojet import DEGR_K, LBF_N, LBM_KG, Turbojet

TOL = 0.015

DESIGN_REF = {"W_kg_s": 147.333 * LBM_KG, "FAR": 0.017765, "PR_turbine": 3.8591,
              "OPR": 13.5, "TSFC_lbm_lbf_h": 0.79852, "Tt3_K": 1187.76 * DEGR_K}
OFF_DESIGN_REF = {"W_kg_s": 142.787 * LBM_KG, "OPR": 12.859, "FAR": 0.016769,
                  "N_rpm": 7943.9, "TSFC_lbm_lbf_h": 0.78364, "Tt3_K": 1168.07 * DEGR_K}


@pytest.fixture(scope="module")
def turbojet():
    tj = Turbojet()
    tj.design(11800.0 * LBF_N, 2370.0 * DEGR_K, 13.5, 0.83, 0.86, 8070.0)
    return tj


@pytest.mark.parametrize("name", sorted(DESIGN_REF))
def test_design_point_matches_pycycle(turbojet, name):
    assert turbojet.design_point[name] == pytest.approx(DESIGN_REF[name], rel=TOL)


def test_design_thrust_and_temperature_exact(turbojet):
    assert turbojet.design_point["F_n_N"] == pytest.approx(11800.0 * LBF_N, rel=1e-12)
    assert turbojet.design_point["Tt4_K"] == pytest.approx(2370.0 * DEGR_K, rel=1e-12)


@pytest.fixture(scope="module")
def off_design(turbojet):
    return turbojet.off_design(11000.0 * LBF_N)


@pytest.mark.parametrize("name", sorted(OFF_DESIGN_REF))
def test_off_design_point_matches_pycycle(off_design, name):
    assert off_design[name] == pytest.approx(OFF_DESIGN_REF[name], rel=TOL)


def test_off_design_keeps_throat_area_and_thrust(turbojet, off_design):
    assert off_design["F_n_N"] == pytest.approx(11000.0 * LBF_N, rel=1e-8)
    assert off_design["A_throat_m2"] == turbojet.area_throat_m2
