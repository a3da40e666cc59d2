"""Single-spool turbojet assembled from the same component library as the turbofan.

It reproduces NASA pyCycle's ``example_cycles/simple_turbojet.py`` benchmark
(OpenMDAO/pyCycle, ``example_cycles/tests/benchmark_simple_turbojet.py``): SLS ISA, inlet,
compressor on the AXI5 map, burner (dP/P 0.03, pyCycle's JP-7 with zero reactant enthalpy),
turbine on the LPT2269 map, convergent-divergent nozzle ideally expanded with Cv 0.99, one
shaft without losses.

- Design (:meth:`Turbojet.design`): net thrust, T_t4, compressor PR and efficiency,
  turbine efficiency given; airflow, FAR and turbine PR follow (thrust scales with airflow at
  a fixed cycle, the turbine PR from the shaft balance); maps are scaled at their design
  points and the nozzle throat area is fixed.
- Off-design (:meth:`Turbojet.off_design`): net thrust and a flight condition (altitude,
  Mach, dT_ISA; the ISA of :mod:`.ambient`, ram drag in the net thrust, the nozzle against
  the ambient static pressure) given; the Newton-Broyden solver finds compressor R-line,
  turbine PR, shaft speed and FAR from turbine flow continuity, throat flow at the design
  area, shaft power balance and the thrust target.

The reference values of ``tests/engine/test_turbojet.py`` come from pyCycle itself with the
same fuel and thermo (``benchmarks/turbojet_pycycle.py``).

Inputs and outputs are SI; the factors of :mod:`eme_cosim.data.conversions` (``LBF_N``,
``LBM_KG``, ``DEGR_K``) convert pyCycle's English units at the edge.
"""

import pathlib

from ..data.conversions import LBF_N, LBM_KG
from ..data.locations import models_dir as default_models_dir
from . import thermo
from .ambient import P0_PA, T0_K, check_flight_condition, isa
from .components import Combustor, Compressor, Inlet, Nozzle, Shaft, Turbine
from .components.turbine import pr_for_work
from .maps import load_map
from .solver import BroydenNewton

T_SLS_K = T0_K
P_SLS_PA = P0_PA


def tsfc_lbm_lbf_h(w_fuel_kg_s, fn_n):
    """Thrust-specific fuel consumption in lbm/(lbf h) from SI fuel flow and thrust.

    Parameters
    ----------
    w_fuel_kg_s : float
        Fuel flow [kg/s].
    fn_n : float
        Net thrust [N].
    """
    return (w_fuel_kg_s / LBM_KG * 3600.0) / (fn_n / LBF_N)


