"""Compiled cycle evaluation: :meth:`Turbofan.evaluate <.turbofan.Turbofan.evaluate>` in C,
bit-identical to the Python reference.

``cycle.c.in`` (next to this module) transcribes the evaluation (compressors, duct, combustor,
turbines, mixer, nozzle capacity, the map lookups, the gas properties and the Newton
iterations inside them) operation by operation, in the Python's order and parenthesisation,
calling the libm functions Python's ``math`` and float ``**`` call; it is compiled with
:data:`EXTRA_CFLAGS` (no FMA contraction, no fast math, no builtin folding such as
``pow(x, 2) -> x*x``) on top of the one compiler rule (:mod:`eme_cosim.cbuild`). So the
compiled evaluation returns the same doubles as the Python one and the solver takes the same
path (tested on random points, at flight conditions, on whole simulations and the steady grid).

**One source of truth.** The C holds no data: the map tables (with the PCHIP cell
coefficients numpy computed at load), the gas coefficients, the design scalars and the flight
condition come from the :class:`~.turbofan.Turbofan` in a :class:`CycleConfig` struct, and the
named limits and tolerances (:data:`TEMPLATE_CONSTANTS`) are filled into the template from
their Python definitions. The struct layout is written into the C from
:data:`CONFIG_FIELDS`.

**Errors.** The C returns a status instead of raising. Wherever the Python raises (infeasible
iterate, a temperature beyond the gas tables, a fuel-air ratio beyond stoichiometric, a
Newton iteration that does not converge) the C returns non-zero, and also whenever IEEE
arithmetic raised divide-by-zero, invalid or overflow (where Python raises
``ZeroDivisionError``, ``ValueError`` or ``OverflowError``, or carries inf/nan on). The
caller then evaluates that point with the Python reference, which raises exactly the
exception (and message) the solver reacts to, or returns its result.

**Build and cache.** Built once per source, compiler and flags into
``<cache>/ncl-cycle/`` (:func:`eme_cosim.cbuild.cache_dir`: ``$EME_COSIM_CACHE``, else
``$XDG_CACHE_HOME/eme-cosim``, else ``~/.cache/eme-cosim``) and loaded with :mod:`ctypes`; a
change of the C or of a filled constant gives a new library name, so the cache rebuilds.
"""

import ctypes
import logging
import pathlib
import threading

import numpy as np

from . import flow, thermo
from .components.combustor import TT_START_RISE_K_PER_FAR
from .components.compressor import P_REF_PA, T_REF_K, CompressorResult
from .components.mixer import MixerResult
from .components.turbine import TurbineResult
from .station import Station
from ..errors import OutOfDomainError

LOG = logging.getLogger(__name__)

#: Backends of :meth:`Turbofan.evaluate`: ``"auto"`` compiled when a C compiler is available
#: (built once, cached), else Python; ``"python"`` the reference; ``"c"`` compiled or an error.
CYCLES = ("auto", "python", "c")
#: The template (package data, beside this module).
SOURCE = pathlib.Path(__file__).resolve().with_name("cycle.c.in")
#: Flags on top of :data:`eme_cosim.cbuild.CFLAGS` (which has ``-ffp-contract=off``).
EXTRA_CFLAGS = ("-fno-fast-math", "-fno-builtin")
LIBS = ("-lm",)
LABEL = "compiled NCL cycle"
#: Sub-folder of the cache.
CACHE_SUBDIR = "ncl-cycle"

_DPTR = ctypes.POINTER(ctypes.c_double)


class Grid(ctypes.Structure):
    """One :class:`~.maps.Grid2D` for the C lookup (``grid_t``)."""

    _fields_ = [("nx", ctypes.c_int), ("ny", ctypes.c_int), ("ntab", ctypes.c_int),
                ("pad", ctypes.c_int), ("x", _DPTR), ("y", _DPTR), ("dx", _DPTR),
                ("dy", _DPTR), ("cells", _DPTR),
                *[(n, ctypes.c_double) for n in ("x_lo", "x_hi", "y_lo", "y_hi",
                                                 "bx_lo", "bx_hi", "by_lo", "by_hi")]]


