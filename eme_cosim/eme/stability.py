"""Stability of an EME model: eigenvalues of the completed A(alpha) over its domain.

The paper (Figures 17-18) checks the 100 steady points; a model can still be unstable between
them, so :func:`stability_report` also sweeps a dense grid over the scheduling domain and
reports the worst (largest) real part and where it occurs. An unstable model gets a loud
``logging.warning``.

The dense grid covers the convex hull of the steady points in alpha when they are known (with
states in alpha the steady points do not fill their bounding box, and the corners outside
the hull are operating points the engine never reaches, where the polynomials are pure
extrapolation), else the bounding-box domain.
"""

import logging

import numpy as np

LOG = logging.getLogger(__name__)

#: Points per scheduling variable of the dense grid (41 x 41 for two).
DENSE_POINTS = 41


def dense_grid(domain, alpha_names, points=DENSE_POINTS):
    """Regular grid over the domain, ``(points^m, m)``."""
    axes = [np.linspace(*domain[a], points) for a in alpha_names]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([g.ravel() for g in mesh])


def survey_grid(domain, alpha_names, steady_alpha=None, points=DENSE_POINTS):
    """:func:`dense_grid` restricted to the convex hull of *steady_alpha* (if given)."""
    grid = dense_grid(domain, alpha_names, points)
    steady_alpha = None if steady_alpha is None else np.asarray(steady_alpha, dtype=float)
    if (steady_alpha is None or len(alpha_names) < 2
            or len(steady_alpha) <= len(alpha_names) + 1):
        return grid             # one scheduling variable: the hull is the domain interval
    from scipy.spatial import Delaunay, QhullError
    spans = np.array([domain[a][1] - domain[a][0] for a in alpha_names])
    try:
        hull = Delaunay(steady_alpha / spans)
    except QhullError:          # degenerate steady set (e.g. collinear): keep the box
        return grid
    inside = hull.find_simplex(grid / spans, tol=1e-9) >= 0
    return grid[inside]


def max_real_parts(model, alphas):
    """Largest real part of the eigenvalues of A at each point ``(N,)`` [1/s]."""
    return np.array([np.max(model.linearize(a).eigenvalues.real) for a in np.atleast_2d(alphas)])


def stability_report(model, points=DENSE_POINTS, warn=True):
    """Eigenvalue survey over the steady grid and a dense grid of the domain.

    Parameters
    ----------
    model : EMEModel
    points : int
        Dense grid points per scheduling variable.
    warn : bool
        Log a warning when some eigenvalue has a non-negative real part.

    Returns
    -------
    dict
        ``{"stable", "steady_worst_real", "steady_points", "dense_worst_real",
        "dense_worst_alpha", "dense_points"}`` (real parts in 1/s, normalised model;
        ``dense_points`` counts the grid points inside the steady hull).
    """
    dense = survey_grid(model.domain, model.alpha, model.steady_alpha, points)
    dense_real = max_real_parts(model, dense)
    worst = int(np.argmax(dense_real))
    report = {"dense_points": int(len(dense)), "dense_worst_real": float(dense_real[worst]),
              "dense_worst_alpha": dense[worst].tolist(),
              "steady_points": int(len(model.steady_alpha)), "steady_worst_real": None}
    if len(model.steady_alpha):
        report["steady_worst_real"] = float(np.max(max_real_parts(model, model.steady_alpha)))
    worst_all = max(report["dense_worst_real"], report["steady_worst_real"]
                    if report["steady_worst_real"] is not None else -np.inf)
    report["stable"] = bool(worst_all < 0)
    if warn and not report["stable"]:
        LOG.warning("UNSTABLE EME MODEL %s: A(alpha) has an eigenvalue with real part %.4g "
                    "at alpha = %s (dense grid); simulations may diverge. Identify with "
                    "--enforce-stability or from a richer path.", model.name,
                    worst_all, dict(zip(model.alpha, dense[worst].round(4).tolist())))
    return report
