"""Structure of a MIMO EME model (paper Eq. 9): roles, free deviations, coefficient names.

With states x (n), inputs u (m) and scheduling variables alpha (m names among x and u), write
``z = [x, u]``. The alpha components of ``z`` have identically zero deviation from the
manifold, so exactly ``n`` components remain "free": their deviations ``dz_free`` carry the
dynamics, ``x' = G(alpha) dz_free`` and ``y = y_e(alpha) + H(alpha) dz_free`` for the outputs
that are not states. ``G`` collects the identifiable columns of ``[A B]`` and ``H`` those of
``[C D]``; every entry is affine in alpha (Eq. 13/16).

Entry names follow the paper: the matrix letter (``a``, ``b``, ``c``, ``d``), the row-major
1-based index q of the entry in its matrix, and the term t (1..m multiplies alpha_t, m + 1 is
the constant), so ``a12`` of a 2x2 ``A`` is ``k_a21, k_a22, k_a23``. ``C`` and ``D`` rows count
the outputs that are not states, in the order of ``outputs`` (the paper's Eq. 9 has EPR first,
so ``c12`` is ``k_c2*``). Indices of 10 or more are separated by ``_``.

Dynamic degree (``dynamic_degree`` d, 1..3; 1 is the paper's affine form): every entry of G
and H is a polynomial of total degree d in alpha. Its first m + 1 terms are the paper's, named
as above; each term of degree 2 or more is named by the entry and the exponents of alpha_1 ..
alpha_m after ``_x``: ``k_a2_x20`` multiplies alpha_1^2 in ``a12``, ``k_a2_x11`` alpha_1
alpha_2, ``k_b3_x03`` alpha_2^3 in ``b21`` (exponents of 10 or more, impossible for d <= 3,
would be separated by ``_``). ``_x`` cannot occur in a paper-style name, so no two names clash.

Runtime module: standard library and numpy only (vendored into FMUs).
"""

import math

import numpy as np

from ..data.names import name_problem
from . import polynomial


#: Highest manifold polynomial degree accepted (the paper uses 4, ``--cv-order`` tries 1..7).
#: An unbounded order would let a model file allocate memory for hours (em_order 1e5).
MAX_EM_ORDER = 10

#: Most manifold coefficients per variable, ``C(em_order + m, m)`` with m inputs (1001 is
#: order 10 with 4 inputs); bounds the exponent table for many inputs as well.
MAX_EM_TERMS = 1001

#: Most names per role (states, inputs, outputs); the dynamic coefficients grow as n² m.
MAX_ROLE_NAMES = 32


def size_problems(n_states, n_inputs, n_outputs, em_order):
    """Problems with the size of a model (roles and manifold order), before anything is built.

    Parameters
    ----------
    n_states, n_inputs, n_outputs : int
        Number of names of each role.
    em_order : int
        Manifold polynomial degree (already known to be an integer >= 0).

    Returns
    -------
    list of str
        Empty when every size is within :data:`MAX_ROLE_NAMES`, :data:`MAX_EM_ORDER` and
        :data:`MAX_EM_TERMS`.
    """
    found = [f"{field} has {count} names; expected at most {MAX_ROLE_NAMES}"
             for field, count in (("states", n_states), ("inputs", n_inputs),
                                  ("outputs", n_outputs)) if count > MAX_ROLE_NAMES]
    if em_order > MAX_EM_ORDER:
        found.append(f"em_order is {em_order}; expected at most {MAX_EM_ORDER}")
    elif n_inputs <= MAX_ROLE_NAMES and math.comb(em_order + n_inputs, n_inputs) > MAX_EM_TERMS:
        found.append(f"em_order {em_order} with {n_inputs} inputs needs "
                     f"{math.comb(em_order + n_inputs, n_inputs)} manifold coefficients per "
                     f"variable; expected at most {MAX_EM_TERMS}")
    return found


