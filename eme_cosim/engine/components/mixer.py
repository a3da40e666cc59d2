"""Constant-area mixer of the core (station 5) and bypass (station 16) streams.

The two streams enter through fixed areas (sized at the design point) at a common static
pressure: the solver drives the residual ``(ps5 - ps16)/p_ref`` to zero (Kutta condition at
the splitter trailing edge), which sets the bypass ratio off-design. Mixing conserves mass,
energy and momentum in the constant total area ``A6 = A5 + A16``::

    ps5 A5 + W5 V5 + ps16 A16 + W16 V16 = ps6 A6 + W6 V6

so the mixed-out total pressure carries the real mixing loss. Each stream is treated as a
locally perfect gas with gamma from the real-gas cp at its total temperature.
"""

import math
from typing import NamedTuple

from .. import flow, thermo
from ..station import Station
from ..watched import Watched


_new = tuple.__new__


class MixerResult(NamedTuple):
    """One mixer evaluation: mixed station 6, the static pressures of the core (5) and bypass
    (16) streams at the mixer entry [Pa], the three Mach numbers and whether any stream is
    supercritical (choked: the static pressure is then continued, not physical).

    Attributes
    ----------
    station : Station
        Mixed station 6.
    ps_core_Pa, ps_bypass_Pa : float
        Static pressures of the core (5) and bypass (16) streams at the mixer entry [Pa].
    mach_core, mach_bypass, mach_mixed : float
        Mach numbers of the core, bypass and mixed streams.
    supercritical : bool
        Whether any stream is choked (its static pressure is then continued, not physical).
    """

    station: Station
    ps_core_Pa: float
    ps_bypass_Pa: float
    mach_core: float
    mach_bypass: float
    mach_mixed: float
    supercritical: bool


def _stream_static(st, area_m2):
    """(ps [Pa], impulse ps A + W V [N], mach, supercritical) of a stream in *area_m2*."""
    mix = st.mix
    g = thermo.gamma(st.Tt, mix)
    q = st.W * math.sqrt(mix.R * st.Tt) / (st.Pt * area_m2 * math.sqrt(g))
    mach, sup = flow.mach_from_flow(q, g)
    ps = flow.static_pressure(st.Pt, mach, g)
    if sup:
        # continue ps smoothly beyond choking so iterations can come back
        ps *= flow.flow_function(1.0, g) / q
    ts = flow.static_temperature(st.Tt, mach, g)
    v = mach * math.sqrt(g * mix.R * ts)
    return ps, ps * area_m2 + st.W * v, mach, sup


class Mixer(Watched):
    """Constant-area mixer.

    Parameters
    ----------
    fuel : thermo.Fuel
        Fuel of the core stream (sets the mixed-gas composition).
    """

    def __init__(self, fuel):
        self.fuel = fuel
        self.area_core_m2 = None
        self.area_bypass_m2 = None

    def size(self, core, bypass, mach_core):
        """Fix both inlet areas: core at Mach *mach_core*, bypass at the core's static pressure.

        Parameters
        ----------
        core, bypass : Station
            Core (5) and bypass (16) streams at the design point.
        mach_core : float
            Design Mach number of the core stream at the mixer entry.

        Raises
        ------
        ValueError
            If the bypass total pressure is below the core static pressure (no such area).
        """
        g5 = thermo.gamma(core.Tt, core.mix)
        ps5 = flow.static_pressure(core.Pt, mach_core, g5)
        q5 = flow.flow_function(mach_core, g5)
        self.area_core_m2 = core.W * math.sqrt(core.mix.R * core.Tt) / (core.Pt * q5 * math.sqrt(g5))
        g16 = thermo.gamma(bypass.Tt, bypass.mix)
        if bypass.Pt <= ps5:
            raise ValueError(f"bypass total pressure {bypass.Pt:.6g} Pa is not above the core "
                             f"static pressure {ps5:.6g} Pa; expected Pt16 > ps5 at design")
        m16 = flow.mach_from_pressure_ratio(bypass.Pt / ps5, g16)
        q16 = flow.flow_function(m16, g16)
        self.area_bypass_m2 = bypass.W * math.sqrt(bypass.mix.R * bypass.Tt) / (
            bypass.Pt * q16 * math.sqrt(g16))
        return {"A5_m2": self.area_core_m2, "A16_m2": self.area_bypass_m2, "M5": mach_core,
                "M16": m16}

    def run(self, core, bypass):
        """Mix the streams.

        Parameters
        ----------
        core, bypass : Station
            Core (5) and bypass (16) streams.

        Returns
        -------
        MixerResult
        """
        ps5, imp5, m5, sup5 = _stream_static(core, self.area_core_m2)
        ps16, imp16, m16, sup16 = _stream_static(bypass, self.area_bypass_m2)
        w6 = core.W + bypass.W
        far5 = core.mix.far
        w_air5 = core.W / (1.0 + far5)
        far6 = far5 * w_air5 / (w_air5 + bypass.W)
        mix6 = thermo.mixture(far6, self.fuel)
        h6 = (core.W * core.ht + bypass.W * bypass.ht) / w6
        tt6 = thermo.t_from_h(h6, mix6, (core.W * core.Tt + bypass.W * bypass.Tt) / w6)
        g6 = thermo.gamma(tt6, mix6)
        a6 = self.area_core_m2 + self.area_bypass_m2
        impulse = imp5 + imp16
        phi = impulse / w6 / math.sqrt(mix6.R * tt6 / g6)
        m6, sup6 = flow.mach_from_impulse(phi, g6)
        ps6 = impulse / (a6 * (1.0 + g6 * m6 * m6))
        pt6 = ps6 * (1.0 + 0.5 * (g6 - 1.0) * m6 * m6) ** (g6 / (g6 - 1.0))
        out = Station(w6, tt6, pt6, h6, mix6)
        # tuple.__new__ skips the NamedTuple's Python-level __new__ (hot path: ~0.3 us)
        return _new(MixerResult, (out, ps5, ps16, m5, m16, m6, sup5 or sup16 or sup6))
