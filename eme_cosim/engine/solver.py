"""Newton-Raphson solver with Broyden updates for small systems of normalised residuals.

Scalar pure-Python linear algebra: the systems have 4-6 unknowns and the solver runs
every transient sub-step, where numpy's per-call overhead would dominate. The solver keeps
its inverse Jacobian between calls (warm start): a transient step usually converges in
two or three residual evaluations with a Jacobian updated by Broyden's "good" rank-one
formula on the inverse (Sherman-Morrison). A fresh finite-difference Jacobian is taken when
there is none, when a step fails to reduce the residual, or when iterations stall.

A point is returned only when ``max |r_i| < tol``; otherwise :class:`ConvergenceError`
names the inputs, the last residuals and the iteration count.
"""

import math
from typing import NamedTuple

from ..data.summation import dot
from ..errors import ConvergenceError, OutOfDomainError


class InfeasibleIterate(Exception):
    """Raised by a residual function for an iterate it cannot evaluate (e.g. negative flow)."""


class SolveResult(NamedTuple):
    """A converged solve: the unknowns, the residuals there (all below the tolerance) and the
    number of iterations (0 when the start already converged). A tuple, so
    ``x, r, it = solver.solve(...)`` also works.

    Attributes
    ----------
    x : list of float
        The unknowns at convergence.
    residuals : list of float
        The residuals there, all below the tolerance.
    iterations : int
        Iterations taken (0 when the start already converged).
    """

    x: list
    residuals: list
    iterations: int


def _mat_vec(m, v):
    return [dot(row, v) for row in m]


def invert(matrix):
    """Inverse of a small square matrix (Gauss-Jordan with partial pivoting).

    Raises
    ------
    ZeroDivisionError
        If the matrix is singular to working precision.
    """
    n = len(matrix)
    a = [list(row) + [1.0 if i == j else 0.0 for j in range(n)] for i, row in enumerate(matrix)]
    for col in range(n):
        piv = max(range(col, n), key=lambda r: abs(a[r][col]))
        if abs(a[piv][col]) < 1e-300:
            raise ZeroDivisionError("singular Jacobian")
        a[col], a[piv] = a[piv], a[col]
        p = a[col][col]
        rowc = [v / p for v in a[col]]
        a[col] = rowc
        for r in range(n):
            if r != col:
                f = a[r][col]
                if f != 0.0:
                    ar = a[r]
                    a[r] = [x - f * y for x, y in zip(ar, rowc)]
    return [row[n:] for row in a]


def _norm(r):
    return max(map(abs, r))


