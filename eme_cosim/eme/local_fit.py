"""Local-model identification (issue 9, ``identify --method local``): small steps around base
equilibria.

Data: records of small input steps (at most :data:`LOCAL_MAX_STEP` of each input's steady-data
range) around a few base equilibria, moving from one base point to the next by jumps of at
least :data:`BASE_MOVE_MIN` (the design of :func:`eme_cosim.data.paths.local_steps_path`, or a
rig's own records). A jump in between is neither local nor a base move and is refused, naming
the row and both limits.

Each record is cut into *groups*: the plateaus between two base moves, around one base
equilibrium. The plateau that follows a base move is a large-signal transient: its rows are
not used (it only brings the engine to the new base point).

Stage 1, one local model per group: ``x' = [A B] (z - z_b) + quadratic terms`` and
``y = y_b + [C D] (z - z_b) + quadratic terms`` (outputs that are not states), with the base
point ``z_b`` unknown: one intercept per group and equation, i.e. every regressor and right-
hand side is centred on its group mean (Frisch-Waugh), then ordinary least squares on
``z = [x, u]`` and the products of its deviations. The quadratic terms absorb the plant's
curvature: without them it biases the linear part by O(step size), because the state
responses to the up and down steps are not symmetric (on the engine: both eigenvalues within
5 % at 77 % / 71 % of the grid with them left out, 86 % / 83 % with them, 2 % steps). The
free columns of the local ``[A B]`` and ``[C D]`` are the EME's G and H at the base point
(differentiate ``x' = G(alpha) dz`` with respect to the free variables at fixed alpha): no
manifold polynomial enters, so its error (up to the size of the small deviations, the bias
of the paper's method that the plateau-end correction removes on settled plateaus) cannot
reach G, and no plateau has to be settled. The scheduling columns are not used: the
completion (Property 2) rebuilds them from the manifold's gradient, as for every EME model.
Stage 2: the coefficients of G(alpha), H(alpha) of the model's dynamic degree are the least-
squares fit of those local models at the groups' mean alpha (:func:`stage2_rows` turns them
into rows of :func:`.dynamic_fit.fit_dynamics`, so its rank check and
:func:`.dynamic_fit.enforce_stability` apply unchanged); then the state rows are refitted with
the completed A's eigenvalues at the base points in the objective (:func:`eigen_weighted`,
weight :data:`EIG_WEIGHT`; ``--enforce-stability`` re-solves the plain least squares, without
it).

A degree-d entry has ``C(d + m, m)`` coefficients: at least that many distinct base points
are needed (refused otherwise, naming the counts).

Runtime module: numpy only.
"""

import numpy as np

from ..data import paths
from ..errors import IdentificationError
from . import completion, derivatives

#: Largest input jump (fraction of the input's steady-data range) that is a local step.
LOCAL_MAX_STEP = 0.06
#: Smallest input jump (fraction of the range) that is a move to a new base point
#: (:data:`eme_cosim.data.paths.BASE_MOVE_MIN`: the local-steps record design checks it too).
BASE_MOVE_MIN = paths.BASE_MOVE_MIN
#: Fraction of an input's range below which a jump does not cut a plateau in local-step data
#: (the paper method's 1 % would miss steps smaller than that).
SEGMENT_FLOOR = 1e-4
#: Largest input change within a plateau (fraction of the steady-data range) taken as held:
#: held samples are equal to the bit; this only absorbs unit-conversion round-off.
HELD_TOL = 1e-9
#: Distinct base points are those whose alpha differ by more than this (normalised range).
BASE_DISTINCT = 0.5 * BASE_MOVE_MIN
#: Weight of the eigenvalue residuals against the entry residuals in stage 2
#: (:func:`eigen_weighted`). Measured on the engine (6 x 6 base points, degree 3, 181 points,
#: n_HC,A_n / W_f,A_n): weight 0 (plain least squares of the entries): both eigenvalues within
#: 5 % at 93 % / 87 % of the points, worst 9.7 % / 12.3 %; 5: 92 % / 91 %, worst 8.1 % /
#: 9.9 %, A and B medians <= 3.6 %, path RMSE <= 0.0029; 10: 95 % / 97 %, worst 7.7 % / 6.6 %,
#: but the B median reaches 6.2 % and path3 n_LC 0.0032 (the eigenvalues are bought with the
#: entries).
EIG_WEIGHT = 5.0


