"""Inlet: free stream to engine-face totals with a total-pressure recovery."""

import math

from .. import thermo
from ..station import Station


class Inlet:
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

        Returns
        -------
        tuple
            ``(station, ram_drag_N)``.
        """
        mix = thermo.AIR
        h0 = thermo.enthalpy(t_amb_k, mix)
        v0 = mach * (thermo.gamma(t_amb_k, mix) * mix.R * t_amb_k) ** 0.5
        ht = h0 + 0.5 * v0 * v0
        tt = thermo.t_from_h(ht, mix, t_amb_k) if mach > 0.0 else t_amb_k
        pt0 = p_amb_pa * thermo_pressure_ratio(t_amb_k, tt, mix)
        return Station(w_kg_s, tt, pt0 * self.recovery, ht, mix), w_kg_s * v0


def thermo_pressure_ratio(t1_k, t2_k, mix):
    """Isentropic pressure ratio p2/p1 between temperatures *t1_k* and *t2_k*."""
    return math.exp((thermo.entropy0(t2_k, mix) - thermo.entropy0(t1_k, mix)) / mix.R)
