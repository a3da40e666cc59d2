"""Two-step identification of an EME model from steady and dynamic tables (paper Section 3).

1. Manifold: every variable not in alpha is a total-degree polynomial of alpha, fitted to the
   steady points (:mod:`.manifold_fit`).
2. Dynamics: state derivatives are estimated within input plateaus (:mod:`.derivatives`),
   deviations are taken from the fitted manifold, and the affine coefficients are fitted by
   linear least squares (:mod:`.dynamic_fit`), optionally constrained to stability.

Plateau-end (settle) correction, on by default: on a settled plateau the state derivative is
zero while the deviation ``dz`` from the *fitted* manifold equals that polynomial's own error
at the plateau's equilibrium (up to ~0.005 normalised on the engine, the size of a small-signal
deviation). Those rows say "x' = 0 at dz != 0", which pulls G toward zero and makes the
completed Jacobians far too slow (issue 9). With the correction, the manifold error measured at
the settled end of each plateau (mean over its last :data:`SETTLE_TAIL_S` seconds) is
subtracted from ``dz`` and from the output deviation on every row of that plateau, so the fit
sees deviations from the plateau's true equilibrium. A plateau counts as settled when the mean
of every state derivative over its last :data:`SETTLE_TAIL_S` seconds is at most
:data:`SETTLE_REL` times the largest |derivative| on the plateau (or below
:data:`SETTLE_ABS`, a plateau with no transient). The test is strict on purpose: on an
unsettled plateau the end deviation still holds part of the transient, and subtracting it from
every row biases G by about the ratio of the two rates divided by the small deviations of the
late rows (a 5e-4 ratio gave 2 % on a slow synthetic plant). Plateaus that fail it (slow plants
on short plateaus; records with input noise, where the state never settles) are left as they
are, so the correction never makes such data worse than the uncorrected fit.

Everything is fitted in normalised units: ``scaling="minmax"`` takes each variable's range
from the steady data (stored in the model), ``"none"`` uses the data as given.
"""

import logging

import numpy as np

from ..data.scaling import Normalisation
from ..data.variables import ENGINE_INPUTS, ENGINE_STATES
from ..errors import EmeCosimError, IdentificationError, OutOfDomainError
from . import derivatives, dynamic_fit, local_fit, manifold_fit, metrics, newton, stability
from .domain import DOMAIN_ROUNDING_ULPS
from .model import EMEModel
from .structure import Structure, size_problems

LOG = logging.getLogger(__name__)

DEFAULT_STATES = ENGINE_STATES
DEFAULT_INPUTS = ENGINE_INPUTS
DEFAULT_OUTPUTS = ("EPR",)

#: Largest ratio of a plateau's mean tail derivative to its peak |derivative| for the plateau
#: to count as settled in the plateau-end correction (the engine's path12 and pathnew plateaus:
#: <= 7.4e-9; the paper-preset plants' 5-s plateaus: 1e-15..1e-4, so some stay uncorrected).
SETTLE_REL = 1e-8
#: Mean tail |derivative| below which a plateau counts as settled whatever its peak (a plateau
#: that starts at its equilibrium has no transient to compare with).
SETTLE_ABS = 1e-9
#: Tail of a plateau [s] over which settling is tested and the manifold error averaged.
SETTLE_TAIL_S = 0.5
#: Fewest rows of a dynamic record: the plateau derivative estimate needs 3 samples.
MIN_DYNAMIC_ROWS = 3


def _columns(table, names, source):
    missing = [n for n in names if n not in table]
    if missing:
        raise IdentificationError(f"{source}: missing column(s) {', '.join(missing)}; "
                                  f"expected {', '.join(names)}")
    out = np.column_stack([np.asarray(table[n], dtype=float) for n in names])
    bad = np.argwhere(~np.isfinite(out))
    if bad.size:
        r, c = bad[0]
        raise IdentificationError(f"{source}: column {names[c]}, row {r + 1}: value "
                                  f"{float(out[r, c])!r} is not finite (NaN rows cannot be "
                                  f"fitted)")
    return out


def _check_varies(columns, names, source, why):
    """Refuse a constant column: nothing can be fitted to (or normalised by) it."""
    for name, values in zip(names, columns.T):
        if values.size and np.ptp(values) == 0:
            raise IdentificationError(f"{source}: column {name} is constant "
                                      f"({float(values[0])!r}); {why}")
    for i, first in enumerate(names):
        for j in range(i + 1, len(names)):
            if np.array_equal(columns[:, i], columns[:, j]):
                raise IdentificationError(f"{source}: columns {first} and {names[j]} are "
                                          f"identical (a copied column?); expected separate "
                                          f"measurements")