class BroydenNewton:
    """Newton-Broyden solver holding its warm start (last solution and inverse Jacobian).

    Parameters
    ----------
    n : int
        Number of unknowns (= residuals).
    tol : float
        Convergence threshold on ``max |r_i|`` (normalised residuals).
    max_iter : int
        Iterations allowed per solve (finite-difference Jacobians included in the count of
        residual evaluations, reported separately).
    fd_step : float
        Forward-difference step on the (normalised) unknowns.
    max_step : sequence of float, optional
        Largest change of each unknown per iteration (step is scaled down to respect it).
    names : sequence of str, optional
        Unknown names for messages.
    """

    def __init__(self, n, tol=1e-9, max_iter=60, fd_step=1e-6, max_step=None, names=None):
        self.n = n
        self.tol = tol
        self.max_iter = max_iter
        self.fd_step = fd_step
        self.max_step = list(max_step) if max_step is not None else [math.inf] * n
        self.names = list(names) if names is not None else [f"x{i}" for i in range(n)]
        self.x = None
        self.jinv = None
        self.evaluations = 0
        self.jacobians = 0

    # -- state for exact rollback ------------------------------------------------------------
    def get_state(self):
        """Copy of the warm start: ``(x, inverse Jacobian)``."""
        return (None if self.x is None else list(self.x),
                None if self.jinv is None else [list(r) for r in self.jinv])

    def set_state(self, state):
        """Restore a warm start from :meth:`get_state`."""
        x, jinv = state
        self.x = None if x is None else list(x)
        self.jinv = None if jinv is None else [list(r) for r in jinv]

    # -- solving ---------------------------------------------------------------------------
    def jacobian(self, fun, x, r):
        """Forward-difference Jacobian of *fun* at *x* (residuals *r* at *x* given).

        Parameters
        ----------
        fun : callable
            Residual function, list of float -> list of float.
        x : list of float
            Point of the Jacobian.
        r : list of float
            ``fun(x)``, already evaluated.
        """
        n = self.n
        cols = []
        for j in range(n):
            xp = list(x)
            h = self.fd_step * max(1.0, abs(x[j]))
            xp[j] += h
            rp = fun(xp)
            self.evaluations += 1
            cols.append([(a - b) / h for a, b in zip(rp, r)])
        self.jacobians += 1
        return [[cols[j][i] for j in range(n)] for i in range(n)]

    def _fresh_inverse(self, fun, x, r):
        try:
            return invert(self.jacobian(fun, x, r))
        except (InfeasibleIterate, OutOfDomainError, ZeroDivisionError, OverflowError,
                ValueError):
            return None

    def solve(self, fun, x0=None, inputs=None):
        """Solve ``fun(x) = 0`` from *x0* (default: the last solution).

        Parameters
        ----------
        fun : callable
            ``fun(list_of_float) -> list_of_float`` normalised residuals; may raise
            :class:`InfeasibleIterate` or :class:`OutOfDomainError` for a bad iterate.
        x0 : sequence of float, optional
        inputs : dict, optional
            Described in a :class:`ConvergenceError`.

        Returns
        -------
        SolveResult
            ``(x, residuals, iterations)``.

        Raises
        ------
        ConvergenceError
            If ``max |r_i| < tol`` is not reached; its ``unknowns`` hold the last iterate.
        """
        x = list(x0 if x0 is not None else self.x)
        try:
            r = fun(x)
        except (InfeasibleIterate, OutOfDomainError, OverflowError, ValueError) as exc:
            raise ConvergenceError(f"residuals cannot be evaluated at the start point "
                                   f"{dict(zip(self.names, x))} for inputs {inputs}: {exc}",
                                   inputs=inputs, residuals=[], iterations=0,
                                   unknowns=[]) from None
        self.evaluations += 1
        norm = _norm(r)
        jinv = self.jinv
        fresh = False
        it = 0
        while norm >= self.tol or not math.isfinite(norm):
            if it >= self.max_iter:
                break
            it += 1
            if jinv is None:
                jinv = self._fresh_inverse(fun, x, r)
                fresh = True
                if jinv is None:
                    break
            dx = [-v for v in _mat_vec(jinv, r)]
            scale = 1.0
            for d, lim in zip(dx, self.max_step):
                if abs(d) * scale > lim:
                    scale = lim / abs(d)
            dx = [d * scale for d in dx]
            accepted = False
            for _ in range(8):
                xn = [a + b for a, b in zip(x, dx)]
                try:
                    rn = fun(xn)
                    self.evaluations += 1
                    nn = _norm(rn)
                    ok = math.isfinite(nn)
                except (InfeasibleIterate, OutOfDomainError, OverflowError, ValueError):
                    ok, nn, rn = False, math.inf, None
                if ok and (nn < norm or (nn < 1e3 * self.tol and nn < 10.0 * norm)):
                    accepted = True
                    break
                if not fresh:
                    break
                dx = [0.5 * d for d in dx]
            if not accepted:
                if fresh:
                    # fresh Jacobian and still no progress: take the damped step anyway if it
                    # evaluated, else give up
                    if rn is None:
                        break
                    xn, rn, nn = xn, rn, nn
                else:
                    jinv = None
                    continue
            # Broyden "good" update of the inverse Jacobian
            s = [a - b for a, b in zip(xn, x)]
            y = [a - b for a, b in zip(rn, r)]
            jy = _mat_vec(jinv, y)
            stj = [dot(s, col) for col in zip(*jinv)]
            denom = dot(stj, y)
            if denom != 0.0 and math.isfinite(denom):
                u = [(a - b) / denom for a, b in zip(s, jy)]
                jinv = [[jk + ui * sk for jk, sk in zip(row, stj)]
                        for row, ui in zip(jinv, u)]
            x, r, norm = xn, rn, nn
            fresh = False
        if norm < self.tol:
            self.x = x
            self.jinv = jinv
            return SolveResult(x, r, it)
        self.jinv = None
        err = ConvergenceError(
            f"Newton-Broyden did not converge for inputs {inputs}: max |residual| "
            f"{norm:.3g} >= {self.tol:g} after {it} iterations; residuals "
            f"{['%.3g' % v for v in (r or [])]} for unknowns {dict(zip(self.names, x))}",
            inputs=inputs, residuals=r, iterations=it, unknowns=x)
        raise err
