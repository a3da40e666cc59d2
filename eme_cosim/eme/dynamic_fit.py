"""Step 2: linear least squares for the affine dynamic coefficients (paper Eq. 13/16).

With the free deviations ``dz`` (n per sample, see :mod:`.structure`) and ``phi = [alpha, 1]``,
each state row ``i`` is ``x'_i = sum_j sum_t k_{ijt} phi_t dz_j``: linear in the coefficients
with regressors ``phi_t dz_j`` shared by every row, so all rows are one least-squares problem
with several right-hand sides; the outputs that are not states are
``y - y_e(alpha) = sum_j sum_t h_{rjt} phi_t dz_j`` on the same regressors.

Regressor columns are scaled to unit norm before the SVD, so the condition number reflects
excitation, not units. A rank-deficient regressor matrix (a path that does not excite some
combination, e.g. one diagonal alone) raises :class:`IdentificationError` naming the
coefficients of the unexcited direction; a merely ill-conditioned one logs a warning.

``enforce_stability`` re-solves the state rows as a constrained least-squares problem (SLSQP)
with ``max Re eig A(alpha) <= -margin`` at grid points, adding the worst violating points of a
dense grid until none is left (iterative constraint addition).
"""

import logging

import numpy as np

from ..errors import IdentificationError

LOG = logging.getLogger(__name__)

#: Relative singular value below which the regressors are rank deficient.
RANK_TOL = 1e-10
#: Condition number (column-scaled regressors) above which a warning is logged.
COND_WARN = 1e6


def regressors(alpha, dz):
    """Regressor matrix ``(N, n_free (m + 1))``: column ``j (m + 1) + t`` is ``phi_t dz_j``."""
    alpha = np.asarray(alpha, dtype=float)
    phi = np.column_stack([alpha, np.ones(len(alpha))])
    return (np.asarray(dz, dtype=float)[:, :, None] * phi[:, None, :]).reshape(len(alpha), -1)


def column_labels(structure):
    """Human-readable label of every regressor column (``dn_LC*n_HC``, ``dW_f*1``)."""
    terms = list(structure.alpha) + ["1"]
    return [f"d{v}*{t}" for v in structure.free_vars for t in terms]