def _scaling(kind, steady, names):
    if isinstance(kind, Normalisation):
        return kind     # a given normalisation (the members of an envelope family share one)
    if kind == "none":
        return None
    if kind != "minmax":
        raise IdentificationError(f"scaling is {kind!r}; expected 'minmax' or 'none'")
    return Normalisation.from_data(steady, names)



def identified_domain(alpha_steady, names, norm):
    """The identified domain: each scheduling variable's range over the steady points.

    An end within :data:`.domain.DOMAIN_ROUNDING_ULPS` of the physical value's rounding of the
    normalisation's own 0 or 1 is that 0 or 1: a given normalisation (the shared one of an
    envelope family's members) meets steady data corrected to it, whose grid ends are the
    normalisation's ends up to the correction's rounding (``lo k / k``, normalised 2.7e-16);
    without this, a member's domain started at 2.7e-16 and a query at the lowest fuel flow,
    0, was "outside the identified domain" (a spurious extrapolation warning).

    Parameters
    ----------
    alpha_steady : numpy.ndarray
        ``(N, m)`` normalised scheduling variables of the steady points.
    names : sequence of str
        The scheduling variables, in column order.
    norm : Normalisation or None
        The normalisation (None: the data are used as given, nothing is rounded).

    Returns
    -------
    dict
        ``name -> [low, high]``.
    """
    domain = {}
    for k, name in enumerate(names):
        low, high = float(alpha_steady[:, k].min()), float(alpha_steady[:, k].max())
        if norm is not None:
            lo, hi = norm.ranges[name]
            tol = DOMAIN_ROUNDING_ULPS * np.finfo(float).eps * max(abs(lo), abs(hi)) / (hi - lo)
            low = 0.0 if abs(low) <= tol else low
            high = 1.0 if abs(high - 1.0) <= tol else high
        domain[name] = [low, high]
    return domain


def with_model_equilibria(em_model, domain, steady_n):
    """The identified domain widened, in each scheduling STATE, to the model's own
    equilibria at the steady points' inputs.

    A scheduling state's data range (:func:`identified_domain`) ends at the engine's
    equilibria; the model's equilibria at the same inputs lie off them by the manifold's
    error (measured up to 7e-4 of a range for corrected n_HC at the envelope family's
    members), and a steady state at the input rectangle's edge was then reported as an
    extrapolation. The ends so set lie :data:`.newton.STEADY_TOL` beyond the roots (a root
    is found again from other starts only to about that tolerance). Scheduling inputs are
    left as they are.

    Parameters
    ----------
    em_model : EMEModel
        The model with the fitted manifold (its dynamics do not matter).
    domain : dict
        ``name -> [low, high]`` (:func:`identified_domain`).
    steady_n : mapping
        Normalised steady columns (every state and input).

    Returns
    -------
    dict
        The widened domain.
    """
    s = em_model.structure
    states = [k for k, pos in enumerate(s.alpha_pos) if pos < s.n]
    if not states:
        return domain
    u = np.column_stack([steady_n[v] for v in s.inputs])
    x = np.column_stack([steady_n[v] for v in s.states])
    found = []
    for u_k, x_k in zip(u, x):
        try:
            found.append(em_model.equilibrium_alpha(u_k, guess=x_k))
        except OutOfDomainError:
            continue    # no root within the margin: nothing to widen by (the fit reports it)
    out = {a: list(v) for a, v in domain.items()}
    if found:
        found = np.array(found)
        # a root found again from another start agrees only to about the Newton tolerance
        # (measured: 4e-16 of the range); far inside the survey's hull tolerance (1e-9)
        pad = newton.STEADY_TOL
        for k in states:
            name = s.alpha[k]
            out[name] = [min(out[name][0], float(found[:, k].min()) - pad),
                         max(out[name][1], float(found[:, k].max()) + pad)]
    return out