_D9 = ctypes.c_double * 9
_D4 = ctypes.c_double * 4
#: Fields of the configuration struct (``cycle_cfg``), in C order.
CONFIG_FIELDS = [
    ("fan_map", Grid), ("hpc_map", Grid), ("hpt_map", Grid), ("lpt_map", Grid),
    ("air_low", _D9), ("air_high", _D9), ("air_r", ctypes.c_double),
    ("d_low", _D9), ("d_high", _D9), ("d_r", ctypes.c_double),
    *[(n, ctypes.c_double) for n in ("far_stoich", "fuel_h", "lhv", "burner_eff", "burner_dp",
                                     "st2_w", "st2_tt", "st2_pt", "st2_ht")],
    ("fan_s", _D4), ("hpc_s", _D4), ("hpt_s", _D4), ("lpt_s", _D4),
    *[(n, ctypes.c_double) for n in ("duct25_dp", "bypass_dp", "jetpipe_dp", "area_core",
                                     "area_bypass", "nozzle_cd", "p_amb", "ref_w4", "ref_w45",
                                     "ref_ps5", "ref_w7", "ref_pr_hpt", "ref_pr_lpt",
                                     "eta_hp", "eta_lp", "fan_rline_stall", "hpc_rline_stall",
                                     "nozzle_cv", "nozzle_convergent")],
]


class CycleConfig(ctypes.Structure):
    """Everything the C evaluation reads (``cycle_cfg``), filled from a Turbofan."""

    _fields_ = CONFIG_FIELDS


#: Named limits and tolerances filled into the template: ``@NAME@`` -> Python value.
TEMPLATE_CONSTANTS = {
    "T_SWITCH_K": thermo.T_SWITCH_K, "T_MIN_K": thermo.T_MIN_K, "T_MAX_K": thermo.T_MAX_K,
    "THERMO_TOL_K": thermo.THERMO_TOL_K, "THERMO_MAX_ITER": thermo.THERMO_MAX_ITER,
    "MACH_TOL": flow.MACH_TOL, "MACH_FLOW_MAX_ITER": flow.MACH_FLOW_MAX_ITER,
    "MACH_IMPULSE_MAX_ITER": flow.MACH_IMPULSE_MAX_ITER,
    "MACH_IMPULSE_START": flow.MACH_IMPULSE_START,
    "TT_START_RISE_K_PER_FAR": TT_START_RISE_K_PER_FAR, "T_REF_K": T_REF_K, "P_REF_PA": P_REF_PA,
}

#: Length of the output buffer (layout: the end of ``cycle()`` in ``cycle.c.in``).
N_OUT = 63


def _c_decl(name, ctype):
    if ctype is ctypes.c_int:
        return f"int {name};"
    if ctype is ctypes.c_double:
        return f"double {name};"
    if ctype is _DPTR:
        return f"const double *{name};"
    if ctype is Grid:
        return f"grid_t {name};"
    return f"double {name}[{ctype._length_}];"


def _c_struct(c_name, fields):
    body = "\n".join(f"    {_c_decl(n, t)}" for n, t in fields)
    return f"typedef struct {{\n{body}\n}} {c_name};"


def c_source():
    """The C source: the template with the constants and the struct layouts filled in.

    Raises
    ------
    CompilerError
        If the template is missing (a broken installation).
    """
    from ..errors import CompilerError
    from .turbofan import MIN_BYPASS_FRACTION, MIN_PR_NORMALISED
    try:
        text = SOURCE.read_text()
    except OSError as exc:
        raise CompilerError(f"{LABEL}: the C template is missing: {exc}") from None
    constants = dict(TEMPLATE_CONSTANTS, MIN_BYPASS_FRACTION=MIN_BYPASS_FRACTION,
                     MIN_PR_NORMALISED=MIN_PR_NORMALISED, N_OUT=N_OUT)
    for name, value in constants.items():
        text = text.replace(f"@{name}@", repr(value))
    structs = _c_struct("grid_t", Grid._fields_) + "\n\n" + _c_struct("cycle_cfg", CONFIG_FIELDS)
    return text.replace("@STRUCTS@", structs)


_LOCK = threading.Lock()
_LOADED = {}
_FAILED = {}


