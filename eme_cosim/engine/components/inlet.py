"""Inlet: free stream to engine-face totals with a total-pressure recovery.

The free-stream totals follow from the static state and the flight Mach number with the
real-gas enthalpy (ht = h(T0) + V0^2/2) and the isentropic entropy function. The total
pressure recovery is the inlet's own loss (``recovery``) times the ram recovery of the
MIL-E-5008B standard (as pyCycle's ``Inlet``)::

    eta_ram = 1                              for Ma <= 1
    eta_ram = 1 - 0.075 (Ma - 1)^1.35        for Ma > 1

Ram drag is the free-stream momentum the engine swallows, ``D_ram = W V0``; net thrust is
gross thrust minus ram drag.
"""

import math
from typing import NamedTuple

from .. import thermo
from ..station import Station
from ..watched import Watched


def ram_recovery(mach):
    """MIL-E-5008B ram recovery Pt2/Pt0 at flight Mach *mach* (1 up to Ma 1).

    Parameters
    ----------
    mach : float
        Flight Mach number (>= 0).

    Returns
    -------
    float
    """
    if mach <= 1.0:
        return 1.0
    return 1.0 - 0.075 * (mach - 1.0) ** 1.35


class InletResult(NamedTuple):
    """Engine-face station, ram drag [N] and flight speed [m/s] of one inlet evaluation.

    Attributes
    ----------
    station : Station
        Engine-face station 2.
    ram_drag_N : float
        Ram drag W2 V0 [N].
    v0_m_s : float
        Flight speed [m/s].
    """

    station: Station
    ram_drag_N: float
    v0_m_s: float


class Inlet(Watched):
    """Inlet with ram recovery.

    Parameters
    ----------
    recovery : float
        Total-pressure recovery Pt2/Pt0 (1 = loss-free).
    """

    def __init__(self, recovery=1.0):
        self.recovery = float(recovery)

    def run(self, w_kg_s, t_amb_k, p_amb_pa, mach):
        """Engine-face station and ram drag [N] for free-stream static state and Mach.

        Parameters
        ----------
        w_kg_s : float
            Engine air flow [kg/s].
        t_amb_k : float
            Free-stream static temperature [K].
        p_amb_pa : float
            Free-stream static pressure [Pa].
        mach : float
            Flight Mach number.

        Returns
        -------
        InletResult
        """
        mix = thermo.AIR
        h0 = thermo.enthalpy(t_amb_k, mix)
        v0 = mach * (thermo.gamma(t_amb_k, mix) * mix.R * t_amb_k) ** 0.5
        ht = h0 + 0.5 * v0 * v0
        tt = thermo.t_from_h(ht, mix, t_amb_k) if mach > 0.0 else t_amb_k
        pt0 = p_amb_pa * thermo_pressure_ratio(t_amb_k, tt, mix)
        recovery = self.recovery * ram_recovery(mach)
        return InletResult(Station(w_kg_s, tt, pt0 * recovery, ht, mix), w_kg_s * v0, v0)


def thermo_pressure_ratio(t1_k, t2_k, mix):
    """Isentropic pressure ratio p2/p1 between temperatures *t1_k* and *t2_k*.

    Parameters
    ----------
    t1_k, t2_k : float
        Temperatures [K] before and after the isentropic change.
    mix : Mixture
        The gas.
    """
    return math.exp((thermo.entropy0(t2_k, mix) - thermo.entropy0(t1_k, mix)) / mix.R)