def identify(steady, dynamic, alpha, states=DEFAULT_STATES, inputs=DEFAULT_INPUTS,
             outputs=DEFAULT_OUTPUTS, em_order=4, scaling="minmax", enforce_stability=False,
             cv_order=False, units=None, provenance=None, name="eme",
             derivative_window=derivatives.DEFAULT_WINDOW,
             derivative_degree=derivatives.DEFAULT_DEGREE, validate=True,
             settle_correction=True, dynamic_degree=1, method="paper", gradient_steps=None,
             gradient_weight="auto"):
    """Identify an EME model.

    Parameters
    ----------
    steady : mapping
        Steady points: a column per variable (physical units), e.g. a :class:`Table`.
    dynamic : sequence of mapping
        Dynamic records with ``time`` [s] and every variable; inputs held between rows.
    alpha : sequence of str
        Scheduling variables (m names among *states* and *inputs*).
    states, inputs, outputs : sequence of str
        Roles; *outputs* are the outputs besides the states (states are outputs too).
    em_order : int
        Manifold polynomial degree (ignored with *cv_order*, which picks it).
    scaling : {"minmax", "none"} or Normalisation
        The steady data's ranges, none, or a given normalisation (shared by the members of
        an envelope family, :mod:`.family`).
    enforce_stability : bool
        Constrain the state rows so A(alpha) is Hurwitz on a dense grid.
    cv_order : bool
        Choose the manifold order 1..7 by leave-one-out cross-validation.
    units : mapping, optional
        ``name -> unit`` of the data.
    provenance : dict, optional
        Stored in the model (data hashes, tool version, date...).
    name : str
    derivative_window, derivative_degree : int
        Savitzky-Golay settings (:func:`.derivatives.plateau_derivatives`).
    validate : bool
        Simulate the identified model on each dynamic record and report the metrics.
    settle_correction : bool
        Apply the plateau-end correction (module docstring); the dynamics report counts the
        corrected plateaus.
    dynamic_degree : int
        Total degree in alpha of every G and H entry (1 = the paper's affine Eq. 13/16).
    method : {"paper", "local"}
        ``"paper"``: the two-step method on any staircase records; ``"local"``: records of
        small steps around base equilibria (:mod:`.local_fit`: local linear models, then
        G(alpha), H(alpha) fitted to them; *settle_correction* does not apply).
    gradient_steps : sequence of mapping, optional
        Records of small steps around base equilibria (as for ``method="local"``) whose local
        DC gains (:func:`.local_fit.steady_gradient`) the manifold fits as gradients beside
        the steady values (a Hermite fit, :func:`.manifold_fit.fit_manifold`). They do not
        enter the dynamics. Without them the manifold fits the values alone.
    gradient_weight : "auto" or float
        With *gradient_steps*: ``"auto"`` chooses the manifold order (among
        :data:`.manifold_fit.HERMITE_ORDERS`, instead of *em_order*) and the weight by
        held-out errors (:func:`.manifold_fit.select_hermite`); a number >= 0 is the weight
        (a length in normalised alpha, :func:`.manifold_fit.hermite_system`) at *em_order*.

    Returns
    -------
    EMEModel
        With ``model.fit`` holding the report: ``{"manifold", "dynamics", "stability",
        "validation"}``.

    Raises
    ------
    IdentificationError
        Bad roles, missing columns, NaN rows, constant columns, too few steady points, rank
        deficiency, failed stability enforcement.
    """
    all_outputs = tuple(states) + tuple(o for o in outputs if o not in states)
    structure = Structure(states, inputs, all_outputs, alpha, dynamic_degree)
    problems = structure.problems()
    if problems:
        raise IdentificationError("; ".join(problems))
    order_problems = ([] if cv_order else
                      ([f"em_order is {em_order!r}; expected an integer >= 0"]
                       if isinstance(em_order, bool) or not isinstance(em_order, int)
                       or em_order < 0 else
                       size_problems(len(states), len(inputs), len(all_outputs), em_order)))
    if order_problems:
        raise IdentificationError("; ".join(order_problems))
    if not dynamic:
        raise IdentificationError("no dynamic data; expected at least one dynamic record")
    if method not in ("paper", "local"):
        raise IdentificationError(f"method is {method!r}; expected 'paper' or 'local'")
    variables = structure.z_names + structure.output_only
    steady_raw = _columns(steady, variables, "steady data")
    _check_varies(steady_raw, variables, "steady data",
                  "a manifold needs every variable to vary over the steady points")
    steady_tab = dict(zip(variables, steady_raw.T))
    norm = _scaling(scaling, steady_tab, variables)

    def to_n(name, values):
        return values if norm is None else norm.to_norm(name, values)

    steady_n = {v: to_n(v, steady_tab[v]) for v in variables}
    alpha_steady = np.column_stack([steady_n[a] for a in structure.alpha])
    em_values = {v: steady_n[v] for v in structure.em_vars}
    cv_table = None
    if cv_order:
        em_order, cv_table = manifold_fit.select_order(alpha_steady, em_values, structure.alpha)
        LOG.info("cross-validation chose manifold order %d", em_order)
    em_coef, em_report = manifold_fit.fit_manifold(alpha_steady, em_values, em_order,
                                                   structure.alpha)
    if cv_table is not None:
        em_report["cv_loo_rmse"] = {str(k): v for k, v in cv_table.items()}
    domain = identified_domain(alpha_steady, structure.alpha, norm)

    # a model with the fitted manifold and zero dynamics evaluates the deviations
    zero_dyn = dict.fromkeys(structure.dynamic_names(), 0.0)
    em_model = EMEModel(states, inputs, all_outputs, alpha, em_order, em_coef, zero_dyn,
                        domain, units=units, scaling=norm, dynamic_degree=dynamic_degree)
    if gradient_steps:
        grads = _gradient_data(em_model, gradient_steps, to_n, steady_tab, derivative_window,
                               derivative_degree)
        if gradient_weight == "auto":
            em_order, weight, table = manifold_fit.select_hermite(
                alpha_steady, em_values, grads, structure.alpha)
            LOG.info("held-out errors chose manifold order %d, gradient weight %g", em_order,
                     weight)
        else:
            weight, table = manifold_fit.checked_gradient_weight(gradient_weight), None
        em_coef, em_report = manifold_fit.fit_manifold(alpha_steady, em_values, em_order,
                                                       structure.alpha, grads, weight)
        em_report["gradient_selection"] = table
        em_report["gradient_base_points"] = grads.alpha.tolist()
        em_model = EMEModel(states, inputs, all_outputs, alpha, em_order, em_coef, zero_dyn,
                            domain, units=units, scaling=norm, dynamic_degree=dynamic_degree)
    # the final manifold's own equilibria belong to the domain (with_model_equilibria)
    domain = with_model_equilibria(em_model, domain, steady_n)
    em_model.domain = {a: tuple(v) for a, v in domain.items()}
    if method == "local":
        spans = np.array([np.ptp(to_n(v, steady_tab[v])) for v in structure.inputs])
        rows, labels = [], []
        for i, rec in enumerate(dynamic):
            a, z, xd, yo, grp = _local_rows(em_model, rec, f"dynamic data {i + 1}", to_n,
                                            derivative_window, derivative_degree, spans)
            rows.append((a, z, xd, yo))
            labels.append(grp + (max(lab.max() for lab in labels) + 1 if labels else 0))
        groups = np.concatenate(labels)
        a_loc, z_loc, xd_loc, yo_loc = (np.vstack([r[k] for r in rows]) for k in range(4))
        bases = local_fit.base_points(a_loc, groups)
        local_fit.check_base_points(bases, structure.n_dyn_terms, dynamic_degree)
        local_models = local_fit.local_models(structure, a_loc, z_loc, xd_loc, yo_loc, groups)
        a_all, dz_all, xd_all, yd_all = local_fit.stage2_rows(structure, local_models)
        advice = local_fit.rank_advice(structure, bases, dynamic_degree)
    else:
        rows = [_dynamic_rows(em_model, rec, f"dynamic data {i + 1}", to_n, derivative_window,
                              derivative_degree, settle_correction)
                for i, rec in enumerate(dynamic)]
        a_all, dz_all, xd_all, yd_all = (np.vstack([r[k] for r in rows]) for k in range(4))
        advice = dynamic_fit.PAPER_ADVICE
    kg, kh, dyn_report = dynamic_fit.fit_dynamics(structure, a_all, dz_all, xd_all, yd_all,
                                                  advice)
    if method == "local":
        grads = np.array([em_model.em_gradient(mdl["alpha"]) for mdl in local_models])
        kg = local_fit.eigen_weighted(structure, kg, local_models, grads)
    dyn_report["method"] = method
    if method == "local":
        dyn_report["local"] = {"groups": int(len(np.unique(groups))),
                               "rows": int(len(groups)),
                               "base_points": bases.tolist(),
                               "local_max_step": local_fit.LOCAL_MAX_STEP,
                               "base_move_min": local_fit.BASE_MOVE_MIN,
                               "eigenvalue_weight": local_fit.EIG_WEIGHT}
    else:
        dyn_report["settle_correction"] = {
            "enabled": bool(settle_correction),
            "plateaus": int(sum(r[4]["plateaus"] for r in rows)),
            "corrected": int(sum(r[4]["corrected"] for r in rows))}
    if enforce_stability:
        # the report checks the dense grid and the steady points: constrain both
        grid = np.vstack([stability.survey_grid(domain, structure.alpha, alpha_steady),
                          alpha_steady])
        nf = len(structure.free_pos)
        grads = [em_model.em_gradient(g)[:nf] for g in grid]
        kg, info = dynamic_fit.enforce_stability(structure, kg, a_all, dz_all, xd_all, grid,
                                                 grads)
        dyn_report["enforce_stability"] = info
    dyn_coef = _named(structure, kg, kh)
    bad = [k for k, v in dyn_coef.items() if not np.isfinite(v)]
    if bad:
        raise IdentificationError(f"dynamic fit produced non-finite {', '.join(bad)}")
    model = EMEModel(states, inputs, all_outputs, alpha, em_order, em_coef, dyn_coef, domain,
                     units=units, scaling=norm, steady_alpha=alpha_steady,
                     provenance=provenance, name=name, dynamic_degree=dynamic_degree)
    report = {"manifold": em_report, "dynamics": dyn_report,
              "stability": stability.stability_report(model)}
    if validate:
        report["validation"] = [_validate(model, rec) for rec in dynamic]
    model.fit = report
    return model


