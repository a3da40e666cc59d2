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

Runtime module: standard library and numpy only (vendored into FMUs).
"""

from ..data.names import name_problem
from . import polynomial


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

    def __init__(self, states, inputs, outputs, alpha):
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
        if len(self.alpha) != len(self.inputs):
            found.append(f"alpha has {len(self.alpha)} name(s) {list(self.alpha)}; expected "
                         f"{len(self.inputs)} (one per input)")
        outside = [a for a in self.alpha if a not in self.z_names and name_problem(a) is None]
        if outside:
            found.append(f"alpha name(s) {', '.join(map(str, outside))} are neither states nor "
                         f"inputs; expected names among "
                         f"{', '.join(v for v in self.z_names if name_problem(v) is None)}")
        return found

    # ----------------------------------------------------------------------------- names
    def em_coefficient_names(self, variable, order):
        """Manifold coefficient names of *variable* (one of :attr:`em_vars`)."""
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
        def term_name(letter, q, t):
            sep = "_" if (q >= 10 or t >= 10) else ""
            return f"k_{letter}{q}{sep}{t}"

        def grid(kind, rows):
            out = []
            for i in range(rows):
                row = []
                for j in range(len(self.free_pos)):
                    letter, q, _, _ = self.entry_of_free(kind, i, j)
                    row.append([term_name(letter, q, t) for t in range(1, self.m + 2)])
                out.append(row)
            return out

        return grid("state", self.n), grid("output", len(self.output_only))

    def dynamic_names(self):
        """Flat list of every dynamic coefficient name (state rows first, then outputs)."""
        g_names, h_names = self.dynamic_names_grid()
        return [name for block in (g_names, h_names) for row in block for entry in row
                for name in entry]
