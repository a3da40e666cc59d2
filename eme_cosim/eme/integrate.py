"""Fixed-step RK4 integration of an EME model along an input path.

Two exact-equivalent implementations of the same classical RK4 scheme:

- :func:`rk4_path`: the general case, one RK4 step at a time on plain Python floats
  (:class:`Kernel`; for n, m of a few, interpreted float arithmetic beats numpy's per-call
  overhead by about three times).
- :func:`linear_rk4_path`: when every scheduling variable is an input (e.g. alpha = W_f, A_n),
  alpha, the manifold point ``x_e`` and ``A(alpha)`` are fixed over each held input row, and
  the model is linear in x there: ``x' = A_k (x - x_e,k)``. RK4 applied to a linear system
  is exactly the map ``x_e + P(hA)(x - x_e)`` with ``P(M) = I + M + M^2/2 + M^3/6 + M^4/24``,
  so the matrices are computed for all rows at once with numpy and only a small affine
  recurrence remains in the loop. The result equals step-by-step RK4 to round-off (tested).

Runtime module: numpy, the standard library and ``data.summation`` (sums left to right).
"""

import numpy as np

from ..data.summation import dot
from . import polynomial


def rk4_path(kernel, x0, u, dt, n_sub):
    """States at every row by RK4 sub-steps, inputs held over each interval.

    Parameters
    ----------
    kernel : Kernel
    x0 : array_like
        States at the first row (normalised).
    u : numpy.ndarray
        ``(N, m)`` inputs (normalised), row k held on ``[t_k, t_k+1)``.
    dt : numpy.ndarray
        ``(N - 1,)`` row intervals [s].
    n_sub : numpy.ndarray
        ``(N - 1,)`` RK4 sub-steps per interval.

    Returns
    -------
    numpy.ndarray
        ``(N, n)`` states at the rows.
    """
    rk4 = kernel.rk4
    x = [float(v) for v in x0]
    u_rows = u.tolist()
    out = [x]
    for uk, h_row, steps in zip(u_rows, dt.tolist(), n_sub.tolist()):
        h = h_row / steps
        for _ in range(steps):
            x = rk4(x, uk, h)
        out.append(x)
    return np.array(out, dtype=float).reshape(len(u), -1)


def one_state_rk4_path(model, x0, u, dt, n_sub):
    """:func:`rk4_path` for two states and two inputs with one state in alpha (the paper's
    alpha = n_HC, A_n), same result.

    Over a held input row the input part of every monomial is fixed, so each manifold
    polynomial collapses to a univariate polynomial in the scheduling state (evaluated by
    Horner's rule) and each affine entry to ``slope * a + offset``; these row constants are
    computed for all rows at once with numpy, leaving a short float loop per RK4 stage.

    Parameters
    ----------
    model : EMEModel
        The model (its structure must fit this special case).
    x0 : array_like
        States at the first row (normalised).
    u : numpy.ndarray
        ``(N, m)`` inputs (normalised), row k held on ``[t_k, t_k+1)``.
    dt : numpy.ndarray
        ``(N - 1,)`` row intervals [s].
    n_sub : numpy.ndarray
        ``(N - 1,)`` RK4 sub-steps per interval.
    """
    s = model.structure
    k_s = next(k for k, p in enumerate(s.alpha_pos) if p < s.n)     # alpha index of the state
    k_in = 1 - k_s
    st = s.alpha_pos[k_s]                       # the scheduling state
    other = 1 - st                              # the free state (free variable 0)
    in_alpha = s.alpha_pos[k_in] - s.n          # the scheduling input
    free_in = s.free_pos[1] - s.n               # the free input (free variable 1)
    exps, order = model._exps, model.em_order
    a_in = u[:, in_alpha]
    pw = a_in[:, None] ** exps[None, :, k_in]                       # (N, K)
    select = (exps[:, k_s][:, None] == np.arange(order + 1)).astype(float)
    coef = np.einsum("ke,ve,ei->kvi", pw, model._P[:2], select)     # (N, 2, order + 1)
    # pairs (c_n_free, c_u_free) of each power, highest power first, for Horner's rule
    horner = np.stack([coef[:, 0, ::-1], coef[:, 1, ::-1]], axis=-1).tolist()
    slope = model._Kg[:, :, k_s]
    offset = model._Kg[:, :, k_in][None] * a_in[:, None, None] + model._Kg[:, :, 2][None]
    (s00, s01), (s10, s11) = slope.tolist()
    offsets = offset.reshape(len(u), 4).tolist()
    free_u = u[:, free_in].tolist()

    x = [float(v) for v in x0]
    xa, xo = x[st], x[other]                   # scheduling state, free state
    out = [(xa, xo)]
    for k, (h_row, steps) in enumerate(zip(dt.tolist(), n_sub.tolist())):
        pairs = horner[k]
        o00, o01, o10, o11 = offsets[k]
        uf = free_u[k]
        h = h_row / steps

        def f(a, xf):
            e0 = e1 = 0.0
            for c0, c1 in pairs:
                e0 = e0 * a + c0
                e1 = e1 * a + c1
            d0, d1 = xf - e0, uf - e1
            f0 = (s00 * a + o00) * d0 + (s01 * a + o01) * d1
            f1 = (s10 * a + o10) * d0 + (s11 * a + o11) * d1
            return (f0, f1) if st == 0 else (f1, f0)   # (d scheduling, d free)

        for _ in range(steps):
            ka1, ko1 = f(xa, xo)
            ka2, ko2 = f(xa + 0.5 * h * ka1, xo + 0.5 * h * ko1)
            ka3, ko3 = f(xa + 0.5 * h * ka2, xo + 0.5 * h * ko2)
            ka4, ko4 = f(xa + h * ka3, xo + h * ko3)
            xa = xa + (h / 6.0) * (ka1 + 2.0 * ka2 + 2.0 * ka3 + ka4)
            xo = xo + (h / 6.0) * (ko1 + 2.0 * ko2 + 2.0 * ko3 + ko4)
        out.append((xa, xo))
    arr = np.array(out, dtype=float)
    states = np.empty_like(arr)
    states[:, st], states[:, other] = arr[:, 0], arr[:, 1]
    return states


