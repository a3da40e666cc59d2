"""Linearization completion from Property 2 (paper Eq. 6), for any choice of alpha.

Write ``z = [x, u]`` and ``Z = dz_e/dalpha`` (``(n + m) x m``). Eq. 6 reads
``[A B] Z = 0`` and ``[C D] Z = dy_e/dalpha``. The rows of ``Z`` of the scheduling
variables are the identity (``d alpha_k / d alpha_l = delta_kl``, Eq. 18), the other rows are
the analytic gradients of the manifold polynomials. Splitting the columns of ``[A B]`` into the
identified ones ``G`` (free variables) and the missing ones (scheduling variables) gives the
completion in closed form::

    [A B][:, alpha] = -G Z_free
    [C D][:, alpha] = dy_e/dalpha - H Z_free

which is Eq. 19 for alpha = (n_HC, A_n) and Eq. 20 for alpha = (W_f, A_n) with their index
typos corrected (e.g. ``c11 = dEPR_e/dn_HC - c12 dn_LCe/dn_HC - d11 dW_fe/dn_HC``; the printed
Eq. 19 uses ``d/dA_n`` in that line). It is also exactly the Jacobian of the EME model
(Eq. 9 with ``alpha = h(x, u)``) at the equilibrium, which the tests check by finite
differences.

Runtime module: numpy only (vendored into FMUs).
"""

import numpy as np


def complete(structure, g, h, em_grad):
    """Full ``A, B, C, D`` at one scheduling point, or at many at once.

    Parameters
    ----------
    structure : Structure
        Roles of the model.
    g : numpy.ndarray
        Identified columns of ``[A B]`` at alpha, ``(n, n)`` (one column per free variable).
    h : numpy.ndarray
        Identified columns of ``[C D]`` for the outputs that are not states, ``(r', n)``.
    em_grad : numpy.ndarray
        ``d v_e / d alpha`` for every variable of ``structure.em_vars``, ``(n + r', m)``.

    Every array may have the same leading batch dimensions (``(N, n, n)`` etc.: the
    stability survey completes a whole grid at once); the results then have them too.

    Returns
    -------
    tuple of numpy.ndarray
        ``A (n, n), B (n, m), C (r, n), D (r, m)`` with rows of ``C``/``D`` in
        ``structure.outputs`` order.
    """
    s = structure
    n, m = s.n, s.m
    n_free = len(s.free_pos)
    batch = np.shape(g)[:-2]
    z_free = em_grad[..., :n_free, :]          # d z_free,e / d alpha
    dy = em_grad[..., n_free:, :]              # d y_e / d alpha, outputs that are not states
    ab = np.zeros(batch + (n, n + m))
    ab[..., list(s.free_pos)] = g
    ab[..., list(s.alpha_pos)] = -g @ z_free
    cd_only = np.zeros(batch + (len(s.output_only), n + m))
    cd_only[..., list(s.free_pos)] = h
    cd_only[..., list(s.alpha_pos)] = dy - h @ z_free
    cd = np.zeros(batch + (len(s.outputs), n + m))
    for row, name in enumerate(s.outputs):
        if name in s.states:
            # an output that is a state is the state itself (Eq. 11/15): unit row, no D
            cd[..., row, s.states.index(name)] = 1.0
        else:
            cd[..., row, :] = cd_only[..., s.output_only.index(name), :]
    return ab[..., :n], ab[..., n:], cd[..., :n], cd[..., n:]


def equation6_residual(structure, A, B, C, D, em_grad):
    """Residuals of Eq. 6, ``[A B] Z`` and ``[C D] Z - dy_e/dalpha``, for the tests.

    Parameters
    ----------
    structure : Structure
        Roles of the model.
    A, B, C, D : numpy.ndarray
        The completed matrices at one scheduling point.
    em_grad : numpy.ndarray
        ``d v_e / d alpha`` for every variable of ``structure.em_vars``, ``(n + r', m)``.

    Returns
    -------
    tuple of numpy.ndarray
        ``(n, m)`` and ``(r, m)``.
    """
    s = structure
    m = s.m
    grads = dict(zip(s.em_vars, em_grad))
    rows = []
    for v in s.z_names:
        if v in s.alpha:
            rows.append(np.eye(m)[s.alpha.index(v)])
        else:
            rows.append(grads[v])
    z = np.array(rows)
    dy = []
    for name in s.outputs:
        dy.append(z[s.states.index(name)] if name in s.states else grads[name])
    return np.hstack([A, B]) @ z, np.hstack([C, D]) @ z - np.array(dy)
