"""ICAO standard atmosphere and the similarity parameters (theta, delta) of a flight condition.

One place for the two rules that both the NCL engine (:mod:`eme_cosim.engine.ambient`, its
corrected fuel-flow limits) and the EME models in corrected variables
(:mod:`eme_cosim.eme.corrected`) need; ``eme`` must not import ``engine``, so the rules sit in
``data`` (standard library only, vendored into every FMU).

Atmosphere: ICAO 1993 (Doc 7488/3) below 20 km, two closed-form layers (6.5 K/km lapse to
11 km, isothermal 216.65 K to 20 km). ``H`` is the geopotential (pressure) altitude; the static
pressure is the standard one whatever ``dT_ISA``, the static temperature is the standard one
plus ``dT_ISA`` (the usual hot/cold-day convention).

Similarity parameters of the engine face (station 2) relative to sea-level static, standard
day::

    theta = Tt2 / 288.15 K = (T_s / 288.15 K) (1 + (gamma - 1)/2 Ma^2)
    delta = Pt2 / 101325 Pa = (p_s / 101325 Pa) (1 + (gamma - 1)/2 Ma^2)^(gamma/(gamma - 1))

with ``gamma = 1.4`` and the MIL-E-5008B ram recovery, which is 1 up to Ma 1 (the only Mach
numbers a flight condition may have); the inlet's own recovery is the same at SLS and at
altitude, so it cancels in the ratio. This is the perfect-gas convention of the corrected
parameters (engine decks, pyCycle's ``Wc``/``Nc``); the engine's real-gas inlet gives face
totals that differ from it by at most 3.2e-4 (Tt2) and 2.9e-4 (Pt2) relative over the envelope
box (12 km, Ma 0.8), which is immaterial because every user applies this one definition.
"""

import math

#: ICAO standard sea-level values and constants (Doc 7488/3, 1993).
T0_K = 288.15
P0_PA = 101325.0
G0_M_S2 = 9.80665
R_AIR_J_KG_K = 287.05287
LAPSE_K_M = 0.0065
TROPOPAUSE_M = 11000.0
T_TROPOPAUSE_K = T0_K - LAPSE_K_M * TROPOPAUSE_M           # 216.65 K
#: Base pressure of the isothermal layer as ICAO 1993 Table D gives it (and ``ambiance`` uses);
#: the troposphere formula reaches 22632.04 Pa there, a 1.8e-6 step kept for fidelity to ICAO.
P_TROPOPAUSE_PA = 22632.0
#: Highest altitude of the atmosphere model (top of the isothermal layer) [m].
H_MAX_MODEL_M = 20000.0
#: Ratio of specific heats of the similarity convention (perfect gas, see module docstring).
GAMMA_SIMILARITY = 1.4

#: Names and units of the flight-condition columns of tables and FMU variables.
FLIGHT_COLUMNS = ("H", "Ma", "dT_ISA")
FLIGHT_UNITS = {"H": "m", "Ma": "1", "dT_ISA": "K"}


def isa(h_m, dt_isa_k=0.0):
    """ICAO standard atmosphere static temperature [K] and pressure [Pa] at altitude *h_m*.

    Parameters
    ----------
    h_m : float
        Geopotential altitude [m], 0..20 km.
    dt_isa_k : float
        Temperature offset from the standard day [K] (pressure unaffected).

    Returns
    -------
    tuple
        ``(T_s [K], p_s [Pa])``.
    """
    if h_m <= TROPOPAUSE_M:
        t_std = T0_K - LAPSE_K_M * h_m
        p = P0_PA * (t_std / T0_K) ** (G0_M_S2 / (R_AIR_J_KG_K * LAPSE_K_M))
    else:
        t_std = T_TROPOPAUSE_K
        p = P_TROPOPAUSE_PA * math.exp(-G0_M_S2 * (h_m - TROPOPAUSE_M) / (R_AIR_J_KG_K * t_std))
    return t_std + dt_isa_k, p


def similarity(h_m, mach, dt_isa_k=0.0):
    """``(theta, delta)`` of the engine face at a flight condition (module docstring).

    Exactly ``(1.0, 1.0)`` at sea-level static, standard day. The caller validates the
    condition (:func:`eme_cosim.engine.ambient.check_flight_condition`, or a model's own
    flight-condition range).

    Parameters
    ----------
    h_m : float
        Geopotential altitude [m].
    mach : float
        Flight Mach number (0..1).
    dt_isa_k : float
        ISA temperature offset [K].

    Returns
    -------
    tuple of float
    """
    t_s, p_s = isa(h_m, dt_isa_k)
    ram = 1.0 + 0.5 * (GAMMA_SIMILARITY - 1.0) * mach * mach
    theta = t_s / T0_K * ram
    delta = p_s / P0_PA * ram ** (GAMMA_SIMILARITY / (GAMMA_SIMILARITY - 1.0))
    return theta, delta


def atmosphere_problem(h_m, mach, dt_isa_k):
    """Why a flight condition is outside the atmosphere model, or None (the part of the
    flight-condition rule that needs no engine data; the engine adds its gas-data and
    envelope limits in :func:`eme_cosim.engine.ambient.check_flight_condition`).

    Parameters
    ----------
    h_m : float
        Geopotential altitude [m]; 0..20 km expected.
    mach : float
        Flight Mach number; 0..1 expected.
    dt_isa_k : float
        ISA offset [K]; finite, with a positive static temperature.

    Returns
    -------
    str or None
    """
    for name, v in (("H", h_m), ("Ma", mach), ("dT_ISA", dt_isa_k)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            return (f"flight condition {name} is {v!r}; expected a finite number "
                    f"[{FLIGHT_UNITS[name]}]")
    if not 0.0 <= h_m <= H_MAX_MODEL_M:
        return (f"flight condition H is {h_m!r} m; expected 0..{H_MAX_MODEL_M:g} m (the ICAO "
                f"atmosphere model below 20 km)")
    if not 0.0 <= mach <= 1.0:
        return f"flight condition Ma is {mach!r}; expected 0..1 (subsonic inlet and flight)"
    if isa(h_m, dt_isa_k)[0] <= 0.0:
        return (f"flight condition dT_ISA is {dt_isa_k!r} K at H={h_m!r} m; expected a "
                f"positive static temperature")
    return None