def _check_rank(phi, structure):
    norms = np.linalg.norm(phi, axis=0)
    labels = column_labels(structure)
    dead = [labels[c] for c in np.flatnonzero(norms == 0)]
    if dead:
        raise IdentificationError(
            f"dynamic data never excite regressor(s) {', '.join(dead)} (identically zero); "
            f"use a path that moves every free variable away from the manifold")
    u, sv, vt = np.linalg.svd(phi / norms, full_matrices=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
    if sv[-1] <= RANK_TOL * sv[0]:
        null = vt[sv <= RANK_TOL * sv[0]]
        weight = np.max(np.abs(null), axis=0)
        cols = np.flatnonzero(weight > 0.2 * weight.max())
        g_names, _ = structure.dynamic_names_grid()
        first_row = [t for entry in g_names[0] for t in entry]
        raise IdentificationError(
            f"dynamic regressors are rank deficient (condition number {cond:.3g}, "
            f"{len(null)} unexcited direction(s)): the data do not separate "
            f"{', '.join(labels[c] for c in cols)} (coefficients "
            f"{', '.join(first_row[c] for c in cols)} and the same terms of the other rows); "
            f"use a path that moves the scheduling variables independently (e.g. path1 and "
            f"path2 together, or pathnew)")
    if cond > COND_WARN:
        LOG.warning("dynamic regressors are ill conditioned (condition number %.3g); "
                    "dynamic coefficients may be poorly determined", cond)
    return cond


def fit_dynamics(structure, alpha, dz, xdot, y_dev):
    """Least-squares fit of every identifiable entry.

    Parameters
    ----------
    structure : Structure
    alpha : array_like
        ``(N, m)`` scheduling variables of the rows used.
    dz : array_like
        ``(N, n)`` free deviations.
    xdot : array_like
        ``(N, n)`` state derivative estimates [1/s].
    y_dev : array_like
        ``(N, r')`` output deviations ``y - y_e(alpha)`` of the outputs that are not states.

    Returns
    -------
    kg, kh : numpy.ndarray
        ``(n, n, m + 1)`` and ``(r', n, m + 1)`` coefficients.
    report : dict
        ``{"n_rows", "condition_number", "state_rmse": [...], "output_rmse": [...]}``
        (residual RMS of each equation, normalised units [1/s] and [-]).
    """
    phi = regressors(alpha, dz)
    if phi.shape[0] < phi.shape[1]:
        raise IdentificationError(f"dynamic data have {phi.shape[0]} usable row(s); the "
                                  f"{phi.shape[1]} regressors need at least as many")
    cond = _check_rank(phi, structure)
    n, m = structure.n, structure.m
    nf = len(structure.free_pos)
    rhs = np.column_stack([np.asarray(xdot, dtype=float), np.asarray(y_dev, dtype=float)])
    sol, *_ = np.linalg.lstsq(phi, rhs, rcond=None)
    resid = phi @ sol - rhs
    rms = np.sqrt(np.mean(resid ** 2, axis=0))
    kg = sol[:, :n].T.reshape(n, nf, m + 1)
    kh = sol[:, n:].T.reshape(rhs.shape[1] - n, nf, m + 1)
    report = {"n_rows": int(phi.shape[0]), "condition_number": cond,
              "state_rmse": rms[:n].tolist(), "output_rmse": rms[n:].tolist()}
    return kg, kh, report


def completed_a(structure, kg, alpha, free_grad):
    """Completed ``A(alpha)`` from the state-row coefficients *kg* (Eq. 6, as
    :func:`.completion.complete`); *free_grad* is ``d z_free,e / d alpha`` ``(n, m)``."""
    g = kg @ np.append(alpha, 1.0)
    ab = np.zeros((structure.n, structure.n + structure.m))
    ab[:, list(structure.free_pos)] = g
    ab[:, list(structure.alpha_pos)] = -g @ free_grad
    return ab[:, :structure.n]


def enforce_stability(structure, kg, alpha, dz, xdot, grid_alpha, grid_em_grad, margin=0.05,
                      max_rounds=20):
    """Constrained re-fit of the state rows so that A(alpha) is Hurwitz on a grid.

    Parameters
    ----------
    structure : Structure
    kg : numpy.ndarray
        Unconstrained state-row coefficients ``(n, n, m + 1)`` (start point).
    alpha, dz, xdot : array_like
        The regression data of :func:`fit_dynamics`.
    grid_alpha : array_like
        ``(G, m)`` dense grid of the scheduling domain.
    grid_em_grad : sequence of numpy.ndarray
        ``d z_free,e / d alpha`` at each grid point (``(n, m)`` each).
    margin : float
        Required stability margin: ``max Re eig <= -margin`` [1/s].
    max_rounds : int
        Constraint-addition rounds.

    Returns
    -------
    kg : numpy.ndarray
        Constrained coefficients.
    info : dict
        ``{"rounds", "active_points", "cost_increase"}`` (relative increase of the residual
        sum of squares over the unconstrained fit).

    Raises
    ------
    IdentificationError
        If no stable fit is found.
    """
    from scipy.optimize import minimize

    phi = regressors(alpha, dz)
    xdot = np.asarray(xdot, dtype=float)
    shape = kg.shape
    gram = phi.T @ phi
    scale = float(np.trace(gram)) or 1.0
    cross = phi.T @ xdot                                  # (p, n)
    base_cost = None

    def cost(k_flat):
        k = k_flat.reshape(shape[0], -1)                  # (n, p)
        return float(np.sum(k @ gram * k) - 2 * np.sum(k * cross.T)) / scale

    def grad(k_flat):
        k = k_flat.reshape(shape[0], -1)
        return (2 * (k @ gram) - 2 * cross.T).ravel() / scale

    def worst(k_flat, idx):
        k = k_flat.reshape(shape)
        return np.array([np.max(np.linalg.eigvals(
            completed_a(structure, k, grid_alpha[g], grid_em_grad[g])).real) for g in idx])

    grid_alpha = np.asarray(grid_alpha, dtype=float)
    every = np.arange(len(grid_alpha))
    k_now = kg.ravel().copy()
    base_cost = cost(k_now)
    active = []
    for rounds in range(1, max_rounds + 1):
        real = worst(k_now, every)
        bad = np.flatnonzero(real > -margin + 1e-9)
        if bad.size == 0:
            sse0 = base_cost * scale + float(np.sum(xdot ** 2))
            sse1 = cost(k_now) * scale + float(np.sum(xdot ** 2))
            return k_now.reshape(shape), {"rounds": rounds - 1, "active_points": len(active),
                                          "cost_increase": float(sse1 / sse0 - 1.0)}
        # add the worst few violators to the active set
        for g in bad[np.argsort(real[bad])[::-1][:5]]:
            if g not in active:
                active.append(int(g))
        constraints = [{"type": "ineq",
                        "fun": (lambda k, g=g: -margin - worst(k, [g])[0])} for g in active]
        res = minimize(cost, k_now, jac=grad, method="SLSQP", constraints=constraints,
                       options={"maxiter": 300, "ftol": 1e-12})
        k_now = res.x
    raise IdentificationError(f"enforce_stability: no fit with max Re eig(A) <= -{margin} on "
                              f"the grid after {max_rounds} constraint rounds")
