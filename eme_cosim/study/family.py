"""Corrected EME models over the flight envelope: identification at a condition, the envelope
family, and their errors against the NCL engine.

- :func:`identify_at`: the NCL's steady grid and standard paths (``path12``; the family's
  members also ``pathnew`` and ``pathnew2``, :data:`FAMILY_PATHS`), all scaled to
  the flight condition (corrected fuel flow), identified in corrected variables
  (:func:`eme_cosim.eme.corrected.correct_records`), scheduled on the corrected HP-spool
  speed and the nozzle (:data:`ALPHA`, as ``models/identified/ncl_nhc_an.json``);
- :func:`build_family`: :func:`identify_at` at every point of a (T_s, Ma) grid with one shared
  normalisation (the corrected SLS data's), gathered into an :class:`~eme_cosim.eme.family.EMEFamily`;
- :func:`steady_errors`, :func:`path_errors`: a corrected model's (or a family's) error at a
  flight condition, normalised by the SLS output ranges of the engine
  (``engine.scaling``), in corrected units (so the same physical error weighs the same
  relative to the engine's own range at that condition).
"""

import math

import numpy as np

from ..data.flight import (FLIGHT_COLUMNS, LAPSE_K_M, T0_K, T_TROPOPAUSE_K, TROPOPAUSE_M,
                           similarity)
from ..data.paths import standard_path
from ..data.scaling import Normalisation, PAPER_INPUT_RANGES
from ..data.table import Table
from ..eme.corrected import Correction, correct_records, default_exponents, flight_ratios
from ..eme.family import EMEFamily
from ..eme.identify import identify
from ..engine.ambient import FlightCondition
from ..engine.grid import steady_grid
from ..engine.thermo import T_MIN_K
from ..errors import IdentificationError

