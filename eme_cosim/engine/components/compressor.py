"""Compressor (fan or HPC) on a scaled map with the R-line parametrisation.

The operating point is fixed by corrected speed and R-line (a solver unknown). Corrected
quantities use the SLS ISA reference (288.15 K, 101325 Pa)::

    Nc = N / sqrt(Tt/288.15),   Wc = W sqrt(Tt/288.15) / (Pt/101325)

Surge margin at constant corrected speed (the form of pyCycle's SMN, with the surge line at
the map's stall R-line), computed on the SCALED map (our ``SM_fan``, ``SM_HPC`` outputs)::

    SM = ((PR_surge / Wc_surge) / (PR / Wc) - 1) * 100   [%]

pyCycle 4.4 (``pycycle/maps/map_data`` ``StallCalcs``) evaluates its margins on the UNSCALED
map values ``PRmap``, ``WcMap`` at the operating point's map speed and R-line, and offers two:

    SMN = ((Wc / Wc_stall,N) / (PR / PR_stall,N) - 1) * 100   at constant map speed
    SMW = (PR_stall,W - PR) / PR * 100                        at constant corrected flow

(the stall point ``W`` found on the stall R-line at the map speed whose ``WcMap`` equals the
operating point's). :meth:`Compressor.pycycle_margins` computes both; SMN on the unscaled map
differs from our scaled-map SM because the PR scalar acts on ``PR - 1``, not on PR.
"""

import math
from typing import NamedTuple

from .. import thermo
from ..ambient import P0_PA, T0_K
from ..station import Station
from ..watched import Watched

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


class Compressor(Watched):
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

    def pycycle_margins(self, st_in, n_rpm, st_out):
        """pyCycle's stall margins SMN and SMW [%] on the unscaled map (module docstring).

        Parameters
        ----------
        st_in, st_out : Station
            Inlet and outlet of an evaluated point.
        n_rpm : float
            Mechanical speed.

        Returns
        -------
        dict
            ``{"SMN": %, "SMW": %}``; SMW is None when no stall-line point of the map has the
            operating point's corrected flow (the map's speed range does not reach it).
        """
        theta = st_in.Tt / T_REF_K
        sq = math.sqrt(theta)
        nc_map = n_rpm / sq / self.s_nc
        wc_map = st_out.W * sq / (st_in.Pt / P_REF_PA) / self.s_wc
        pr_map = 1.0 + (st_out.Pt / st_in.Pt - 1.0) / self.s_pr
        rs = self.map.rline_stall
        (wc_n, _, pr_n), _ = self.map.grid(nc_map, rs)
        smn = ((wc_map / wc_n) / (pr_map / pr_n) - 1.0) * 100.0

        def gap(nc):
            return self.map.grid(nc, rs)[0][0] - wc_map

        lo, hi = float(self.map.grid.x[0]), float(self.map.grid.x[-1])
        g_lo, g_hi = gap(lo), gap(hi)
        smw = None
        if g_lo * g_hi <= 0.0:
            for _ in range(200):    # bisection: the stall-line flow rises with speed
                mid = 0.5 * (lo + hi)
                g_mid = gap(mid)
                if (g_mid <= 0.0) == (g_lo <= 0.0):
                    lo, g_lo = mid, g_mid
                else:
                    hi = mid
                if hi - lo <= 1e-12 * max(1.0, abs(hi)):
                    break
            pr_w = self.map.grid(0.5 * (lo + hi), rs)[0][2]
            smw = (pr_w - pr_map) / pr_map * 100.0
        return {"SMN": smn, "SMW": smw}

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
