"""Two-spool mixed-exhaust turbofan with a variable convergent nozzle, over a flight envelope.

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

Flight condition (:mod:`.ambient`): the engine is designed at the definition's ambient (SLS)
and operated at :attr:`Turbofan.flight` (default SLS, so every SLS result is as before; set it
with :meth:`Turbofan.set_flight_condition` or the ``flight`` argument of the public methods).
The flight condition sets the engine-face totals (inlet with ram recovery), the ram drag
(``F_n = F_g - W2 V0``) and the nozzle back pressure. Inputs scale with the engine face's
similarity parameters relative to SLS, ``theta = Tt2/288.15 K``, ``delta = Pt2/101325 Pa`` (the
one perfect-gas rule :func:`eme_cosim.data.flight.similarity`): the
fuel-flow limits and the paper's input rectangle apply to the corrected fuel flow
``W_f / (delta sqrt(theta))`` (:meth:`Turbofan.corrected_fuel_factor`).
"""

import ctypes
import logging
import math
import pathlib
from dataclasses import dataclass
from typing import NamedTuple

from ..data.json_file import data_file_error, number_problem, read_json
from ..data.locations import models_dir as default_models_dir
from ..data.names import name_problem, shown
from ..data.scaling import Normalisation, PAPER_INPUT_RANGES
from ..data.variables import ENGINE_INPUTS, ENGINE_OUTPUTS, ENGINE_STATES, ENGINE_UNITS
from ..errors import ConvergenceError, ModelFileError, OutOfDomainError
from . import compiled_cycle, thermo
from .ambient import P0_PA, SLS, T0_K, FlightCondition, similarity
from .components import Combustor, Compressor, Duct, Inlet, Mixer, Nozzle, Shaft, Turbine
from .components.compressor import CompressorResult
from .components.mixer import MixerResult
from .components.turbine import TurbineResult, pr_for_work
from .maps import load_map
from .operating_point import OperatingPoint
from .solver import BroydenNewton, InfeasibleIterate
from .station import Station
from .watched import DataVersion, Watched, watch

LOG = logging.getLogger(__name__)

_new = tuple.__new__

OUTPUTS = ENGINE_OUTPUTS
UNITS = ENGINE_UNITS
INPUTS = ENGINE_INPUTS
STATES = ENGINE_STATES

#: Unknowns of the per-time-step match (normalised) and their step limits.
MATCH_UNKNOWNS = ("Rline_fan", "Rline_HPC", "PR_HPT/des", "PR_LPT/des")
STEADY_UNKNOWNS = MATCH_UNKNOWNS + ("n_HC/des", "n_LC/des")
_MAX_STEP = (0.25, 0.25, 0.08, 0.08, 0.05, 0.05)

#: An iterate is infeasible (:class:`~.solver.InfeasibleIterate`) when the bypass flow is not
#: above this fraction of the fan flow, or a normalised turbine pressure ratio is not above
#: MIN_PR_NORMALISED (the compiled cycle takes both from here).
MIN_BYPASS_FRACTION = 1e-3
MIN_PR_NORMALISED = 0.2

#: Hard physical limits on inputs (beyond them no engine point exists or makes sense).
INPUT_LIMITS = {"W_f": (0.3, 4.0), "A_n": (0.10, 0.60)}


def input_limits_at(flight=None, ranges=None):
    """Input limits (or *ranges*) at a flight condition: the fuel flow's scale with the
    corrected fuel-flow factor ``delta sqrt(theta)`` (:func:`eme_cosim.data.flight.similarity`),
    the nozzle area's do not (geometry). The one rule of the engine (``check_inputs``), the
    NCL FMU slave's input guard and its modelDescription bounds (:func:`input_limits_bounds`).

    Parameters
    ----------
    flight : FlightCondition, optional
        Default SLS (then the limits as they are).
    ranges : mapping, optional
        ``{"W_f": (lo, hi), "A_n": (lo, hi)}`` at SLS (default :data:`INPUT_LIMITS`).

    Returns
    -------
    dict
    """
    ranges = dict(INPUT_LIMITS if ranges is None else ranges)
    if flight is None:
        return ranges
    theta, delta = similarity(flight.H, flight.Ma, flight.dT_ISA)
    f = delta * math.sqrt(theta)
    ranges["W_f"] = (ranges["W_f"][0] * f, ranges["W_f"][1] * f)
    return ranges


def input_limits_bounds():
    """The widest physical input limits over the flight envelope (the FMU's ``min``/``max``;
    the limits at the condition of a step are :func:`input_limits_at`).

    ``delta sqrt(theta)`` falls with altitude, rises with Mach and with dT_ISA; its extremes
    lie on the envelope's boundary (:func:`.ambient.envelope_boundary`).
    """
    from .ambient import envelope_boundary
    factors = []
    for h, ma, dt in envelope_boundary():
        theta, delta = similarity(h, ma, dt)
        factors.append(delta * math.sqrt(theta))
    f_lo, f_hi = min(factors), max(factors)
    out = dict(INPUT_LIMITS)
    out["W_f"] = (INPUT_LIMITS["W_f"][0] * f_lo, INPUT_LIMITS["W_f"][1] * f_hi)
    return out