def local_groups(time_s, inputs, spans, source):
    """Group index of every sample (-1: not used) of one record.

    Parameters
    ----------
    time_s : numpy.ndarray
        ``(N,)`` sample times [s].
    inputs : numpy.ndarray
        ``(N, m)`` inputs in the units the fit uses.
    spans : numpy.ndarray
        ``(m,)`` each input's range in the steady data (same units).
    source : str
        Record name for messages.

    Returns
    -------
    numpy.ndarray
        ``(N,)`` int: the group of each sample, -1 for the samples of a plateau that follows
        a base move.

    Raises
    ------
    IdentificationError
        No small step at all, or a jump between the local and the base-move limits.
    """
    threshold = segment_threshold(inputs)
    starts = derivatives.segment_starts(inputs, threshold)
    ends = np.append(starts[1:], len(inputs))
    group = np.full(len(inputs), -1, dtype=int)
    current = 0
    small = 0
    for k, (s0, s1) in enumerate(zip(starts, ends)):
        _check_held(time_s, inputs, spans, threshold, s0, s1, source)
        if k > 0:
            jump = np.abs(inputs[s0] - inputs[s0 - 1]) / spans
            worst = int(np.argmax(jump))
            if np.max(jump) >= BASE_MOVE_MIN:
                current += 1
                continue                    # a large-signal transient: rows not used
            if np.max(jump) > LOCAL_MAX_STEP:
                raise IdentificationError(
                    f"{source}: row {s0 + 1} (t = {time_s[s0]:.6g} s): input {worst + 1} jumps "
                    f"by {jump[worst]:.3g} of its steady-data range; --method local takes "
                    f"steps of at most {LOCAL_MAX_STEP} (local) and treats jumps of "
                    f"{BASE_MOVE_MIN} or more as moves to a new base point; a step in between "
                    f"is too large to be local")
            small += 1
        group[s0:s1] = current
    if small == 0:
        raise IdentificationError(
            f"{source}: no small steps (input jumps of at most {LOCAL_MAX_STEP} of the steady "
            f"data's range); --method local needs small steps around base equilibria, e.g. "
            f"`eme-cosim paths local-steps`")
    return group


def _check_held(time_s, inputs, spans, threshold, s0, s1, source):
    """Refuse an input that moves inside a plateau by less than the step threshold.

    Such moves (steps below :data:`SEGMENT_FLOOR` of the record's range, ramps, input noise)
    cut no plateau, so their response would be fitted as if the input were held: a synthetic
    plant with steps of 7e-5 of the range gave coefficients 98 % off without a word.
    """
    held = inputs[s0:s1]
    moved = np.abs(held - held[0]) / spans
    if np.any(moved > HELD_TOL):
        row, col = np.unravel_index(int(np.argmax(moved)), moved.shape)
        raise IdentificationError(
            f"{source}: row {s0 + row + 1} (t = {time_s[s0 + row]:.6g} s): input {col + 1} "
            f"moves by {moved[row, col]:.3g} of its steady-data range within a plateau, less "
            f"than the step threshold ({threshold[col] / spans[col]:.3g} of that range; "
            f"steps must be at least {SEGMENT_FLOOR} of the record's range and above its "
            f"noise); --method local needs inputs held between steps")


def segment_threshold(inputs):
    """Plateau-cutting threshold of local-step data (:data:`SEGMENT_FLOOR` of the range).

    Parameters
    ----------
    inputs : numpy.ndarray
        ``(N, m)`` inputs.

    Returns
    -------
    numpy.ndarray
        ``(m,)``.
    """
    return derivatives.default_threshold(inputs, SEGMENT_FLOOR)


