"""Stability and sanity of an EME model: eigenvalues of the completed A(alpha) over its domain.

The paper (Figures 17-18) checks the 100 steady points; a model can still be unstable between
them, so :func:`survey` also sweeps a dense grid over the scheduling domain and finds the
worst (largest) real part and where it occurs. Two users share that one survey:

- identification's report (:func:`stability_report`, in ``model.fit["stability"]``; an
  unstable model gets a loud ``logging.warning``);
- the check every runtime use of a model makes first (:func:`usability`, through
  :meth:`.model.EMEModel.check_usable`: simulate, linearize, export). A model file is data
  from anyone: a flipped sign or a ``1e308`` coefficient must not give garbage. Refused
  always: a non-finite ``A, B, C, D`` or manifold value on the domain. Refused unless the
  caller allows it (``--allow-unstable``; then a loud warning): an eigenvalue with a
  non-negative real part, or (scaled models) a manifold value far outside the steady data's
  range (:data:`MANIFOLD_BAND`).

The survey also gives the fastest eigenvalue, from which :func:`stable_step` derives the
default RK4 step, and the manifold range of every state and output, from which
:func:`divergence_bands` derives when a simulation has diverged.

The dense grid covers the convex hull of the steady points in alpha when they are known (with
states in alpha the steady points do not fill their bounding box, and the corners outside
the hull are operating points the engine never reaches, where the polynomials are pure
extrapolation), else the bounding-box domain. The survey is vectorised (one batched
completion and eigenvalue call), a few milliseconds for a 41 x 41 grid.
"""

import logging

import numpy as np

LOG = logging.getLogger(__name__)

#: Points per scheduling variable of the dense grid (41 x 41 for two).
DENSE_POINTS = 41


#: Most points of a survey grid: the 41 x 41 grid of two scheduling variables. More variables
#: get fewer points per axis (11 for three, 6 for four, ...), since ``points^m`` would need
#: terabytes for the 32 inputs a model file may have.
MAX_SURVEY_POINTS = DENSE_POINTS ** 2

#: Fewest points per axis of a regular survey grid; below it the survey draws
#: :data:`MAX_SURVEY_POINTS` seeded uniform points over the box instead (plus its centre).
MIN_AXIS_POINTS = 3


def dense_grid(domain, alpha_names, points=DENSE_POINTS):
    """Grid over the domain: regular, ``(points^m, m)``, up to :data:`MAX_SURVEY_POINTS`.

    Parameters
    ----------
    domain : dict
        ``name -> (low, high)`` of every scheduling variable.
    alpha_names : sequence of str
        The scheduling variables (m of them), in the order of the columns.
    points : int
        Points per axis asked for; lowered to ``floor(MAX_SURVEY_POINTS^(1/m))`` when
        ``points^m`` would exceed :data:`MAX_SURVEY_POINTS`. Where even
        :data:`MIN_AXIS_POINTS` per axis would, the grid is :data:`MAX_SURVEY_POINTS`
        uniform points drawn with a fixed seed (the same on every call) and the box centre.
    """
    m = len(alpha_names)
    if points ** m > MAX_SURVEY_POINTS:
        points = int(MAX_SURVEY_POINTS ** (1.0 / m) + 1e-9)
    if points < MIN_AXIS_POINTS:
        low = np.array([domain[a][0] for a in alpha_names], dtype=float)
        high = np.array([domain[a][1] for a in alpha_names], dtype=float)
        unit = np.random.default_rng(0).random((MAX_SURVEY_POINTS - 1, m))
        return np.vstack([(low + high) / 2, low + unit * (high - low)])
    axes = [np.linspace(*domain[a], points) for a in alpha_names]
    mesh = np.meshgrid(*axes, indexing="ij")
    return np.column_stack([g.ravel() for g in mesh])


