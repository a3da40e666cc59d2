"""Two-step identification of an EME model from steady and dynamic tables (paper Section 3).

1. Manifold: every variable not in alpha is a total-degree polynomial of alpha, fitted to the
   steady points (:mod:`.manifold_fit`).
2. Dynamics: state derivatives are estimated within input plateaus (:mod:`.derivatives`),
   deviations are taken from the fitted manifold, and the affine coefficients are fitted by
   linear least squares (:mod:`.dynamic_fit`), optionally constrained to stability.

Everything is fitted in normalised units: ``scaling="minmax"`` takes each variable's range
from the steady data (stored in the model), ``"none"`` uses the data as given.
"""

import logging

import numpy as np

from ..data.scaling import Normalisation
from ..errors import EmeCosimError, IdentificationError
from . import derivatives, dynamic_fit, manifold_fit, metrics, stability
from .model import EMEModel
from .model_file import size_problems
from .structure import Structure

LOG = logging.getLogger(__name__)

DEFAULT_STATES = ("n_HC", "n_LC")
DEFAULT_INPUTS = ("W_f", "A_n")
DEFAULT_OUTPUTS = ("EPR",)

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
    if kind == "none":
        return None
    if kind != "minmax":
        raise IdentificationError(f"scaling is {kind!r}; expected 'minmax' or 'none'")
    return Normalisation.from_data(steady, names)


def identify(steady, dynamic, alpha, states=DEFAULT_STATES, inputs=DEFAULT_INPUTS,
             outputs=DEFAULT_OUTPUTS, em_order=4, scaling="minmax", enforce_stability=False,
             cv_order=False, units=None, provenance=None, name="eme",
             derivative_window=derivatives.DEFAULT_WINDOW,
             derivative_degree=derivatives.DEFAULT_DEGREE, validate=True):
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
    scaling : {"minmax", "none"}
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
    structure = Structure(states, inputs, all_outputs, alpha)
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
    domain = {a: [float(alpha_steady[:, k].min()), float(alpha_steady[:, k].max())]
              for k, a in enumerate(structure.alpha)}

    # a model with the fitted manifold and zero dynamics evaluates the deviations
    zero_dyn = dict.fromkeys(structure.dynamic_names(), 0.0)
    em_model = EMEModel(states, inputs, all_outputs, alpha, em_order, em_coef, zero_dyn,
                        domain, units=units, scaling=norm)
    rows = [_dynamic_rows(em_model, rec, f"dynamic data {i + 1}", to_n, derivative_window,
                          derivative_degree) for i, rec in enumerate(dynamic)]
    a_all, dz_all, xd_all, yd_all = (np.vstack([r[k] for r in rows]) for k in range(4))
    kg, kh, dyn_report = dynamic_fit.fit_dynamics(structure, a_all, dz_all, xd_all, yd_all)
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
                     provenance=provenance, name=name)
    report = {"manifold": em_report, "dynamics": dyn_report,
              "stability": stability.stability_report(model)}
    if validate:
        report["validation"] = [_validate(model, rec) for rec in dynamic]
    model.fit = report
    return model


def _dynamic_rows(em_model, record, source, to_n, window, degree):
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
    xdot, valid = derivatives.plateau_derivatives(time_s, x, u, window=window, degree=degree)
    z = np.column_stack([x, u])
    alpha = z[:, list(s.alpha_pos)]
    from .polynomial import monomials
    em = monomials(alpha, em_model._exps) @ em_model._P.T
    nf = len(s.free_pos)
    dz = z[:, list(s.free_pos)] - em[:, :nf]
    y_dev = y - em[:, nf:]
    return alpha[valid], dz[valid], xdot[valid], y_dev[valid]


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