#: Variables of the corrected models (as ``models/identified/ncl_nhc_an.json``).
NAMES = ("n_HC", "n_LC", "W_f", "A_n", "EPR")
OUTPUTS = ("n_HC", "n_LC", "EPR")
#: Scheduling variables: the corrected HP-spool speed (a state) and the nozzle area. During
#: a transient the engine's local dynamics follow the spool's present speed, not the
#: equilibrium the fuel flow is heading for; with alpha = W_f, A_n the model used the latter's
#: A(alpha) all along a plateau, and at altitude, where a plateau of 10 physical seconds is
#: only 2.3 s of corrected time and the path is mostly transient, that was the larger error
#: (path12 RMSE 0.0052 -> 0.0020, path3 0.0037 -> 0.0019 for a member identified at 12 km,
#: ISA+30 K, Ma 0.5; steady 0.0037 -> 0.0036; measured, docs/envelope.md).
ALPHA = ("n_HC", "A_n")
#: The committed family's grid in T_s: the envelope's coldest static temperature (200 K, the
#: lower end of the gas data, :data:`eme_cosim.engine.thermo.T_MIN_K`: ISA-30 K at 8.95 km, the
#: cold-day limit above), the ISA tropopause (216.65 K) and three more levels evenly up to
#: ISA+30 K at sea level (318.15 K, the hottest). The cold cell is half as wide as the others:
#: the engine's corrected behaviour changes fastest there. Mach levels span the envelope box.
FAMILY_T_S_K = (T_MIN_K,) + tuple(float(v) for v in np.linspace(T_TROPOPAUSE_K, T0_K + 30.0, 4))
FAMILY_MA = tuple(float(v) for v in np.linspace(0.0, 0.8, 4))
#: Manifold order of the family's members. At the cold members order 4 left a steady error of
#: 0.011-0.016 of the SLS ranges (216.65 K and 200 K at Ma 0.4; measured, docs/envelope.md);
#: order 6 brings it to 0.004 at the same path errors; order 5 leaves 0.005-0.006 and a
#: slightly larger path3 error.
FAMILY_EM_ORDER = 6
#: The standard paths the family's members are identified on. path12 alone leaves the cold
#: members' off-design error high (path3 RMSE 0.0111 at 216.65 K, Ma 0, against 0.0043 on
#: path12 itself); pathnew's Halton plateaus excite the coefficients away from the diagonals;
#: pathnew2 (the next 17 Halton points) brings the cold members' path3 error down once more
#: (0.0053 -> 0.0048 at 200 K, Ma 0.267; 0.0047 -> 0.0044 at 216.65 K, Ma 0.267; measured,
#: docs/envelope.md). path3 stays out: it is the family's validation path.
FAMILY_PATHS = ("path12", "pathnew", "pathnew2")
#: Least-squares weight of each path's record (an integer: the record is repeated). path12
#: weighted 3 keeps its own fit (0.0053 instead of 0.0061 at 216.65 K, Ma 0, measured; 2 gave
#: 0.0056) at the same path3 error (0.0050); 5 or pathnew weighted 2 gave no better path3.
FAMILY_PATH_WEIGHTS = (3, 1, 1)
#: Grid points identified on other paths: ``(T_s, Ma) -> (paths, weights)``. At 200 K, Ma 0
#: (outside the envelope: at 200 K the envelope's lowest Mach is 0.264, but the bilinear cell
#: needs the corner) path12's jump at t = 90 s from the top of path1 (W_f, A_n high) to the
#: start of path2 (W_f low) drives the fan off its map; path1 and path2 as two records (the
#: same plateaus, without that jump) run there.
FAMILY_MEMBER_PATHS = {(T_MIN_K, 0.0): (("path1", "path2", "pathnew", "pathnew2"), (3, 3, 1, 1))}
def condition_for(t_s_k, mach):
    """A flight condition with static temperature *t_s_k* at Mach *mach*: the standard-day
    altitude where there is one, else sea level (hot) or 11 km (cold) with an ISA offset.
    Only T_s and Ma matter to a corrected model (:mod:`eme_cosim.eme.family`).

    Parameters
    ----------
    t_s_k : float
        Static temperature [K].
    mach : float
        Flight Mach number.

    Returns
    -------
    FlightCondition
        Not checked against the envelope (a grid corner may lie outside it).
    """
    if t_s_k > T0_K:
        return FlightCondition(0.0, mach, t_s_k - T0_K, envelope=False)
    if t_s_k < T_TROPOPAUSE_K:
        return FlightCondition(TROPOPAUSE_M, mach, t_s_k - T_TROPOPAUSE_K, envelope=False)
    return FlightCondition((T0_K - t_s_k) / LAPSE_K_M, mach, 0.0, envelope=False)


def _with_flight(table, fc):
    n = table.n_rows
    out = Table((c, table[c]) for c in table)
    for c, v in fc.as_dict().items():
        out[c] = np.full(n, v)
    return out


def _path_record(engine, fc, path):
    """The NCL's response to *path* scaled to *fc* (the engine already at *fc*), with flight
    columns."""
    inp = standard_path(path, input_ranges=engine.input_ranges(PAPER_INPUT_RANGES))
    return _with_flight(engine.simulate(inp["time"], inp["W_f"], inp["A_n"]), fc)


def condition_data(engine, fc, paths=("path12",)):
    """The NCL's steady grid (10 x 10) and each of *paths* at *fc*, inputs scaled to it, with
    flight columns (what ``ncl steady`` / ``ncl simulate`` write at that condition).

    Parameters
    ----------
    engine : Turbofan
        Left at SLS afterwards; its steady warm start is forgotten first
        (:meth:`~eme_cosim.engine.turbofan.Turbofan.forget_warm_start`), so the data do not
        depend on what the engine solved before.
    fc : FlightCondition
    paths : sequence of str
        Standard path names, simulated in this order after the steady grid (none: the
        steady grid alone).

    Returns
    -------
    tuple
        ``(steady, records)``: a Table and a list of Tables, one per path.
    """
    try:
        engine.set_flight_condition(fc)
        engine.forget_warm_start()
        steady = _with_flight(steady_grid(engine), fc)
        records = [_path_record(engine, fc, p) for p in paths]
    finally:
        engine.set_flight_condition(None)
    return steady, records