def base_points(alpha, groups):
    """Distinct base points (mean alpha of each group, merged within :data:`BASE_DISTINCT`).

    Parameters
    ----------
    alpha : numpy.ndarray
        ``(N, m)`` normalised scheduling variables of the used rows.
    groups : numpy.ndarray
        ``(N,)`` group of each row (>= 0).

    Returns
    -------
    numpy.ndarray
        ``(B, m)`` distinct base points.
    """
    centres = np.array([alpha[groups == g].mean(axis=0) for g in np.unique(groups)])
    distinct = []
    for c in centres:
        if all(np.max(np.abs(c - d)) > BASE_DISTINCT for d in distinct):
            distinct.append(c)
    return np.array(distinct)


def check_base_points(points, n_terms, degree):
    """Refuse too few distinct base points for the dynamic degree.

    Parameters
    ----------
    points : numpy.ndarray
        ``(B, m)`` distinct base points.
    n_terms : int
        Coefficients of one entry at this degree.
    degree : int
        The dynamic degree.

    Raises
    ------
    IdentificationError
    """
    if len(points) < n_terms:
        raise IdentificationError(
            f"local-step data have {len(points)} distinct base point(s); dynamic degree "
            f"{degree} has {n_terms} coefficients per entry and needs at least {n_terms} base "
            f"points (e.g. `eme-cosim paths local-steps --base 4` gives 16), or a lower "
            f"--dynamic-degree")


def rank_advice(structure, points, degree):
    """What a rank-deficient stage 2 (:func:`.dynamic_fit.fit_dynamics` on
    :func:`stage2_rows`) tells the user: the base points do not determine G(alpha)'s terms.

    Parameters
    ----------
    structure : Structure
    points : numpy.ndarray
        ``(B, m)`` distinct base points (normalised alpha).
    degree : int
        The dynamic degree.

    Returns
    -------
    str
        Names the scheduling variables the base points do not vary (or, when each varies,
        says they lie on too few lines for the degree) and what to add.
    """
    flat = [a for k, a in enumerate(structure.alpha)
            if np.ptp(points[:, k]) <= BASE_DISTINCT]
    where = (f"no two base points differ in {', '.join(flat)}" if flat else
             f"the {len(points)} base points do not determine a degree-{degree} polynomial "
             f"in {', '.join(structure.alpha)} (too few distinct levels of a variable, or "
             f"all on a few lines)")
    return (f"in --method local the rows are local models at base points and {where}; add "
            f"base points that vary every scheduling variable independently (e.g. `eme-cosim "
            f"paths local-steps --base 4`, a rectangle of base points), or use a lower "
            f"--dynamic-degree")


