"""Stability of an EME model: eigenvalues of the completed A(alpha) over its domain.

The paper (Figures 17-18) checks the 100 steady points; a model can still be unstable between
them, so :func:`stability_report` also sweeps a dense grid over the whole scheduling domain and
reports the worst (largest) real part and where it occurs. An unstable model gets a loud
``logging.warning``.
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
        "dense_worst_alpha", "dense_points"}`` (real parts in 1/s, normalised model).
    """
    dense = dense_grid(model.domain, model.alpha, points)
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