def identify_at(engine, fc, scaling="minmax", name=None, paths=("path12",), weights=None,
                em_order=4):
    """A corrected EME model identified from the NCL at *fc* (module docstring).

    Parameters
    ----------
    engine : Turbofan
    fc : FlightCondition
    scaling : "minmax" or Normalisation
        The normalisation (a family's members share one).
    name : str, optional
    paths : sequence of str
        Standard paths scaled to *fc*, one dynamic record each (the family uses
        :data:`FAMILY_PATHS`).
    weights : sequence of int, optional
        Least-squares weight of each path (its record repeated that often); default 1 each.
    em_order : int
        Manifold order (4, the paper's; the family's members :data:`FAMILY_EM_ORDER`).

    Returns
    -------
    EMEModel
    """
    weights = [1] * len(paths) if weights is None else [int(w) for w in weights]
    if len(weights) != len(paths) or min(weights) < 1:
        raise IdentificationError(f"weights is {weights!r}; expected one integer >= 1 per path "
                         f"({len(paths)})")
    steady, records = condition_data(engine, fc, paths)
    dyns = [r for r, w in zip(records, weights) for _ in range(w)]
    units = {n: engine.UNITS[n] for n in NAMES}
    corr, steady_c, dyn_c = correct_records(steady, dyns, NAMES, units)
    model = identify(steady_c, dyn_c, alpha=list(ALPHA), states=["n_HC", "n_LC"],
                     inputs=["W_f", "A_n"], outputs=["EPR"], scaling=scaling, units=units,
                     em_order=em_order,
                     name=name or f"ncl_nhc_an_corrected_H{fc.H:.0f}_Ma{fc.Ma:.3f}",
                     provenance={"flight_condition": fc.as_dict(),
                                 "data": f"ncl steady (10 x 10) and {', '.join(paths)} scaled "
                                         f"to the flight condition, in corrected variables",
                                 **({} if set(weights) == {1} else
                                    {"path_weights": dict(zip(paths, weights))})})
    model.correction = corr
    return model


def sls_scaling(engine):
    """The normalisation of the corrected SLS steady data (= physical SLS minmax)."""
    steady, _ = condition_data(engine, FlightCondition(), paths=())
    return Normalisation.from_data(steady, list(NAMES))


def member_paths(t_s, mach):
    """``(paths, weights)`` a family member at grid point (*t_s*, *mach*) is identified on:
    :data:`FAMILY_PATHS` and their weights, or the point's entry of
    :data:`FAMILY_MEMBER_PATHS`.

    Parameters
    ----------
    t_s : float
        Static temperature [K] of the grid point.
    mach : float
        Its Mach number.
    """
    return FAMILY_MEMBER_PATHS.get((float(t_s), float(mach)), (FAMILY_PATHS, FAMILY_PATH_WEIGHTS))


def build_family(engine, t_levels=FAMILY_T_S_K, ma_levels=FAMILY_MA, progress=None,
                 paths=None, weights=None, em_order=FAMILY_EM_ORDER):
    """The envelope family identified on the (T_s, Ma) grid.

    Parameters
    ----------
    engine : Turbofan
    t_levels, ma_levels : sequence of float
        Grid (T_s [K], Ma).
    progress : callable, optional
        Called with a text after each member.
    paths : sequence of str, optional
        Standard paths each member is identified on (default :func:`member_paths`).
    weights : sequence of int, optional
        Their least-squares weights (:func:`identify_at`; with *paths*).
    em_order : int
        Manifold order of every member.

    Returns
    -------
    EMEFamily
    """
    scaling = sls_scaling(engine)
    members = []
    for t_s in t_levels:
        for ma in ma_levels:
            fc = condition_for(t_s, ma)
            p, w = member_paths(t_s, ma) if paths is None else (paths, weights)
            members.append(identify_at(engine, fc, scaling=scaling, paths=p, weights=w,
                                       em_order=em_order,
                                       name=f"member T_s={t_s:.2f} K Ma={ma:.3f}"))
            if progress is not None:
                progress(f"member T_s={t_s:.2f} K, Ma={ma:.3f} ({fc!r})")
    return EMEFamily({"T_s": list(t_levels), "Ma": list(ma_levels)}, members,
                     name="ncl_nhc_an_family")


