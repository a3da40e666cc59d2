"""Flight condition and ambient state: ICAO standard atmosphere below 20 km, the envelope.

A flight condition is altitude ``H`` [m], flight Mach number ``Ma`` [1] and the offset of the
ambient temperature from the standard day ``dT_ISA`` [K]. ``H`` is the geopotential (pressure)
altitude, as in engine decks and the ICAO tables (11 km: 216.65 K, 22632 Pa); the static
pressure is the standard one at ``H`` whatever ``dT_ISA`` (the usual "hot/cold day" convention),
the static temperature is the standard one plus ``dT_ISA``.

Why the atmosphere is written here and not imported from ``ambiance`` (ICAO 1993): this
package is vendored into the NCL FMU, which runs in the importing tool's Python; a third-party
dependency there would make the FMU fail to load wherever ``ambiance`` is not installed. Below
20 km the ICAO atmosphere is two closed-form layers (a 6.5 K/km lapse to 11 km, isothermal
216.65 K to 20 km), so the formulae below are short; ``tests/engine/test_ambient.py`` checks
them against ``ambiance`` (a test dependency) and against the published table values.

The operating envelope (:data:`ENVELOPE`, documented in docs/envelope.md) is an
AGTF30-like box, H 0-12 km, Ma 0-0.8, dT_ISA -30..+30 K, cut by two lines:

- ceiling line (minimum Mach): ``Ma >= 0.4 (H - 3 km) / 9 km`` above 3 km (a transport
  cannot fly slowly high up: Ma 0.4 at 12 km);
- floor line (maximum Mach): ``Ma <= 0.6 + 0.2 H / 6 km`` below 6 km (the dynamic-pressure
  limit near the ground: Ma 0.6 at sea level, 0.8 from 6 km);
- cold-day limit: the static temperature must stay at or above 200 K, the lower end of the
  gas property data (:data:`.thermo.T_MIN_K`): ISA-30 K is reachable up to 8.95 km, above it
  the coldest day is ``dT_ISA = 200 K - T_ISA(H)`` (-16.65 K from 11 km).

:func:`check_flight_condition` is the one rule for a valid condition (finite, inside the
atmosphere model, inside the envelope); the CLI and the FMU slave call it.
"""

import math

# the atmosphere and its constants are data-layer rules (shared with the EME models in
# corrected variables, which may not import the engine); re-exported here
from ..data.flight import (G0_M_S2, H_MAX_MODEL_M, LAPSE_K_M, P0_PA,  # noqa: F401
                           P_TROPOPAUSE_PA, R_AIR_J_KG_K, T0_K, T_TROPOPAUSE_K, TROPOPAUSE_M,
                           FLIGHT_UNITS as UNITS, atmosphere_problem, isa,
                           similarity)
from ..errors import OutOfDomainError
from .thermo import T_MIN_K

#: The operating envelope (see module docstring); one place for its numbers.
ENVELOPE = {"H_m": (0.0, 12000.0), "Ma": (0.0, 0.8), "dT_ISA_K": (-30.0, 30.0),
            "ceiling": {"H_from_m": 3000.0, "H_to_m": 12000.0, "Ma_at_top": 0.4},
            "floor": {"H_to_m": 6000.0, "Ma_at_sea_level": 0.6}}


def mach_limits(h_m):
    """Lowest and highest flight Mach number of :data:`ENVELOPE` at altitude *h_m*.

    Parameters
    ----------
    h_m : float
        Altitude [m].

    Returns
    -------
    tuple
        ``(Ma_min, Ma_max)``.
    """
    env = ENVELOPE
    c, f = env["ceiling"], env["floor"]
    lo = 0.0
    if h_m > c["H_from_m"]:
        lo = c["Ma_at_top"] * (h_m - c["H_from_m"]) / (c["H_to_m"] - c["H_from_m"])
    ma_top = env["Ma"][1]
    hi = ma_top
    if h_m < f["H_to_m"]:
        hi = f["Ma_at_sea_level"] + (ma_top - f["Ma_at_sea_level"]) * h_m / f["H_to_m"]
    return max(lo, env["Ma"][0]), min(hi, ma_top)


def envelope_boundary(step_m=100.0):
    """Flight conditions on the boundary of :data:`ENVELOPE`, where the extremes of the
    similarity factors lie (``theta^a delta^b`` is monotone in H, Ma and dT_ISA): every
    *step_m* of altitude, at its lowest and highest Mach number and at the coldest (cut at
    the gas data's :data:`.thermo.T_MIN_K`) and hottest ISA offset. The FMUs' declared input
    ``min``/``max`` are the widest input limits over these.

    Parameters
    ----------
    step_m : float
        Altitude step [m].

    Returns
    -------
    list of tuple
        ``(H [m], Ma, dT_ISA [K])``.
    """
    lo_h, hi_h = ENVELOPE["H_m"]
    lo_t, hi_t = ENVELOPE["dT_ISA_K"]
    out = []
    for h in [lo_h + k * step_m for k in range(int((hi_h - lo_h) / step_m) + 1)]:
        t_std = FlightCondition(h, mach_limits(h)[0], 0.0).T_s_K
        for ma in mach_limits(h):
            for dt in (max(lo_t, T_MIN_K - t_std), hi_t):
                out.append((h, ma, dt))
    return out