def linear_rk4_path(model, x0, u, dt, n_sub):
    """:func:`rk4_path` for models scheduled on inputs only, vectorised (same result).

    Parameters
    ----------
    model : EMEModel
        The model (its structure must fit this special case).
    x0 : array_like
        States at the first row (normalised).
    u : numpy.ndarray
        ``(N, m)`` inputs (normalised), row k held on ``[t_k, t_k+1)``.
    dt : numpy.ndarray
        ``(N - 1,)`` row intervals [s].
    n_sub : numpy.ndarray
        ``(N - 1,)`` RK4 sub-steps per interval.
    """
    s = model.structure
    n = s.n
    alpha = u[:, [p - n for p in s.alpha_pos]]
    em = polynomial.monomials(alpha, model._exps) @ model._P.T
    x_e = em[:, :n]                           # free variables are the states, in order
    phi = s.dynamic_basis(alpha)
    a_mat = np.einsum("ijt,kt->kij", model._Kg, phi)[:-1]        # (N-1, n, n)
    m_mat = a_mat * (dt / n_sub)[:, None, None]
    eye = np.broadcast_to(np.eye(n), m_mat.shape)
    m2 = m_mat @ m_mat
    m3 = m2 @ m_mat
    step = eye + m_mat + m2 / 2.0 + m3 / 6.0 + (m3 @ m_mat) / 24.0
    for count in np.unique(n_sub):
        if count > 1:
            rows = n_sub == count
            step[rows] = np.linalg.matrix_power(step[rows], int(count))
    if n == 2:
        return _affine_recurrence_2(x0, step, x_e[:-1])
    xs = [float(v) for v in x0]
    out = [xs]
    for phi_k, xe_k in zip(step.tolist(), x_e[:-1].tolist()):
        d = [a - b for a, b in zip(xs, xe_k)]
        xs = [e + dot(row, d) for e, row in zip(xe_k, phi_k)]
        out.append(xs)
    return np.array(out, dtype=float).reshape(len(u), n)


def _affine_recurrence_2(x0, step, x_e):
    """``x_k+1 = x_e,k + step_k (x_k - x_e,k)`` unrolled for two states (the engine's case)."""
    x1, x2 = (float(v) for v in x0)
    out = [(x1, x2)]
    append = out.append
    flat = step.reshape(len(step), 4).tolist()
    for (p11, p12, p21, p22), (e1, e2) in zip(flat, x_e.tolist()):
        d1, d2 = x1 - e1, x2 - e2
        x1, x2 = e1 + p11 * d1 + p12 * d2, e2 + p21 * d1 + p22 * d2
        append((x1, x2))
    return np.array(out, dtype=float)


