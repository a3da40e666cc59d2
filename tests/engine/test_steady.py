"""Steady state: design point, thermodynamic closure, solver facts, API."""

import json

import pytest

from eme_cosim.engine import OUTPUTS, UNITS, load_turbofan
from eme_cosim.engine import thermo

TOL = 1e-9


def test_api_constants(engine):
    assert engine.OUTPUTS == OUTPUTS == ("n_HC", "n_LC", "EPR", "PR_C", "T_t4", "F_n", "SM_fan",
                                         "SM_HPC")
    assert UNITS == {"W_f": "kg/s", "A_n": "m2", "n_HC": "rpm", "n_LC": "rpm", "EPR": "1",
                     "PR_C": "1", "T_t4": "K", "F_n": "N", "SM_fan": "%", "SM_HPC": "%"}


def test_design_point_reproduces_design_values(repo_root):
    spec = json.loads((repo_root / "models/engine/turbofan.json").read_text())["design"]
    engine = load_turbofan()      # fresh: the first solve starts from the design unknowns
    dp = engine.design_point
    op = engine.steady_state(dp["W_f"], dp["A_n"])
    assert op.iterations == 0
    assert op["n_HC"] == pytest.approx(spec["n_HC_rpm"], rel=1e-12)
    assert op["n_LC"] == pytest.approx(spec["n_LC_rpm"], rel=1e-12)
    assert op["T_t4"] == pytest.approx(spec["T_t4_K"], rel=1e-12)
    st = op.stations
    assert st["2"].W == pytest.approx(spec["W2_kg_s"], rel=1e-12)
    assert st["13"].Pt / st["2"].Pt == pytest.approx(spec["fan_PR"], rel=1e-12)
    assert st["3"].Pt / st["25"].Pt == pytest.approx(spec["hpc_PR"], rel=1e-12)
    assert op.info["BPR"] == pytest.approx(spec["BPR"], rel=1e-12)
    assert op.unknowns[0] == spec["fan_Rline"]


@pytest.fixture(scope="module")
def point(engine):
    return engine.steady_state(1.9, 0.28)


def test_residuals_below_tolerance(point):
    assert len(point.residuals) == 6
    assert max(abs(r) for r in point.residuals) < TOL
    assert all(abs(d) < 1e-4 for d in point.derivatives)   # rpm/s


def test_mass_continuity_through_all_stations(point):
    st, w_f = point.stations, point.inputs["W_f"]
    assert st["13"].W == st["2"].W
    assert st["3"].W + st["16"].W == pytest.approx(st["2"].W, rel=1e-14)
    assert st["4"].W == pytest.approx(st["3"].W + w_f, rel=1e-14)
    assert st["45"].W == st["4"].W and st["5"].W == st["4"].W
    assert st["6"].W == pytest.approx(st["5"].W + st["16"].W, rel=1e-14)
    assert st["7"].W == st["6"].W
    # the flow the maps pass matches the flow arriving (continuity residuals)
    eng_w4 = st["4"].W
    assert abs(point.residuals[0]) * eng_w4 < 1e-7
    # fuel is conserved: mixed FAR carries all fuel over all air
    w_air = st["2"].W
    assert st["6"].mix.far == pytest.approx(w_f / w_air, rel=1e-12)


def test_shaft_power_balances(engine, point):
    p = point.info["powers_W"]
    hp = p["HPT"] * engine.hp_shaft.eta_mech - p["HPC"]
    lp = p["LPT"] * engine.lp_shaft.eta_mech - p["fan"]
    # residuals are normalised by the design compressor powers
    assert abs(hp) < TOL * engine.design_point["P_HPC_W"]
    assert abs(lp) < TOL * engine.design_point["P_fan_W"]
    assert abs(hp) / p["HPC"] < 2 * TOL and abs(lp) / p["fan"] < 2 * TOL