def local_models(structure, alpha, z, xdot, y_only, groups, gradients=False):
    """Stage 1: the local linear model of every group.

    Parameters
    ----------
    structure : Structure
    alpha : numpy.ndarray
        ``(N, m)`` normalised scheduling variables of the used rows.
    z : numpy.ndarray
        ``(N, n + m)`` states and inputs.
    xdot : numpy.ndarray
        ``(N, n)`` derivative estimates.
    y_only : numpy.ndarray
        ``(N, r')`` outputs that are not states.
    groups : numpy.ndarray
        ``(N,)`` group of each row.
    gradients : bool
        Also the DC gains (``identify --gradient-steps``); only then must each local A be
        regular.

    Returns
    -------
    list of dict
        ``{"alpha": mean alpha (m,), "G": (n, n_free), "H": (r', n_free), "rows": count}``,
        with *gradients* also ``"dc": (len(em_vars), m)`` DC gains (:func:`steady_gradient`).

    Raises
    ------
    IdentificationError
        A group whose rows do not excite every state and input independently; with
        *gradients*, one whose local A is singular (no DC gains; names its base point).
    """
    free = list(structure.free_pos)
    out = []
    for g in np.unique(groups):
        rows = groups == g
        reg = centre_within(z[rows], np.zeros(rows.sum()))
        rhs = centre_within(np.column_stack([xdot[rows], y_only[rows]]),
                            np.zeros(rows.sum()))
        norms = np.linalg.norm(reg, axis=0)
        sv = np.linalg.svd(reg / np.where(norms > 0, norms, 1.0), compute_uv=False)
        if np.any(norms == 0) or sv[-1] <= 1e-8 * sv[0]:
            dead = [structure.z_names[k] for k in np.flatnonzero(norms == 0)]
            mean = alpha[rows].mean(axis=0)
            raise IdentificationError(
                f"local-step data: the group around alpha = "
                f"({', '.join(f'{a}={v:.3g}' for a, v in zip(structure.alpha, mean))}) does "
                f"not move every state and input independently"
                + (f" ({', '.join(dead)} constant)" if dead else "")
                + "; step each input on its own and both together around every base point")
        # quadratic terms of the deviations absorb the plant's curvature, which otherwise
        # biases the linear part by O(step size) (the state responses are not symmetric)
        k = reg.shape[1]
        quad = np.column_stack([reg[:, a] * reg[:, b] for a in range(k) for b in range(a, k)])
        full = np.column_stack([reg, centre_within(quad, np.zeros(len(quad)))])
        sol, *_ = np.linalg.lstsq(full, rhs, rcond=None)
        jac = sol[:k].T                                       # (n + r', n + m)
        model = {"alpha": alpha[rows].mean(axis=0), "G": jac[:structure.n][:, free],
                 "H": jac[structure.n:][:, free], "rows": int(rows.sum())}
        if gradients:
            try:
                model["dc"] = steady_gradient(structure, jac)
            except np.linalg.LinAlgError:
                where = ", ".join(f"{a}={v:.3g}" for a, v in zip(structure.alpha,
                                                                model["alpha"]))
                raise IdentificationError(
                    f"gradient steps: the local model around alpha = ({where})"
                    f" has a singular state matrix (free columns "
                    f"{', '.join(structure.free_vars)}); expected a regular one, whose "
                    f"equilibrium moves with alpha (no DC gains without it)") from None
        out.append(model)
    return out


def steady_gradient(structure, jac):
    """The equilibrium manifold's gradient that a local linear model implies (its DC gains).

    At an equilibrium ``x' = 0``: ``J_free dz_free + J_alpha d alpha = 0`` (the state rows of
    *jac* split into the free and the scheduling columns), so ``dz_free / d alpha = -J_free^-1
    J_alpha``, and an output moves by ``dy / d alpha = H_alpha + H_free dz_free / d alpha``.
    With alpha = the inputs this is ``-A^-1 B`` and ``D - C A^-1 B``. These are the DC gains
    the completed B of the EME reproduces (``B = -A x_e'``) when its manifold has them.

    Parameters
    ----------
    structure : Structure
    jac : numpy.ndarray
        ``(n + r', n + m)`` local ``[A B; C D]`` in z order (states, then inputs).

    Returns
    -------
    numpy.ndarray
        ``(len(em_vars), m)``: ``d v_e / d alpha`` in :attr:`Structure.em_vars` order.
    """
    n = structure.n
    free, sched = list(structure.free_pos), list(structure.alpha_pos)
    d_free = -np.linalg.solve(jac[:n][:, free], jac[:n][:, sched])
    d_out = jac[n:][:, sched] + jac[n:][:, free] @ d_free
    return np.vstack([d_free, d_out])


def stage2_rows(structure, models):
    """Rows for :func:`.dynamic_fit.fit_dynamics` whose least squares is stage 2.

    For every local model and free variable j: ``alpha`` = the model's, ``dz`` = the unit
    vector e_j, ``x'`` = column j of its G and the output deviation column j of its H; then
    ``x' = G(alpha) dz`` on these rows is the fit of G(alpha) to the local models.

    Parameters
    ----------
    structure : Structure
    models : list of dict
        From :func:`local_models`.

    Returns
    -------
    tuple of numpy.ndarray
        ``alpha (K, m), dz (K, n_free), xdot (K, n), y_dev (K, r')``.
    """
    nf = len(structure.free_pos)
    alpha, dz, xdot, ydev = [], [], [], []
    for mdl in models:
        for j in range(nf):
            alpha.append(mdl["alpha"])
            dz.append(np.eye(nf)[j])
            xdot.append(mdl["G"][:, j])
            ydev.append(mdl["H"][:, j])
    return (np.array(alpha), np.array(dz), np.array(xdot),
            np.array(ydev).reshape(len(dz), -1))


