"""Flight conditions: ISA, ram recovery and ram drag, net thrust, similarity, bad conditions."""

import math

import pytest

from eme_cosim.engine import load_turbofan, thermo
from eme_cosim.engine.ambient import (ENVELOPE, SLS, FlightCondition, check_flight_condition,
                                      isa, mach_limits)
from eme_cosim.engine.components.combustor import Combustor
from eme_cosim.engine.components.inlet import Inlet, ram_recovery
from eme_cosim.engine.station import Station
from eme_cosim.errors import ConvergenceError, OutOfDomainError

# ICAO Doc 7488/3 table values at geopotential altitude [m]: (T [K], p [Pa])
ICAO_TABLE = {0.0: (288.15, 101325.0), 11000.0: (216.65, 22632.0), 20000.0: (216.65, 5474.9),
              5000.0: (255.65, 54020.0)}


@pytest.mark.parametrize("h", sorted(ICAO_TABLE))
def test_isa_published_table_values(h):
    t, p = isa(h)
    assert t == pytest.approx(ICAO_TABLE[h][0], abs=1e-9)
    assert p == pytest.approx(ICAO_TABLE[h][1], rel=2e-5)     # table printed to 5 digits


def test_isa_sea_level_is_exact():
    # exactly today's SLS numbers, so the default flight condition changes nothing
    assert isa(0.0) == (288.15, 101325.0)
    assert (SLS.T_s_K, SLS.p_s_Pa, SLS.Ma) == (288.15, 101325.0, 0.0)


def test_isa_matches_ambiance_library():
    ambiance = pytest.importorskip("ambiance")
    for h in [0.0, 500.0, 2000.0, 6000.0, 10999.0, 11000.0, 11001.0, 15000.0, 19999.0]:
        geometric = ambiance.Atmosphere.geop2geom_height(h)
        ref = ambiance.Atmosphere(geometric)
        t, p = isa(h)
        assert t == pytest.approx(float(ref.temperature[0]), rel=1e-9), h
        assert p == pytest.approx(float(ref.pressure[0]), rel=1e-8), h


def test_isa_temperature_offset_keeps_pressure():
    t, p = isa(7000.0, 25.0)
    t0, p0 = isa(7000.0)
    assert t == t0 + 25.0 and p == p0


def test_ram_recovery_mil_e_5008b():
    assert ram_recovery(0.0) == ram_recovery(0.8) == ram_recovery(1.0) == 1.0
    assert ram_recovery(1.5) == pytest.approx(1.0 - 0.075 * 0.5 ** 1.35, rel=1e-15)
    assert ram_recovery(2.0) == pytest.approx(0.925, rel=1e-15)


def test_inlet_ram_state_and_drag_by_hand():
    t0, p0 = isa(6000.0)
    w = 50.0
    res = Inlet(0.99).run(w, t0, p0, 0.7)
    g = thermo.gamma(t0, thermo.AIR)
    v0 = 0.7 * math.sqrt(g * thermo.AIR.R * t0)
    assert res.v0_m_s == pytest.approx(v0, rel=1e-14)
    assert res.ram_drag_N == pytest.approx(w * v0, rel=1e-14)
    # energy: ht = h(T0) + V0^2/2 exactly
    assert res.station.ht - thermo.enthalpy(t0, thermo.AIR) == pytest.approx(0.5 * v0 ** 2,
                                                                              rel=1e-12)
    # perfect-gas hand values with gamma 1.4: Tt/T = 1 + 0.2 Ma^2, Pt/p = (Tt/T)^3.5; the
    # real gas (cp(T)) differs by ~1e-4 at these temperatures
    assert res.station.Tt / t0 == pytest.approx(1.0 + 0.2 * 0.49, rel=3e-4)
    assert res.station.Pt / (0.99 * p0) == pytest.approx((1.0 + 0.2 * 0.49) ** 3.5, rel=1e-3)


@pytest.fixture(scope="module")
def flying():
    """A fresh engine at H 9 km, Ma 0.7 and its steady state at a corrected design-ish input."""
    eng = load_turbofan()
    eng.set_flight_condition({"H": 9000.0, "Ma": 0.7})
    op = eng.steady_state(2.0 * eng.corrected_fuel_factor(), 0.29)
    return eng, op


