"""Two-spool mixed-exhaust turbofan with a variable convergent nozzle, at SLS ISA.

Stations (SAE ARP755): 0 ambient, 2 fan face, 13 fan exit, 16 bypass duct exit (mixer),
25 HPC inlet, 3 HPC exit, 4 combustor exit, 45 LPT inlet, 5 LPT exit (mixer), 6 mixed,
7 nozzle inlet, 8 nozzle throat.

Matching (the solver's unknowns and residuals, all normalised):

- unknowns: fan R-line, HPC R-line, HPT and LPT pressure ratios (over their design values),
  and in steady state the spool speeds n_HC, n_LC (over design);
- residuals: HPT and LPT flow continuity (map flow vs arriving flow, over design flow),
  mixer static-pressure balance (ps5 - ps16 over design ps5), nozzle flow (arriving flow
  vs throat capacity), and in steady state the two shaft power balances (net power over
  design compressor power).

The fan passes the total inlet flow, the HPC map fixes the core flow; the bypass flow is
their difference (so the bypass ratio floats and is set by the mixer balance).

Design point: :meth:`Turbofan.design` runs the cycle once from the design values in
``models/engine/turbofan.json`` and sizes map scalars, mixer areas and the nozzle area.
"""

import math
import pathlib

from ..data.json_file import data_file_error, number_problem, read_json
from ..data.locations import models_dir as default_models_dir
from ..data.names import name_problem, shown
from ..data.scaling import Normalisation, PAPER_INPUT_RANGES
from ..errors import ConvergenceError, ModelFileError, OutOfDomainError
from . import thermo
from .components import Combustor, Compressor, Duct, Inlet, Mixer, Nozzle, Shaft, Turbine
from .components.turbine import pr_for_work
from .maps import load_map
from .operating_point import OperatingPoint
from .solver import BroydenNewton, InfeasibleIterate
from .station import Station

OUTPUTS = ("n_HC", "n_LC", "EPR", "PR_C", "T_t4", "F_n", "SM_fan", "SM_HPC")
UNITS = {"W_f": "kg/s", "A_n": "m2", "n_HC": "rpm", "n_LC": "rpm", "EPR": "1", "PR_C": "1",
         "T_t4": "K", "F_n": "N", "SM_fan": "%", "SM_HPC": "%"}
INPUTS = ("W_f", "A_n")
STATES = ("n_HC", "n_LC")

#: Unknowns of the per-time-step match (normalised) and their step limits.
MATCH_UNKNOWNS = ("Rline_fan", "Rline_HPC", "PR_HPT/des", "PR_LPT/des")
STEADY_UNKNOWNS = MATCH_UNKNOWNS + ("n_HC/des", "n_LC/des")
_MAX_STEP = (0.25, 0.25, 0.08, 0.08, 0.05, 0.05)

#: Hard physical limits on inputs (beyond them no engine point exists or makes sense).
INPUT_LIMITS = {"W_f": (0.3, 4.0), "A_n": (0.10, 0.60)}