def _corrected_outputs(table, correction, names=OUTPUTS):
    theta, delta = flight_ratios(table)
    return {n: np.asarray(table[n], dtype=float) / correction.factor(n, theta, delta)
            for n in names}


def ncl_steady(engine, fc, wf_levels=10, an_levels=10):
    """The NCL's steady grid at *fc* over the scaled input rectangle, with flight columns
    (what :func:`steady_errors` compares with; computed once, it serves several models).

    Parameters
    ----------
    engine : Turbofan
        Left at SLS afterwards.
    fc : FlightCondition
    wf_levels, an_levels : int
        Input levels.

    Returns
    -------
    Table
    """
    try:
        return _with_flight(steady_grid(engine, wf_levels, an_levels, flight=fc), fc)
    finally:
        engine.set_flight_condition(None)


def steady_errors(engine, fc, model_at, wf_levels=10, an_levels=10, steady=None):
    """Steady manifold error of a corrected model at *fc* over the scaled input rectangle.

    Parameters
    ----------
    engine : Turbofan
    fc : FlightCondition
    model_at : callable
        ``model_at(H, Ma, dT_ISA)`` -> corrected EMEModel (a family's ``model_at``, or
        ``lambda *c: model`` for one model).
    wf_levels, an_levels : int
        Input levels.
    steady : Table, optional
        The NCL's steady grid at *fc* (:func:`ncl_steady`); computed when not given.

    Returns
    -------
    dict
        ``output -> max |error|`` normalised by the SLS range, and ``"max"``, ``"rms"``.
    """
    model = model_at(fc.H, fc.Ma, fc.dT_ISA)
    if steady is None:
        steady = ncl_steady(engine, fc, wf_levels, an_levels)
    corr = model.correction
    theta, delta = flight_ratios(steady)
    ncl = _corrected_outputs(steady, corr)
    u_n = np.column_stack([model.to_norm(n, np.asarray(steady[n]) / corr.factor(n, theta, delta))
                           for n in model.inputs])
    errs = {n: [] for n in OUTPUTS}
    for k, u in enumerate(u_n):
        x = model.steady_state(u)
        y = np.asarray(model.output(x, u), dtype=float)
        for j, n in enumerate(model.outputs):
            errs[n].append(abs(float(model.to_phys(n, y[j])) - ncl[n][k])
                           / engine.scaling.span(n))
    out = {n: float(np.max(v)) for n, v in errs.items()}
    every = np.concatenate([np.asarray(v) for v in errs.values()])
    out["max"] = float(np.max(every))
    out["rms"] = float(math.sqrt(np.mean(every ** 2)))
    return out


def ncl_path(engine, fc, path="path12"):
    """The NCL's response to the standard *path* scaled to *fc*, with flight columns.

    Parameters
    ----------
    engine : Turbofan
        Left at SLS afterwards.
    fc : FlightCondition
    path : str
        Standard path name.

    Returns
    -------
    Table
    """
    try:
        engine.set_flight_condition(fc)
        return _path_record(engine, fc, path)
    finally:
        engine.set_flight_condition(None)


def path_errors(engine, fc, simulate, path="path12", ncl=None):
    """RMSE of a corrected model's response on *path* scaled to *fc*, against the NCL.

    Parameters
    ----------
    engine : Turbofan
    fc : FlightCondition
    simulate : callable
        ``simulate(table)`` -> output table (``model.simulate`` or ``family.simulate``).
    path : str
        Standard path name.
    ncl : Table, optional
        The NCL's response (:func:`ncl_path`); computed when not given.

    Returns
    -------
    dict
        ``output -> RMSE`` normalised by the SLS range (corrected units), and ``"max"``.
    """
    if ncl is None:
        ncl = ncl_path(engine, fc, path)
    eme = simulate(Table((c, ncl[c]) for c in ("time", "W_f", "A_n") + FLIGHT_COLUMNS))
    return rmse_normalised(engine, ncl, eme, ncl)

