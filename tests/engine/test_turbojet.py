"""Single-spool turbojet from the same components vs NASA pyCycle run with the same fuel and thermo.

Reference: ``benchmarks/turbojet_pycycle_reference.json``, written by
``benchmarks/turbojet_pycycle.py`` from pyCycle 4.4's ``simple_turbojet`` cycle with CEA
thermodynamics and JP-7 (our turbojet's fuel and property data; pyCycle's own benchmark test
uses TABULAR Jet-A, ~1 % apart in FAR and TSFC by the fuel alone). Design: SLS, Fn 11800 lbf,
T4 2370 degR, compressor PR 13.5 eff 0.83 (AXI5), turbine eff 0.86 (LPT2269), burner dP/P 0.03,
CD nozzle Cv 0.99, Nmech 8070 rpm; off-design at SLS Fn 11000, 10000, 9000, 8000 lbf and at
5000 ft, Ma 0.2, Fn 8000 lbf. English units are converted here, at the edge.

Tolerance 0.7 %: measured worst 0.65 % (FAR at the altitude point; 0.56-0.62 % at the SLS
points near design). What remains is physics we model differently on purpose: frozen
combustion products instead of CEA's chemical equilibrium (FAR, TSFC, Tt4), and C1 cubic map
interpolation (right for Newton and Jacobians) where pyCycle interpolates its maps bilinearly
(speed, flow, Tt3).
"""

import json
import pathlib

import pytest

from eme_cosim.data.conversions import DEGR_K, FOOT_M, LBF_N, LBM_KG
from eme_cosim.engine.turbojet import Turbojet

TOL = 0.007
REFERENCE = json.loads((pathlib.Path(__file__).resolve().parents[2] / "benchmarks"
                        / "turbojet_pycycle_reference.json").read_text())
POINTS = REFERENCE["points"]
QUANTITIES = ("W_lbm_s", "FAR", "PR_turbine", "OPR", "TSFC_lbm_lbf_h", "Tt3_degR", "Tt4_degR",
              "N_rpm")


def _ours(summary):
    """Our summary (SI) in pyCycle's units and names."""
    return {"W_lbm_s": summary["W_kg_s"] / LBM_KG, "FAR": summary["FAR"],
            "PR_turbine": summary["PR_turbine"], "OPR": summary["OPR"],
            "TSFC_lbm_lbf_h": summary["TSFC_lbm_lbf_h"], "Tt3_degR": summary["Tt3_K"] / DEGR_K,
            "Tt4_degR": summary["Tt4_K"] / DEGR_K, "N_rpm": summary["N_rpm"]}


@pytest.fixture(scope="module")
def turbojet():
    tj = Turbojet()
    tj.design(11800.0 * LBF_N, 2370.0 * DEGR_K, 13.5, 0.83, 0.86, 8070.0)
    return tj


@pytest.fixture(scope="module")
def results(turbojet):
    out = {"DESIGN": dict(turbojet.design_point)}
    for name, ref in POINTS.items():
        if name != "DESIGN":
            out[name] = turbojet.off_design(ref["Fn_target_lbf"] * LBF_N, ref["alt_ft"] * FOOT_M,
                                            ref["MN"])
    return out


def test_reference_covers_design_four_off_design_and_the_altitude_point():
    assert REFERENCE["provenance"]["thermo_method"] == "CEA"
    assert REFERENCE["provenance"]["fuel_type"] == "JP-7"
    off = [p for n, p in POINTS.items() if n != "DESIGN"]
    assert sum(p["alt_ft"] == 0.0 for p in off) >= 4
    assert any(p["alt_ft"] == 5000.0 and p["MN"] == 0.2 and p["Fn_target_lbf"] == 8000.0
               for p in off)


@pytest.mark.parametrize("point", sorted(POINTS))
@pytest.mark.parametrize("name", QUANTITIES)
def test_matches_pycycle_same_fuel(results, point, name):
    ours = _ours(results[point])[name]
    assert ours == pytest.approx(POINTS[point][name], rel=TOL), (point, name)


def test_design_thrust_and_temperature_exact(turbojet):
    assert turbojet.design_point["F_n_N"] == pytest.approx(11800.0 * LBF_N, rel=1e-12)
    assert turbojet.design_point["Tt4_K"] == pytest.approx(2370.0 * DEGR_K, rel=1e-12)


def test_off_design_keeps_throat_area_and_thrust(turbojet, results):
    for name, ref in POINTS.items():
        if name == "DESIGN":
            continue
        assert results[name]["F_n_N"] == pytest.approx(ref["Fn_target_lbf"] * LBF_N, rel=1e-8)
        assert results[name]["A_throat_m2"] == turbojet.area_throat_m2


def test_altitude_point_ambient_and_ram_drag(results):
    """5000 ft, Ma 0.2: our ISA ambient equals pyCycle's to 1e-5, and the ram drag (net thrust
    = gross - ram drag) to within the airflow difference."""
    from eme_cosim.engine.ambient import isa
    ref = POINTS["OD_5000ft_M02_8000"]
    t, p = isa(5000.0 * FOOT_M)
    assert t / DEGR_K == pytest.approx(ref["Ts0_degR"], rel=1e-5)
    assert p / 6894.757293168 == pytest.approx(ref["Ps0_psia"], rel=1e-5)
    ours = results["OD_5000ft_M02_8000"]
    assert ours["ram_drag_N"] / LBF_N == pytest.approx(ref["ram_drag_lbf"], rel=TOL)
    assert ours["F_g_N"] - ours["ram_drag_N"] == pytest.approx(ours["F_n_N"], rel=1e-12)
