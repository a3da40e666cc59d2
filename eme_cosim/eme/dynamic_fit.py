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
with ``max Re eig A(alpha) <= -margin`` at every point of a dense grid of the domain.
"""

import logging

import numpy as np

from ..errors import IdentificationError

LOG = logging.getLogger(__name__)

#: Relative singular value below which the regressors are rank deficient.
RANK_TOL = 1e-10
#: Condition number (column-scaled regressors) above which a warning is logged.
COND_WARN = 1e6


def regressors(alpha, dz, structure=None):
    """Regressor matrix ``(N, n_free T)``: column ``j T + t`` is ``phi_t dz_j``.

    ``phi`` is *structure*'s dynamic basis (``T`` terms; the paper's ``[alpha, 1]`` when
    *structure* is None or of degree 1).

    Parameters
    ----------
    alpha : numpy.ndarray
        ``(N, m)`` scheduling variables of the rows (normalised).
    dz : numpy.ndarray
        ``(N, n_free)`` deviations of the free variables from the manifold.
    structure : Structure, optional
        Gives the dynamic basis; ``None`` for the paper's affine ``[alpha, 1]``.
    """
    alpha = np.asarray(alpha, dtype=float)
    phi = (structure.dynamic_basis(alpha) if structure is not None
           else np.column_stack([alpha, np.ones(len(alpha))]))
    return (np.asarray(dz, dtype=float)[:, :, None] * phi[:, None, :]).reshape(len(alpha), -1)


def column_labels(structure):
    """Human-readable label of every regressor column (``dn_LC*n_HC``, ``dW_f*1``,
    ``dW_f*n_HC^2*A_n``)."""
    terms = []
    for e in structure.dyn_exps:
        parts = [a if v == 1 else f"{a}^{v}" for a, v in zip(structure.alpha, e) if v]
        terms.append("*".join(parts) or "1")
    return [f"d{v}*{t}" for v in structure.free_vars for t in terms]


#: What a rank-deficient fit of the paper's method advises (the data are staircase paths).
PAPER_ADVICE = ("use a path that moves the scheduling variables independently (e.g. path1 and "
                "path2 together, or pathnew)")


def _check_rank(phi, structure, advice=PAPER_ADVICE):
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
            f"{advice}")
    if cond > COND_WARN:
        LOG.warning("dynamic regressors are ill conditioned (condition number %.3g); "
                    "dynamic coefficients may be poorly determined", cond)
    return cond


def fit_dynamics(structure, alpha, dz, xdot, y_dev, advice=PAPER_ADVICE):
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
    advice : str
        What a rank-deficiency error tells the user to do (the local method's rows come from
        base points, not paths: :func:`.local_fit.rank_advice`).

    Returns
    -------
    kg, kh : numpy.ndarray
        ``(n, n, T)`` and ``(r', n, T)`` coefficients (T terms of the dynamic basis).
    report : dict
        ``{"n_rows", "condition_number", "state_rmse": [...], "output_rmse": [...]}``
        (residual RMS of each equation, normalised units [1/s] and [-]).
    """
    phi = regressors(alpha, dz, structure)
    rhs = np.column_stack([np.asarray(xdot, dtype=float), np.asarray(y_dev, dtype=float)])
    if phi.shape[0] < phi.shape[1]:
        raise IdentificationError(f"dynamic data have {phi.shape[0]} usable row(s); the "
                                  f"{phi.shape[1]} regressors need at least as many")
    cond = _check_rank(phi, structure, advice)
    n, terms = structure.n, structure.n_dyn_terms
    nf = len(structure.free_pos)
    sol, *_ = np.linalg.lstsq(phi, rhs, rcond=None)
    resid = phi @ sol - rhs
    rms = np.sqrt(np.mean(resid ** 2, axis=0))
    kg = sol[:, :n].T.reshape(n, nf, terms)
    kh = sol[:, n:].T.reshape(rhs.shape[1] - n, nf, terms)
    report = {"n_rows": int(phi.shape[0]), "condition_number": cond,
              "state_rmse": rms[:n].tolist(), "output_rmse": rms[n:].tolist()}
    return kg, kh, report


def _a_stack(structure, kg, phi_g, zfree_g):
    """Completed A at every grid point ``(G, n, n)`` from the state-row coefficients *kg*
    (Eq. 6 as in :func:`.completion.complete`; *zfree_g* = ``d z_free,e / d alpha``)."""
    g = np.einsum("ijt,gt->gij", kg, phi_g)                         # (G, n, n_free)
    ab = np.zeros((len(phi_g), structure.n, structure.n + structure.m))
    ab[:, :, list(structure.free_pos)] = g
    ab[:, :, list(structure.alpha_pos)] = -g @ zfree_g
    return ab[:, :, :structure.n]