@dataclass(slots=True)
class CycleState:
    """One evaluation of the flowsheet, keyed by SAE ARP755 station.

    The solver's last evaluation is kept as a ``CycleState`` so that the outputs of a
    converged match cost no second cycle evaluation; a new component adds a field here and
    one line in :meth:`Turbofan.evaluate`.

    Attributes
    ----------
    key : tuple
        ``(x, W_f, A_n, n_HC, n_LC)`` of the evaluation (identifies the point).
    st2, st13, st25, st3, st4, st45, st5, st16, st6, st7 : Station
        Stations as the components produced them (``st2`` carries the design inlet flow
        per unit state; the fan and HPC results carry the flows their maps pass).
    fan, hpc : CompressorResult
    hpt, lpt : TurbineResult
    mixer : MixerResult
    pr_hpt, pr_lpt : float
        Turbine total-pressure ratios.
    w_bypass : float
        Bypass flow [kg/s].
    """

    key: tuple
    st2: Station
    st13: Station
    st25: Station
    st3: Station
    st4: Station
    st45: Station
    st5: Station
    st16: Station
    st6: Station
    st7: Station
    fan: CompressorResult
    hpc: CompressorResult
    hpt: TurbineResult
    lpt: TurbineResult
    mixer: MixerResult
    pr_hpt: float
    pr_lpt: float
    w_bypass: float

    @property
    def off_map(self):
        """Off-map flags of the fan, HPC, HPT and LPT lookups (bounded extrapolation used)."""
        return (self.fan.off_map, self.hpc.off_map, self.hpt.off_map, self.lpt.off_map)


class MatchEvaluation(NamedTuple):
    """Result of :meth:`Turbofan.evaluate`: the four normalised match residuals, the net HP
    and LP shaft powers [W] and the full info dict (``None`` unless asked for).

    Attributes
    ----------
    residuals : list of float
        The four normalised match residuals.
    net_power_hp_W, net_power_lp_W : float
        Net power into the HP and LP rotors [W].
    info : dict or None
        Stations, powers, surge margins and flags of the evaluation (``full=True`` only).
    """

    residuals: list
    net_power_hp_W: float
    net_power_lp_W: float
    info: object


