"""Compressor (fan or HPC) on a scaled map with the R-line parametrisation.

The operating point is fixed by corrected speed and R-line (a solver unknown). Corrected
quantities use the SLS ISA reference (288.15 K, 101325 Pa)::

    Nc = N / sqrt(Tt/288.15),   Wc = W sqrt(Tt/288.15) / (Pt/101325)

Surge margin at constant corrected speed (pyCycle's SMN, with the surge line at the map's
stall R-line)::

    SM = ((PR_surge / Wc_surge) / (PR / Wc) - 1) * 100   [%]
"""

import math
from typing import NamedTuple

from .. import thermo
from ..ambient import P0_PA, T0_K
from ..station import Station

T_REF_K = T0_K
P_REF_PA = P0_PA
_new = tuple.__new__


class CompressorResult(NamedTuple):
    """One compressor evaluation: outlet station (its ``W`` is the flow the map passes),
    absorbed power [W], surge margin [%] (``None`` when not computed) and the off-map flag.

    Attributes
    ----------
    station : Station
        Outlet station; its ``W`` is the flow the map passes.
    power_W : float
        Absorbed power [W].
    surge_margin_pct : float or None
        Surge margin [%], ``None`` when not computed.
    off_map : bool
        Whether a map lookup left the tabulated grid.
    """

    station: Station
    power_W: float
    surge_margin_pct: object
    off_map: bool


class Compressor:
    """Map-based compressor.

    Parameters
    ----------
    cmap : maps.CompressorMap
        Unscaled map.
    name : str
        Label used in messages.
    """

    def __init__(self, cmap, name):
        self.map = cmap
        self.name = name
        self.s_nc = self.s_wc = self.s_pr = self.s_eff = None
        self.design = {}

    def size(self, st_in, pr_design, eff_design, n_design_rpm, rline_design=None):
        """Fix the map scalars so the map design point gives these design values.

        The design point sits at the map's design speed and at *rline_design* (default the
        map's own design R-line); the map values there are scaled to the design values.

        Parameters
        ----------
        st_in : Station
            Inlet station at the design point (its flow is the design flow).
        pr_design : float
            Design total-pressure ratio.
        eff_design : float
            Design isentropic efficiency.
        n_design_rpm : float
            Design mechanical speed [rpm].
        rline_design : float, optional
            R-line of the design point on the map (default the map's own design R-line).
        """
        m = self.map
        self.rline_design = m.rline_design if rline_design is None else float(rline_design)
        (wc_m, eff_m, pr_m), off = m.grid(m.nc_design, self.rline_design)
        if off:
            raise ValueError(f"{self.name}: design R-line {self.rline_design} is off the map")
        theta = st_in.Tt / T_REF_K
        nc = n_design_rpm / math.sqrt(theta)
        wc = st_in.W * math.sqrt(theta) / (st_in.Pt / P_REF_PA)
        self.s_nc = nc / m.nc_design
        self.s_wc = wc / wc_m
        self.s_pr = (pr_design - 1.0) / (pr_m - 1.0)
        self.s_eff = eff_design / eff_m
        self.design = {"PR": pr_design, "eff": eff_design, "Wc_kg_s": wc, "Nc_rpm": nc,
                       "N_rpm": n_design_rpm, "Rline": self.rline_design}

    def map_point(self, nc_map, rline):
        """Scaled (Wc [kg/s], PR, eff) and off-map flag at map speed and R-line.

        Parameters
        ----------
        nc_map : float
            Corrected speed in map units.
        rline : float
            R-line.
        """
        (wc, eff, pr), off = self.map.grid(nc_map, rline)
        return wc * self.s_wc, 1.0 + self.s_pr * (pr - 1.0), eff * self.s_eff, off

    def run(self, st_in, n_rpm, rline, surge_margin=True):
        """Evaluate the compressor at mechanical speed *n_rpm* and *rline*.

        Parameters
        ----------
        st_in : Station
            Inlet station.
        n_rpm : float
            Mechanical speed [rpm].
        rline : float
            Operating R-line (a match unknown).
        surge_margin : bool, optional
            Compute the surge margin (one more map lookup).

        Returns
        -------
        CompressorResult
            ``station.W`` is the flow the map passes (the solver matches it against the flow
            elsewhere). With ``surge_margin=False`` the margin (an extra map lookup) is
            skipped and ``None``.
        """
        theta = st_in.Tt / T_REF_K
        sq = math.sqrt(theta)
        nc_map = n_rpm / sq / self.s_nc
        wc, pr, eff, off = self.map_point(nc_map, rline)
        w = wc * (st_in.Pt / P_REF_PA) / sq
        mix = st_in.mix
        t_s = thermo.t_isentropic(st_in.Tt, pr, mix)
        h_s = thermo.enthalpy(t_s, mix)
        ht_out = st_in.ht + (h_s - st_in.ht) / eff
        tt_out = thermo.t_from_h(ht_out, mix, st_in.Tt + (t_s - st_in.Tt) / eff)
        out = Station(w, tt_out, st_in.Pt * pr, ht_out, mix)
        if not surge_margin:
            # tuple.__new__ skips the NamedTuple's Python-level __new__ (hot path: ~0.3 us)
            return _new(CompressorResult, (out, w * (ht_out - st_in.ht), None, off))
        wc_s, pr_s, _, off_s = self.map_point(nc_map, self.map.rline_stall)
        sm = ((pr_s / wc_s) / (pr / wc) - 1.0) * 100.0
        return CompressorResult(out, w * (ht_out - st_in.ht), sm, off or off_s)

    def surge_margin(self, st_in, n_rpm, st_out):
        """Surge margin [%] (see module docstring) and off-map flag of an evaluated point.

        Parameters
        ----------
        st_in : Station
            Inlet station.
        n_rpm : float
            Mechanical speed [rpm].
        st_out : Station
            Outlet station of the evaluated point.
        """
        theta = st_in.Tt / T_REF_K
        sq = math.sqrt(theta)
        nc_map = n_rpm / sq / self.s_nc
        wc = st_out.W * sq / (st_in.Pt / P_REF_PA)
        pr = st_out.Pt / st_in.Pt
        wc_s, pr_s, _, off = self.map_point(nc_map, self.map.rline_stall)
        return ((pr_s / wc_s) / (pr / wc) - 1.0) * 100.0, off