def _record_arrays(em_model, record, source, to_n, window, degree, threshold=None):
    """Checked, normalised arrays of one record: time, inputs, alpha, dz, x', valid, y_dev."""
    s = em_model.structure
    time_s = _columns(record, ["time"], source)[:, 0]
    if len(time_s) < MIN_DYNAMIC_ROWS:
        raise IdentificationError(f"{source}: {len(time_s)} row(s); expected at least "
                                  f"{MIN_DYNAMIC_ROWS} (a derivative estimate needs 3 samples "
                                  f"per input plateau)")
    if np.any(np.diff(time_s) <= 0):
        raise IdentificationError(f"{source}: time is not strictly increasing")
    responses = tuple(s.states) + tuple(s.output_only)
    _check_varies(_columns(record, responses, source), responses, source,
                  "a dynamic record whose state or output never moves is a dead sensor or a "
                  "copied column, and cannot be fitted")
    x = np.column_stack([to_n(v, c) for v, c in zip(s.states, _columns(record, s.states,
                                                                        source).T)])
    u = np.column_stack([to_n(v, c) for v, c in zip(s.inputs, _columns(record, s.inputs,
                                                                        source).T)])
    y = (np.column_stack([to_n(v, c) for v, c in
                          zip(s.output_only, _columns(record, s.output_only, source).T)])
         if s.output_only else np.zeros((len(time_s), 0)))
    xdot, valid = derivatives.plateau_derivatives(
        time_s, x, u, window=window, degree=degree,
        threshold=None if threshold is None else threshold(u))
    z = np.column_stack([x, u])
    alpha = z[:, list(s.alpha_pos)]
    from .polynomial import monomials
    em = monomials(alpha, em_model._exps) @ em_model._P.T
    nf = len(s.free_pos)
    dz = z[:, list(s.free_pos)] - em[:, :nf]
    y_dev = y - em[:, nf:]
    return time_s, u, alpha, dz, xdot, valid, y_dev