class Turbojet:
    """Single-spool turbojet.

    Parameters
    ----------
    models_dir : path-like, optional
        Folder with ``maps/`` (default :func:`eme_cosim.data.locations.models_dir`).
    compressor_map, turbine_map : str
        Map names (default pyCycle's AXI5 and LPT2269).
    burner_dp_qp, nozzle_cv : float
        Burner pressure loss and nozzle velocity coefficient.
    fuel : thermo.Fuel
        Default pyCycle's JP-7 convention (zero reactant enthalpy).
    """

    def __init__(self, models_dir=None, compressor_map="AXI5", turbine_map="LPT2269",
                 burner_dp_qp=0.03, nozzle_cv=0.99, fuel=thermo.JP7_PYCYCLE):
        root = pathlib.Path(models_dir) if models_dir is not None else default_models_dir()
        maps = root / "maps"
        self.inlet = Inlet(1.0)
        self.comp = Compressor(load_map(maps, compressor_map), "compressor")
        self.burner = Combustor(fuel, burner_dp_qp, 1.0)
        self.turb = Turbine(load_map(maps, turbine_map), "turbine")
        self.nozzle = Nozzle("cd", cv=nozzle_cv)
        self.t_amb_k, self.p_amb_pa = T_SLS_K, P_SLS_PA
        #: Flight Mach number of the run; pyCycle's "static" is Ma 1e-6.
        self.mach = 1e-6
        self.design_point = None
        self.shaft = None
        self.area_throat_m2 = None
        self._ref = None

    def _cycle_per_flow(self, w_kg_s, pr, eff_c, t4_k, eff_t, n_rpm):
        st2, ram, _ = self.inlet.run(w_kg_s, self.t_amb_k, self.p_amb_pa, self.mach)
        self.comp.size(st2, pr, eff_c, n_rpm)
        st3, p_c, _, _ = self.comp.run(st2, n_rpm, self.comp.rline_design)
        w_f = self.burner.fuel_for_t4(st3, t4_k)
        st4 = self.burner.run(st3, w_f)
        pr_t = pr_for_work(st4, p_c / st4.W, eff_t)
        self.turb.size(st4, pr_t, eff_t, n_rpm)
        st5, p_t, _, _ = self.turb.run(st4, n_rpm, pr_t)
        fg = self.nozzle.thrust(st5, 1.0, self.p_amb_pa).F_g
        area = st5.W / self.nozzle.capacity(st5, 1.0, self.p_amb_pa)
        return {"st2": st2, "st3": st3, "st4": st4, "st5": st5, "W_f": w_f, "PR_t": pr_t,
                "F_n": fg - ram, "A_throat": area, "P_c": p_c, "P_t": p_t}

    def design(self, fn_n, t4_k, pr, eff_c, eff_t, n_rpm):
        """Size the engine for net thrust *fn_n* [N] at SLS; returns the design summary (SI).

        The cycle per unit airflow is independent of the airflow, so one evaluation at unit
        flow gives the airflow that meets the thrust, then the cycle is re-run at that flow.

        Parameters
        ----------
        fn_n : float
            Design net thrust [N] at SLS.
        t4_k : float
            Turbine entry temperature [K].
        pr : float
            Compressor total-pressure ratio.
        eff_c, eff_t : float
            Compressor and turbine isentropic efficiencies.
        n_rpm : float
            Design spool speed [rpm].
        """
        self.t_amb_k, self.p_amb_pa, self.mach = T_SLS_K, P_SLS_PA, 1e-6
        unit = self._cycle_per_flow(1.0, pr, eff_c, t4_k, eff_t, n_rpm)
        w = fn_n / unit["F_n"]
        c = self._cycle_per_flow(w, pr, eff_c, t4_k, eff_t, n_rpm)
        self.shaft = Shaft(1.0, 1.0, n_rpm)
        self.area_throat_m2 = c["A_throat"]
        self._ref = {"W4": c["st4"].W, "P": c["P_c"], "F": fn_n, "far": c["st4"].mix.far,
                     "pr_t": c["PR_t"]}
        self.design_point = self._summary(c, n_rpm)
        return self.design_point

    def _summary(self, c, n_rpm):
        return {"W_kg_s": c["st2"].W, "FAR": c["st4"].mix.far, "PR_turbine": c["PR_t"],
                "OPR": c["st3"].Pt / c["st2"].Pt, "F_n_N": c["F_n"], "W_f_kg_s": c["W_f"],
                "Tt3_K": c["st3"].Tt, "Tt4_K": c["st4"].Tt, "N_rpm": n_rpm,
                "TSFC_lbm_lbf_h": tsfc_lbm_lbf_h(c["W_f"], c["F_n"]),
                "A_throat_m2": c["A_throat"]}

    def _off_design_cycle(self, x):
        rline, prt_n, n_n, far_n = x
        ref = self._ref
        n_rpm = n_n * self.shaft.n_design
        st2, ram_per_w, _ = self.inlet.run(1.0, self.t_amb_k, self.p_amb_pa, self.mach)
        st3, p_c, _, _ = self.comp.run(st2, n_rpm, rline)
        ram = ram_per_w * st3.W
        w_f = far_n * ref["far"] * st3.W
        st4 = self.burner.run(st3, w_f)
        pr_t = 1.0 + (ref["pr_t"] - 1.0) * prt_n
        st5, p_t, w_map, _ = self.turb.run(st4, n_rpm, pr_t)
        fg = self.nozzle.thrust(st5, self.area_throat_m2, self.p_amb_pa).F_g
        cap = self.nozzle.capacity(st5, self.area_throat_m2, self.p_amb_pa)
        return {"st2": st2, "st3": st3, "st4": st4, "st5": st5, "W_f": w_f, "PR_t": pr_t,
                "F_n": fg - ram, "ram_drag_N": ram, "A_throat": self.area_throat_m2,
                "P_c": p_c, "P_t": p_t,
                "w_map": w_map, "cap": cap, "n_rpm": n_rpm}

    def off_design(self, fn_n, altitude_m=0.0, mach=1e-6, dt_isa_k=0.0):
        """Off-design point at net thrust *fn_n* [N] and a flight condition; the summary (SI).

        Parameters
        ----------
        fn_n : float
            Net thrust [N] (gross thrust minus ram drag).
        altitude_m : float
            Geopotential altitude [m] (ICAO ISA, :mod:`.ambient`; default SLS).
        mach : float
            Flight Mach number (default pyCycle's static 1e-6).
        dt_isa_k : float
            ISA temperature offset [K].
        """
        if self.design_point is None:
            raise RuntimeError("call design() before off_design()")
        h, ma, dt = check_flight_condition(altitude_m, mach, dt_isa_k, envelope=False)
        self.t_amb_k, self.p_amb_pa = isa(h, dt)
        self.mach = ma
        ref = self._ref

        def fun(x):
            c = self._off_design_cycle(x)
            return [(c["w_map"] - c["st4"].W) / ref["W4"], (c["st4"].W - c["cap"]) / ref["W4"],
                    self.shaft.net_power(c["P_t"], c["P_c"]) / ref["P"],
                    (c["F_n"] - fn_n) / ref["F"]]

        solver = BroydenNewton(4, tol=1e-10, max_step=(0.2, 0.1, 0.05, 0.1),
                               names=("Rline", "PR_t/des", "N/des", "FAR/des"))
        x, _, _ = solver.solve(fun, [self.comp.rline_design, 1.0, 1.0, 1.0], {"F_n": fn_n})
        c = self._off_design_cycle(x)
        # station 2 carries the compressor flow
        from .station import Station
        st2 = c["st2"]
        c["st2"] = Station(c["st3"].W, st2.Tt, st2.Pt, st2.ht, st2.mix)
        out = self._summary(c, c["n_rpm"])
        out["ram_drag_N"] = c["ram_drag_N"]
        out["F_g_N"] = c["F_n"] + c["ram_drag_N"]
        return out
