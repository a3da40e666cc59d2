"""Total-degree multivariate polynomials of the equilibrium manifold (paper Eq. 12).

A manifold component ``v_e(alpha) = sum_{|e| <= order} k_{v,e} prod_t alpha_t^{e_t}`` is held
as an exponent table (one multi-index per row) and a coefficient vector. The exponent order is
lexicographic, so for two scheduling variables it is the paper's table order
``k_00, k_01, ..., k_04, k_10, ..., k_40``.

Coefficient names follow the paper (Table 1): one letter per engine variable
(:data:`PAPER_LETTERS`) followed by the exponents, ``k_l00``, ``k_f13``; any other variable
uses its own name and an underscore, ``k_T_t4_12``. Exponents of 10 or more are joined with
underscores so names stay unambiguous.

Runtime module: numpy and the standard library only (vendored into FMUs).
"""

import numpy as np

#: Largest manifold order accepted (``--em-order``; model files should use it too): the paper
#: uses 4, order 10 already has 66 terms in two variables, and an order of 1e5 exhausts memory.
MAX_ORDER = 10

#: Letters of the paper's Table 1 (and Eq. 13/16 for the dynamic matrices).
PAPER_LETTERS = {"n_HC": "h", "n_LC": "l", "W_f": "f", "A_n": "a", "EPR": "p"}


def exponents(n_vars, order):
    """Multi-indices of total degree <= *order* in lexicographic order.

    Parameters
    ----------
    n_vars : int
        Number of scheduling variables m (>= 1).
    order : int
        Total polynomial degree (>= 0).

    Returns
    -------
    numpy.ndarray
        Integer array of shape ``(K, n_vars)``; ``K = C(order + n_vars, n_vars)``.
    """
    if n_vars < 1 or order < 0:
        raise ValueError(f"exponents: n_vars={n_vars}, order={order}; expected n_vars >= 1 "
                         f"and order >= 0")
    # built degree by degree (not by filtering the (order + 1)^m product, which for 32
    # inputs at order 1 would visit 4e9 tuples); same lexicographic order
    rows = [()]
    for _ in range(n_vars):
        rows = [r + (e,) for r in rows for e in range(order - sum(r) + 1)]
    return np.array(rows, dtype=int).reshape(-1, n_vars)


#: Largest total degree of the dynamic coefficients G(alpha), H(alpha) (``--dynamic-degree``).
MAX_DYNAMIC_DEGREE = 3


def dynamic_exponents(n_vars, degree):
    """Multi-indices of the dynamic basis of total degree <= *degree* (1..3).

    The paper's affine terms come first in the paper's order, ``alpha_1 .. alpha_m, 1``
    (Eq. 13/16: ``k_a21 alpha_1 + k_a22 alpha_2 + k_a23``), then the terms of degree 2 and
    more in :func:`exponents` order; so a degree-1 basis is exactly the paper's.

    Parameters
    ----------
    n_vars : int
        Number of scheduling variables m (>= 1).
    degree : int
        Total degree (>= 1).

    Returns
    -------
    numpy.ndarray
        Integer array ``(T, n_vars)``.
    """
    if n_vars < 1 or degree < 1:
        raise ValueError(f"dynamic_exponents: n_vars={n_vars}, degree={degree}; expected "
                         f"n_vars >= 1 and degree >= 1")
    affine = [tuple(int(k == t) for k in range(n_vars)) for t in range(n_vars)]
    affine.append((0,) * n_vars)
    higher = [tuple(int(v) for v in e) for e in exponents(n_vars, degree) if sum(e) >= 2]
    return np.array(affine + higher, dtype=int).reshape(-1, n_vars)


def n_terms(n_vars, order):
    """Number of coefficients of a total-degree polynomial (``C(order + m, m)``).

    Parameters
    ----------
    n_vars : int
        Number of variables m.
    order : int
        Total degree.
    """
    return len(exponents(n_vars, order))


def coefficient_prefix(variable):
    """Name prefix of *variable*'s manifold coefficients: ``k_l`` or ``k_T_t4_``."""
    letter = PAPER_LETTERS.get(variable)
    return f"k_{letter}" if letter else f"k_{variable}_"


def coefficient_names(variable, n_vars, order):
    """Names of *variable*'s manifold coefficients, in :func:`exponents` order.

    Parameters
    ----------
    variable : str
        The variable the polynomial belongs to (its letter: ``n_LC -> l``).
    n_vars : int
        Number of scheduling variables m.
    order : int
        Total degree.

    Examples
    --------
    >>> coefficient_names("n_LC", 2, 1)
    ['k_l00', 'k_l01', 'k_l10']
    """
    prefix = coefficient_prefix(variable)
    names = []
    for e in exponents(n_vars, order):
        sep = "_" if any(v >= 10 for v in e) else ""
        names.append(prefix + sep.join(str(int(v)) for v in e))
    return names


def monomials(alpha, exps):
    """Monomials ``prod_t alpha_t^{e_t}`` for every exponent row.

    Parameters
    ----------
    alpha : array_like
        Shape ``(m,)`` or ``(N, m)``.
    exps : numpy.ndarray
        Exponent table ``(K, m)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(K,)`` or ``(N, K)``.
    """
    alpha = np.asarray(alpha, dtype=float)
    powers = _power_table(alpha, int(exps.max(initial=0)))
    m = exps.shape[1]
    # powers[..., t, p] = alpha_t^p; pick the needed power of each variable and multiply
    out = powers[..., 0, exps[:, 0]]
    for t in range(1, m):
        out = out * powers[..., t, exps[:, t]]
    return out


def monomial_gradients(alpha, exps):
    """Derivatives of every monomial with respect to every scheduling variable.

    Parameters
    ----------
    alpha : array_like
        Shape ``(m,)`` or ``(N, m)``.
    exps : numpy.ndarray
        Exponent table ``(K, m)``.

    Returns
    -------
    numpy.ndarray
        Shape ``(m, K)`` or ``(N, m, K)``: ``[..., s, k] = d monomial_k / d alpha_s``.
    """
    alpha = np.asarray(alpha, dtype=float)
    powers = _power_table(alpha, int(exps.max(initial=0)))
    m = exps.shape[1]
    grads = []
    for s in range(m):
        # d/d alpha_s of alpha_s^e = e alpha_s^(e-1); the e = 0 term is zero (index clipped)
        factor = exps[:, s] * powers[..., s, np.maximum(exps[:, s] - 1, 0)]
        for t in range(m):
            if t != s:
                factor = factor * powers[..., t, exps[:, t]]
        grads.append(factor)
    return np.stack(grads, axis=-2)


def _power_table(alpha, max_power):
    """``[..., t, p] = alpha_t ** p`` for p = 0..max_power (repeated products, exact 0**0=1)."""
    shape = alpha.shape + (max_power + 1,)
    table = np.empty(shape)
    table[..., 0] = 1.0
    for p in range(1, max_power + 1):
        table[..., p] = table[..., p - 1] * alpha
    return table
