"""EME models in corrected (similarity) variables: the one conversion rule and its runtime.

A *corrected* model is an ordinary :class:`~.model.EMEModel` whose variables are the engine's
similarity parameters instead of physical values. The conversion, applied at the model's
boundary (data in for identification, inputs in and outputs out for simulation), is::

    x_c = x / (theta^a_x delta^b_x)            every state, input and output x
    t_c = t / (theta^a_t delta^b_t)            time (corrected time), a_t = 0.5, b_t = -1

with ``theta = Tt2/288.15 K`` and ``delta = Pt2/101325 Pa`` of the engine face at the row's
flight condition (:func:`eme_cosim.data.flight.similarity`, the same rule the NCL engine's
corrected fuel-flow limits use). The exponents ``(a, b)`` are recorded per variable in the
model file (``correction`` field, validated on load); the defaults by physical unit
(:func:`default_exponents`) are the classical ones::

    rpm  (spool speeds)        n / sqrt(theta)                 (0.5, 0)
    kg/s (fuel flow)           W_f / (delta sqrt(theta))       (0.5, 1)
    K    (temperatures)        T / theta                       (1, 0)
    N, Pa (thrust, pressure)   F / delta                       (0, 1)
    anything else (EPR, PR, area, %)  as is                    (0, 0)

Corrected time ``t_c = t delta / sqrt(theta)`` makes the spool dynamics similar too
(``J omega d omega/dt = dP``: the corrected power over the corrected speed sets
``d n_c / d t_c``), so a model identified at one condition carries its time constants over.

Simulation at a varying flight condition (:func:`simulate_corrected`) holds the flight
condition of each row over the interval to the next row (zero-order hold, like the inputs) and
carries the PHYSICAL states across row boundaries (the spools do not jump when theta
changes): each interval integrates the corrected model over its corrected duration, starting
from the physical states re-corrected with that row's theta, delta.

Runtime module: numpy and the standard library only (vendored into FMUs).
"""

import math

import numpy as np

from ..data.flight import FLIGHT_COLUMNS, atmosphere_problem, similarity
from ..data.names import shown
from ..data.stepping import substep_counts, substeps
from ..data.table import Table
from ..errors import InputDataError, OutOfDomainError
from . import domain

#: Exponents (a, b) of theta and delta by physical unit (module docstring).
UNIT_EXPONENTS = {"rpm": (0.5, 0.0), "kg/s": (0.5, 1.0), "K": (1.0, 0.0), "N": (0.0, 1.0),
                  "Pa": (0.0, 1.0)}
#: Exponents of time: t_c = t delta / sqrt(theta).
TIME_EXPONENTS = (0.5, -1.0)
#: Reference state of theta = 1, delta = 1 (recorded in the model file, checked on load).
REFERENCE = {"T_K": 288.15, "p_Pa": 101325.0}
#: Largest |exponent| accepted in a model file.
MAX_EXPONENT = 4.0


def default_exponents(names, units):
    """``name -> [a, b]`` of every variable, from its unit (module docstring).

    Parameters
    ----------
    names : sequence of str
        Variables of the model.
    units : mapping
        ``name -> unit``.

    Returns
    -------
    dict
    """
    return {n: list(UNIT_EXPONENTS.get(units.get(n, "1"), (0.0, 0.0))) for n in names}