def load_library(cc=None):
    """The compiled evaluation function: loaded, from the cache, or compiled now.

    Parameters
    ----------
    cc : str, optional
        C compiler (default ``$CC``, ``cc``, ``gcc``; :func:`eme_cosim.cbuild.find_compiler`).

    Returns
    -------
    ctypes function
        ``eme_cycle_evaluate(cfg_address, x0, x1, x2, x3, w_f, a_n, n_hc, n_lc, out)``, with
        ``eme_cycle_outputs(cfg_address, evaluation, a_n, n_hc, n_lc, out)`` as its
        ``outputs`` attribute and the transient's match
        ``eme_match(cfg_address, params, state, w_f, a_n, n_hc, n_lc, results, out)``
        (:mod:`.compiled_match`) as its ``match`` attribute.

    Raises
    ------
    CompilerError
        If no compiler is found (the message names those tried), the build fails (compiler
        output in the message) or the library does not load (a cached one that does not is
        built again once first, :func:`eme_cosim.cbuild.cached_library`). A failure is
        remembered for the rest of the process.
    """
    from .. import cbuild
    from ..errors import CompilerError
    compiler = cbuild.find_compiler(cc, label=LABEL)
    source = c_source()
    key = (compiler, str(cbuild.cache_dir()), source)
    with _LOCK:
        if key in _LOADED:
            return _LOADED[key]
        if key in _FAILED:
            raise CompilerError(_FAILED[key])
        def load(path):
            lib = cbuild.load_shared(path, label=LABEL)
            try:
                lib.eme_match     # the compiled match (engine/compiled_match.py) needs it too
                return lib, lib.eme_cycle_evaluate, lib.eme_cycle_outputs
            except AttributeError as exc:
                raise CompilerError(f"{LABEL}: cannot load {path}: {exc}") from None
        try:
            path, compiled, (lib, fn, _) = cbuild.cached_library(
                "ncl_cycle", source, compiler, extra_flags=EXTRA_CFLAGS, libs=LIBS,
                label=LABEL, subdir=CACHE_SUBDIR, load=load)
        except CompilerError as exc:
            _FAILED[key] = str(exc)
            raise
        LOG.debug("%s: %s %s", LABEL, "compiled" if compiled else "loaded from the cache", path)
        fn.restype = ctypes.c_int
        fn.argtypes = [ctypes.c_void_p] + [ctypes.c_double] * 8 + [_DPTR]
        fn.library = lib        # keeps the library loaded as long as the function lives
        fn.outputs = lib.eme_cycle_outputs
        fn.outputs.restype = ctypes.c_int
        fn.outputs.argtypes = [ctypes.c_void_p, _DPTR] + [ctypes.c_double] * 3 + [_DPTR]
        fn.match = lib.eme_match
        fn.match.restype = ctypes.c_int
        fn.match.argtypes = ([ctypes.c_void_p, _DPTR, _DPTR] + [ctypes.c_double] * 4
                             + [_DPTR, _DPTR])
        _LOADED[key] = fn
        return fn


def clear_loaded():
    """Forget the libraries loaded and the failures remembered in this process (tests)."""
    with _LOCK:
        _LOADED.clear()
        _FAILED.clear()


def _array(values):
    return np.ascontiguousarray(np.asarray(values, dtype=np.float64))