def survey_grid(domain, alpha_names, steady_alpha=None, points=DENSE_POINTS):
    """:func:`dense_grid` restricted to the convex hull of *steady_alpha* (if given).

    Two scheduling variables (every model of this project) use :func:`inside_hull_2d`
    (numpy: no scipy import on the path of every simulate), more use scipy's Delaunay
    triangulation; both count a point within 1e-9 (span-normalised) of the hull as inside.
    A degenerate steady set (fewer than m + 2 points, collinear) keeps the box.

    Parameters
    ----------
    domain : dict
        ``name -> (low, high)`` of every scheduling variable.
    alpha_names : sequence of str
        The scheduling variables (m of them), in the order of the columns.
    steady_alpha : array_like, optional
        ``(K, m)`` scheduling points of the steady data; the grid keeps the points inside
        their convex hull.
    points : int, optional
        Points per axis (see :func:`dense_grid`).
    """
    grid = dense_grid(domain, alpha_names, points)
    steady_alpha = None if steady_alpha is None else np.asarray(steady_alpha, dtype=float)
    if steady_alpha is None or len(steady_alpha) <= len(alpha_names) + 1:
        return grid
    if len(alpha_names) == 1:   # the hull of points on a line is their interval (qhull needs 2-D)
        low, high = steady_alpha.min(), steady_alpha.max()
        return grid[(grid[:, 0] >= low - 1e-9) & (grid[:, 0] <= high + 1e-9)]
    spans = np.array([domain[a][1] - domain[a][0] for a in alpha_names])
    if len(alpha_names) == 2:
        inside = inside_hull_2d(steady_alpha / spans, grid / spans, tol=HULL_TOL)
        return grid if inside is None else grid[inside]
    if len(alpha_names) > MAX_DELAUNAY_DIM:
        return grid[_inside_hull_lp(steady_alpha / spans, grid / spans)]
    from scipy.spatial import Delaunay, QhullError
    try:
        hull = Delaunay(steady_alpha / spans)
    except QhullError:          # degenerate steady set (e.g. collinear): keep the box
        return grid
    inside = hull.find_simplex(grid / spans, tol=HULL_TOL) >= 0
    return grid[inside]


#: Distance within which a grid point counts as inside the steady hull (normalised).
HULL_TOL = 1e-9

#: Most scheduling variables triangulated with qhull; a Delaunay triangulation grows
#: exponentially with the dimension, so more variables test hull membership by linear
#: programming, one small LP per grid point.
MAX_DELAUNAY_DIM = 5


def _inside_hull_lp(points, queries):
    """Whether each query is a convex combination of *points* (within :data:`HULL_TOL`).

    Parameters
    ----------
    points : numpy.ndarray
        ``(k, m)`` hull points (normalised).
    queries : numpy.ndarray
        ``(q, m)`` points to test (normalised).
    """
    from scipy.optimize import linprog
    k = len(points)
    a_eq = np.vstack([points.T, np.ones((1, k))])
    inside = np.zeros(len(queries), dtype=bool)
    for i, q in enumerate(queries):
        # feasibility of lambda >= 0, sum lambda = 1, points^T lambda = q, with slack HULL_TOL
        res = linprog(np.zeros(k), A_ub=np.vstack([a_eq[:-1], -a_eq[:-1]]),
                      b_ub=np.concatenate([q + HULL_TOL, -(q - HULL_TOL)]),
                      A_eq=a_eq[-1:], b_eq=[1.0], bounds=(0, None), method="highs")
        inside[i] = res.status == 0
    return inside


def inside_hull_2d(points, queries, tol=HULL_TOL):
    """Which *queries* lie in the convex hull of *points* (two dimensions).

    Parameters
    ----------
    points : numpy.ndarray
        ``(N, 2)`` points spanning the hull.
    queries : numpy.ndarray
        ``(M, 2)`` points to classify.
    tol : float
        A query at most this far outside an edge counts as inside.

    Returns
    -------
    numpy.ndarray of bool or None
        ``(M,)``; None when the hull is degenerate (fewer than three non-collinear points).
    """
    pts = np.unique(np.asarray(points, dtype=float), axis=0)     # sorted by x, then y
    if len(pts) < 3:
        return None

    def chain(seq):
        # Andrew's monotone chain: keep only counter-clockwise turns
        out = []
        for p in seq:
            while len(out) >= 2 and _cross(out[-2], out[-1], p) <= 0:
                out.pop()
            out.append(p)
        return out[:-1]

    hull = np.array(chain(pts) + chain(pts[::-1]))
    if len(hull) < 3:
        return None
    start, end = hull, np.roll(hull, -1, axis=0)
    edge = end - start
    length = np.hypot(edge[:, 0], edge[:, 1])
    rel = np.asarray(queries, dtype=float)[:, None, :] - start[None, :, :]
    cross = edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0]
    return np.all(cross >= -tol * length[None, :], axis=1)