class Correction:
    """The conversion of one model (module docstring).

    Parameters
    ----------
    exponents : mapping
        ``variable -> (a, b)`` for every state, input and output.
    time : sequence of float
        ``(a_t, b_t)`` of time (default :data:`TIME_EXPONENTS`).
    """

    def __init__(self, exponents, time=TIME_EXPONENTS):
        self.exponents = {k: (float(v[0]), float(v[1])) for k, v in exponents.items()}
        self.time = (float(time[0]), float(time[1]))

    def to_dict(self):
        """The model file's ``correction`` field."""
        return {"rule": "similarity", "reference": dict(REFERENCE),
                "exponents": {k: list(v) for k, v in self.exponents.items()},
                "time": list(self.time)}

    @classmethod
    def from_dict(cls, data, variables):
        """Validate a ``correction`` field; return ``(Correction or None, problems)``.

        Parameters
        ----------
        data : object
            The parsed field.
        variables : sequence of str
            Every state, input and output of the model (each needs its exponents).
        """
        if not isinstance(data, dict):
            return None, [f"correction is {shown(data)}; expected an object"]
        problems = []
        if data.get("rule") != "similarity":
            problems.append(f"correction.rule is {shown(data.get('rule'))}; expected "
                            f"'similarity'")
        if data.get("reference") != REFERENCE:
            problems.append(f"correction.reference is {shown(data.get('reference'))}; expected "
                            f"{REFERENCE} (theta, delta relative to SLS, standard day)")
        unknown = sorted(set(data) - {"rule", "reference", "exponents", "time"})
        if unknown:
            problems.append(f"correction has unknown field(s) {', '.join(map(shown, unknown))}")

        def pair(value, where):
            if (isinstance(value, list) and len(value) == 2
                    and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                            and math.isfinite(v) and abs(v) <= MAX_EXPONENT for v in value)):
                return True
            problems.append(f"{where} is {shown(value)}; expected [a, b], two finite numbers "
                            f"within +-{MAX_EXPONENT:g}")
            return False

        exps = data.get("exponents")
        if not isinstance(exps, dict):
            problems.append(f"correction.exponents is {shown(exps)}; expected an object")
            exps = {}
        missing = [v for v in variables if v not in exps]
        extra = sorted(set(exps) - set(variables))
        if missing:
            problems.append(f"correction.exponents lacks {', '.join(missing)}")
        if extra:
            problems.append(f"correction.exponents has {', '.join(map(shown, extra))}, which "
                            f"are not variables of the model")
        good = {k: v for k, v in exps.items() if k in variables
                and pair(v, f"correction.exponents.{k}")}
        time = data.get("time")
        time_ok = pair(time, "correction.time")
        if problems:
            return None, problems
        return cls(good, time if time_ok else TIME_EXPONENTS), []

    def factor(self, name, theta, delta):
        """``theta^a delta^b`` of *name* (physical = corrected x factor).

        Parameters
        ----------
        name : str
            Variable.
        theta, delta : float or numpy.ndarray
            Similarity parameters.
        """
        a, b = self.exponents[name]
        return theta ** a * delta ** b

    def time_factor(self, theta, delta):
        """``theta^a_t delta^b_t``: physical duration over corrected duration.

        Parameters
        ----------
        theta, delta : float or numpy.ndarray
            Similarity parameters.
        """
        a, b = self.time
        return theta ** a * delta ** b


def flight_ratios(table, source="table"):
    """``(theta, delta)`` arrays of every row of *table* from its ``H``, ``Ma``, ``dT_ISA``
    columns (each row checked against the atmosphere model).

    Parameters
    ----------
    table : mapping
        Columns ``H`` [m], ``Ma`` [1], ``dT_ISA`` [K] (the ``ncl`` commands write them).
    source : str
        Name for messages.

    Returns
    -------
    tuple of numpy.ndarray
    """
    missing = [c for c in FLIGHT_COLUMNS if c not in table]
    if missing:
        raise InputDataError(f"{source}: a corrected model needs the flight-condition columns "
                             f"{', '.join(FLIGHT_COLUMNS)}; missing {', '.join(missing)} (the "
                             f"ncl commands write them; give --altitude/--mach/--dt-isa)")
    cols = [np.asarray(table[c], dtype=float) for c in FLIGHT_COLUMNS]
    theta = np.empty(len(cols[0]))
    delta = np.empty(len(cols[0]))
    cache = {}
    for k, cond in enumerate(zip(*(c.tolist() for c in cols))):
        if cond not in cache:
            problem = atmosphere_problem(*cond)
            if problem is not None:
                raise OutOfDomainError(f"{source}: row {k + 1}: {problem}")
            cache[cond] = similarity(*cond)
        theta[k], delta[k] = cache[cond]
    return theta, delta