class CompiledCycle:
    """The compiled evaluation bound to one :class:`~.turbofan.Turbofan`.

    Parameters
    ----------
    engine : Turbofan
        A designed engine (its components sized).
    fn : ctypes function
        From :func:`load_library`.

    Raises
    ------
    OutOfDomainError
        If the engine is one the C cannot evaluate: the mixer and the combustor burn
        different fuels, or the engine face (station 2) is not dry air.

    Attributes
    ----------
    fn : ctypes function
        The C entry point.
    address : int
        Address of the configuration struct.
    last, spare : ctypes array
        Output buffers: *last* holds the last successful evaluation; a call writes into
        *spare* and the two are swapped when it succeeds.
    """

    def __init__(self, engine, fn):
        self.fn = fn
        self.config = CycleConfig()
        self.refill(engine)
        self.address = ctypes.addressof(self.config)
        self.last = (ctypes.c_double * N_OUT)()
        self.spare = (ctypes.c_double * N_OUT)()
        self.outputs_fn = fn.outputs
        self.parts_out = (ctypes.c_double * 4)()

    def refill(self, engine):
        """Copy the engine's component data and flight condition into the configuration
        struct (at construction, and again after a change of the engine's data,
        :mod:`.watched`).

        Parameters
        ----------
        engine : Turbofan
            The designed engine whose data are copied (its components sized).

        Raises
        ------
        OutOfDomainError
            For an engine the C cannot evaluate (as the class).
        """
        keep = []                # numpy arrays the struct points into
        cfg = self.config
        for field, comp in (("fan_map", engine.fan), ("hpc_map", engine.hpc),
                            ("hpt_map", engine.hpt), ("lpt_map", engine.lpt)):
            keep += self._fill_grid(getattr(cfg, field), comp.map.grid)
        self._keep = keep
        fuel = engine.burner.fuel
        if engine.mixer.fuel is not fuel:
            # the C has one set of burnt-gas coefficients (d_low, d_high, d_r) for both
            raise OutOfDomainError(f"{LABEL}: mixer fuel is {engine.mixer.fuel!r}, combustor "
                                   f"fuel is {fuel!r}; expected one fuel for both")
        d_low, d_high, d_r = thermo._delta(fuel)
        cfg.air_low[:] = thermo.AIR_LOW
        cfg.air_high[:] = thermo.AIR_HIGH
        cfg.air_r = thermo.AIR_R
        cfg.d_low[:] = d_low
        cfg.d_high[:] = d_high
        cfg.d_r = d_r
        cfg.far_stoich = fuel.far_stoich
        cfg.fuel_h = fuel.h_j_kg
        cfg.lhv = engine.burner.lhv_j_kg
        cfg.burner_eff = engine.burner.efficiency
        cfg.burner_dp = engine.burner.dp_qp
        for field, comp in (("fan_s", engine.fan), ("hpc_s", engine.hpc)):
            getattr(cfg, field)[:] = (comp.s_nc, comp.s_wc, comp.s_pr, comp.s_eff)
        for field, comp in (("hpt_s", engine.hpt), ("lpt_s", engine.lpt)):
            getattr(cfg, field)[:] = (comp.s_np, comp.s_wp, comp.s_pr, comp.s_eff)
        cfg.duct25_dp = engine.duct25.dp_qp
        cfg.bypass_dp = engine.bypass_duct.dp_qp
        cfg.jetpipe_dp = engine.jetpipe.dp_qp
        cfg.area_core = engine.mixer.area_core_m2
        cfg.area_bypass = engine.mixer.area_bypass_m2
        cfg.nozzle_cd = engine.nozzle.cd
        ref = engine._ref
        cfg.ref_w4, cfg.ref_w45, cfg.ref_ps5, cfg.ref_w7 = ref.w4, ref.w45, ref.ps5, ref.w7
        cfg.ref_pr_hpt, cfg.ref_pr_lpt = ref.pr_hpt, ref.pr_lpt
        cfg.eta_hp = engine.hp_shaft.eta_mech
        cfg.eta_lp = engine.lp_shaft.eta_mech
        cfg.fan_rline_stall = engine.fan.map.rline_stall
        cfg.hpc_rline_stall = engine.hpc.map.rline_stall
        cfg.nozzle_cv = engine.nozzle.cv
        cfg.nozzle_convergent = 1.0 if engine.nozzle.kind == "convergent" else 0.0
        self.set_flight(engine)
        self.fuel = fuel

    def outputs(self, buf, a_n, n_hc, n_lc):
        """Fan and HPC surge margins [%] and gross thrust [N] of the evaluation in *buf*
        (:meth:`Turbofan.last_outputs <.turbofan.Turbofan.last_outputs>`), or ``None`` where
        the C refused (the caller then takes the Python path).

        Parameters
        ----------
        buf : ctypes array
            A successful evaluation's outputs.
        a_n, n_hc, n_lc : float
            Its nozzle area and speeds.
        """
        out = self.parts_out
        if self.outputs_fn(self.address, buf, a_n, n_hc, n_lc, out):
            return None
        return out[0], out[1], out[2]

    def _fill_grid(self, g, grid):
        cells = _array([v for row in grid._cell_tables for cell in row for tab in cell
                        for v in tab])
        arrays = [_array(grid.x), _array(grid.y), _array(grid._dx), _array(grid._dy), cells]
        g.nx, g.ny, g.ntab = len(grid.x), len(grid.y), len(grid.names)
        g.x, g.y, g.dx, g.dy, g.cells = (a.ctypes.data_as(_DPTR) for a in arrays)
        g.x_lo, g.x_hi, g.y_lo, g.y_hi = grid._x_lo, grid._x_hi, grid._y_lo, grid._y_hi
        g.bx_lo, g.bx_hi, g.by_lo, g.by_hi = grid.bounds
        return arrays

    def set_flight(self, engine):
        """Take the engine face (station 2) and the back pressure of the engine's current
        flight condition.

        Parameters
        ----------
        engine : Turbofan
            The engine this evaluation belongs to.

        Raises
        ------
        OutOfDomainError
            If the engine face is not dry air (the message names its fuel-air ratio).
        """
        st2 = engine.st2_ref
        mix = st2.mix     # thermo.AIR, or an equal copy in a deep-copied engine
        if (mix.far, mix.low, mix.high, mix.R) != (0.0, thermo.AIR_LOW, thermo.AIR_HIGH,
                                                    thermo.AIR_R):
            # the C starts the cycle from dry air (its gas coefficients are AIR's)
            raise OutOfDomainError(f"{LABEL}: engine face (station 2) fuel-air ratio is "
                                   f"{mix.far!r}, gas constant {mix.R!r} J/(kg K); expected "
                                   f"dry air (fuel-air ratio 0, thermo.AIR's coefficients)")
        cfg = self.config
        cfg.st2_w, cfg.st2_tt, cfg.st2_pt, cfg.st2_ht = st2.W, st2.Tt, st2.Pt, st2.ht
        cfg.p_amb = engine.p_amb_pa

    def cycle_state(self, state_class, key, st2, buf):
        """The :class:`~.turbofan.CycleState` of an evaluation held in *buf*.

        Parameters
        ----------
        state_class : type
            :class:`~.turbofan.CycleState`.
        key : tuple
            ``(x, W_f, A_n, n_HC, n_LC)`` of the evaluation.
        st2 : Station
            The engine face it used.
        buf : ctypes array
            Its outputs.
        """
        v = buf[:]
        air = thermo.AIR
        mix4 = thermo.mixture(v[42], self.fuel)
        mix6 = thermo.mixture(v[43], self.fuel)
        st = [Station(v[k], v[k + 1], v[k + 2], v[k + 3], mix)
              for k, mix in ((6, air), (10, air), (14, air), (18, mix4), (22, mix4),
                             (26, mix4), (30, air), (34, mix6), (38, mix6))]
        st13, st25, st3, st4, st45, st5, st16, st6, st7 = st
        new = tuple.__new__
        fan = new(CompressorResult, (st13, v[44], None, bool(v[58])))
        hpc = new(CompressorResult, (st3, v[45], None, bool(v[59])))
        hpt = new(TurbineResult, (st45, v[46], v[47], bool(v[60])))
        lpt = new(TurbineResult, (st5, v[48], v[49], bool(v[61])))
        mixer = new(MixerResult, (st6, v[50], v[51], v[52], v[53], v[54], bool(v[62])))
        return state_class(key, st2, st13, st25, st3, st4, st45, st5, st16, st6, st7, fan,
                           hpc, hpt, lpt, mixer, v[55], v[56], v[57])