def _gradient_data(em_model, records, to_n, steady_tab, window, degree):
    """The local DC gains of every base point of the *records* (:func:`identify`'s
    *gradient_steps*), as :class:`.manifold_fit.GradientData`."""
    s = em_model.structure
    spans = np.array([np.ptp(to_n(v, steady_tab[v])) for v in s.inputs])
    models = []
    for i, rec in enumerate(records):
        a, z, xd, yo, grp = _local_rows(em_model, rec, f"gradient steps {i + 1}", to_n,
                                        window, degree, spans)
        models += local_fit.local_models(s, a, z, xd, yo, grp, gradients=True)
    dc = np.array([mdl["dc"] for mdl in models])                  # (B, len(em_vars), m)
    return manifold_fit.GradientData([mdl["alpha"] for mdl in models],
                                     {v: dc[:, k] for k, v in enumerate(s.em_vars)})


def _local_rows(em_model, record, source, to_n, window, degree, spans):
    """Rows of one record for the local mode, with their group labels (:mod:`.local_fit`)."""
    time_s, u, alpha, dz, xdot, valid, y_dev = _record_arrays(
        em_model, record, source, to_n, window, degree, local_fit.segment_threshold)
    groups = local_fit.local_groups(time_s, u, spans, source)
    keep = valid & (groups >= 0)
    s = em_model.structure
    x = np.column_stack([to_n(v, c) for v, c in zip(s.states, _columns(record, s.states,
                                                                        source).T)])
    y = (np.column_stack([to_n(v, c) for v, c in
                          zip(s.output_only, _columns(record, s.output_only, source).T)])
         if s.output_only else np.zeros((len(time_s), 0)))
    z = np.column_stack([x, u])
    return alpha[keep], z[keep], xdot[keep], y[keep], groups[keep]