def climb_profile(duration_s=300.0, dt_s=0.05):
    """A climb: H 0 -> 10 km and Ma 0.2 -> 0.8 linearly over *duration_s*, ISA, with a
    throttle schedule in corrected fuel flow (take-off 2.3 kg/s, climb-power steps 2.0 / 2.2,
    a chop to 1.7 and back to 2.1) and nozzle-area moves (0.30 -> 0.285 -> 0.31 m2); the
    physical fuel flow is the corrected one times delta sqrt(theta) of each row.

    Parameters
    ----------
    duration_s : float
        Length [s] (the schedule's times scale with it).
    dt_s : float
        Row interval [s].

    Returns
    -------
    Table
        ``time, W_f, A_n, H, Ma, dT_ISA``.
    """
    t = np.arange(0.0, duration_s + 1e-9, dt_s)
    s = t / duration_s
    h = 10000.0 * s
    ma = 0.2 + 0.6 * s
    k = duration_s / 300.0
    wfc = np.interp(t, np.array([0, 20, 21, 100, 101, 180, 181, 230, 232, 300]) * k,
                    [2.3, 2.3, 2.0, 2.0, 2.2, 2.2, 1.7, 1.7, 2.1, 2.1])
    an = np.interp(t, np.array([0, 60, 62, 150, 152, 300]) * k,
                   [0.30, 0.30, 0.285, 0.285, 0.31, 0.31])
    fac = np.array([th ** 0.5 * de for th, de in (similarity(a, b) for a, b in zip(h, ma))])
    return Table(time=t, W_f=wfc * fac, A_n=an, H=h, Ma=ma, dT_ISA=np.zeros_like(t))


def ncl_climb(engine, table, progress=None):
    """The NCL's response to a table with flight columns: the transient simulator, its flight
    condition and inputs changed at every row and held over the row, each row's outputs read
    after both are set (the FMU with ``--flight-inputs`` driven by the harness, docs/fmu.md).

    Parameters
    ----------
    engine : Turbofan
        Left at SLS afterwards.
    table : mapping
        ``time, W_f, A_n, H, Ma, dT_ISA``.
    progress : object, optional
        Progress bar with ``update(n)`` (one per row).

    Returns
    -------
    Table
        ``n_HC, n_LC, EPR`` per row.
    """
    rows = {n: [] for n in OUTPUTS}
    sim = None
    try:
        for k in range(len(table["time"])):
            fc = {c: float(table[c][k]) for c in FLIGHT_COLUMNS}
            w, a = float(table["W_f"][k]), float(table["A_n"][k])
            if sim is None:
                engine.set_flight_condition(fc)
                sim = engine.transient(w, a)
            else:
                sim.set_flight_condition(fc, w, a)
            out = sim.outputs
            for n in rows:
                rows[n].append(out[n])
            if k + 1 < len(table["time"]):
                sim.step(w, a, float(table["time"][k + 1] - table["time"][k]))
            if progress is not None:
                progress.update(1)
    finally:
        engine.set_flight_condition(None)
    return Table((n, np.array(v)) for n, v in rows.items())


def rmse_normalised(engine, table, a, b):
    """RMSE of outputs *a* vs *b* (tables) in corrected units over the SLS ranges.

    Parameters
    ----------
    engine : Turbofan
        Its ``scaling`` gives the SLS ranges.
    table : mapping
        The flight columns of the rows.
    a, b : mapping
        Outputs ``n_HC, n_LC, EPR``.
    """
    theta, delta = flight_ratios(table)
    corr = Correction(default_exponents(OUTPUTS, engine.UNITS))
    out = {}
    for n in OUTPUTS:
        err = ((np.asarray(a[n]) - np.asarray(b[n])) / corr.factor(n, theta, delta)
               / engine.scaling.span(n))
        out[n] = float(math.sqrt(np.mean(err ** 2)))
    out["max"] = max(out[n] for n in OUTPUTS)
    return out