def correct_table(table, correction, names, source="table"):
    """The corrected copy of *table*: *names* converted, ``time`` (if any) turned into corrected
    time (each interval's duration divided by its start row's time factor, zero-order hold),
    the flight columns kept.

    Parameters
    ----------
    table : mapping
        Physical columns and ``H``, ``Ma``, ``dT_ISA``.
    correction : Correction
    names : sequence of str
        Columns to convert (present in *table*).
    source : str
        Name for messages.

    Returns
    -------
    Table
    """
    theta, delta = flight_ratios(table, source)
    out = Table()
    if "time" in table:
        t = np.asarray(table["time"], dtype=float)
        scale = correction.time_factor(theta, delta)
        tc = np.empty_like(t)
        if len(t):
            tc[0] = t[0]
            tc[1:] = t[0] + np.cumsum(np.diff(t) / scale[:-1])
        out["time"] = tc
    for n in names:
        out[n] = np.asarray(table[n], dtype=float) / correction.factor(n, theta, delta)
    for c in FLIGHT_COLUMNS:
        out[c] = np.asarray(table[c], dtype=float)
    return out


def correct_records(steady, dynamic, names, units):
    """Corrected copies of identification data and the :class:`Correction` used (the default
    exponents of *units*): what ``eme-cosim identify --corrected`` fits.

    Parameters
    ----------
    steady : Table
        Steady points with ``H``, ``Ma``, ``dT_ISA`` columns.
    dynamic : sequence of Table
        Dynamic records (``time`` and the flight columns).
    names : sequence of str
        The model's variables.
    units : mapping
        Their physical units.

    Returns
    -------
    tuple
        ``(correction, steady_c, [dynamic_c, ...])``.
    """
    corr = Correction(default_exponents(names, units))
    steady_c = correct_table(steady, corr, names, "steady data")
    dynamic_c = [correct_table(d, corr, names, f"dynamic record {k + 1}")
                 for k, d in enumerate(dynamic)]
    return corr, steady_c, dynamic_c