#: The fields of ``turbofan.json``: section -> field -> (low, high, low excluded, high
#: excluded, required). Pressure ratios exceed 1, efficiencies and recoveries lie in (0, 1],
#: pressure-loss fractions in [0, 1), flows, speeds, inertias and temperatures are positive;
#: the upper bounds keep every value inside what the thermodynamic tables and maps represent
#: (T_MAX_K) or far beyond any real engine, so an absurd file cannot overflow the design cycle.
_POSITIVE = (0.0, None, True, False)
_FRACTION = (0.0, 1.0, True, False)
_LOSS = (0.0, 1.0, False, True)
DEFINITION_FIELDS = {
    "ambient": {"T_K": (150.0, 400.0, False, False, False),
                "p_Pa": (1000.0, 2e5, False, False, False),
                "mach": (0.0, 1.0, False, True, False)},
    "design": {"W2_kg_s": (0.0, 1e4, True, False, True), "BPR": (0.0, 20.0, True, False, True),
               "fan_PR": (1.0, 10.0, True, False, True), "fan_eff": _FRACTION + (True,),
               "hpc_PR": (1.0, 60.0, True, False, True), "hpc_eff": _FRACTION + (True,),
               "T_t4_K": (300.0, thermo.T_MAX_K, False, False, True),
               "hpt_eff": _FRACTION + (True,), "lpt_eff": _FRACTION + (True,),
               "n_HC_rpm": (0.0, 1e6, True, False, True),
               "n_LC_rpm": (0.0, 1e6, True, False, True),
               "mixer_core_mach": (0.0, 1.0, True, True, True),
               "fan_Rline": (None, None, False, False, False),
               "hpc_Rline": (None, None, False, False, False),
               "hpt_Np_map": _POSITIVE + (False,), "lpt_Np_map": _POSITIVE + (False,)},
    "losses": {"inlet_recovery": _FRACTION + (True,), "duct25_dp_qp": _LOSS + (True,),
               "combustor_dp_qp": _LOSS + (True,), "combustor_efficiency": _FRACTION + (True,),
               "bypass_dp_qp": _LOSS + (True,), "jetpipe_dp_qp": _LOSS + (True,),
               "nozzle_cv": _FRACTION + (True,), "nozzle_cd": _FRACTION + (True,),
               "eta_mech_HP": _FRACTION + (True,), "eta_mech_LP": _FRACTION + (True,)},
    "dynamics": {"J_HP_kg_m2": (0.0, 1e4, True, False, True),
                 "J_LP_kg_m2": (0.0, 1e4, True, False, True)},
}

#: Map file of each component, by kind, and its default name.
MAP_FIELDS = {"fan": ("compressor", "FanMap"), "hpc": ("compressor", "HPCMap"),
              "hpt": ("turbine", "HPTMap"), "lpt": ("turbine", "LPTMap")}


def definition_problems(definition):
    """Every problem of a parsed engine definition (empty list when it is usable).

    Parameters
    ----------
    definition : object
        The parsed ``turbofan.json``.

    Returns
    -------
    list of str
        Missing sections or fields, wrong types, non-finite or out-of-range numbers (see
        :data:`DEFINITION_FIELDS`), map names that are not plain names.
    """
    if not isinstance(definition, dict):
        return [f"top level is {type(definition).__name__}; expected an object"]
    problems = []
    for section, fields in DEFINITION_FIELDS.items():
        values = definition.get(section, {} if section == "ambient" else None)
        if not isinstance(values, dict):
            problems.append(f"{section} is {shown(values)}; expected an object")
            continue
        for key, (low, high, low_open, high_open, required) in fields.items():
            if key not in values:
                if required:
                    problems.append(f"{section}.{key} is missing; expected a number")
                continue
            problem = number_problem(values[key], f"{section}.{key}", low=low, high=high,
                                     low_open=low_open, high_open=high_open)
            if problem:
                problems.append(problem)
    maps = definition.get("maps", {})
    if not isinstance(maps, dict):
        problems.append(f"maps is {shown(maps)}; expected an object {{component: map name}}")
    else:
        for key in sorted(set(maps) - set(MAP_FIELDS), key=str):
            problems.append(f"maps has unknown component {shown(key)}; expected "
                            f"{', '.join(MAP_FIELDS)}")
        for key in MAP_FIELDS:
            if key in maps:
                problem = name_problem(maps[key], f"maps.{key}")
                if problem:
                    problems.append(problem)
    return problems


def _req(d, key, where):
    """A field of the (already validated) definition as a float."""
    return float(d[key])