class _MatchReferences(NamedTuple):
    """Design-point values that normalise the unknowns and residuals of the match."""

    w4: float
    w45: float
    w7: float
    ps5: float
    p_hp: float
    p_lp: float
    pr_hpt: float
    pr_lpt: float
    x_design: tuple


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
    cycle : {"auto", "python", "c"}
        Backend of :meth:`evaluate` (:mod:`.compiled_cycle`): ``"python"`` the reference,
        ``"c"`` the compiled transcription (bit-identical results; an error without a
        compiler), ``"auto"`` compiled when a C compiler is available, else Python.

    Attributes
    ----------
    cycle : str
        The backend in use, ``"python"`` or ``"c"``.

    Raises
    ------
    ModelFileError
        Listing every problem of the definition (:func:`definition_problems`) or of a map
        file, or when the design cycle is infeasible.
    CompilerError
        With ``cycle="c"``, if the compiled evaluation cannot be built or loaded.
    """

    OUTPUTS = OUTPUTS
    UNITS = UNITS
    INPUTS = INPUTS
    STATES = STATES

    def __init__(self, definition, maps_dir, scaling=None, source="turbofan.json",
                 cycle="auto"):
        problems = definition_problems(definition)
        if problems:
            raise data_file_error("engine definition", source, problems)
        self.definition = definition
        amb = definition.get("ambient", {})
        self.t_amb_k = float(amb.get("T_K", T0_K))
        self.p_amb_pa = float(amb.get("p_Pa", P0_PA))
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
        #: Engine-face station at the design inlet flow (its W is replaced by the fan's).
        self.st2_ref = None
        #: Flight speed [m/s] (ram drag per unit inlet flow).
        self._v0 = None
        #: Normalisation references of the match (design point).
        self._ref = None
        # the last cycle evaluation: its parts, and the CycleState made of them on demand
        self._last_parts = None
        self._last_cycle = None
        # the compiled evaluation (:mod:`.compiled_cycle`), attached once the design is done
        self._compiled = None
        # (flight condition, input limits there, corrected-fuel factors) of check_inputs
        self._input_limits = None
        #: Operating flight condition (:class:`~.ambient.FlightCondition`).
        self.flight = SLS
        #: (theta, delta) of the engine face relative to the design ambient.
        self._correction = (1.0, 1.0)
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
        # from here on a change of a component, map or grid counts (.watched): the compiled
        # copy of the data and the kept last evaluation are renewed before the next use
        self._data_version = DataVersion()
        watch(self._watched_objects(), self._data_version)
        self._data_seen = 0
        self._compiled = compiled_cycle.attach(self, cycle)
        self.cycle = "python" if self._compiled is None else "c"

    def _watched_objects(self):
        """The components, their maps and the maps' grids (:mod:`.watched`): found, not
        listed, so a component added later is watched too."""
        comps = [v for v in vars(self).values() if isinstance(v, Watched)]
        maps = [c.map for c in comps if isinstance(getattr(c, "map", None), Watched)]
        return comps + maps + [m.grid for m in maps]

    def _sync_data(self):
        """Renew the copies of the engine's data if it changed since they were made (before
        every evaluation and every reuse of the last one)."""
        if self._data_version.n != self._data_seen:
            self._renew_copies()

    def _renew_copies(self):
        """After a change of the engine's data (:mod:`.watched`): forget the last evaluation
        and the steady solver's inverse Jacobian, and refill the compiled evaluation's copy
        (or, if the changed engine is one the C cannot evaluate, use the Python cycle)."""
        self._data_seen = self._data_version.n
        self._last_parts = self._last_cycle = None
        self._steady_solver.jinv = None
        if self._compiled is not None:
            try:
                self._compiled.refill(self)
            except OutOfDomainError as exc:
                LOG.debug("compiled cycle dropped after a data change: %s", exc)
                self._compiled = None
                self.cycle = "python"

    def __getstate__(self):
        """Picklable state (copy, deepcopy, pickle): the compiled evaluation holds ctypes
        pointers, so it is left out and attached again on unpickling; a compiled last
        evaluation is kept as the equivalent Python parts."""
        state = self.__dict__.copy()
        if self._compiled is not None:
            parts = self._last_parts
            if parts is not None and len(parts) == 2:
                cyc = self.last_cycle
                state["_last_parts"] = tuple(getattr(cyc, f) for f in cyc.__slots__)
                state["_last_cycle"] = cyc
            state["_compiled"] = None
        return state

    def __setstate__(self, state):
        """Restore :meth:`__getstate__`'s state; a compiled engine gets its compiled
        evaluation again (the Python one if that cannot be loaded here)."""
        self.__dict__.update(state)
        if self.cycle == "c":
            self._compiled = compiled_cycle.attach(self, "auto")
            self.cycle = "python" if self._compiled is None else "c"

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
        st0 = self.inlet.run(w2, self.t_amb_k, self.p_amb_pa, self.mach).station
        self.st2_ref = st0
        self._v0 = self.inlet.run(1.0, self.t_amb_k, self.p_amb_pa, self.mach).ram_drag_N
        self.fan.size(st0, _req(d, "fan_PR", "design"), _req(d, "fan_eff", "design"), n_lc,
                      d.get("fan_Rline"))
        fan = self.fan.run(st0, n_lc, self.fan.rline_design)
        st13, p_fan = fan.station, fan.power_W
        w_core = w2 / (1.0 + bpr)
        st25 = self.duct25.run(Station(w_core, st13.Tt, st13.Pt, st13.ht, st13.mix))
        self.hpc.size(st25, _req(d, "hpc_PR", "design"), _req(d, "hpc_eff", "design"), n_hc,
                      d.get("hpc_Rline"))
        hpc = self.hpc.run(st25, n_hc, self.hpc.rline_design)
        st3, p_hpc = hpc.station, hpc.power_W
        t4 = _req(d, "T_t4_K", "design")
        try:
            w_f = self.burner.fuel_for_t4(st3, t4)
        except ConvergenceError as exc:
            raise ModelFileError(f"engine definition: design cycle infeasible: {exc}") from None
        st4 = self.burner.run(st3, w_f)
        # HPT work from the HP power balance, LPT from the LP balance
        eff_hpt = _req(d, "hpt_eff", "design")
        dh_hpt = p_hpc / self.hp_shaft.eta_mech / st4.W
        pr_hpt = pr_for_work(st4, dh_hpt, eff_hpt)
        self.hpt.size(st4, pr_hpt, eff_hpt, n_hc, d.get("hpt_Np_map"))
        hpt = self.hpt.run(st4, n_hc, pr_hpt)
        st45, p_hpt = hpt.station, hpt.power_W
        eff_lpt = _req(d, "lpt_eff", "design")
        dh_lpt = p_fan / self.lp_shaft.eta_mech / st45.W
        pr_lpt = pr_for_work(st45, dh_lpt, eff_lpt)
        self.lpt.size(st45, pr_lpt, eff_lpt, n_lc, d.get("lpt_Np_map"))
        lpt = self.lpt.run(st45, n_lc, pr_lpt)
        st5, p_lpt = lpt.station, lpt.power_W
        st16 = self.bypass_duct.run(Station(w2 - w_core, st13.Tt, st13.Pt, st13.ht, st13.mix))
        try:
            mixer_info = self.mixer.size(st5, st16, _req(d, "mixer_core_mach", "design"))
        except ValueError as exc:
            raise ModelFileError(f"engine definition: design cycle infeasible: {exc}") from None
        mixed = self.mixer.run(st5, st16)
        st7 = self.jetpipe.run(mixed.station)
        cap_per_m2 = self.nozzle.capacity(st7, 1.0, self.p_amb_pa)
        a_n = st7.W / cap_per_m2
        fg = self.nozzle.thrust(st7, a_n, self.p_amb_pa).F_g
        self._ref = _MatchReferences(
            w4=st4.W, w45=st45.W, w7=st7.W, ps5=mixed.ps_core_Pa, p_hp=p_hpc, p_lp=p_fan,
            pr_hpt=pr_hpt, pr_lpt=pr_lpt,
            x_design=(self.fan.rline_design, self.hpc.rline_design, 1.0, 1.0, 1.0, 1.0))
        return {"W_f": w_f, "A_n": a_n, "W2_kg_s": w2, "BPR": bpr, "T_t4": st4.Tt,
                "n_HC": n_hc, "n_LC": n_lc, "fan_PR": st13.Pt / st0.Pt,
                "hpc_PR": st3.Pt / st25.Pt, "PR_C": st3.Pt / st0.Pt, "EPR": st7.Pt / st0.Pt,
                "HPT_PR": pr_hpt, "LPT_PR": pr_lpt, "F_n": fg, "FAR": st4.mix.far,
                "Pt16/Pt5": st16.Pt / st5.Pt, **mixer_info,
                "P_fan_W": p_fan, "P_HPC_W": p_hpc, "P_HPT_W": p_hpt, "P_LPT_W": p_lpt}

    # ------------------------------------------------------------------------------------
    # cycle evaluation
    # ------------------------------------------------------------------------------------
    def evaluate(self, x, w_f, a_n, n_hc, n_lc, full=False):
        """Residuals of the match at unknowns *x* (4 match unknowns), inputs and speeds.

        The evaluation is kept as :attr:`last_cycle` (a :class:`CycleState`). With the
        compiled backend (:attr:`cycle` ``"c"``, :mod:`.compiled_cycle`) the C computes it
        (the same bits); a point the C refuses is evaluated by the Python reference
        (:meth:`_evaluate_python`), which raises what the solver expects.

        Parameters
        ----------
        x : sequence of float
            Fan R-line, HPC R-line, HPT and LPT pressure ratios (normalised).
        w_f, a_n : float
            Fuel flow [kg/s] and nozzle area [m²].
        n_hc, n_lc : float
            Spool speeds [rpm].
        full : bool
            Also build the info dict (stations, powers, surge margins, flags).

        Returns
        -------
        MatchEvaluation
            ``(residuals[4], net_power_hp_W, net_power_lp_W, info)``; *info* is ``None``
            unless *full*.
        """
        self._sync_data()
        compiled = self._compiled
        if compiled is not None:
            buf = compiled.spare
            x0, x1, x2, x3 = x
            try:
                status = compiled.fn(compiled.address, x0, x1, x2, x3, w_f, a_n, n_hc, n_lc,
                                     buf)
            except ctypes.ArgumentError:    # not a float for ctypes (e.g. a numpy integer)
                status = -1
            if not status:
                self._keep_compiled(buf, x, w_f, a_n, n_hc, n_lc)
                res = buf[0:4]
                if not full:
                    return _new(MatchEvaluation, (res, buf[4], buf[5], None))
                return _new(MatchEvaluation, (res, buf[4], buf[5],
                                              self._info(self.last_cycle, a_n, n_hc, n_lc)))
            # the C refused the point (an infeasible iterate, a domain or IEEE error): the
            # Python reference evaluates it and raises what the solver expects
        return self._evaluate_python(x, w_f, a_n, n_hc, n_lc, full)

    def _keep_compiled(self, buf, x, w_f, a_n, n_hc, n_lc):
        """Make the compiled result *buf* (from :attr:`_compiled`'s spare buffer) the last
        evaluation, at unknowns *x*, inputs *w_f*, *a_n* and speeds *n_hc*, *n_lc*: by
        :meth:`evaluate` and by the compiled match (:mod:`.compiled_match`)."""
        compiled = self._compiled
        compiled.spare = compiled.last
        compiled.last = buf
        # a 2-tuple marks a compiled evaluation (see :attr:`last_cycle`)
        self._last_parts = ((tuple(x), w_f, a_n, n_hc, n_lc), buf)
        self._last_cycle = None

    def _evaluate_python(self, x, w_f, a_n, n_hc, n_lc, full=False):
        """The Python reference of :meth:`evaluate` (same parameters and result)."""
        rl_fan, rl_hpc, pr_hpt_n, pr_lpt_n = x
        ref = self._ref
        st2 = self.st2_ref
        fan = self.fan.run(st2, n_lc, rl_fan, False)
        st13 = fan.station
        st25 = self.duct25.run(st13)
        hpc = self.hpc.run(st25, n_hc, rl_hpc, False)
        st3 = hpc.station
        w_bypass = st13.W - st3.W
        if w_bypass <= MIN_BYPASS_FRACTION * st13.W or st3.W <= 0.0:
            raise InfeasibleIterate(f"bypass flow {w_bypass:.4g} kg/s not positive")
        if pr_hpt_n <= MIN_PR_NORMALISED or pr_lpt_n <= MIN_PR_NORMALISED:
            raise InfeasibleIterate("turbine pressure ratio out of range")
        st4 = self.burner.run(st3, w_f)
        # PR unknowns are normalised as (PR - 1)/(PR_des - 1)
        pr_hpt = 1.0 + (ref.pr_hpt - 1.0) * pr_hpt_n
        pr_lpt = 1.0 + (ref.pr_lpt - 1.0) * pr_lpt_n
        hpt = self.hpt.run(st4, n_hc, pr_hpt)
        st45 = hpt.station
        lpt = self.lpt.run(st45, n_lc, pr_lpt)
        st5 = lpt.station
        st16 = self.bypass_duct.run(Station(w_bypass, st13.Tt, st13.Pt, st13.ht, st13.mix))
        mixed = self.mixer.run(st5, st16)
        st7 = self.jetpipe.run(mixed.station)
        w_cap = self.nozzle.capacity(st7, a_n, self.p_amb_pa)
        res = [(hpt.w_map_kg_s - st4.W) / ref.w4, (lpt.w_map_kg_s - st45.W) / ref.w45,
               (mixed.ps_core_Pa - mixed.ps_bypass_Pa) / ref.ps5, (st7.W - w_cap) / ref.w7]
        net_hp = self.hp_shaft.net_power(hpt.power_W, hpc.power_W)
        net_lp = self.lp_shaft.net_power(lpt.power_W, fan.power_W)
        # the parts of the CycleState; built only when asked for (:attr:`last_cycle`), since
        # the dataclass costs ~1.5 us of a ~60 us evaluation that runs every match iteration
        self._last_parts = ((tuple(x), w_f, a_n, n_hc, n_lc), st2, st13, st25, st3, st4, st45,
                            st5, st16, mixed.station, st7, fan, hpc, hpt, lpt, mixed, pr_hpt,
                            pr_lpt, w_bypass)
        self._last_cycle = None
        if not full:
            return _new(MatchEvaluation, (res, net_hp, net_lp, None))
        return _new(MatchEvaluation, (res, net_hp, net_lp,
                                      self._info(self.last_cycle, a_n, n_hc, n_lc)))

    @property
    def last_cycle(self):
        """The last cycle evaluation (:class:`CycleState`), ``None`` before the first (and
        after a change of flight condition)."""
        self._sync_data()
        parts = self._last_parts
        if self._last_cycle is None and parts is not None:
            if len(parts) == 2:     # (key, output buffer) of a compiled evaluation
                self._last_cycle = self._compiled.cycle_state(CycleState, parts[0],
                                                              self.st2_ref, parts[1])
            else:
                self._last_cycle = CycleState(*parts)
        return self._last_cycle

    def last_info(self, x, w_f, a_n, n_hc, n_lc):
        """Full info of the point (x, inputs, speeds): reused from the last evaluation if it
        was exactly this point, else evaluated afresh.

        Parameters
        ----------
        x : sequence of float
            The four match unknowns.
        w_f, a_n, n_hc, n_lc : float
            Inputs and speeds, as for :meth:`evaluate`.
        """
        return self._info(self._cycle_at(x, w_f, a_n, n_hc, n_lc), a_n, n_hc, n_lc)

    def last_outputs(self, x, w_f, a_n, n_hc, n_lc):
        """``output_values(last_info(...))``, the same values without building the info dict
        (the transient reads the outputs of every row).

        Parameters
        ----------
        x, w_f, a_n, n_hc, n_lc
            The point, as for :meth:`last_info`.
        """
        self._sync_data()
        compiled = self._compiled
        if compiled is not None:
            key = (tuple(x), w_f, a_n, n_hc, n_lc)
            parts = self._last_parts
            if parts is None or len(parts) != 2 or parts[0] != key:
                self.evaluate(x, w_f, a_n, n_hc, n_lc)
                parts = self._last_parts
            if len(parts) == 2:
                buf = parts[1]
                got = compiled.outputs(buf, a_n, n_hc, n_lc)
                if got is not None:
                    return _output_dict(n_hc, n_lc, self.st2_ref.Pt, buf[16], buf[19], buf[40],
                                        got[2], buf[6] * self._v0, got[0], got[1])
            # the C refused the point: the Python reference below raises or returns
        cyc = self._cycle_at(x, w_f, a_n, n_hc, n_lc)
        (sm_fan, _), (sm_hpc, _), exit_ = self._margins_and_exit(cyc, a_n, n_hc, n_lc)
        return _output_dict(n_hc, n_lc, cyc.st2.Pt, cyc.st3.Pt, cyc.st4.Tt, cyc.st7.Pt,
                            exit_.F_g, cyc.st13.W * self._v0, sm_fan, sm_hpc)

    def last_off_map(self):
        """``(off-map flags of fan, HPC, HPT, LPT, mixer supercritical)`` of the last evaluation
        (:attr:`CycleState.off_map` and the mixer's flag, without building the CycleState
        of a compiled evaluation)."""
        parts = self._last_parts
        if parts is not None and len(parts) == 2:
            b = parts[1]
            return (b[58] != 0.0, b[59] != 0.0, b[60] != 0.0, b[61] != 0.0), b[62] != 0.0
        cyc = self.last_cycle
        return cyc.off_map, cyc.mixer.supercritical

    def _cycle_at(self, x, w_f, a_n, n_hc, n_lc):
        """The :class:`CycleState` of the point: the last evaluation if it was this point."""
        cyc = self.last_cycle
        if cyc is None or cyc.key != (tuple(x), w_f, a_n, n_hc, n_lc):
            self.evaluate(x, w_f, a_n, n_hc, n_lc)
            cyc = self.last_cycle
        return cyc

    def _margins_and_exit(self, cyc, a_n, n_hc, n_lc):
        """Fan and HPC ``(surge margin, off map)`` and the nozzle exit of a cycle."""
        return (self.fan.surge_margin(cyc.st2, n_lc, cyc.st13),
                self.hpc.surge_margin(cyc.st25, n_hc, cyc.st3),
                self.nozzle.thrust(cyc.st7, a_n, self.p_amb_pa))

    def _info(self, cyc, a_n, n_hc, n_lc):
        (sm_fan, off_sf), (sm_hpc, off_sh), exit_ = self._margins_and_exit(cyc, a_n, n_hc, n_lc)
        # stations 2 and 25 carry the flows the fan and HPC maps pass at this point
        st2 = Station(cyc.st13.W, cyc.st2.Tt, cyc.st2.Pt, cyc.st2.ht, cyc.st2.mix)
        st25 = Station(cyc.st3.W, cyc.st25.Tt, cyc.st25.Pt, cyc.st25.ht, cyc.st25.mix)
        mixed = cyc.mixer
        return {
            "stations": {"2": st2, "13": cyc.st13, "16": cyc.st16, "25": st25, "3": cyc.st3,
                         "4": cyc.st4, "45": cyc.st45, "5": cyc.st5, "6": cyc.st6,
                         "7": cyc.st7},
            "SM_fan": sm_fan, "SM_HPC": sm_hpc, "F_g": exit_.F_g, "V8": exit_.v_exit,
            "p8": exit_.p_exit, "nozzle_choked": exit_.choked, "BPR": cyc.w_bypass / cyc.st3.W,
            "powers_W": {"fan": cyc.fan.power_W, "HPC": cyc.hpc.power_W,
                         "HPT": cyc.hpt.power_W, "LPT": cyc.lpt.power_W},
            "PR_HPT": cyc.pr_hpt, "PR_LPT": cyc.pr_lpt,
            "mixer_mach": (mixed.mach_core, mixed.mach_bypass, mixed.mach_mixed),
            "off_map": {"fan": cyc.fan.off_map or off_sf, "HPC": cyc.hpc.off_map or off_sh,
                        "HPT": cyc.hpt.off_map, "LPT": cyc.lpt.off_map,
                        "mixer": mixed.supercritical},
            "ram_drag_N": st2.W * self._v0,
            "flight_condition": self.flight.as_dict(),
            # static states where the model computes them: free stream (0), mixer entries
            # (5, 16; continued beyond choking, see mixer), nozzle exit (8)
            "statics": {"0": {"Ts": self.t_amb_k, "ps": self.p_amb_pa, "V": self._v0,
                              "Ma": self.mach},
                        "5": {"ps": mixed.ps_core_Pa, "Ma": mixed.mach_core},
                        "16": {"ps": mixed.ps_bypass_Pa, "Ma": mixed.mach_bypass},
                        "8": {"Ts": exit_.T_exit, "ps": exit_.p_exit, "V": exit_.v_exit,
                              "Ma": exit_.mach_exit}},
        }

    def match_residuals(self, w_f, a_n, n_hc, n_lc):
        """The 4-residual function of the match at fixed speeds (for the solver).

        Parameters
        ----------
        w_f : float
            Fuel flow [kg/s].
        a_n : float
            Nozzle throat area [m²].
        n_hc, n_lc : float
            HP and LP spool speeds [rpm].
        """
        def fun(x):
            return self.evaluate(x, w_f, a_n, n_hc, n_lc)[0]
        return fun

    def steady_residuals(self, w_f, a_n):
        """The 6-residual function of the steady state (speeds unknown).

        Parameters
        ----------
        w_f : float
            Fuel flow [kg/s].
        a_n : float
            Nozzle throat area [m²].
        """
        n_hc_des, n_lc_des = self.hp_shaft.n_design, self.lp_shaft.n_design

        def fun(x):
            n_hc, n_lc = x[4] * n_hc_des, x[5] * n_lc_des
            if n_hc <= 0.0 or n_lc <= 0.0:
                raise InfeasibleIterate("non-positive spool speed")
            res, net_hp, net_lp, _ = self.evaluate(x[:4], w_f, a_n, n_hc, n_lc)
            return res + [net_hp / self._ref.p_hp, net_lp / self._ref.p_lp]
        return fun

    def derivatives(self, n_hc, n_lc, info_powers):
        """(dn_HC/dt, dn_LC/dt) [rpm/s] from the component powers of a matched point.

        Parameters
        ----------
        n_hc, n_lc : float
            HP and LP spool speeds [rpm].
        info_powers : dict
            Component powers [W] of the matched point (``info["powers_W"]``: ``HPT``, ``HPC``,
            ``LPT``, ``fan``).
        """
        p = info_powers
        return (self.hp_shaft.speed_derivative(n_hc, p["HPT"], p["HPC"]),
                self.lp_shaft.speed_derivative(n_lc, p["LPT"], p["fan"]))

    def output_values(self, info, n_hc, n_lc):
        """Output name -> value (physical units) from the *info* of a full evaluation.

        Parameters
        ----------
        info : dict
            The info dict of a full evaluation (``evaluate(..., full=True)``).
        n_hc, n_lc : float
            HP and LP spool speeds [rpm].
        """
        st = info["stations"]
        return _output_dict(n_hc, n_lc, st["2"].Pt, st["3"].Pt, st["4"].Tt, st["7"].Pt,
                            info["F_g"], info["ram_drag_N"], info["SM_fan"], info["SM_HPC"])

    def operating_point(self, x4, w_f, a_n, n_hc, n_lc, residuals, iterations, steady):
        """Build the :class:`OperatingPoint` of a converged match (refuses off-map points).

        Parameters
        ----------
        x4 : sequence of float
            The converged match unknowns (fan and HPC R-lines, HPT and LPT pressure ratios,
            normalised).
        w_f : float
            Fuel flow [kg/s].
        a_n : float
            Nozzle throat area [m²].
        n_hc, n_lc : float
            HP and LP spool speeds [rpm].
        residuals : list of float
            Final normalised residuals of the solve.
        iterations : int
            Iterations the solve took.
        steady : bool
            Whether the point is a steady state (speeds solved) or a match at given speeds.
        """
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
    def forget_warm_start(self):
        """Forget the steady solver's warm start: the next steady solve starts from the
        design point, as in a freshly loaded engine. Results of a sequence of solves then do
        not depend on what was solved before it (they differ within the solver tolerance
        otherwise); :func:`eme_cosim.study.family.condition_data` uses it so that a family
        member's data, and so the member, are the same whichever members came first."""
        self._steady_solver.set_state((None, None))

    def set_flight_condition(self, flight=None):
        """Operate at *flight* from now on (``None``: SLS); a no-op if it is the current one.

        Parameters
        ----------
        flight : FlightCondition or dict, optional
            A :class:`~.ambient.FlightCondition` or ``{"H": m, "Ma": 1, "dT_ISA": K}``
            (checked against the envelope).

        Returns
        -------
        FlightCondition
        """
        if flight is None:
            flight = SLS
        elif isinstance(flight, dict):
            unknown = sorted(set(flight) - {"H", "Ma", "dT_ISA"})
            if unknown:
                raise OutOfDomainError(f"flight condition has unknown field(s) {unknown}; "
                                       f"expected H, Ma, dT_ISA")
            flight = FlightCondition(flight.get("H", 0.0), flight.get("Ma", 0.0),
                                     flight.get("dT_ISA", 0.0))
        elif not isinstance(flight, FlightCondition):
            raise OutOfDomainError(f"flight condition is {flight!r}; expected a "
                                   f"FlightCondition or a dict with H, Ma, dT_ISA")
        if flight == self.flight:
            return self.flight
        w2 = self.st2_ref.W
        self.t_amb_k, self.p_amb_pa, self.mach = flight.T_s_K, flight.p_s_Pa, flight.Ma
        inlet = self.inlet.run(w2, self.t_amb_k, self.p_amb_pa, self.mach)
        self.st2_ref = inlet.station
        self._v0 = inlet.v0_m_s
        # the one similarity rule (data.flight), shared with the EME models in corrected
        # variables; the real-gas face totals above differ from it by <= 3.2e-4
        self._correction = similarity(flight.H, flight.Ma, flight.dT_ISA)
        self.flight = flight
        # a Jacobian of another condition would mislead the next solve
        self._steady_solver.jinv = None
        self._last_parts = self._last_cycle = None
        if self._compiled is not None:
            self._compiled.set_flight(self)
        return flight

    def pycycle_margins(self, op):
        """pyCycle's stall margins (SMN at constant speed, SMW at constant corrected flow,
        unscaled maps; :mod:`.components.compressor`) of the fan and the HPC at a steady
        point, besides our scaled-map ``SM_fan``/``SM_HPC``.

        Parameters
        ----------
        op : OperatingPoint
            A :meth:`steady_state` result (its stations and spool speeds).

        Returns
        -------
        dict
            ``{"fan": {"SMN": %, "SMW": %}, "HPC": {...}}``.
        """
        st = op.stations
        return {"fan": self.fan.pycycle_margins(st["2"], op["n_LC"], st["13"]),
                "HPC": self.hpc.pycycle_margins(st["25"], op["n_HC"], st["3"])}

    def corrected_fuel_factor(self):
        """``delta sqrt(theta)`` of the engine face relative to SLS (1 at SLS): the physical
        fuel flow that corresponds to a corrected (SLS-equivalent) one is ``W_fc`` times it."""
        theta, delta = self._correction
        return delta * math.sqrt(theta)

    def input_ranges(self, ranges=None):
        """The input rectangle *ranges* (default the paper's) scaled to the flight condition:
        W_f by :meth:`corrected_fuel_factor`, A_n unchanged (geometry).

        Parameters
        ----------
        ranges : dict, optional
            ``{"W_f": (lo, hi), "A_n": (lo, hi)}`` at SLS.
        """
        ranges = dict(ranges or PAPER_INPUT_RANGES)
        f = self.corrected_fuel_factor()
        ranges["W_f"] = (ranges["W_f"][0] * f, ranges["W_f"][1] * f)
        return ranges

    def check_inputs(self, w_f, a_n):
        """Raise unless the inputs are finite numbers within :data:`INPUT_LIMITS` (the fuel
        flow as corrected to SLS, see :meth:`corrected_fuel_factor`).

        Parameters
        ----------
        w_f : float
            Fuel flow [kg/s].
        a_n : float
            Nozzle area [m²].
        """
        cached = self._input_limits
        if cached is None or cached[0] is not self.flight:
            # once per flight condition: the transient checks every step's inputs
            cached = self._input_limits = (self.flight, input_limits_at(self.flight),
                                           {"W_f": self.corrected_fuel_factor(), "A_n": 1.0})
        _, limits, factor = cached
        for name, value in (("W_f", w_f), ("A_n", a_n)):
            try:
                v = float(value)
            except (TypeError, ValueError):
                raise OutOfDomainError(f"input {name} is {value!r}; expected a number "
                                       f"[{UNITS[name]}]") from None
            # the limits hold for the corrected value; the physical ones are named here
            lo, hi = limits[name]
            if not math.isfinite(v) or not lo <= v <= hi:
                paper = PAPER_INPUT_RANGES[name]
                where = ""
                if factor[name] != 1.0:
                    where = (f" at {self.flight!r}, where the SLS limits "
                             f"{INPUT_LIMITS[name][0]}..{INPUT_LIMITS[name][1]} scale by "
                             f"delta sqrt(theta) = {factor[name]:.4g}")
                    paper = (paper[0] * factor[name], paper[1] * factor[name])
                raise OutOfDomainError(f"input {name} is {value!r} {UNITS[name]}; expected a "
                                       f"finite value in {lo:.6g}..{hi:.6g} {UNITS[name]}{where} "
                                       f"(paper range {paper[0]:.6g}..{paper[1]:.6g})")
        return float(w_f), float(a_n)

    def steady_state(self, W_f, A_n, guess=None, flight=None):
        """Steady operating point for fuel flow *W_f* [kg/s] and nozzle area *A_n* [m²].

        Parameters
        ----------
        W_f : float
            Fuel flow [kg/s].
        A_n : float
            Nozzle throat area [m²].
        guess : OperatingPoint, optional
            Start from this point (default: the last steady solution, then the design point).
        flight : FlightCondition or dict, optional
            Operate at this flight condition from now on (default: keep :attr:`flight`).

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
        if flight is not None:
            self.set_flight_condition(flight)
        w_f, a_n = self.check_inputs(W_f, A_n)
        solver = self._steady_solver
        inputs = {"W_f": w_f, "A_n": a_n}
        starts = []
        if guess is not None:
            starts.append(list(guess.unknowns))
        if solver.x is not None:
            starts.append(list(solver.x))
        starts.append(self._design_start())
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
        x = exc.unknowns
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

    def _design_start(self):
        """The design unknowns with the spool speeds at the same corrected speed at this
        flight condition (the design unknowns themselves at SLS)."""
        x = list(self._ref.x_design)
        sq = math.sqrt(self._correction[0])
        if sq != 1.0:
            x[4] *= sq
            x[5] *= sq
        return x

    def _continuation(self, w_f, a_n, inputs):
        """March from the (corrected) design point to the target inputs in small steps."""
        solver = self._steady_solver
        solver.jinv = None
        x = self._design_start()
        w0 = self.design_point["W_f"] * self.corrected_fuel_factor()
        a0 = self.design_point["A_n"]
        steps = 20
        for k in range(1, steps + 1):
            f = k / steps
            x, r, it = solver.solve(self.steady_residuals(w0 + f * (w_f - w0), a0 + f * (a_n - a0)),
                                    x, inputs)
        return x, r, it

    def transient(self, W_f0, A_n0, dt_max_s=0.01, method="ab2", flight=None):
        """A :class:`~.transient.TransientSimulator` starting on the steady state of the
        inputs (at *flight*, default the current :attr:`flight`).

        Parameters
        ----------
        W_f0, A_n0 : float
            Initial inputs [kg/s, m²].
        dt_max_s : float
            Largest internal step [s].
        method : str
            Integration method.
        flight : FlightCondition or dict, optional
            Flight condition of the run.
        """
        from .transient import TransientSimulator
        if flight is not None:
            self.set_flight_condition(flight)
        return TransientSimulator(self, W_f0, A_n0, dt_max_s=dt_max_s, method=method)

    def simulate(self, time_s, W_f, A_n, dt_max_s=0.01, interp="zoh", progress=None,
                 method="ab2", flight=None):
        """Transient response to input histories; see :func:`.transient.simulate`.

        Parameters
        ----------
        time_s, W_f, A_n : array_like
            Input histories.
        dt_max_s : float
            Largest internal step [s].
        interp : {"zoh", "linear"}
            Inputs between rows.
        progress : object, optional
            Progress bar with ``update(n)``.
        method : str
            Integration method.
        flight : FlightCondition or dict, optional
            Flight condition of the run (default the current :attr:`flight`).
        """
        from .transient import simulate
        if flight is not None:
            self.set_flight_condition(flight)
        return simulate(self, time_s, W_f, A_n, dt_max_s=dt_max_s, interp=interp,
                        progress=progress, method=method)

    def linearize(self, W_f, A_n, rel_step=1e-4, flight=None):
        """Finite-difference linear model at the steady point; see :func:`.linearize.linearize`.

        Parameters
        ----------
        W_f, A_n : float
            Inputs of the steady point [kg/s, m²].
        rel_step : float
            Relative finite-difference step.
        flight : FlightCondition or dict, optional
            Flight condition (default the current :attr:`flight`).
        """
        from .linearize import linearize
        if flight is not None:
            self.set_flight_condition(flight)
        return linearize(self, W_f, A_n, rel_step=rel_step)


def _output_dict(n_hc, n_lc, pt2, pt3, tt4, pt7, f_g, ram_drag, sm_fan, sm_hpc):
    """The :data:`OUTPUTS` from the quantities they are made of (SI units, margins in %)."""
    return {"n_HC": n_hc, "n_LC": n_lc, "EPR": pt7 / pt2, "PR_C": pt3 / pt2, "T_t4": tt4,
            "F_n": f_g - ram_drag, "SM_fan": sm_fan, "SM_HPC": sm_hpc}


def load_turbofan(models_dir=None, cycle="auto"):
    """Load the reference turbofan from ``<models_dir>/engine/turbofan.json`` and the maps.

    Parameters
    ----------
    models_dir : path-like, optional
        Folder holding ``engine/`` and ``maps/`` (default
        :func:`eme_cosim.data.locations.models_dir`).
    cycle : {"auto", "python", "c"}
        Backend of the cycle evaluation (see :class:`Turbofan`); results are the same bits.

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
    return Turbofan(definition, root / "maps", scaling, source=str(path), cycle=cycle)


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