def simulate_corrected(model, table, model_at=None, dt_max_s=None, allow_unstable=False):
    """Simulate a corrected model (or a family) on a physical input table with flight columns.

    Parameters
    ----------
    model : EMEModel
        The corrected model (its ``correction`` set); for a family, the model at the first
        row, used for the checks shared by every row.
    table : mapping
        ``time`` [s], the model's inputs (physical), ``H``, ``Ma``, ``dT_ISA``.
    model_at : callable, optional
        ``model_at(H, Ma, dT_ISA)`` -> the EMEModel of a row's flight condition (a family);
        default: *model* at every row.
    dt_max_s : float, optional
        Largest RK4 step in corrected time [s] (default the model's).
    allow_unstable : bool
        As :meth:`EMEModel.simulate`.

    Returns
    -------
    Table
        ``time``, the inputs, ``H``, ``Ma``, ``dT_ISA``, then every output (physical).
    """
    from .model import MAX_SUBSTEPS     # here: model imports this module lazily
    corr = model.correction
    missing = [c for c in ("time",) + tuple(model.inputs) if c not in table]
    if missing:
        raise InputDataError(f"simulate: input table lacks column(s) {', '.join(missing)}; "
                             f"expected time, {', '.join(model.inputs)}, "
                             f"{', '.join(FLIGHT_COLUMNS)}")
    time_s = np.asarray(table["time"], dtype=float)
    raw = [np.asarray(table[n], dtype=float) for n in model.inputs]
    if not all(np.all(np.isfinite(c)) for c in raw + [time_s]):
        raise InputDataError("simulate: input table has non-finite values")
    dt = np.diff(time_s)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0])
        raise InputDataError(f"simulate: time is not increasing at row {k + 2} "
                             f"({time_s[k + 1]!r} s after {time_s[k]!r} s)")
    if dt_max_s is not None and not (isinstance(dt_max_s, (int, float))
                                     and not isinstance(dt_max_s, bool)
                                     and math.isfinite(dt_max_s) and dt_max_s > 0):
        raise InputDataError(f"simulate: dt_max_s is {dt_max_s!r}; expected a finite step > 0 s")
    theta, delta = flight_ratios(table, "simulate")
    model.check_usable(allow_unstable=allow_unstable, context="simulate")
    corrected = [c / corr.factor(n, theta, delta) for n, c in zip(model.inputs, raw)]
    # the input policy of .domain on the CORRECTED inputs: one rule for the corrected range
    ranges = domain.input_ranges(model)
    bad = domain.first_refused(ranges, corrected)
    if bad is not None:
        row, k = bad
        raise OutOfDomainError(
            f"simulate: row {row + 1} (t={time_s[row]:.6g} s, H={float(table['H'][row])!r} m, "
            f"Ma={float(table['Ma'][row])!r}): corrected " + ranges[k].problem(float(corrected[k][row])))
    u = np.column_stack([model.to_norm(n, c) for n, c in zip(model.inputs, corrected)])
    h_max = model.default_dt_max() if dt_max_s is None else float(dt_max_s)
    tscale = corr.time_factor(theta, delta)
    with np.errstate(over="ignore"):    # an infinite count is refused just below
        total = float(np.sum(substep_counts(dt / tscale[:-1], h_max)))
    if not total <= MAX_SUBSTEPS:
        raise InputDataError(f"simulate: {total:.3g} RK4 steps of at most {h_max:.3g} s "
                             f"(corrected time) needed; expected at most {MAX_SUBSTEPS} (use "
                             f"a larger dt_max or split the path)")
    sfac = np.array([[corr.factor(s, th, de) for s in model.states]
                     for th, de in zip(theta, delta)])
    conds = list(zip(*(np.asarray(table[c], dtype=float).tolist() for c in FLIGHT_COLUMNS)))
    # the normalisation is affine: physical = low + span * normalised (per state)
    lo = [float(model.to_phys(x, 0.0)) for x in model.states]
    span = [float(model.to_phys(x, 1.0)) - v for x, v in zip(model.states, lo)]
    ylo = np.array([float(model.to_phys(y, 0.0)) for y in model.outputs])
    yspan = np.array([float(model.to_phys(y, 1.0)) for y in model.outputs]) - ylo
    yfac = np.column_stack([corr.factor(y, theta, delta) for y in model.outputs])
    current, m = None, model
    y_n = np.empty((len(time_s), len(model.outputs)))
    alphas = np.empty((len(time_s), len(model.alpha)))
    x_n = x_phys = None
    n_states = len(model.states)
    for k in range(len(time_s)):
        if model_at is not None and conds[k] != current:
            m, current = model_at(*conds[k]), conds[k]
        uk = u[k].tolist()
        f = sfac[k]
        if x_n is None:
            x_n = m.steady_state(u[k]).tolist()
        else:
            # physical states carried over the boundary, re-corrected with this row's theta
            x_n = [(x_phys[j] / f[j] - lo[j]) / span[j] for j in range(n_states)]
        y_n[k] = m.output_floats(x_n, uk)
        alphas[k] = m.scheduling(x_n, uk)
        if k + 1 < len(time_s):
            dtc = dt[k] / tscale[k]
            n_sub, h_sub = substeps(dtc, h_max)
            x_n = m.step_floats(x_n, uk, h_sub, n_sub)
            if not all(math.isfinite(v) for v in x_n):
                raise OutOfDomainError(f"simulate: the model diverged in the interval after "
                                       f"row {k + 1} (t={time_s[k]:.6g} s)")
            x_phys = [(lo[j] + span[j] * x_n[j]) * f[j] for j in range(n_states)]
    outputs = (ylo + yspan * y_n) * yfac
    excess = model.domain_excess_rows(alphas)
    worst = int(np.argmax(excess))
    model.check_domain(alphas[worst], context=f"simulate at t={time_s[worst]:.6g} s")
    if not np.all(np.isfinite(outputs)):
        row = int(np.flatnonzero(~np.all(np.isfinite(outputs), axis=1))[0])
        raise OutOfDomainError(f"simulate: the model diverged at row {row + 1} "
                               f"(t={time_s[row]:.6g} s)")
    out = Table(time=time_s.copy())
    for n, c in zip(model.inputs, raw):
        out[n] = c.copy()
    for c in FLIGHT_COLUMNS:
        out[c] = np.asarray(table[c], dtype=float).copy()
    for j, o in enumerate(model.outputs):
        out[o] = outputs[:, j]
    return out