def test_net_thrust_is_gross_minus_ram_drag(flying):
    eng, op = flying
    st2 = op.stations["2"]
    t0, p0 = isa(9000.0)
    v0 = 0.7 * math.sqrt(thermo.gamma(t0, thermo.AIR) * thermo.AIR.R * t0)
    assert op.info["ram_drag_N"] == pytest.approx(st2.W * v0, rel=1e-14)
    assert op["F_n"] == op.info["F_g"] - op.info["ram_drag_N"]
    assert op.info["ram_drag_N"] > 0.3 * op["F_n"]      # large at Ma 0.7: not negligible
    assert op.info["flight_condition"] == {"H": 9000.0, "Ma": 0.7, "dT_ISA": 0.0}


def test_nozzle_exit_static_state(flying):
    eng, op = flying
    s8, s0 = op.info["statics"]["8"], op.info["statics"]["0"]
    st7 = op.stations["7"]
    assert op.info["nozzle_choked"]
    # choked convergent throat: exit at the critical pressure ratio of gamma(Tt7); the
    # real-gas expansion to it ends at Ma 0.996, not exactly 1
    assert s8["Ma"] == pytest.approx(1.0, abs=0.01)
    assert s8["ps"] > s0["ps"]                            # under-expanded: pressure thrust
    g = thermo.gamma(st7.Tt, st7.mix)
    assert st7.Pt / s8["ps"] == pytest.approx(((g + 1) / 2) ** (g / (g - 1)), rel=1e-12)
    # energy: the exit velocity is the enthalpy drop to the exit static temperature
    assert s8["V"] ** 2 / 2 == pytest.approx(st7.ht - thermo.enthalpy(s8["Ts"], st7.mix),
                                             rel=1e-10)


def test_unchoked_nozzle_expands_to_ambient():
    """Below the critical pressure ratio a convergent exit expands to ambient static pressure:
    no pressure thrust, subsonic exit, V from the enthalpy drop (hand calculation)."""
    from eme_cosim.engine.components.nozzle import Nozzle
    t0, p0 = isa(3000.0)
    st = Station(50.0, 700.0, 1.5 * p0, thermo.enthalpy(700.0, thermo.AIR), thermo.AIR)
    ex = Nozzle("convergent", cv=1.0).thrust(st, 0.3, p0)
    assert not ex.choked and ex.p_exit == p0 and 0.5 < ex.mach_exit < 1.0
    t_exit = thermo.t_isentropic(700.0, 1.0 / 1.5, thermo.AIR)
    v = math.sqrt(2.0 * (st.ht - thermo.enthalpy(t_exit, thermo.AIR)))
    assert ex.T_exit == t_exit and ex.F_g == pytest.approx(50.0 * v, rel=1e-14)
    # perfect-gas hand value: M = sqrt(5 ((Pt/p)^(1/3.5) - 1)) = 0.784 at gamma 1.4
    assert ex.mach_exit == pytest.approx(math.sqrt(5.0 * (1.5 ** (1 / 3.5) - 1.0)), rel=2e-2)


def _corrected_change(flight):
    """Relative change of the corrected outputs at *flight* vs SLS at the same corrected
    inputs (W_f / (delta sqrt(theta)) = 2.0 kg/s, A_n = 0.29 m2), and (theta, delta)."""
    sls = load_turbofan()
    eng = load_turbofan()
    eng.set_flight_condition(flight)
    theta, delta = eng._correction
    a = sls.steady_state(2.0, 0.29)
    b = eng.steady_state(2.0 * eng.corrected_fuel_factor(), 0.29)
    sq = math.sqrt(theta)
    pairs = {"n_HC": (b["n_HC"] / sq, a["n_HC"]), "n_LC": (b["n_LC"] / sq, a["n_LC"]),
             "EPR": (b["EPR"], a["EPR"]), "PR_C": (b["PR_C"], a["PR_C"]),
             "T_t4": (b["T_t4"] / theta, a["T_t4"]), "F_n": (b["F_n"] / delta, a["F_n"]),
             "W2": (b.stations["2"].W * sq / delta, a.stations["2"].W)}
    return {k: alt / ref - 1.0 for k, (alt, ref) in pairs.items()}, (theta, delta), (a, b)


def test_corrected_outputs_invariant_with_pressure_alone():
    """Same inlet temperature, 4.5x lower pressure (11 km, hot day +71.5 K, outside the
    envelope on purpose): the model has no Reynolds effects and its thermodynamics do not
    depend on pressure, so the corrected outputs agree to the solver tolerance."""
    change, (theta, delta), (a, b) = _corrected_change(
        FlightCondition(11000.0, 0.0, 288.15 - 216.65, envelope=False))
    assert theta == pytest.approx(1.0, abs=1e-12)
    assert delta == pytest.approx(isa(11000.0)[1] / 101325.0, rel=1e-12)
    for name, rel in change.items():
        assert abs(rel) < 1e-6, (name, rel)
    assert b["F_n"] < 0.3 * a["F_n"]        # the physical thrust did change