def eigen_weighted(structure, kg, models, em_grads, weight=EIG_WEIGHT):
    """Stage 2 of the state rows with the completed A's eigenvalues in the objective.

    Plain least squares of the entries (:func:`stage2_rows`) spreads the error evenly over the
    entries, but the slow eigenvalue (a small difference of large entries) is far more
    sensitive to some combinations than to others: on the engine it leaves the slow
    eigenvalue 10-20 % off where it changes fastest (the high-W_f corner), while the local
    models themselves are within 1.8 % there. This minimises (Gauss-Newton, from the plain
    fit *kg*) the sum of squared entry residuals, each relative to its entry's largest
    |value| over the base points, plus *weight*^2 times the squared relative errors of the
    eigenvalues of the completed A at every base point (against the A completed from that
    base point's local G, both with the model's manifold gradient).

    Parameters
    ----------
    structure : Structure
    kg : numpy.ndarray
        ``(n, n_free, T)`` plain least-squares coefficients (the start).
    models : list of dict
        The local models (:func:`local_models`).
    em_grads : numpy.ndarray
        ``(B, len(em_vars), m)`` the fitted manifold's gradient at every model's alpha.
    weight : float
        Weight of the eigenvalue residuals (:data:`EIG_WEIGHT`; 0 returns *kg*).

    Returns
    -------
    numpy.ndarray
        ``(n, n_free, T)``.
    """
    if weight == 0:
        return kg
    from scipy.optimize import least_squares
    alphas = np.array([mdl["alpha"] for mdl in models])
    g_loc = np.array([mdl["G"] for mdl in models])                       # (B, n, n_free)
    phi = structure.dynamic_basis(alphas)                                # (B, T)
    no_h = np.zeros((len(models), len(structure.output_only), g_loc.shape[2]))

    def eigs(g):
        a = completion.complete(structure, g, no_h, em_grads)[0]
        lam = np.linalg.eigvals(a)
        return lam[np.arange(len(lam))[:, None], np.lexsort((lam.imag, lam.real))]

    lam_ref = eigs(g_loc)
    lam_scale = np.maximum(np.abs(lam_ref), 1e-12)
    scale = np.maximum(np.max(np.abs(g_loc), axis=0), 1e-12)

    def residuals(flat):
        g = np.einsum("ijt,bt->bij", flat.reshape(kg.shape), phi)
        d_lam = (eigs(g) - lam_ref) / lam_scale
        return np.concatenate([((g - g_loc) / scale).ravel(), weight * d_lam.real.ravel(),
                               weight * d_lam.imag.ravel()])

    # tight tolerances: the degree-3 coefficients partly cancel, so a loose stop leaves them
    # 1e-5 apart between runs on data that differ only in the last digits (CSV round trip)
    sol = least_squares(residuals, kg.ravel(), method="lm", jac="3-point", xtol=1e-14,
                        ftol=1e-14, gtol=1e-14)
    return sol.x.reshape(kg.shape)


def centre_within(values, groups):
    """*values* ``(N, k)`` minus their mean within each group (the per-group intercepts).

    Parameters
    ----------
    values : numpy.ndarray
    groups : numpy.ndarray
        ``(N,)`` group labels.

    Returns
    -------
    numpy.ndarray
    """
    values = np.asarray(values, dtype=float)
    out = values.copy()
    for g in np.unique(groups):
        rows = groups == g
        out[rows] -= values[rows].mean(axis=0)
    return out