def attach(engine, cycle, cc=None):
    """The :class:`CompiledCycle` for *engine* under backend *cycle*, or ``None`` (Python).

    Parameters
    ----------
    engine : Turbofan
        A designed engine.
    cycle : {"auto", "python", "c"}
        See :data:`CYCLES`.
    cc : str, optional
        C compiler.

    Raises
    ------
    OutOfDomainError
        For an unknown *cycle*.
    CompilerError
        With ``cycle="c"``, if the library cannot be built or loaded (names the compiler
        tried); ``"auto"`` falls back to Python (reason logged at debug level).
    OutOfDomainError
        Also with ``cycle="c"``, if the engine is one the C cannot evaluate
        (:class:`CompiledCycle`); ``"auto"`` falls back to Python likewise.
    """
    from ..errors import CompilerError
    if cycle not in CYCLES:
        raise OutOfDomainError(f"cycle backend is {cycle!r}; expected one of "
                               f"{', '.join(map(repr, CYCLES))}")
    if cycle == "python":
        return None
    try:
        return CompiledCycle(engine, load_library(cc))
    except (CompilerError, ImportError, OSError, OutOfDomainError) as exc:
        # ImportError: a vendored engine (NCL FMU) carries no eme_cosim.cbuild
        if cycle == "c":
            raise
        LOG.debug("%s unavailable, using the Python cycle: %s", LABEL, exc)
        return None