def test_corrected_outputs_nearly_invariant_with_altitude():
    """Standard day at 11 km (theta 0.752): corrected outputs move by up to 4 % (measured: T_t4
    3.9 %, PR_C 3.5 %, F_n 2.9 %, n_HC 0.9 %). Not exact because the gas properties depend on
    temperature (cp(T), gamma(T): the same corrected fuel flow gives a different corrected
    temperature rise in a colder engine; the classical W_f/(delta sqrt(theta)) assumes a
    perfect gas); Reynolds effects are not modelled, so pressure alone changes nothing (test
    above). Allowed: 5 %. Without the flight condition (no ram, no delta/theta) the changes
    would be tens of per cent, and a cold engine deviates the other way from a hot one."""
    cold, (theta, _), _ = _corrected_change(FlightCondition(11000.0, 0.0, envelope=False))
    hot, (theta_hot, _), _ = _corrected_change(FlightCondition(0.0, 0.0, 30.0))
    assert theta == pytest.approx(216.65 / 288.15, rel=1e-12)
    assert theta_hot == pytest.approx(318.15 / 288.15, rel=1e-12)
    for name in cold:
        assert abs(cold[name]) < 0.05, (name, cold[name])
        assert abs(hot[name]) < 0.02, (name, hot[name])
    for name in ("T_t4", "PR_C", "F_n", "n_LC"):
        assert cold[name] > 0.0 > hot[name], name


def test_back_to_sls_reproduces_sls():
    eng = load_turbofan()
    ref = load_turbofan().steady_state(2.1, 0.30)
    eng.steady_state(2.1 * 0.5, 0.30, flight={"H": 6000.0, "Ma": 0.5})
    again = eng.steady_state(2.1, 0.30, flight=SLS)
    assert eng.flight is SLS
    for k in eng.OUTPUTS:
        assert again[k] == pytest.approx(ref[k], rel=1e-8)


def test_fuel_limits_scale_with_condition():
    eng = load_turbofan()
    eng.set_flight_condition({"H": 12000.0, "Ma": 0.5})
    f = eng.corrected_fuel_factor()
    assert 0.1 < f < 0.3
    lo, hi = eng.input_ranges()["W_f"]
    assert lo == pytest.approx(1.5906 * f) and hi == pytest.approx(2.4060 * f)
    with pytest.raises(OutOfDomainError, match="W_f"):
        eng.steady_state(2.0, 0.29)         # the SLS fuel flow: 5x the corrected limit


def test_transient_follows_a_flight_change_and_state_round_trips():
    eng = load_turbofan()
    sim = eng.transient(2.0, 0.29)
    f_sls = sim.outputs["F_n"]
    state = sim.get_state()
    sim.set_flight_condition({"H": 0.0, "Ma": 0.5})
    sim.step(2.0, 0.29, 0.1)
    moved = sim.outputs
    assert moved["F_n"] < f_sls                  # ram drag at once, speeds lag
    sim.set_state(state)
    assert sim.flight == SLS and sim.outputs["F_n"] == f_sls
    sim.set_flight_condition({"H": 0.0, "Ma": 0.5})
    sim.step(2.0, 0.29, 0.1)
    assert sim.outputs == moved                  # bit for bit


def test_transient_sets_a_flight_condition_and_inputs_together():
    """Inputs given with the condition are checked at the new condition only: 0.4 kg/s at
    12 km, Ma 0.5 is a corrected 1.9 kg/s (valid), while the old 2.0 kg/s there would be a
    corrected 9.6 kg/s (refused alone); given inputs equal set_flight_condition + set_inputs
    bit for bit; a refused call leaves condition and inputs as they were."""
    eng = load_turbofan()
    sim = eng.transient(2.0, 0.29)
    high = {"H": 12000.0, "Ma": 0.5}
    with pytest.raises(OutOfDomainError, match="W_f"):
        sim.set_flight_condition(high)
    assert sim.flight == SLS and sim.u == [2.0, 0.29]
    sim.set_flight_condition(high, 0.4, 0.3)
    assert sim.flight.H == 12000.0 and sim.u == [0.4, 0.3]
    with pytest.raises(OutOfDomainError, match="W_f"):
        sim.set_flight_condition(SLS, 0.2, 0.3)          # below the SLS limit 0.3 kg/s
    assert sim.flight.H == 12000.0 and sim.u == [0.4, 0.3]
    a = load_turbofan().transient(2.0, 0.29)
    a.set_flight_condition({"H": 500.0, "Ma": 0.2}, 2.1, 0.3)
    b = load_turbofan().transient(2.0, 0.29)
    b.set_flight_condition({"H": 500.0, "Ma": 0.2})
    b.set_inputs(2.1, 0.3)
    assert a.outputs == b.outputs and a.get_state() == b.get_state()