class Turbofan:
    """The reference NCL turbofan.

    Use :func:`load_turbofan`. Attributes :attr:`OUTPUTS`, :attr:`UNITS` and
    :attr:`scaling` (a :class:`~eme_cosim.data.scaling.Normalisation` of inputs and outputs)
    follow ``docs/CONTRACTS.md``.

    Parameters
    ----------
    definition : dict
        Parsed ``turbofan.json``.
    maps_dir : path-like
        Folder with the map JSON files.
    scaling : Normalisation, optional
        Input/output normalisation (``turbofan_scaling.json``).
    source : str
        Where *definition* came from, for messages.

    Raises
    ------
    ModelFileError
        Listing every problem of the definition (:func:`definition_problems`) or of a map
        file, or when the design cycle is infeasible.
    """

    OUTPUTS = OUTPUTS
    UNITS = UNITS
    INPUTS = INPUTS
    STATES = STATES

    def __init__(self, definition, maps_dir, scaling=None, source="turbofan.json"):
        problems = definition_problems(definition)
        if problems:
            raise data_file_error("engine definition", source, problems)
        self.definition = definition
        amb = definition.get("ambient", {})
        self.t_amb_k = float(amb.get("T_K", 288.15))
        self.p_amb_pa = float(amb.get("p_Pa", 101325.0))
        self.mach = float(amb.get("mach", 0.0))
        d = definition["design"]
        losses = definition["losses"]
        map_names = definition.get("maps", {})
        maps = {key: load_map(maps_dir, map_names.get(key, default), kind)
                for key, (kind, default) in MAP_FIELDS.items()}
        dyn = definition["dynamics"]
        fuel = thermo.JET_A
        self.fuel = fuel
        self.inlet = Inlet(_req(losses, "inlet_recovery", "losses"))
        self.fan = Compressor(maps["fan"], "fan")
        self.duct25 = Duct(_req(losses, "duct25_dp_qp", "losses"))
        self.hpc = Compressor(maps["hpc"], "HPC")
        self.burner = Combustor(fuel, _req(losses, "combustor_dp_qp", "losses"),
                                _req(losses, "combustor_efficiency", "losses"))
        self.hpt = Turbine(maps["hpt"], "HPT")
        self.lpt = Turbine(maps["lpt"], "LPT")
        self.bypass_duct = Duct(_req(losses, "bypass_dp_qp", "losses"))
        self.mixer = Mixer(fuel)
        self.jetpipe = Duct(_req(losses, "jetpipe_dp_qp", "losses"))
        self.nozzle = Nozzle("convergent", cv=_req(losses, "nozzle_cv", "losses"),
                             cd=_req(losses, "nozzle_cd", "losses"))
        self.hp_shaft = Shaft(_req(dyn, "J_HP_kg_m2", "dynamics"),
                              _req(losses, "eta_mech_HP", "losses"), _req(d, "n_HC_rpm", "design"))
        self.lp_shaft = Shaft(_req(dyn, "J_LP_kg_m2", "dynamics"),
                              _req(losses, "eta_mech_LP", "losses"), _req(d, "n_LC_rpm", "design"))
        try:
            self.design_point = self.design(d)
        except (ArithmeticError, ValueError) as exc:
            if isinstance(exc, ModelFileError):
                raise
            # each value is in range, but together they admit no design cycle
            raise ModelFileError(f"engine definition {source}: design cycle infeasible: "
                                 f"{shown(str(exc), 200)}") from None
        self.scaling = scaling if scaling is not None else Normalisation(PAPER_INPUT_RANGES)
        self._steady_solver = BroydenNewton(6, tol=1e-9, max_step=_MAX_STEP,
                                            names=STEADY_UNKNOWNS)

    # ------------------------------------------------------------------------------------
    # design point
    # ------------------------------------------------------------------------------------
    def design(self, d):
        """Run the design cycle from the design values *d* and size every component.

        Returns
        -------
        dict
            Design-point values (W_f, A_n, T_t4, spool speeds, pressure ratios, thrust...).
        """
        w2 = _req(d, "W2_kg_s", "design")
        bpr = _req(d, "BPR", "design")
        n_hc, n_lc = _req(d, "n_HC_rpm", "design"), _req(d, "n_LC_rpm", "design")
        st0, _ = self.inlet.run(w2, self.t_amb_k, self.p_amb_pa, self.mach)
        self.st2_ref = st0
        self._v0 = self.inlet.run(1.0, self.t_amb_k, self.p_amb_pa, self.mach)[1]
        self.fan.size(st0, _req(d, "fan_PR", "design"), _req(d, "fan_eff", "design"), n_lc,
                      d.get("fan_Rline"))
        st13, p_fan, _, _ = self.fan.run(st0, n_lc, self.fan.rline_design)
        w_core = w2 / (1.0 + bpr)
        st25 = self.duct25.run(Station(w_core, st13.Tt, st13.Pt, st13.ht, st13.mix))
        self.hpc.size(st25, _req(d, "hpc_PR", "design"), _req(d, "hpc_eff", "design"), n_hc,
                      d.get("hpc_Rline"))
        st3, p_hpc, _, _ = self.hpc.run(st25, n_hc, self.hpc.rline_design)
        t4 = _req(d, "T_t4_K", "design")
        w_f = self._fuel_for_t4(st3, t4)
        st4 = self.burner.run(st3, w_f)
        # HPT work from the HP power balance, LPT from the LP balance
        eff_hpt = _req(d, "hpt_eff", "design")
        dh_hpt = p_hpc / self.hp_shaft.eta_mech / st4.W
        pr_hpt = pr_for_work(st4, dh_hpt, eff_hpt)
        self.hpt.size(st4, pr_hpt, eff_hpt, n_hc, d.get("hpt_Np_map"))
        st45, p_hpt, _, _ = self.hpt.run(st4, n_hc, pr_hpt)
        eff_lpt = _req(d, "lpt_eff", "design")
        dh_lpt = p_fan / self.lp_shaft.eta_mech / st45.W
        pr_lpt = pr_for_work(st45, dh_lpt, eff_lpt)
        self.lpt.size(st45, pr_lpt, eff_lpt, n_lc, d.get("lpt_Np_map"))
        st5, p_lpt, _, _ = self.lpt.run(st45, n_lc, pr_lpt)
        st16 = self.bypass_duct.run(Station(w2 - w_core, st13.Tt, st13.Pt, st13.ht, st13.mix))
        try:
            mixer_info = self.mixer.size(st5, st16, _req(d, "mixer_core_mach", "design"))
        except ValueError as exc:
            raise ModelFileError(f"engine definition: design cycle infeasible: {exc}") from None
        st6, ps5, ps16, _ = self.mixer.run(st5, st16)
        st7 = self.jetpipe.run(st6)
        cap_per_m2 = self.nozzle.capacity(st7, 1.0, self.p_amb_pa)
        a_n = st7.W / cap_per_m2
        fg = self.nozzle.thrust(st7, a_n, self.p_amb_pa)[0]
        # normalisation references of the residuals
        self._w4_ref, self._w45_ref, self._w7_ref = st4.W, st45.W, st7.W
        self._ps_ref = ps5
        self._p_hp_ref, self._p_lp_ref = p_hpc, p_fan
        self._pr_hpt_des, self._pr_lpt_des = pr_hpt, pr_lpt
        self._x_design = [self.fan.rline_design, self.hpc.rline_design, 1.0, 1.0, 1.0, 1.0]
        return {"W_f": w_f, "A_n": a_n, "W2_kg_s": w2, "BPR": bpr, "T_t4": st4.Tt,
                "n_HC": n_hc, "n_LC": n_lc, "fan_PR": st13.Pt / st0.Pt,
                "hpc_PR": st3.Pt / st25.Pt, "PR_C": st3.Pt / st0.Pt, "EPR": st7.Pt / st0.Pt,
                "HPT_PR": pr_hpt, "LPT_PR": pr_lpt, "F_n": fg, "FAR": st4.mix.far,
                "Pt16/Pt5": st16.Pt / st5.Pt, **mixer_info,
                "P_fan_W": p_fan, "P_HPC_W": p_hpc, "P_HPT_W": p_hpt, "P_LPT_W": p_lpt}

    def _fuel_for_t4(self, st3, t4_k):
        w_f = st3.W * 0.025
        for _ in range(50):
            t = self.burner.run(st3, w_f).Tt
            t2 = self.burner.run(st3, w_f * 1.0001).Tt
            dw = (t4_k - t) / ((t2 - t) / (w_f * 1e-4))
            w_f += dw
            if abs(dw) < 1e-12:
                return w_f
        raise ModelFileError(f"engine definition: no fuel flow gives T_t4 = {t4_k} K")

    # ------------------------------------------------------------------------------------
    # cycle evaluation
    # ------------------------------------------------------------------------------------
    def evaluate(self, x, w_f, a_n, n_hc, n_lc, full=False):
        """Residuals of the match at unknowns *x* (4 match unknowns), inputs and speeds.

        Returns
        -------
        tuple
            ``(residuals[4], net_power_hp_W, net_power_lp_W, info)``; *info* is ``None``
            unless *full*, then a dict of stations, powers, surge margins and flags.
        """
        rl_fan, rl_hpc, pr_hpt_n, pr_lpt_n = x
        st2 = self.st2_ref
        st13, p_fan, _, off_fan = self.fan.run(st2, n_lc, rl_fan, False)
        st25 = self.duct25.run(st13)
        st3, p_hpc, _, off_hpc = self.hpc.run(st25, n_hc, rl_hpc, False)
        w_bypass = st13.W - st3.W
        if w_bypass <= 1e-3 * st13.W or st3.W <= 0.0:
            raise InfeasibleIterate(f"bypass flow {w_bypass:.4g} kg/s not positive")
        if pr_hpt_n <= 0.2 or pr_lpt_n <= 0.2:
            raise InfeasibleIterate("turbine pressure ratio out of range")
        st4 = self.burner.run(st3, w_f)
        # PR unknowns are normalised as (PR - 1)/(PR_des - 1)
        pr_hpt = 1.0 + (self._pr_hpt_des - 1.0) * pr_hpt_n
        pr_lpt = 1.0 + (self._pr_lpt_des - 1.0) * pr_lpt_n
        st45, p_hpt, w_hpt, off_hpt = self.hpt.run(st4, n_hc, pr_hpt)
        st5, p_lpt, w_lpt, off_lpt = self.lpt.run(st45, n_lc, pr_lpt)
        st16 = self.bypass_duct.run(Station(w_bypass, st13.Tt, st13.Pt, st13.ht, st13.mix))
        st6, ps5, ps16, mix_info = self.mixer.run(st5, st16)
        st7 = self.jetpipe.run(st6)
        w_cap = self.nozzle.capacity(st7, a_n, self.p_amb_pa)
        res = [(w_hpt - st4.W) / self._w4_ref, (w_lpt - st45.W) / self._w45_ref,
               (ps5 - ps16) / self._ps_ref, (st7.W - w_cap) / self._w7_ref]
        net_hp = self.hp_shaft.net_power(p_hpt, p_hpc)
        net_lp = self.lp_shaft.net_power(p_lpt, p_fan)
        # everything the full info needs, kept so that the outputs of a converged match
        # (the solver's last evaluation) cost no second cycle evaluation
        self._last = ((tuple(x), w_f, a_n, n_hc, n_lc),
                      (st2, st13, st25, st3, st4, st45, st5, st16, st6, st7, p_fan, p_hpc,
                       p_hpt, p_lpt, pr_hpt, pr_lpt, w_bypass, mix_info,
                       (off_fan, off_hpc, off_hpt, off_lpt)))
        if not full:
            return res, net_hp, net_lp, None
        return res, net_hp, net_lp, self._info(self._last[1], a_n, n_hc, n_lc)

    def last_info(self, x, w_f, a_n, n_hc, n_lc):
        """Full info of the point (x, inputs, speeds): reused from the last evaluation if it
        was exactly this point, else evaluated afresh."""
        key = (tuple(x), w_f, a_n, n_hc, n_lc)
        last = getattr(self, "_last", None)
        if last is not None and last[0] == key:
            return self._info(last[1], a_n, n_hc, n_lc)
        return self.evaluate(x, w_f, a_n, n_hc, n_lc, full=True)[3]

    def _info(self, cyc, a_n, n_hc, n_lc):
        (st2, st13, st25, st3, st4, st45, st5, st16, st6, st7, p_fan, p_hpc, p_hpt, p_lpt,
         pr_hpt, pr_lpt, w_bypass, mix_info, offs) = cyc
        off_fan, off_hpc, off_hpt, off_lpt = offs
        sm_fan, off_sf = self.fan.surge_margin(st2, n_lc, st13)
        sm_hpc, off_sh = self.hpc.surge_margin(st25, n_hc, st3)
        fg, v8, p8, choked = self.nozzle.thrust(st7, a_n, self.p_amb_pa)
        # stations 2 and 25 carry the flows the fan and HPC maps pass at this point
        st2 = Station(st13.W, st2.Tt, st2.Pt, st2.ht, st2.mix)
        st25 = Station(st3.W, st25.Tt, st25.Pt, st25.ht, st25.mix)
        return {
            "stations": {"2": st2, "13": st13, "16": st16, "25": st25, "3": st3, "4": st4,
                         "45": st45, "5": st5, "6": st6, "7": st7},
            "SM_fan": sm_fan, "SM_HPC": sm_hpc, "F_g": fg, "V8": v8, "p8": p8,
            "nozzle_choked": choked, "BPR": w_bypass / st3.W,
            "powers_W": {"fan": p_fan, "HPC": p_hpc, "HPT": p_hpt, "LPT": p_lpt},
            "PR_HPT": pr_hpt, "PR_LPT": pr_lpt, "mixer_mach": mix_info[:3],
            "off_map": {"fan": off_fan or off_sf, "HPC": off_hpc or off_sh, "HPT": off_hpt,
                        "LPT": off_lpt, "mixer": mix_info[3]},
        }

    def match_residuals(self, w_f, a_n, n_hc, n_lc):
        """The 4-residual function of the match at fixed speeds (for the solver)."""
        def fun(x):
            return self.evaluate(x, w_f, a_n, n_hc, n_lc)[0]
        return fun

    def steady_residuals(self, w_f, a_n):
        """The 6-residual function of the steady state (speeds unknown)."""
        n_hc_des, n_lc_des = self.hp_shaft.n_design, self.lp_shaft.n_design

        def fun(x):
            n_hc, n_lc = x[4] * n_hc_des, x[5] * n_lc_des
            if n_hc <= 0.0 or n_lc <= 0.0:
                raise InfeasibleIterate("non-positive spool speed")
            res, net_hp, net_lp, _ = self.evaluate(x[:4], w_f, a_n, n_hc, n_lc)
            return res + [net_hp / self._p_hp_ref, net_lp / self._p_lp_ref]
        return fun

    def derivatives(self, n_hc, n_lc, info_powers):
        """(dn_HC/dt, dn_LC/dt) [rpm/s] from the component powers of a matched point."""
        p = info_powers
        return (self.hp_shaft.speed_derivative(n_hc, p["HPT"], p["HPC"]),
                self.lp_shaft.speed_derivative(n_lc, p["LPT"], p["fan"]))

    def output_values(self, info, n_hc, n_lc):
        """Output name -> value (physical units) from the *info* of a full evaluation."""
        st = info["stations"]
        return {"n_HC": n_hc, "n_LC": n_lc, "EPR": st["7"].Pt / st["2"].Pt,
                "PR_C": st["3"].Pt / st["2"].Pt, "T_t4": st["4"].Tt,
                "F_n": info["F_g"] - st["2"].W * self._v0, "SM_fan": info["SM_fan"],
                "SM_HPC": info["SM_HPC"]}

    def operating_point(self, x4, w_f, a_n, n_hc, n_lc, residuals, iterations, steady):
        """Build the :class:`OperatingPoint` of a converged match (refuses off-map points)."""
        res, net_hp, net_lp, info = self.evaluate(x4, w_f, a_n, n_hc, n_lc, full=True)
        off = [k for k, v in info["off_map"].items() if v]
        if off:
            raise OutOfDomainError(
                f"operating point W_f={w_f!r} kg/s, A_n={a_n!r} m2 (n_HC={n_hc:.1f}, "
                f"n_LC={n_lc:.1f} rpm) lies outside the map(s) of {', '.join(off)}; "
                f"expected a point inside the tabulated maps (no extrapolation)")
        values = self.output_values(info, n_hc, n_lc)
        dn = self.derivatives(n_hc, n_lc, info["powers_W"])
        return OperatingPoint(values, {"W_f": w_f, "A_n": a_n}, info, residuals, iterations,
                              derivatives=dn, steady=steady,
                              net_power_W=(net_hp, net_lp))

    # ------------------------------------------------------------------------------------
    # public API
    # ------------------------------------------------------------------------------------
    def check_inputs(self, w_f, a_n):
        """Raise unless the inputs are finite numbers within :data:`INPUT_LIMITS`."""
        for name, value in (("W_f", w_f), ("A_n", a_n)):
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise OutOfDomainError(f"input {name} is {value!r}; expected a number "
                                       f"[{UNITS[name]}]") from None
            lo, hi = INPUT_LIMITS[name]
            if not math.isfinite(v) or not lo <= v <= hi:
                raise OutOfDomainError(f"input {name} is {value!r} {UNITS[name]}; expected a "
                                       f"finite value in {lo}..{hi} {UNITS[name]} (paper range "
                                       f"{PAPER_INPUT_RANGES[name][0]}..{PAPER_INPUT_RANGES[name][1]})")
        return float(w_f), float(a_n)

    def steady_state(self, W_f, A_n, guess=None):
        """Steady operating point for fuel flow *W_f* [kg/s] and nozzle area *A_n* [m²].

        Parameters
        ----------
        W_f : float
            Fuel flow [kg/s].
        A_n : float
            Nozzle throat area [m²].
        guess : OperatingPoint, optional
            Start from this point (default: the last steady solution, then the design point).

        Returns
        -------
        OperatingPoint

        Raises
        ------
        ConvergenceError
            If no steady state is found (names inputs, residuals, iterations).
        OutOfDomainError
            For non-finite inputs or a solution outside the maps.
        """
        w_f, a_n = self.check_inputs(W_f, A_n)
        solver = self._steady_solver
        inputs = {"W_f": w_f, "A_n": a_n}
        starts = []
        if guess is not None:
            starts.append(list(guess.unknowns))
        if solver.x is not None:
            starts.append(list(solver.x))
        starts.append(list(self._x_design))
        for start in starts:
            try:
                x, r, it = solver.solve(self.steady_residuals(w_f, a_n), start, inputs)
                break
            except ConvergenceError:   # try the next start, then continuation
                solver.jinv = None
        else:
            try:
                x, r, it = self._continuation(w_f, a_n, inputs)
            except ConvergenceError as exc:
                self._raise_if_off_map(exc, w_f, a_n)
                raise
        n_hc = x[4] * self.hp_shaft.n_design
        n_lc = x[5] * self.lp_shaft.n_design
        op = self.operating_point(x[:4], w_f, a_n, n_hc, n_lc, r, it, steady=True)
        op.unknowns = tuple(x)
        return op

    def _raise_if_off_map(self, exc, w_f, a_n):
        """Turn a failed steady solve whose last iterate left the maps into OutOfDomainError.

        Beyond the tabulated maps the lookups are bounded (flat), so the solver stalls there;
        the honest diagnosis is that the inputs ask for an operating point off the maps.
        """
        x = getattr(exc, "unknowns", None)
        if not x:
            return
        try:
            info = self.evaluate(x[:4], w_f, a_n, x[4] * self.hp_shaft.n_design,
                                 x[5] * self.lp_shaft.n_design, full=True)[3]
        except (InfeasibleIterate, OutOfDomainError, ValueError, OverflowError):
            return
        off = [k for k, v in info["off_map"].items() if v]
        if off:
            raise OutOfDomainError(
                f"no steady state for W_f={w_f!r} kg/s, A_n={a_n!r} m2 within the component "
                f"maps: the solution would leave the map(s) of {', '.join(off)} (fan R-line "
                f"{x[0]:.3f}, HPC R-line {x[1]:.3f}; maps span R-line "
                f"{self.fan.map.grid.y[0]}-{self.fan.map.grid.y[-1]}); expected inputs nearer "
                f"the paper's rectangle W_f {PAPER_INPUT_RANGES['W_f']}, A_n "
                f"{PAPER_INPUT_RANGES['A_n']}") from exc

    def _continuation(self, w_f, a_n, inputs):
        """March from the design point to the target inputs in small steps."""
        solver = self._steady_solver
        solver.jinv = None
        x = list(self._x_design)
        w0, a0 = self.design_point["W_f"], self.design_point["A_n"]
        steps = 20
        for k in range(1, steps + 1):
            f = k / steps
            x, r, it = solver.solve(self.steady_residuals(w0 + f * (w_f - w0), a0 + f * (a_n - a0)),
                                    x, inputs)
        return x, r, it

    def transient(self, W_f0, A_n0, dt_max_s=0.01, method="ab2"):
        """A :class:`~.transient.TransientSimulator` starting on the steady state of the inputs."""
        from .transient import TransientSimulator
        return TransientSimulator(self, W_f0, A_n0, dt_max_s=dt_max_s, method=method)

    def simulate(self, time_s, W_f, A_n, dt_max_s=0.01, interp="zoh", progress=None,
                 method="ab2"):
        """Transient response to input histories; see :func:`.transient.simulate`."""
        from .transient import simulate
        return simulate(self, time_s, W_f, A_n, dt_max_s=dt_max_s, interp=interp,
                        progress=progress, method=method)

    def linearize(self, W_f, A_n, rel_step=1e-4):
        """Finite-difference linear model at the steady point; see :func:`.linearize.linearize`."""
        from .linearize import linearize
        return linearize(self, W_f, A_n, rel_step=rel_step)


