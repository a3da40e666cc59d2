"""Step 1: least-squares fit of the equilibrium manifold polynomials (paper Eq. 12).

Every manifold variable ``v_e(alpha)`` is fitted independently on the same design matrix of
monomials; columns are scaled to unit norm before the SVD so the reported condition number
measures the geometry of the steady points, not the size of ``alpha^4``. Optional order
selection uses leave-one-out cross-validation (exact for linear least squares through the hat
matrix, ``e_loo = e / (1 - h_ii)``), summed over the fitted variables.
"""

import logging

import numpy as np

from ..data.summation import total
from ..errors import IdentificationError
from . import polynomial

LOG = logging.getLogger(__name__)

#: Relative singular value below which the design is rank deficient.
RANK_TOL = 1e-12
#: Condition number (scaled design) above which a warning is logged.
COND_WARN = 1e8


def design(alpha, order):
    """Monomial design matrix ``(N, K)`` of *alpha* ``(N, m)``.

    Parameters
    ----------
    alpha : array_like
        ``(N, m)`` scheduling variables of the steady points (normalised).
    order : int
        Total degree of the polynomial.
    """
    alpha = np.asarray(alpha, dtype=float)
    return polynomial.monomials(alpha, polynomial.exponents(alpha.shape[1], order))


def _checked_design(alpha, order, alpha_names):
    alpha = np.asarray(alpha, dtype=float)
    n_points, m = alpha.shape
    k = polynomial.n_terms(m, order)
    if n_points < k:
        raise IdentificationError(
            f"steady data have {n_points} point(s); a total-degree-{order} polynomial in "
            f"{m} scheduling variable(s) has {k} coefficients, so at least {k} distinct "
            f"steady points are needed (lower --em-order or add steady points)")
    for j, name in enumerate(alpha_names):
        if np.ptp(alpha[:, j]) == 0:
            raise IdentificationError(f"scheduling variable {name} is constant "
                                      f"({alpha[0, j]!r}) in the steady data; the manifold "
                                      f"cannot be fitted in it")
    x = design(alpha, order)
    norms = np.linalg.norm(x, axis=0)
    sv = np.linalg.svd(x / norms, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    if sv[-1] <= RANK_TOL * sv[0]:
        raise IdentificationError(
            f"steady design matrix of order {order} is rank deficient (condition number "
            f"{cond:.3g}): the {n_points} steady points do not determine the "
            f"{k} coefficients (too few distinct alpha values?)")
    if cond > COND_WARN:
        LOG.warning("steady design matrix of order %d is ill conditioned (condition number "
                    "%.3g); manifold coefficients may be poorly determined", order, cond)
    return x, cond


def fit_manifold(alpha, values, order, alpha_names, gradients=None, gradient_weight=0.0):
    """Fit every manifold variable as a total-degree polynomial of *alpha*.

    Parameters
    ----------
    alpha : array_like
        ``(N, m)`` scheduling variables of the steady points (normalised).
    values : mapping of str to array_like
        ``variable -> (N,)`` steady values (normalised).
    order : int
        Total polynomial degree.
    alpha_names : sequence of str
        Names of the scheduling variables (for messages and names).
    gradients : GradientData, optional
        Measured gradients ``d v / d alpha`` (a Hermite fit, :func:`hermite_system`); every
        variable of *values* must have them.
    gradient_weight : float
        Weight ``w`` of the gradient rows (a length in normalised alpha, see
        :func:`hermite_system`); 0 (or no *gradients*) fits the values alone.

    Returns
    -------
    coefficients : dict
        ``variable -> {coefficient name -> value}`` (paper naming).
    report : dict
        ``{"order", "n_points", "condition_number", "variables": {variable: {"rmse",
        "error_min", "error_max", "max_abs"}}}``, errors = fit - data (as the paper's
        "absolute error" panels).
    """
    x, cond = _checked_design(alpha, order, alpha_names)
    m = np.asarray(alpha).shape[1]
    if gradients is not None:
        gradient_weight = checked_gradient_weight(gradient_weight)
        missing = [v for v in values if v not in gradients.values]
        if missing:
            raise IdentificationError(f"no gradients of {missing} in the gradient data (it "
                                      f"has {sorted(gradients.values)}); expected every "
                                      f"manifold variable")
    hermite = gradients is not None and gradient_weight > 0
    if hermite:
        xg = gradient_design(gradients.alpha, order)
    coefficients, per_var = {}, {}
    for var, y in values.items():
        y = np.asarray(y, dtype=float)
        if hermite:
            a, b = hermite_system(x, y, xg, gradients.values[var].ravel(), gradient_weight)
            coef = _lstsq_scaled(a, b)
        else:
            coef, *_ = np.linalg.lstsq(x, y, rcond=None)
        err = x @ coef - y
        names = polynomial.coefficient_names(var, m, order)
        coefficients[var] = dict(zip(names, coef.tolist()))
        per_var[var] = {"rmse": float(np.sqrt(np.mean(err ** 2))),
                        "error_min": float(err.min()), "error_max": float(err.max()),
                        "max_abs": float(np.max(np.abs(err)))}
        if gradients is not None and var in gradients.values:
            g_err = (gradient_design(gradients.alpha, order) @ coef
                     - np.asarray(gradients.values[var], dtype=float).ravel())
            per_var[var]["gradient_rmse"] = float(np.sqrt(np.mean(g_err ** 2)))
    report = {"order": order, "n_points": int(x.shape[0]), "condition_number": cond,
              "variables": per_var}
    if gradients is not None:
        report["gradient_weight"] = float(gradient_weight)
        report["gradient_points"] = int(len(gradients.alpha))
    return coefficients, report


def checked_gradient_weight(weight):
    """*weight* as a float when it is a finite number >= 0 (the one rule of the
    gradient weight: :func:`fit_manifold`, :func:`.identify.identify`, ``identify
    --gradient-weight``).

    Raises
    ------
    IdentificationError
        Naming the value and the expectation.
    """
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not (
            np.isfinite(weight) and weight >= 0):
        raise IdentificationError(f"gradient_weight is {weight!r}; expected 'auto' or a "
                                  f"finite number >= 0")
    return float(weight)


class GradientData:
    """Measured gradients of the manifold variables at some points (a Hermite fit's data).

    Parameters
    ----------
    alpha : array_like
        ``(B, m)`` points (normalised scheduling variables).
    values : mapping of str to array_like
        ``variable -> (B, m)``: ``d v / d alpha_j`` at each point (normalised units).
    """

    def __init__(self, alpha, values):
        self.alpha = np.atleast_2d(np.asarray(alpha, dtype=float))
        self.values = {k: np.asarray(v, dtype=float).reshape(self.alpha.shape)
                       for k, v in values.items()}

    def subset(self, keep):
        """The gradients at the points *keep* (a boolean mask or indices)."""
        return GradientData(self.alpha[keep], {k: v[keep] for k, v in self.values.items()})


def gradient_design(alpha, order):
    """Rows ``d monomial / d alpha_j`` ``(B m, K)``: point-major, then component j.

    Parameters
    ----------
    alpha : array_like
        ``(B, m)`` points (normalised).
    order : int
        Total degree of the polynomial.
    """
    alpha = np.atleast_2d(np.asarray(alpha, dtype=float))
    exps = polynomial.exponents(alpha.shape[1], order)
    grads = polynomial.monomial_gradients(alpha, exps)              # (B, m, K)
    return grads.reshape(-1, len(exps))


def hermite_system(x, y, xg, g, weight):
    """Stacked least-squares system of a value-and-gradient (Hermite) fit.

    Minimises ``mean(value residual^2) + weight^2 mean(gradient residual^2)``: each data kind
    is averaged over its own rows, so *weight* does not depend on how many points of each
    there are, and it is a length in normalised alpha: a slope error ``e`` costs as much as
    a value error ``weight e`` (a slope that is wrong by ``e`` moves the value by ``weight
    e`` over a distance ``weight``).

    Parameters
    ----------
    x, y : numpy.ndarray
        ``(N, K)`` value design (:func:`design`) and ``(N,)`` values.
    xg, g : numpy.ndarray
        ``(B m, K)`` gradient design (:func:`gradient_design`) and ``(B m,)`` gradients.
    weight : float
        The gradient weight (> 0).

    Returns
    -------
    tuple of numpy.ndarray
        ``(N + B m, K)`` matrix and ``(N + B m,)`` right-hand side.
    """
    sv, sg = 1.0 / np.sqrt(len(y)), weight / np.sqrt(len(g))
    return np.vstack([sv * x, sg * xg]), np.concatenate([sv * y, sg * g])


def _lstsq_scaled(a, b):
    """Least squares with unit-norm columns (the gradient rows of the constant are zero)."""
    norms = np.linalg.norm(a, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    coef, *_ = np.linalg.lstsq(a / norms, b, rcond=None)
    return coef / norms


def loo_rmse(alpha, values, order, alpha_names):
    """Leave-one-out RMSE of every variable at one order (``{variable: rmse}``).

    Parameters
    ----------
    alpha : array_like
        ``(N, m)`` scheduling variables of the steady points (normalised).
    values : mapping of str to array_like
        ``variable -> (N,)`` steady values (normalised).
    order : int
        Total degree of the polynomials.
    alpha_names : sequence of str
        Names of the scheduling variables (for messages).
    """
    x, _ = _checked_design(alpha, order, alpha_names)
    q, _ = np.linalg.qr(x / np.linalg.norm(x, axis=0))
    leverage = np.sum(q ** 2, axis=1)
    if np.any(leverage > 1 - 1e-10):
        return {var: float("inf") for var in values}
    out = {}
    for var, y in values.items():
        y = np.asarray(y, dtype=float)
        resid = y - q @ (q.T @ y)
        out[var] = float(np.sqrt(np.mean((resid / (1 - leverage)) ** 2)))
    return out


#: Parsimony of :func:`select_order`: the lowest order within this fraction of the best
#: total leave-one-out RMSE wins (exact polynomial data tie at round-off for every order at
#: or above the true one).
CV_TOLERANCE = 0.05


def select_order(alpha, values, alpha_names, orders=range(1, 8)):
    """Lowest order whose total leave-one-out RMSE is within :data:`CV_TOLERANCE` of the best.

    Orders that the steady data cannot support (too few points, rank deficiency) are skipped.

    Parameters
    ----------
    alpha : array_like
        ``(N, m)`` scheduling variables of the steady points (normalised).
    values : mapping of str to array_like
        ``variable -> (N,)`` steady values (normalised).
    alpha_names : sequence of str
        Names of the scheduling variables (for messages).
    orders : iterable of int, optional
        Orders to try, ascending.

    Returns
    -------
    best : int
    table : dict
        ``{order: {variable: loo_rmse}}`` of every order tried.

    Raises
    ------
    IdentificationError
        If no order can be fitted.
    """
    table = {}
    for order in orders:
        try:
            table[order] = loo_rmse(alpha, values, order, alpha_names)
        except IdentificationError as exc:
            LOG.info("order %d skipped in cross-validation: %s", order, exc)
    if not table:
        raise IdentificationError(f"no manifold order among {list(orders)} can be fitted to "
                                  f"the steady data")
    totals = {o: total(v.values()) for o, v in table.items()}
    best_total = min(totals.values())
    best = min(o for o, t in totals.items() if t <= best_total * (1 + CV_TOLERANCE) + 1e-12)
    return best, table


def hermite_cv(alpha, values, gradients, order, weight, alpha_names):
    """Held-out errors of a Hermite fit: leave-one-out values, leave-one-point-out gradients.

    Exact for linear least squares through the hat matrix ``H`` of the stacked weighted
    system (:func:`hermite_system`): a value row's held-out residual is ``e_i / (1 - H_ii)``;
    a gradient point's *m* rows are held out together, ``(I - H_pp)^-1 e_p`` (the other
    rows keep their weights, the means of :func:`hermite_system` over all rows). With *weight*
    0 the gradients are not fitted, so the value fit's own gradient error is already a
    held-out one.

    Parameters
    ----------
    alpha : array_like
        ``(N, m)`` steady points (normalised).
    values : mapping of str to array_like
        ``variable -> (N,)`` steady values.
    gradients : GradientData
        Gradients of every variable of *values*.
    order : int
        Total degree.
    weight : float
        Gradient weight (>= 0).
    alpha_names : sequence of str
        Names of the scheduling variables (for messages).

    Returns
    -------
    dict
        ``variable -> {"value": held-out value RMSE, "gradient": held-out gradient RMSE}``
        (``inf`` where a held-out point is not determined by the others).
    """
    x, _ = _checked_design(alpha, order, alpha_names)
    xg = gradient_design(gradients.alpha, order)
    n, m = len(x), gradients.alpha.shape[1]
    a, _ = hermite_system(x, np.zeros(n), xg, np.zeros(len(xg)), weight)
    if weight == 0:
        a = a[:n]
    q, _ = np.linalg.qr(a / np.maximum(np.linalg.norm(a, axis=0), 1e-300))
    lev = np.sum(q[:n] ** 2, axis=1)
    out = {}
    for var, y in values.items():
        y = np.asarray(y, dtype=float)
        gv = gradients.values[var].ravel()
        _, b = hermite_system(x, y, xg, gv, weight)
        b = b if weight > 0 else b[:n]
        r = b - q @ (q.T @ b)
        if np.any(lev > 1 - 1e-10):
            out[var] = {"value": float("inf"), "gradient": float("inf")}
            continue
        v_loo = r[:n] / (1 - lev) * np.sqrt(n)
        if weight == 0:
            coef = _lstsq_scaled(x, y)
            g_loo = xg @ coef - gv
        else:
            sg = weight / np.sqrt(len(gv))
            g_loo = np.empty(len(gv))
            for p in range(len(gradients.alpha)):
                rows = n + np.arange(p * m, (p + 1) * m)
                h = q[rows] @ q[rows].T
                g_loo[rows - n] = np.linalg.solve(np.eye(m) - h, r[rows]) / sg
        out[var] = {"value": float(np.sqrt(np.mean(v_loo ** 2))),
                    "gradient": float(np.sqrt(np.mean(g_loo ** 2)))}
    return out


#: Gradient weights :func:`select_hermite` tries (lengths in normalised alpha; 0: values only).
GRADIENT_WEIGHTS = (0.0, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0)
#: Manifold orders :func:`select_hermite` tries.
HERMITE_ORDERS = (4, 5, 6, 7, 8)


def select_hermite(alpha, values, gradients, alpha_names, orders=HERMITE_ORDERS,
                   weights=GRADIENT_WEIGHTS):
    """Order and gradient weight of a Hermite fit by held-out errors (:func:`hermite_cv`).

    Each candidate's held-out value error (leave-one-out over the steady points) and held-out
    gradient error (leave-one-gradient-point-out), both summed over the variables, are taken
    relative to the smallest of each over all candidates, and the candidate with the
    smallest sum of the two ratios wins: a scale-free compromise (a value and a slope have
    no common unit) that neither kind of data can dominate. Only the data enter, not the
    engine's own linear models.

    Parameters
    ----------
    alpha : array_like
        ``(N, m)`` steady points (normalised).
    values : mapping of str to array_like
        ``variable -> (N,)`` steady values.
    gradients : GradientData
        Gradients of every variable of *values*.
    alpha_names : sequence of str
        Names of the scheduling variables (for messages).
    orders : iterable of int, optional
        Orders to try (:data:`HERMITE_ORDERS`).
    weights : iterable of float, optional
        Gradient weights to try (:data:`GRADIENT_WEIGHTS`).

    Returns
    -------
    order : int
    weight : float
    table : list of dict
        ``{"order", "weight", "value", "gradient", "score"}`` of every candidate fitted.

    Raises
    ------
    IdentificationError
        If no candidate can be fitted.
    """
    table = []
    for order in orders:
        try:
            _checked_design(alpha, order, alpha_names)
        except IdentificationError as exc:
            LOG.info("order %d skipped in the Hermite selection: %s", order, exc)
            continue
        for weight in weights:
            cv = hermite_cv(alpha, values, gradients, order, weight, alpha_names)
            table.append({"order": int(order), "weight": float(weight),
                          "value": total(c["value"] for c in cv.values()),
                          "gradient": total(c["gradient"] for c in cv.values())})
    table = [row for row in table if np.isfinite(row["value"] + row["gradient"])]
    if not table:
        raise IdentificationError(f"no manifold order among {list(orders)} can be fitted to "
                                  f"the steady data and gradients")
    best_v = max(min(row["value"] for row in table), 1e-300)
    best_g = max(min(row["gradient"] for row in table), 1e-300)
    for row in table:
        row["score"] = row["value"] / best_v + row["gradient"] / best_g
    best = min(table, key=lambda row: (row["score"], row["order"], row["weight"]))
    return best["order"], best["weight"], table