def check_flight_condition(H, Ma, dT_ISA, envelope=True):
    """Validate a flight condition; return it as three floats.

    Parameters
    ----------
    H : float
        Geopotential altitude [m].
    Ma : float
        Flight Mach number [1].
    dT_ISA : float
        Offset from the ISA temperature [K].
    envelope : bool
        Also require the point inside :data:`ENVELOPE` (else only inside the atmosphere
        model, 0..20 km, Ma 0..1, and a positive static temperature).

    Returns
    -------
    tuple of float

    Raises
    ------
    OutOfDomainError
        Naming the variable, its value and the expected range.
    """
    values = []
    for name, v in (("H", H), ("Ma", Ma), ("dT_ISA", dT_ISA)):
        try:
            f = float(v)
        except (TypeError, ValueError):
            raise OutOfDomainError(f"flight condition {name} is {v!r}; expected a number "
                                   f"[{UNITS[name]}]") from None
        if not math.isfinite(f) or isinstance(v, bool):
            raise OutOfDomainError(f"flight condition {name} is {v!r}; expected a finite "
                                   f"number [{UNITS[name]}]")
        values.append(f)
    h, ma, dt = values
    problem = atmosphere_problem(h, ma, dt)     # the atmosphere part of the rule (data layer)
    if problem is not None:
        raise OutOfDomainError(problem)
    t_s = isa(h, dt)[0]
    if t_s < T_MIN_K:
        raise OutOfDomainError(f"flight condition dT_ISA is {dt!r} K at H={h!r} m: static "
                               f"temperature {t_s:.2f} K; expected at least {T_MIN_K:g} K (the "
                               f"range of the gas property data), i.e. dT_ISA >= "
                               f"{T_MIN_K - isa(h)[0]:.2f} K at this altitude")
    if envelope:
        env = ENVELOPE
        lo_h, hi_h = env["H_m"]
        lo_t, hi_t = env["dT_ISA_K"]
        if not lo_h <= h <= hi_h:
            raise OutOfDomainError(f"flight condition H is {h!r} m; expected {lo_h:g}..{hi_h:g} "
                                   f"m (the flight envelope)")
        if not lo_t <= dt <= hi_t:
            raise OutOfDomainError(f"flight condition dT_ISA is {dt!r} K; expected "
                                   f"{lo_t:g}..{hi_t:g} K (the flight envelope)")
        lo_m, hi_m = mach_limits(h)
        # a relative slack of 1e-12 so that grid points computed on the lines are inside
        if not lo_m - 1e-12 <= ma <= hi_m + 1e-12:
            raise OutOfDomainError(f"flight condition Ma is {ma!r} at H={h!r} m; expected "
                                   f"{lo_m:.4g}..{hi_m:.4g} at this altitude (the flight "
                                   f"envelope's ceiling and floor lines)")
    return h, ma, dt


class FlightCondition:
    """A validated flight condition and its free-stream static state.

    Parameters
    ----------
    H : float
        Geopotential altitude [m] (default 0).
    Ma : float
        Flight Mach number (default 0).
    dT_ISA : float
        ISA temperature offset [K] (default 0).
    envelope : bool
        Require the point inside :data:`ENVELOPE` (default True).

    Attributes
    ----------
    H, Ma, dT_ISA : float
    T_s_K, p_s_Pa : float
        Free-stream static temperature and pressure.
    """

    __slots__ = ("H", "Ma", "dT_ISA", "T_s_K", "p_s_Pa")

    def __init__(self, H=0.0, Ma=0.0, dT_ISA=0.0, envelope=True):
        self.H, self.Ma, self.dT_ISA = check_flight_condition(H, Ma, dT_ISA, envelope)
        self.T_s_K, self.p_s_Pa = isa(self.H, self.dT_ISA)

    def as_dict(self):
        """``{"H": m, "Ma": 1, "dT_ISA": K}`` (the ``flight_condition`` record of outputs)."""
        return {"H": self.H, "Ma": self.Ma, "dT_ISA": self.dT_ISA}

    @property
    def is_sls(self):
        """True at sea-level static, standard day."""
        return self.H == 0.0 and self.Ma == 0.0 and self.dT_ISA == 0.0

    def __eq__(self, other):
        return isinstance(other, FlightCondition) and self.as_dict() == other.as_dict()

    def __hash__(self):
        return hash((self.H, self.Ma, self.dT_ISA))

    def __repr__(self):
        return f"FlightCondition(H={self.H:g} m, Ma={self.Ma:g}, dT_ISA={self.dT_ISA:g} K)"


#: Sea-level static, standard day: the paper's (and the design's) condition.
SLS = FlightCondition()