def load_turbofan(models_dir=None):
    """Load the reference turbofan from ``<models_dir>/engine/turbofan.json`` and the maps.

    Parameters
    ----------
    models_dir : path-like, optional
        Folder holding ``engine/`` and ``maps/`` (default
        :func:`eme_cosim.data.locations.models_dir`).

    Returns
    -------
    Turbofan
    """
    root = pathlib.Path(models_dir) if models_dir is not None else default_models_dir()
    path = root / "engine" / "turbofan.json"
    definition = read_json(path, "engine definition")
    scaling = None
    scale_path = root / "engine" / "turbofan_scaling.json"
    if scale_path.is_file():
        scaling = _read_scaling(scale_path)
    return Turbofan(definition, root / "maps", scaling, source=str(path))


def _read_scaling(path):
    """The engine normalisation file: a range for every input and output."""
    data = read_json(path, "engine normalisation")
    ranges = data.get("scaling") if isinstance(data, dict) else None
    if not isinstance(ranges, dict):
        raise data_file_error("engine normalisation", path, [
            f"scaling is {shown(ranges)}; expected an object {{name: [low, high]}}"])
    problems = [f"scaling lacks {name}; expected [low, high]"
                for name in INPUTS + OUTPUTS if name not in ranges]
    problems += [f"scaling has unknown name {shown(name)}; expected {', '.join(INPUTS + OUTPUTS)}"
                 for name in ranges if name not in INPUTS + OUTPUTS]
    try:
        scaling = Normalisation.from_dict(ranges)
    except ModelFileError as exc:
        problems.append(str(exc))
    if problems:
        raise data_file_error("engine normalisation", path, problems)
    return scaling