class Structure:
    """Roles of the variables of an EME model and the names of its coefficients.

    Parameters
    ----------
    states, inputs : sequence of str
        State and input names (n and m of them).
    outputs : sequence of str
        Output names; may include states (an output that is a state is the state itself,
        Eq. 11/15). States not listed are still available through :attr:`states`.
    alpha : sequence of str
        The m scheduling variables, each a state or an input.
    dynamic_degree : int
        Total degree in alpha of every G and H entry (1..3; 1 is the paper's affine form).

    Attributes
    ----------
    z_names : tuple of str
        ``states + inputs``.
    alpha_pos, free_pos : tuple of int
        Positions in ``z`` of the scheduling variables and of the n free variables.
    output_only : tuple of str
        Outputs that are not states.
    em_vars : tuple of str
        Variables with a manifold polynomial: the free variables, then ``output_only``.
    """

    def __init__(self, states, inputs, outputs, alpha, dynamic_degree=1):
        self.dynamic_degree = dynamic_degree
        self.states = tuple(states)
        self.inputs = tuple(inputs)
        self.outputs = tuple(outputs)
        self.alpha = tuple(alpha)
        self.z_names = self.states + self.inputs
        self.output_only = tuple(o for o in self.outputs if o not in self.states)
        self.alpha_pos = tuple(self.z_names.index(a) for a in self.alpha
                               if a in self.z_names)
        self.free_pos = tuple(i for i, v in enumerate(self.z_names) if v not in self.alpha)
        self.free_vars = tuple(self.z_names[i] for i in self.free_pos)
        self.em_vars = self.free_vars + self.output_only
        ok_degree = (isinstance(dynamic_degree, int) and not isinstance(dynamic_degree, bool)
                     and 1 <= dynamic_degree <= polynomial.MAX_DYNAMIC_DEGREE)
        #: exponent rows of the dynamic basis (:func:`.polynomial.dynamic_exponents`)
        self.dyn_exps = polynomial.dynamic_exponents(max(len(self.inputs), 1),
                                                     dynamic_degree if ok_degree else 1)

    @property
    def n(self):
        """Number of states."""
        return len(self.states)

    @property
    def m(self):
        """Number of inputs (= number of scheduling variables)."""
        return len(self.inputs)

    def problems(self):
        """Every inconsistency of the roles, as a list of messages (empty when valid)."""
        found = []
        for field, names in (("states", self.states), ("inputs", self.inputs),
                             ("outputs", self.outputs), ("alpha", self.alpha)):
            if not names:
                found.append(f"{field} is empty; expected at least one name")
            found.extend(p for i, v in enumerate(names)
                         if (p := name_problem(v, f"{field}[{i}]")) is not None)
            # invalid names are reported above; repeats among the valid ones are safe to print
            dup = sorted({v for v in names if name_problem(v) is None and names.count(v) > 1})
            if dup:
                found.append(f"{field} repeats {', '.join(dup)}; expected distinct names")
        if any(name_problem(v) is not None
               for names in (self.states, self.inputs, self.outputs, self.alpha) for v in names):
            # the checks below print names: only once every name is known to be plain
            return found
        both = sorted(set(self.states) & set(self.inputs))
        if both:
            found.append(f"states and inputs share {', '.join(both)}; expected disjoint roles")
        out_in = sorted(v for v in set(self.outputs) & set(self.inputs)
                        if name_problem(v) is None)
        if out_in:
            found.append(f"outputs include input(s) {', '.join(out_in)}; expected states or "
                         f"other outputs")
        if not (isinstance(self.dynamic_degree, int)
                and not isinstance(self.dynamic_degree, bool)
                and 1 <= self.dynamic_degree <= polynomial.MAX_DYNAMIC_DEGREE):
            found.append(f"dynamic_degree is {self.dynamic_degree!r}; expected an integer "
                         f"1..{polynomial.MAX_DYNAMIC_DEGREE}")
        if len(self.alpha) != len(self.inputs):
            found.append(f"alpha has {len(self.alpha)} name(s) {list(self.alpha)}; expected "
                         f"{len(self.inputs)} (one per input)")
        outside = [a for a in self.alpha if a not in self.z_names and name_problem(a) is None]
        if outside:
            found.append(f"alpha name(s) {', '.join(map(str, outside))} are neither states nor "
                         f"inputs; expected names among "
                         f"{', '.join(v for v in self.z_names if name_problem(v) is None)}")
        return found

    @property
    def n_dyn_terms(self):
        """Number of terms of every dynamic entry (m + 1 for the affine form)."""
        return len(self.dyn_exps)

    def dynamic_basis(self, alpha):
        """The dynamic basis ``[alpha_1 .. alpha_m, 1, higher terms]`` at *alpha*.

        Parameters
        ----------
        alpha : array_like
            ``(m,)`` or ``(N, m)``.

        Returns
        -------
        numpy.ndarray
            ``(T,)`` or ``(N, T)``.
        """
        alpha = np.asarray(alpha, dtype=float)
        if self.dynamic_degree == 1:
            # the affine basis as the paper (and format 1) built it: bit-identical results
            if alpha.ndim == 1:
                return np.append(alpha, 1.0)
            return np.column_stack([alpha, np.ones(len(alpha))])
        return polynomial.monomials(alpha, self.dyn_exps)

    # ----------------------------------------------------------------------------- names
    def em_coefficient_names(self, variable, order):
        """Manifold coefficient names of *variable* (one of :attr:`em_vars`).

        Parameters
        ----------
        variable : str
            One of :attr:`em_vars`.
        order : int
            Total degree of the manifold polynomial.
        """
        return polynomial.coefficient_names(variable, self.m, order)

    def entry_of_free(self, row_kind, row, j):
        """Matrix letter and 1-based row-major index q of an identifiable entry.

        Parameters
        ----------
        row_kind : {"state", "output"}
            ``"state"``: a row of ``[A B]`` (state *row*); ``"output"``: a row of ``[C D]``
            (the *row*-th of :attr:`output_only`).
        row : int
            0-based row.
        j : int
            0-based index into :attr:`free_pos`.

        Returns
        -------
        tuple
            ``(letter, q, matrix_row, matrix_col)``; e.g. ``("a", 2, 0, 1)`` for ``a12``.
        """
        zpos = self.free_pos[j]
        is_state = zpos < self.n
        col = zpos if is_state else zpos - self.n
        width = self.n if is_state else self.m
        if row_kind == "state":
            letter = "a" if is_state else "b"
        else:
            letter = "c" if is_state else "d"
        return letter, row * width + col + 1, row, col

    def dynamic_names_grid(self):
        """Names of every dynamic coefficient as nested lists.

        Returns
        -------
        tuple
            ``(g_names, h_names)``: ``g_names[i][j][t]`` for state row i, free variable j,
            term t; ``h_names[r][j][t]`` for the r-th output that is not a state.
        """
        m = self.m

        def term_name(letter, q, t):
            if t > m + 1:                      # a term of degree >= 2: named by exponents
                e = self.dyn_exps[t - 1]
                sep = "_" if any(v >= 10 for v in e) else ""
                return f"k_{letter}{q}_x" + sep.join(str(int(v)) for v in e)
            sep = "_" if (q >= 10 or t >= 10) else ""
            return f"k_{letter}{q}{sep}{t}"

        def grid(kind, rows):
            out = []
            for i in range(rows):
                row = []
                for j in range(len(self.free_pos)):
                    letter, q, _, _ = self.entry_of_free(kind, i, j)
                    row.append([term_name(letter, q, t)
                                for t in range(1, self.n_dyn_terms + 1)])
                out.append(row)
            return out

        return grid("state", self.n), grid("output", len(self.output_only))

    def dynamic_names(self):
        """Flat list of every dynamic coefficient name (state rows first, then outputs)."""
        g_names, h_names = self.dynamic_names_grid()
        return [name for block in (g_names, h_names) for row in block for entry in row
                for name in entry]