class Kernel:
    """The state derivative and RK4 step on plain Python floats.

    For the model sizes of engine work (n, m <= a few) interpreted float arithmetic is about
    three times faster than numpy's per-call overhead, and the RK4 loop is the whole cost of
    a simulation (and of every FMU step). Same equations as :meth:`EMEModel.state_derivative`
    (the tests compare them).
    """

    def __init__(self, model):
        s = model.structure
        self.n = s.n
        #: every scheduling variable is an input: linear in x over a held input row
        self.linear = all(p >= s.n for p in s.alpha_pos)
        #: two states, two inputs, one scheduling state: see :func:`one_state_rk4_path`
        self.one_state = (s.n == 2 and s.m == 2 and s.dynamic_degree == 1
                          and sum(p < s.n for p in s.alpha_pos) == 1)
        self.alpha_pos = list(s.alpha_pos)
        self.free_pos = list(s.free_pos)
        self.order = max(model.em_order, s.dynamic_degree)
        self.exps = [tuple(int(v) for v in e) for e in model._exps]
        #: exponent rows of the dynamic terms beyond the affine ones (degree >= 2)
        self.dyn_higher = [tuple(int(v) for v in e) for e in s.dyn_exps[s.m + 1:]]
        self.p_free = model._P[:len(s.free_pos)].tolist()
        self.kg = model._Kg.tolist()
        self.p_out = model._P[len(s.free_pos):].tolist()
        self.kh = model._Kh.tolist()
        # where each output comes from: ("x", state index) or ("y", output-only index)
        self.out_src = [("x", s.states.index(o)) if o in s.states
                        else ("y", s.output_only.index(o)) for o in s.outputs]

    def _alpha_mono_dz(self, z):
        alpha = [z[p] for p in self.alpha_pos]
        powers = []
        for a in alpha:
            row = [1.0]
            for _ in range(self.order):
                row.append(row[-1] * a)
            powers.append(row)
        if len(alpha) == 2:
            p0, p1 = powers
            mono = [p0[i] * p1[j] for i, j in self.exps]
        else:
            mono = []
            for e in self.exps:
                v = 1.0
                for t, et in enumerate(e):
                    v *= powers[t][et]
                mono.append(v)
        dz = [z[p] - dot(coefs, mono)
              for p, coefs in zip(self.free_pos, self.p_free)]
        if self.dyn_higher:
            # the dynamic basis [alpha, 1, higher terms], each term as polynomial.monomials
            # forms it (products of the power table in variable order): same rounding
            phi = alpha + [1.0]
            for e in self.dyn_higher:
                v = powers[0][e[0]]
                for t in range(1, len(e)):
                    v = v * powers[t][e[t]]
                phi.append(v)
            return phi, mono, dz
        return alpha, mono, dz

    def _affine_times(self, rows, phi, dz):
        out = []
        if self.dyn_higher:
            for row in rows:
                acc = 0.0
                for entry, d in zip(row, dz):
                    acc += dot(entry, phi) * d
                out.append(acc)
            return out
        for row in rows:
            acc = 0.0
            for entry, d in zip(row, dz):
                acc += (dot(entry, phi) + entry[-1]) * d
            out.append(acc)
        return out

    def output(self, x, u):
        """Outputs in model order as a list, from lists *x* and *u* (normalised).

        Parameters
        ----------
        x : list of float
            States (normalised).
        u : list of float
            Inputs (normalised).
        """
        alpha, mono, dz = self._alpha_mono_dz(x + u)
        lin = self._affine_times(self.kh, alpha, dz)
        y_only = [dot(coefs, mono) + v
                  for coefs, v in zip(self.p_out, lin)]
        return [x[i] if kind == "x" else y_only[i] for kind, i in self.out_src]

    def derivative(self, x, u):
        """``x'`` as a list, from lists *x* and *u* (normalised).

        Parameters
        ----------
        x : list of float
            States (normalised).
        u : list of float
            Inputs (normalised).
        """
        alpha, _, dz = self._alpha_mono_dz(x + u)
        return self._affine_times(self.kg, alpha, dz)

    def rk4(self, x, u, h):
        """One classical RK4 step of length *h* [s] with *u* held (lists in, list out).

        Parameters
        ----------
        x : list of float
            States (normalised).
        u : list of float
            Inputs (normalised).
        h : float
            Step [s].
        """
        f = self.derivative
        k1 = f(x, u)
        k2 = f([xi + 0.5 * h * ki for xi, ki in zip(x, k1)], u)
        k3 = f([xi + 0.5 * h * ki for xi, ki in zip(x, k2)], u)
        k4 = f([xi + h * ki for xi, ki in zip(x, k3)], u)
        return [xi + (h / 6.0) * (a + 2.0 * b + 2.0 * c + d)
                for xi, a, b, c, d in zip(x, k1, k2, k3, k4)]