@pytest.mark.parametrize("cond, word", [
    ((float("nan"), 0.0, 0.0), "H"), ((0.0, -0.1, 0.0), "Ma"), ((25000.0, 0.8, 0.0), "H"),
    ((0.0, float("inf"), 0.0), "Ma"), ((0.0, 0.0, "hot"), "dT_ISA"), ((0.0, True, 0.0), "Ma"),
    ((12000.0, 0.1, 0.0), "ceiling"), ((0.0, 0.75, 0.0), "floor"), ((0.0, 0.0, 40.0), "dT_ISA"),
    ((15000.0, 0.8, 0.0), "envelope"), ((11000.0, 0.6, -20.0), "200 K"),
])
def test_bad_flight_conditions_are_refused(cond, word):
    with pytest.raises(OutOfDomainError, match=word):
        FlightCondition(*cond)


def test_envelope_lines():
    assert mach_limits(0.0) == (0.0, 0.6)
    assert mach_limits(12000.0) == (pytest.approx(0.4), 0.8)
    assert mach_limits(6000.0) == (pytest.approx(0.4 / 3), 0.8)
    assert ENVELOPE["H_m"] == (0.0, 12000.0)
    # the atmosphere model alone reaches 20 km
    assert check_flight_condition(20000.0, 0.9, 0.0, envelope=False) == (20000.0, 0.9, 0.0)


def test_engine_refuses_unknown_flight_fields():
    with pytest.raises(OutOfDomainError, match="unknown field"):
        load_turbofan().set_flight_condition({"H": 0.0, "mach": 0.3})


def test_fuel_for_t4_never_returns_an_unconverged_value():
    """The turbojet's copy used to return the last iterate after 50 steps whatever it was."""
    burner = Combustor(thermo.JP7_PYCYCLE, 0.03)
    st3 = Station(10.0, 600.0, 1.0e6, thermo.enthalpy(600.0, thermo.AIR), thermo.AIR)
    w_f = burner.fuel_for_t4(st3, 1500.0)
    assert burner.run(st3, w_f).Tt == pytest.approx(1500.0, rel=1e-12)
    with pytest.raises(ConvergenceError, match="T_t4"):
        burner.fuel_for_t4(st3, 1.0e5)


def test_envelope_grid_and_map_small():
    from eme_cosim.engine.envelope import envelope_map, flight_grid
    conditions, excluded = flight_grid(2, 2, -30.0)
    # 12 km at ISA-30 is below the 200 K of the gas data: excluded, and said why
    assert [(c.H, c.Ma) for c in conditions] == [(0.0, 0.0), (0.0, 0.6)]
    assert len(excluded) == 2 and "200 K" in excluded[0]["reason"]
    eng = load_turbofan()
    table, summary = envelope_map(eng, [FlightCondition(9000.0, 0.7)], 2, 2)
    assert eng.flight is SLS                      # left at SLS
    assert summary[0]["converged"] == 4 and table.n_rows == 4
    assert set(table["H"]) == {9000.0} and set(table["converged"]) == {1.0}
    factor = summary[0]["corrected_fuel_factor"]
    assert table["W_f_corrected"] == pytest.approx(table["W_f"] / factor)
    assert min(table["W_f_corrected"]) == pytest.approx(1.5906, rel=1e-12)


def test_transient_flight_condition_with_one_input_keeps_the_other():
    """W_f and A_n default each on its own: an A_n given alone is set (not dropped), with the
    held W_f; a W_f given alone keeps the held A_n (no check of a missing A_n)."""
    sim = load_turbofan().transient(2.0, 0.29)
    sim.set_flight_condition(SLS, A_n=0.3)
    assert sim.flight == SLS and sim.u == [2.0, 0.3]
    sim.set_flight_condition({"H": 500.0, "Ma": 0.2}, A_n=0.31)
    assert sim.flight.H == 500.0 and sim.u == [2.0, 0.31]
    sim.set_flight_condition({"H": 500.0, "Ma": 0.2}, W_f=2.1)
    assert sim.u == [2.1, 0.31]
