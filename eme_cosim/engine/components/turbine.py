"""Turbine on a scaled (Np, PR) map.

Flow parameter and corrected speed are referred to the inlet totals::

    Wp = W sqrt(Tt) / Pt,   Np = N / sqrt(Tt)

The pressure ratio Pt_in/Pt_out is a solver unknown; the map gives the flow the turbine
passes at that ratio (the solver matches it to the flow arriving) and the efficiency.
"""

import math
from typing import NamedTuple

from .. import thermo
from ..station import Station
from ..watched import Watched


_new = tuple.__new__


class TurbineResult(NamedTuple):
    """One turbine evaluation: outlet station (carrying the arriving flow), delivered power
    [W], the flow the map passes at this pressure ratio [kg/s] and the off-map flag.

    Attributes
    ----------
    station : Station
        Outlet station, carrying the arriving flow.
    power_W : float
        Delivered power [W].
    w_map_kg_s : float
        Flow the map passes at this pressure ratio [kg/s].
    off_map : bool
        Whether a map lookup left the tabulated grid.
    """

    station: Station
    power_W: float
    w_map_kg_s: float
    off_map: bool


class Turbine(Watched):
    """Map-based turbine.

    Parameters
    ----------
    tmap : maps.TurbineMap
    name : str
    """

    def __init__(self, tmap, name):
        self.map = tmap
        self.name = name
        self.s_np = self.s_wp = self.s_pr = self.s_eff = None
        self.design = {}

    def size(self, st_in, pr_design, eff_design, n_design_rpm, np_map_design=None):
        """Fix the map scalars so the map design point gives these design values.

        The design point sits at the map's design PR and at map speed *np_map_design*
        (default the map's own design speed); a lower design map speed leaves room on the
        map for the high corrected speeds of decelerations (cold turbine, fast spool).

        Parameters
        ----------
        st_in : Station
            Inlet station at the design point.
        pr_design : float
            Design total-pressure ratio Pt_in/Pt_out.
        eff_design : float
            Design isentropic efficiency.
        n_design_rpm : float
            Design mechanical speed [rpm].
        np_map_design : float, optional
            Map speed of the design point (default the map's own design speed).
        """
        m = self.map
        self.np_map_design = m.np_design if np_map_design is None else float(np_map_design)
        (wp_m, eff_m), off = m.grid(self.np_map_design, m.pr_design)
        if off:
            raise ValueError(f"{self.name}: design map speed {self.np_map_design} is off the map")
        np_ = n_design_rpm / math.sqrt(st_in.Tt)
        wp = st_in.W * math.sqrt(st_in.Tt) / st_in.Pt
        self.s_np = np_ / self.np_map_design
        self.s_wp = wp / wp_m
        self.s_pr = (pr_design - 1.0) / (m.pr_design - 1.0)
        self.s_eff = eff_design / eff_m
        self.design = {"PR": pr_design, "eff": eff_design, "Wp": wp, "N_rpm": n_design_rpm}

    def map_point(self, np_map, pr):
        """Scaled (Wp, eff) and off-map flag at map speed and (scaled) pressure ratio.

        Parameters
        ----------
        np_map : float
            Corrected speed in map units.
        pr : float
            Scaled total-pressure ratio.
        """
        pr_map = 1.0 + (pr - 1.0) / self.s_pr
        (wp, eff), off = self.map.grid(np_map, pr_map)
        return wp * self.s_wp, eff * self.s_eff, off

    def run(self, st_in, n_rpm, pr):
        """Expand *st_in* by total-pressure ratio *pr* at mechanical speed *n_rpm*.

        Parameters
        ----------
        st_in : Station
            Inlet station.
        n_rpm : float
            Mechanical speed [rpm].
        pr : float
            Total-pressure ratio Pt_in/Pt_out (a match unknown).

        Returns
        -------
        TurbineResult
            The outlet carries the arriving flow ``st_in.W``; ``w_map_kg_s`` is the flow the
            map passes at this PR.
        """
        sq = math.sqrt(st_in.Tt)
        wp, eff, off = self.map_point(n_rpm / sq / self.s_np, pr)
        w_map = wp * st_in.Pt / sq
        mix = st_in.mix
        t_s = thermo.t_isentropic(st_in.Tt, 1.0 / pr, mix)
        h_s = thermo.enthalpy(t_s, mix)
        ht_out = st_in.ht - eff * (st_in.ht - h_s)
        tt_out = thermo.t_from_h(ht_out, mix, st_in.Tt - eff * (st_in.Tt - t_s))
        out = Station(st_in.W, tt_out, st_in.Pt / pr, ht_out, mix)
        # tuple.__new__ skips the NamedTuple's Python-level __new__ (hot path: ~0.3 us)
        return _new(TurbineResult, (out, st_in.W * (st_in.ht - ht_out), w_map, off))


def pr_for_work(st_in, dh_j_kg, eff):
    """Pressure ratio Pt_in/Pt_out that extracts *dh_j_kg* [J/kg] at efficiency *eff*.

    Used at the design point, where the turbine work follows from the shaft power balance.

    Parameters
    ----------
    st_in : Station
        Inlet station.
    dh_j_kg : float
        Specific work to extract [J/kg].
    eff : float
        Isentropic efficiency.
    """
    mix = st_in.mix
    h_s = st_in.ht - dh_j_kg / eff
    t_s = thermo.t_from_h(h_s, mix, st_in.Tt * 0.8)
    return math.exp((thermo.entropy0(st_in.Tt, mix) - thermo.entropy0(t_s, mix)) / mix.R)