def test_combustor_energy_balance(engine, point):
    st, w_f = point.stations, point.inputs["W_f"]
    b = engine.burner
    lhs = st["4"].W * thermo.enthalpy(st["4"].Tt, st["4"].mix)
    rhs = st["3"].W * thermo.enthalpy(st["3"].Tt, st["3"].mix) + w_f * b.fuel.h_j_kg \
        - (1 - b.efficiency) * w_f * b.lhv_j_kg
    assert lhs == pytest.approx(rhs, rel=1e-10)
    assert st["4"].Pt == pytest.approx(st["3"].Pt * (1 - b.dp_qp), rel=1e-14)


def test_mixer_conserves_energy_and_balances_static_pressure(point):
    st = point.stations
    e_in = st["5"].W * st["5"].ht + st["16"].W * st["16"].ht
    assert st["6"].W * st["6"].ht == pytest.approx(e_in, rel=1e-13)
    assert abs(point.residuals[2]) < TOL
    # mixing loses total pressure: mixed Pt below the mass-averaged inlet Pt
    pt_avg = (st["5"].W * st["5"].Pt + st["16"].W * st["16"].Pt) / st["6"].W
    assert st["6"].Pt < pt_avg


def test_turbine_work_matches_enthalpy_drop(point):
    st, p = point.stations, point.info["powers_W"]
    assert p["HPT"] == pytest.approx(st["4"].W * (st["4"].ht - st["45"].ht), rel=1e-13)
    assert p["LPT"] == pytest.approx(st["45"].W * (st["45"].ht - st["5"].ht), rel=1e-13)
    assert p["fan"] == pytest.approx(st["2"].W * (st["13"].ht - st["2"].ht), rel=1e-13)


def test_outputs_definitions(point):
    st = point.stations
    assert point["EPR"] == st["7"].Pt / st["2"].Pt
    assert point["PR_C"] == st["3"].Pt / st["2"].Pt
    assert point["T_t4"] == st["4"].Tt
    assert point.info["nozzle_choked"]
    assert 0.0 < point["SM_fan"] and 0.0 < point["SM_HPC"]


def test_warm_start_and_cold_start_agree(engine):
    warm = engine.steady_state(2.2, 0.30)
    cold = load_turbofan().steady_state(2.2, 0.30)
    for k in OUTPUTS:
        assert warm[k] == pytest.approx(cold[k], rel=1e-8)


def test_forget_warm_start_gives_a_fresh_engines_result():
    """After :meth:`forget_warm_start` a solve is bit for bit a freshly loaded engine's; with
    the warm start of another point it differs within the solver tolerance."""
    engine = load_turbofan()
    engine.steady_state(1.2, 0.33)
    warm = engine.steady_state(2.2, 0.30)
    engine.steady_state(1.2, 0.33)
    engine.forget_warm_start()
    forgot = engine.steady_state(2.2, 0.30)
    fresh = load_turbofan().steady_state(2.2, 0.30)
    assert [forgot[k] for k in OUTPUTS] == [fresh[k] for k in OUTPUTS]
    assert forgot.iterations == fresh.iterations
    assert [warm[k] for k in OUTPUTS] != [fresh[k] for k in OUTPUTS]


def test_guess_argument(engine):
    a = engine.steady_state(2.0, 0.29)
    b = engine.steady_state(2.0, 0.29, guess=a)
    assert b.iterations == 0 and b["n_HC"] == a["n_HC"]


def test_warm_start_converges_in_few_iterations(engine):
    """Warm starts pay off: neighbouring points converge in a few Broyden iterations (measured
    7-9; the first, from the design point, 14). Speed itself is measured by
    benchmarks/ncl_speed.py, not asserted here."""
    engine.steady_state(1.7, 0.27)
    iterations = [engine.steady_state(1.7 + 0.05 * k, 0.27 + 0.003 * k).iterations
                  for k in range(1, 10)]
    assert max(iterations) <= 12