def _dynamic_rows(em_model, record, source, to_n, window, degree, settle_correction=True):
    time_s, u, alpha, dz, xdot, valid, y_dev = _record_arrays(em_model, record, source, to_n,
                                                              window, degree)
    info = {"plateaus": 0, "corrected": 0}
    if settle_correction:
        info = settle_correct(time_s, u, xdot, valid, dz, y_dev)
    return alpha[valid], dz[valid], xdot[valid], y_dev[valid], info


def settle_correct(time_s, inputs, xdot, valid, dz, y_dev):
    """Plateau-end correction (module docstring), in place on *dz* and *y_dev*.

    Parameters
    ----------
    time_s : numpy.ndarray
        ``(N,)`` sample times [s].
    inputs : numpy.ndarray
        ``(N, m)`` inputs (plateaus as :func:`.derivatives.segment_starts` cuts them).
    xdot : numpy.ndarray
        ``(N, n)`` derivative estimates (NaN where not valid).
    valid : numpy.ndarray
        ``(N,)`` rows with a derivative.
    dz, y_dev : numpy.ndarray
        ``(N, n)`` free deviations and ``(N, r')`` output deviations, corrected in place.

    Returns
    -------
    dict
        ``{"plateaus": number of plateaus, "corrected": number corrected}``.
    """
    starts = derivatives.segment_starts(inputs)
    ends = np.append(starts[1:], len(inputs))
    corrected = 0
    for s0, s1 in zip(starts, ends):
        # the tail: samples of the plateau within SETTLE_TAIL_S of its last one; a plateau
        # shorter than twice that has no settled part to speak of
        if time_s[s1 - 1] - time_s[s0] < 2 * SETTLE_TAIL_S:
            continue
        tail = np.arange(s0, s1)[time_s[s0:s1] >= time_s[s1 - 1] - SETTLE_TAIL_S]
        if len(tail) < 2 or not np.all(valid[tail]):
            continue
        rate = np.max(np.abs(np.mean(xdot[tail], axis=0)))
        peak = np.max(np.abs(xdot[s0:s1][valid[s0:s1]]))
        if rate > max(SETTLE_REL * peak, SETTLE_ABS):
            continue
        dz[s0:s1] -= np.mean(dz[tail], axis=0)
        y_dev[s0:s1] -= np.mean(y_dev[tail], axis=0)
        corrected += 1
    return {"plateaus": int(len(starts)), "corrected": corrected}


def _named(structure, kg, kh):
    g_names, h_names = structure.dynamic_names_grid()
    out = {}
    for names, coefs in ((g_names, kg), (h_names, kh)):
        for i, row in enumerate(names):
            for j, entry in enumerate(row):
                for t, name in enumerate(entry):
                    out[name] = float(coefs[i, j, t])
    return out


def _validate(model, record):
    """Metrics of the model simulated on a record's inputs, normalised units."""
    from ..data.table import Table
    table = Table(time=np.asarray(record["time"], dtype=float))
    for name in model.inputs:
        table[name] = np.asarray(record[name], dtype=float)
    try:
        sim = model.simulate(table)
    except EmeCosimError as exc:  # a failed self-check is reported, not fatal
        LOG.warning("validation simulation failed: %s", exc)
        return {"error": str(exc)}
    return metrics.compare_responses(record, sim, model.outputs, inputs=model.inputs,
                                     scaling=model.scaling)