def _cross(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


#: Default RK4 step bound: ``h <= RK4_STEP_FACTOR / max |lambda|``. RK4's region of absolute
#: stability contains the left half-disc ``|h lambda| <= 2.6`` (2.785 on the real axis, 2.83
#: on the imaginary one), so 1 keeps a factor 2.6 to it for eigenvalues between grid points
#: or just outside the domain, and the local error per step is below ``|h lambda|^5 / 120``,
#: under 1 % of the deviation.
RK4_STEP_FACTOR = 1.0

#: Sanity band of the manifold values of a scaled model (normalised): the steady data span
#: [0, 1]; a fitted polynomial stays within a few percent of that inside the steady hull, so
#: a value a whole span outside means the coefficients are not an identified model's.
MANIFOLD_BAND = 1.0

#: A simulated state or output beyond its reference range (:func:`divergence_bands`) widened
#: by this many spans of that range has diverged (the simulation is refused, not written).
DIVERGENCE_SPANS = 1.0


def max_real_parts(model, alphas):
    """Largest real part of the eigenvalues of A at each point ``(N,)`` [1/s]
    (``inf`` where A is not finite).

    Parameters
    ----------
    model : EMEModel
        The model.
    alphas : array_like
        ``(N, m)`` scheduling points (normalised).
    """
    return _eigen(model.linearize_many(np.atleast_2d(alphas))[0])[1]


def _eigen(a):
    """Eigenvalues ``(N, n)`` (NaN rows where A is not finite) and the largest real part per
    point (``inf`` there)."""
    finite = np.all(np.isfinite(a), axis=(-2, -1))
    eig = np.full(a.shape[:-1], np.nan, dtype=complex)
    if np.any(finite):
        eig[finite] = np.linalg.eigvals(a[finite])
    worst = np.full(len(a), np.inf)
    worst[finite] = np.max(eig[finite].real, axis=-1)
    return eig, worst


class Survey:
    """Eigenvalues and manifold values of a model over its steady points and dense grid.

    Parameters
    ----------
    model : EMEModel
    points : int
        Dense grid points per scheduling variable.

    Attributes
    ----------
    dense : numpy.ndarray
        ``(N, m)`` dense grid points (inside the steady hull).
    alphas : numpy.ndarray
        The dense points followed by the model's steady points.
    eigenvalues : numpy.ndarray
        ``(len(alphas), n)`` complex, NaN where A is not finite.
    worst_real : numpy.ndarray
        Largest real part at each point (``inf`` where A is not finite).
    finite : numpy.ndarray of bool
        Where ``A, B, C, D`` and every manifold value are finite.
    manifold : numpy.ndarray
        ``(len(alphas), len(em_vars))`` manifold values (normalised).
    """

    def __init__(self, model, points=DENSE_POINTS):
        self.model = model
        self.dense = survey_grid(model.domain, model.alpha, model.steady_alpha, points)
        self.alphas = np.vstack([self.dense, model.steady_alpha]).reshape(-1, len(model.alpha))
        with np.errstate(all="ignore"):      # overflow is what the checks below report
            mats = model.linearize_many(self.alphas)
            self.eigenvalues, self.worst_real = _eigen(mats[0])
            self.manifold = model.equilibria(self.alphas)
        self.finite = (np.all(np.isfinite(self.manifold), axis=1)
                       & np.all([np.all(np.isfinite(m), axis=(-2, -1)) for m in mats], axis=0))

    @property
    def worst(self):
        """Index of the point with the largest real part."""
        return int(np.argmax(self.worst_real))

    def fastest(self):
        """Largest eigenvalue magnitude over the finite points [1/s] (0 if none)."""
        mags = np.abs(self.eigenvalues[self.finite])
        return float(np.max(mags)) if mags.size else 0.0

    def alpha_text(self, k):
        """``name=value, ...`` of point *k*.

        Parameters
        ----------
        k : int
            Index into :attr:`alphas`.
        """
        return ", ".join(f"{a}={v:.4g}" for a, v in zip(self.model.alpha, self.alphas[k]))

    def eigenvalue_text(self, k):
        """The eigenvalue with the largest real part at point *k*, as ``re+imj``.

        Parameters
        ----------
        k : int
            Index into :attr:`alphas`.
        """
        e = self.eigenvalues[k][int(np.argmax(self.eigenvalues[k].real))]
        return f"{e.real:.4g}{e.imag:+.4g}j"


def survey(model, points=DENSE_POINTS):
    """:class:`Survey` of *model* (see the module docstring).

    Parameters
    ----------
    model : EMEModel
    points : int
        Dense grid points per scheduling variable.
    """
    return Survey(model, points)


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
    found = survey(model, points) if points != DENSE_POINTS else model.survey()
    n_dense = len(found.dense)
    dense_real = found.worst_real[:n_dense]
    worst = int(np.argmax(dense_real))
    report = {"dense_points": n_dense, "dense_worst_real": float(dense_real[worst]),
              "dense_worst_alpha": found.dense[worst].tolist(),
              "steady_points": int(len(model.steady_alpha)), "steady_worst_real": None}
    if len(model.steady_alpha):
        report["steady_worst_real"] = float(np.max(found.worst_real[n_dense:]))
    worst_all = max(report["dense_worst_real"], report["steady_worst_real"]
                    if report["steady_worst_real"] is not None else -np.inf)
    report["stable"] = bool(worst_all < 0)
    if warn and not report["stable"]:
        LOG.warning("UNSTABLE EME MODEL %s: A(alpha) has an eigenvalue with real part %.4g "
                    "at alpha = %s (dense grid); simulations may diverge. Identify with "
                    "--enforce-stability or from a richer path.", model.name,
                    worst_all, dict(zip(model.alpha, found.dense[worst].round(4).tolist())))
    return report


def usability(model, found=None):
    """What is wrong with using *model* at all (fatal) and what only an explicit permission
    allows (unstable, manifold out of band), from its :class:`Survey`.

    Parameters
    ----------
    model : EMEModel
    found : Survey, optional
        Default ``model.survey()``.

    Returns
    -------
    tuple of list of str
        ``(fatal, unsafe)`` messages (empty when the model is fine).
    """
    found = model.survey() if found is None else found
    fatal, unsafe = [], []
    n_points = len(found.alphas)
    if not np.all(found.finite):
        k = int(np.flatnonzero(~found.finite)[0])
        fatal.append(f"model {model.name}: A, B, C, D or the manifold is not finite at "
                     f"alpha = ({found.alpha_text(k)}), {int(np.sum(~found.finite))} of "
                     f"{n_points} points of the domain grid: the coefficients overflow")
        return fatal, unsafe
    k = found.worst
    if found.worst_real[k] >= 0:
        unsafe.append(f"model {model.name} is unstable on its domain: A(alpha) has the "
                      f"eigenvalue {found.eigenvalue_text(k)} 1/s at alpha = "
                      f"({found.alpha_text(k)}) (worst of {n_points} points of the domain "
                      f"grid; expected every real part < 0)")
    if model.scaling is not None:
        low, high = -MANIFOLD_BAND, 1.0 + MANIFOLD_BAND
        excess = np.maximum(low - found.manifold, found.manifold - high)
        point, var = np.unravel_index(int(np.argmax(excess)), excess.shape)
        if excess[point, var] > 0:
            name = model.structure.em_vars[var]
            unsafe.append(f"model {model.name}: manifold value {name}_e = "
                          f"{found.manifold[point, var]:.4g} (normalised) at alpha = "
                          f"({found.alpha_text(point)}) is outside [{low:g}, {high:g}], the "
                          f"steady data's range widened by {MANIFOLD_BAND:g} span: the "
                          f"coefficients are not those of an identified model")
    return fatal, unsafe


def stable_step(found, default_s):
    """Default RK4 step [s]: *default_s*, or less for a model with fast eigenvalues.

    Parameters
    ----------
    found : Survey
    default_s : float
        The step used when the model is slow enough (the FMUs' default ``dt_max``).

    Returns
    -------
    float
        ``min(default_s, RK4_STEP_FACTOR / max |lambda|)``.
    """
    fastest = found.fastest()
    return default_s if fastest <= 0 else min(default_s, RK4_STEP_FACTOR / fastest)


def divergence_bands(model, found):
    """Range beyond which a simulated state or output has diverged (normalised).

    Parameters
    ----------
    model : EMEModel
    found : Survey

    Returns
    -------
    tuple of numpy.ndarray
        ``(low, high)`` of every variable of ``model.states + model.outputs``: its reference
        range widened by :data:`DIVERGENCE_SPANS` of that range on each side. The reference
        range is the steady data's, ``[0, 1]``, for a scaled model (whatever its
        coefficients say), else the variable's range on the manifold over the survey points
        (a scheduling state: its domain).
    """
    s = model.structure
    lows, highs = [], []
    for name in tuple(model.states) + tuple(model.outputs):
        if model.scaling is not None:
            low, high = 0.0, 1.0
        elif name in s.alpha:
            low, high = model.domain[name]
        else:
            column = found.manifold[:, s.em_vars.index(name)]
            low, high = float(np.min(column)), float(np.max(column))
        span = max(high - low, 1e-6 * max(1.0, abs(low), abs(high)))
        lows.append(low - DIVERGENCE_SPANS * span)
        highs.append(high + DIVERGENCE_SPANS * span)
    return np.array(lows), np.array(highs)
