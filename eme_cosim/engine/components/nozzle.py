"""Exhaust nozzle: flow capacity of the throat and gross thrust.

Convergent nozzle (``kind="convergent"``): choked when Pt/p_amb exceeds the critical ratio,
then the throat passes ``W = A Pt sqrt(g/(R Tt)) ((g+1)/2)^(-(g+1)/(2(g-1)))`` and the exit
static pressure exceeds ambient (pressure thrust); otherwise the exit expands to ambient.
Convergent-divergent (``kind="cd"``, ideally expanded): the throat is as above and the jet
expands isentropically to ambient. Flow capacity uses gamma at the inlet total temperature;
jet velocity uses the real-gas enthalpy drop. Gross thrust::

    Fg = Cv W V_exit + (p_exit - p_amb) A_exit
"""

import math
from typing import NamedTuple

from .. import flow, thermo
from ..watched import Watched


class NozzleExit(NamedTuple):
    """Gross thrust [N] and the exit (station 8 for a convergent, 9 for a CD nozzle) static
    state: velocity [m/s], static pressure [Pa] and temperature [K], Mach number, and whether
    the throat is choked (a choked convergent exit sits above the ambient static pressure).

    Attributes
    ----------
    F_g : float
        Gross thrust [N].
    v_exit : float
        Exit velocity [m/s].
    p_exit : float
        Exit static pressure [Pa].
    choked : bool
        Whether the throat is choked.
    T_exit : float
        Exit static temperature [K].
    mach_exit : float
        Exit Mach number.
    """

    F_g: float
    v_exit: float
    p_exit: float
    choked: bool
    T_exit: float
    mach_exit: float


class Nozzle(Watched):
    """Nozzle with a given throat area per call (variable geometry).

    Parameters
    ----------
    kind : {"convergent", "cd"}
    cv : float
        Velocity coefficient on the jet velocity.
    cd : float
        Discharge coefficient on the throat area.
    """

    def __init__(self, kind="convergent", cv=1.0, cd=1.0):
        if kind not in ("convergent", "cd"):
            raise ValueError(f"nozzle kind is {kind!r}; expected 'convergent' or 'cd'")
        self.kind = kind
        self.cv = float(cv)
        self.cd = float(cd)

    def capacity(self, st, area_m2, p_amb_pa):
        """Flow [kg/s] the throat of area *area_m2* passes for inlet *st* and back pressure.

        Parameters
        ----------
        st : Station
            Nozzle inlet station (7).
        area_m2 : float
            Throat area [m²].
        p_amb_pa : float
            Back (ambient static) pressure [Pa].
        """
        mix = st.mix
        g = thermo.gamma(st.Tt, mix)
        ratio = st.Pt / p_amb_pa
        crit = flow.critical_pressure_ratio(g)
        mach = 1.0 if ratio >= crit else flow.mach_from_pressure_ratio(ratio, g)
        return self.cd * area_m2 * st.Pt * math.sqrt(g / (mix.R * st.Tt)) * flow.flow_function(mach, g)

    def thrust(self, st, area_m2, p_amb_pa):
        """Gross thrust and exit static state (:class:`NozzleExit`) against back pressure
        *p_amb_pa*: choked when Pt/p_amb reaches the critical ratio, else expanded to ambient.

        Parameters
        ----------
        st : Station
            Nozzle inlet station (7).
        area_m2 : float
            Throat area [m²].
        p_amb_pa : float
            Back (ambient static) pressure [Pa].
        """
        mix = st.mix
        g = thermo.gamma(st.Tt, mix)
        ratio = st.Pt / p_amb_pa
        choked = ratio >= flow.critical_pressure_ratio(g)
        if self.kind == "convergent" and choked:
            p_exit = st.Pt / flow.critical_pressure_ratio(g)
        else:
            p_exit = p_amb_pa
        t_exit = thermo.t_isentropic(st.Tt, p_exit / st.Pt, mix)
        v = math.sqrt(max(0.0, 2.0 * (st.ht - thermo.enthalpy(t_exit, mix))))
        fg = self.cv * st.W * v
        if self.kind == "convergent" and choked:
            fg += (p_exit - p_amb_pa) * area_m2 * self.cd
        a_exit = math.sqrt(thermo.gamma(t_exit, mix) * mix.R * t_exit)
        return NozzleExit(fg, v, p_exit, choked, t_exit, v / a_exit)
