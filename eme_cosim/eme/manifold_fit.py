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


def fit_manifold(alpha, values, order, alpha_names):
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
    coefficients, per_var = {}, {}
    for var, y in values.items():
        y = np.asarray(y, dtype=float)
        coef, *_ = np.linalg.lstsq(x, y, rcond=None)
        err = x @ coef - y
        names = polynomial.coefficient_names(var, m, order)
        coefficients[var] = dict(zip(names, coef.tolist()))
        per_var[var] = {"rmse": float(np.sqrt(np.mean(err ** 2))),
                        "error_min": float(err.min()), "error_max": float(err.max()),
                        "max_abs": float(np.max(np.abs(err)))}
    return coefficients, {"order": order, "n_points": int(x.shape[0]),
                          "condition_number": cond, "variables": per_var}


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