def _stability_margins(a_g, margin):
    """Constraint values (>= 0 when every eigenvalue has real part <= -margin).

    Two states: the smooth Hurwitz conditions of ``A + margin I`` (trace < 0, det > 0);
    otherwise ``-margin - max Re eig`` (non-smooth, but SLSQP copes for small n).
    """
    n = a_g.shape[1]
    shifted = a_g + margin * np.eye(n)
    if n == 2:
        trace = shifted[:, 0, 0] + shifted[:, 1, 1]
        det = shifted[:, 0, 0] * shifted[:, 1, 1] - shifted[:, 0, 1] * shifted[:, 1, 0]
        return np.concatenate([-trace, det])
    return -np.max(np.linalg.eigvals(shifted).real, axis=1)


def enforce_stability(structure, kg, alpha, dz, xdot, grid_alpha, grid_em_grad, margin=0.05):
    """Constrained re-fit of the state rows so that A(alpha) is Hurwitz on a grid.

    Minimises the same residual sum of squares as :func:`fit_dynamics` subject to
    ``max Re eig A(alpha_g) <= -margin`` at every grid point (SLSQP, vector constraint; for
    two states the equivalent smooth conditions trace(A + margin I) < 0, det(A + margin I) > 0).

    Parameters
    ----------
    structure : Structure
    kg : numpy.ndarray
        Unconstrained state-row coefficients ``(n, n, T)`` (start point).
    alpha, dz, xdot : array_like
        The regression data of :func:`fit_dynamics`.
    grid_alpha : array_like
        ``(G, m)`` dense grid of the scheduling domain.
    grid_em_grad : sequence of numpy.ndarray
        ``d z_free,e / d alpha`` at each grid point (``(n, m)`` each).
    margin : float
        Required stability margin: ``max Re eig <= -margin`` [1/s].

    Returns
    -------
    kg : numpy.ndarray
        Constrained coefficients.
    info : dict
        ``{"grid_points", "violations_before", "cost_increase", "iterations"}``
        (``cost_increase``: relative increase of the residual sum of squares).

    Raises
    ------
    IdentificationError
        If the constrained problem has no solution the optimiser can find.
    """
    from scipy.optimize import minimize

    phi = regressors(alpha, dz, structure)
    xdot = np.asarray(xdot, dtype=float)
    shape = kg.shape
    gram = phi.T @ phi
    scale = float(np.trace(gram)) or 1.0
    cross = phi.T @ xdot                                  # (p, n)
    total = float(np.sum(xdot ** 2))
    grid_alpha = np.asarray(grid_alpha, dtype=float)
    phi_g = structure.dynamic_basis(grid_alpha)
    zfree_g = np.asarray(grid_em_grad, dtype=float)

    def cost(k_flat):
        k = k_flat.reshape(shape[0], -1)                  # (n, p)
        return float(np.sum(k @ gram * k) - 2 * np.sum(k * cross.T)) / scale

    def grad(k_flat):
        k = k_flat.reshape(shape[0], -1)
        return (2 * (k @ gram) - 2 * cross.T).ravel() / scale

    def margins(k_flat):
        return _stability_margins(_a_stack(structure, k_flat.reshape(shape), phi_g, zfree_g),
                                  margin)

    k0 = kg.ravel().copy()
    before = int(np.sum(margins(k0) < 0))
    if before == 0:
        return kg, {"grid_points": len(grid_alpha), "violations_before": 0,
                    "cost_increase": 0.0, "iterations": 0}
    res = minimize(cost, k0, jac=grad, method="SLSQP",
                   constraints=[{"type": "ineq", "fun": margins}],
                   options={"maxiter": 500, "ftol": 1e-14})
    if np.min(margins(res.x)) < -1e-9:
        raise IdentificationError(
            f"enforce_stability: no fit with max Re eig(A) <= -{margin} 1/s on the "
            f"{len(grid_alpha)}-point grid ({res.message}); the data may not support a stable "
            f"affine A(alpha) with this scheduling choice")
    sse0 = cost(k0) * scale + total
    sse1 = cost(res.x) * scale + total
    if sse1 > 2 * sse0:
        LOG.warning("enforce_stability: the stable fit has %.3g times the residual of the "
                    "unconstrained one; the data do not support a stable affine A(alpha) "
                    "with this scheduling choice", sse1 / sse0)
    return res.x.reshape(shape), {"grid_points": len(grid_alpha), "violations_before": before,
                                  "cost_increase": float(sse1 / sse0 - 1.0),
                                  "iterations": int(res.nit)}
