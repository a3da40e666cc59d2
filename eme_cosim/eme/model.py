"""EME model runtime: manifold, state derivative, outputs, steady state, RK4, linearization.

The model is the paper's Eq. 9 in general MIMO form, evaluated in normalised units (see
:mod:`.structure` for the roles and names)::

    alpha  = h(x, u)                       (the scheduling components of z = [x, u])
    dz     = z_free - z_free,e(alpha)      (the n free deviations; alpha ones are 0)
    x'     = G(alpha) dz                   (the identifiable columns of [A B])
    y      = y_e(alpha) + H(alpha) dz      (outputs that are not states; states are x)

Domain policy (shared with the FMUs, :mod:`.domain`): the polynomials are evaluated wherever
alpha is (extrapolation), because clamping alpha would break ``alpha = h(x_e(alpha), u_e(alpha))``
and the zero deviation of the scheduling variables. :meth:`EMEModel.domain_excess` measures how
far alpha lies outside the identified :attr:`EMEModel.domain` as a fraction of each range; up
to :data:`DOMAIN_MARGIN` the model extrapolates with a logged warning, beyond it
:meth:`EMEModel.check_domain` raises :class:`OutOfDomainError`. The inputs have the hard and
soft ranges of :func:`.domain.input_ranges`. :meth:`EMEModel.step` itself never checks (it is
the inner loop of the FMUs, which apply the policy per communication step).

Use policy (:mod:`.stability`): before simulating, and when the CLI linearizes or exports,
:meth:`EMEModel.check_usable` refuses a model whose completed matrices or manifold overflow
on its domain, and, unless explicitly allowed, one that is unstable there or whose manifold
is far outside its data's range.

Runtime module: numpy, the standard library, ``..errors`` and ``..data`` only (vendored into
FMUs). :meth:`EMEModel.simulate` integrates with :func:`python_integrator` unless the caller
passes another integrator; the choice of a compiled backend lives above this package
(:func:`eme_cosim.fmu.native_sim.simulate`), so nothing here compiles or imports ``fmu``.
"""

import logging
import math
import numbers

import numpy as np

from ..data.stepping import substep_counts
from ..data.table import Table
from ..errors import InputDataError, ModelFileError, OutOfDomainError
from . import completion, domain, integrate, newton, polynomial, stability
from .domain import DOMAIN_MARGIN
from .structure import Structure, size_problems

LOG = logging.getLogger(__name__)

#: Default largest RK4 step of :meth:`EMEModel.simulate` [s]: the FMUs' default ``dt_max``
#: and ``ncl simulate``'s step, so the same input path gives the same numbers everywhere;
#: a model with eigenvalues faster than ~100 1/s gets less (:func:`.stability.stable_step`).
DEFAULT_DT_MAX_S = 0.01

#: Most RK4 sub-steps one :meth:`EMEModel.simulate` call takes (1e5 s of simulated time at
#: the default step): more is a time gap or a step the caller did not mean.
MAX_SUBSTEPS = 10_000_000


def model_file_error(problems, source=None):
    """A :class:`ModelFileError` listing every problem (attribute ``problems``).

    Parameters
    ----------
    problems : list of str
        Every problem found, each naming its field.
    source : str, optional
        The file (or other origin) the message starts with.
    """
    head = f"{source}: " if source else ""
    err = ModelFileError(head + "; ".join(problems))
    err.problems = list(problems)
    return err


class LinearModel:
    """Completed local linear model at one alpha (normalised units).

    Parameters
    ----------
    alpha : array_like
        Scheduling point (m,).
    A, B, C, D : numpy.ndarray
        The completed matrices (see Attributes).
    states, inputs, outputs : sequence of str
        Names of the rows and columns.

    Attributes
    ----------
    alpha : numpy.ndarray
        Scheduling point (m,).
    A, B, C, D : numpy.ndarray
        ``(n, n)``, ``(n, m)``, ``(r, n)``, ``(r, m)``; rows of ``C``/``D`` follow
        ``outputs`` (an output that is a state has a unit row in ``C`` and zeros in ``D``).
    eigenvalues : numpy.ndarray
        Complex eigenvalues of ``A`` [1/s].
    states, inputs, outputs : tuple of str
    """

    def __init__(self, alpha, A, B, C, D, states, inputs, outputs):
        self.alpha = np.asarray(alpha, dtype=float)
        self.A, self.B, self.C, self.D = A, B, C, D
        self.eigenvalues = np.linalg.eigvals(A)
        self.states, self.inputs, self.outputs = tuple(states), tuple(inputs), tuple(outputs)

    def to_dict(self):
        """JSON-ready dict (``eigenvalues`` as ``[[re, im], ...]``)."""
        return {"alpha": self.alpha.tolist(), "A": self.A.tolist(), "B": self.B.tolist(),
                "C": self.C.tolist(), "D": self.D.tolist(),
                "eigenvalues": [[float(e.real), float(e.imag)] for e in self.eigenvalues]}


class EMEModel:
    """A MIMO equilibrium-manifold-expansion model (paper Eq. 9), normalised units inside.

    Parameters
    ----------
    states, inputs, outputs, alpha : sequence of str
        Roles (see :class:`.structure.Structure`). ``outputs`` lists every output; the
        states should be among them (the paper's Y = [EPR, n_HC, n_LC]).
    em_order : int
        Total degree of the manifold polynomials.
    em_coefficients : mapping
        ``variable -> {coefficient name -> value}`` for every variable of
        :attr:`Structure.em_vars`, names as :func:`.polynomial.coefficient_names`.
    dynamic_coefficients : mapping
        ``name -> value`` for every name of :meth:`Structure.dynamic_names`.
    domain : mapping
        ``alpha name -> (low, high)`` in normalised units: where the model was identified.
    units : mapping, optional
        ``name -> unit`` of the physical data (default ``"1"``).
    scaling : Normalisation or None
        Physical <-> normalised map of every variable; ``None`` when the data were used as
        given (the paper presets).
    steady_alpha : array_like, optional
        ``(N, m)`` scheduling points of the steady data (default linearization grid).
    fit, provenance : dict, optional
        Fit report and provenance, carried into the model file unchanged.
    name : str, optional
    dynamic_degree : int, optional
        Total degree in alpha of every entry of G and H (1, the paper's affine form, to 3;
        names in :mod:`.structure`).
    correction : Correction, optional
        The model is in corrected variables (:mod:`.corrected`): :meth:`simulate` then needs
        the flight-condition columns and converts at the boundary. None: physical variables.

    Raises
    ------
    ModelFileError
        Listing every inconsistency (roles, missing/extra/non-finite coefficients, domain).
    """

    def __init__(self, states, inputs, outputs, alpha, em_order, em_coefficients,
                 dynamic_coefficients, domain, units=None, scaling=None, steady_alpha=None,
                 fit=None, provenance=None, name="eme", dynamic_degree=1, correction=None):
        self.structure = Structure(states, inputs, outputs, alpha, dynamic_degree)
        s = self.structure
        problems = s.problems()
        if not (isinstance(em_order, int) and not isinstance(em_order, bool) and em_order >= 0):
            problems.append(f"em_order is {em_order!r}; expected an integer >= 0")
        else:   # bounded here too, not only in files: the exponent table grows as C(d+m, m)
            problems.extend(size_problems(len(s.states), len(s.inputs), len(s.outputs),
                                          em_order))
        if problems:
            raise model_file_error(problems)
        self.states, self.inputs, self.outputs, self.alpha = s.states, s.inputs, s.outputs, s.alpha
        self.em_order = em_order
        self.dynamic_degree = dynamic_degree
        #: :class:`.corrected.Correction` of a model in corrected variables, else None
        self.correction = correction
        self.name = name
        self.units = {v: "1" for v in s.z_names + s.output_only}
        self.units.update(units or {})
        self.scaling = scaling
        self.fit = dict(fit or {})
        self.provenance = dict(provenance or {})
        self._exps = polynomial.exponents(s.m, em_order)
        self.em_coefficients, self._P = self._read_em(em_coefficients, problems)
        self.dynamic_coefficients, self._Kg, self._Kh = self._read_dynamics(
            dynamic_coefficients, problems)
        self.domain = self._read_domain(domain, problems)
        self.steady_alpha = self._read_steady_alpha(steady_alpha, problems)
        if scaling is not None:
            missing = [v for v in s.z_names + s.output_only if v not in scaling]
            if missing:
                problems.append(f"scaling lacks range(s) for {', '.join(missing)}")
        if problems:
            raise model_file_error(problems)
        self._alpha_pos = np.array(s.alpha_pos, dtype=int)
        self._free_pos = np.array(s.free_pos, dtype=int)
        self._warned_domain = False
        self._survey = None          # stability.Survey, computed on first use
        self._usable_checked = None  # allow_unstable of the last passed check_usable
        self._kernel = integrate.Kernel(self)

    # ------------------------------------------------------------------ construction
    def _read_em(self, em_coefficients, problems):
        s = self.structure
        em_coefficients = em_coefficients if isinstance(em_coefficients, dict) else {}
        extra = sorted(set(em_coefficients) - set(s.em_vars))
        if extra:
            problems.append(f"em_coefficients has variable(s) {', '.join(map(str, extra))} "
                            f"that need no manifold (expected {', '.join(s.em_vars)})")
        table, rows = {}, []
        for var in s.em_vars:
            names = s.em_coefficient_names(var, self.em_order)
            given = em_coefficients.get(var)
            if not isinstance(given, dict):
                problems.append(f"em_coefficients.{var} is missing; expected "
                                f"{len(names)} coefficients {names[0]}..{names[-1]}")
                rows.append(np.zeros(len(names)))
                continue
            row = self._named_values(f"em_coefficients.{var}", given, names, problems)
            table[var] = dict(zip(names, row.tolist()))
            rows.append(row)
        return table, np.array(rows).reshape(len(s.em_vars), len(self._exps))

    def _read_dynamics(self, dynamic_coefficients, problems):
        s = self.structure
        given = dynamic_coefficients if isinstance(dynamic_coefficients, dict) else {}
        names = s.dynamic_names()
        values = self._named_values("dynamic_coefficients", given, names, problems)
        lookup = dict(zip(names, values.tolist()))
        g_names, h_names = s.dynamic_names_grid()
        kg = np.array([[[lookup[t] for t in e] for e in row] for row in g_names],
                      dtype=float).reshape(s.n, len(s.free_pos), s.n_dyn_terms)
        kh = np.array([[[lookup[t] for t in e] for e in row] for row in h_names],
                      dtype=float).reshape(len(s.output_only), len(s.free_pos), s.n_dyn_terms)
        return lookup, kg, kh

    @staticmethod
    def _named_values(field, given, names, problems):
        missing = [n for n in names if n not in given]
        extra = sorted(set(given) - set(names))
        if missing:
            problems.append(f"{field} lacks {', '.join(missing)}")
        if extra:
            problems.append(f"{field} has unexpected {', '.join(map(str, extra))}")
        values = np.zeros(len(names))
        for k, n in enumerate(names):
            v = given.get(n, 0.0)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                if n in given:
                    problems.append(f"{field}.{n} is {v!r}; expected a finite number")
                continue
            values[k] = float(v)
        return values

    def _read_domain(self, domain, problems):
        out = {}
        domain = domain if isinstance(domain, dict) else {}
        for a in self.alpha:
            pair = domain.get(a)
            try:
                low, high = (float(v) for v in pair)
                ok = math.isfinite(low) and math.isfinite(high) and high > low
            except (TypeError, ValueError):
                ok = False
            if not ok:
                problems.append(f"domain.{a} is {pair!r}; expected [low, high] finite, low < high")
                low, high = 0.0, 1.0
            out[a] = (low, high)
        extra = sorted(set(domain) - set(self.alpha))
        if extra:
            problems.append(f"domain has non-scheduling name(s) {', '.join(map(str, extra))}")
        return out

    def _read_steady_alpha(self, steady_alpha, problems):
        if steady_alpha is None:
            return np.empty((0, self.structure.m))
        try:
            arr = np.asarray(steady_alpha, dtype=float)
        except (TypeError, ValueError):
            problems.append("steady_alpha is not a list of number lists")
            return np.empty((0, self.structure.m))
        if arr.size == 0:
            return np.empty((0, self.structure.m))
        if arr.ndim != 2 or arr.shape[1] != self.structure.m or not np.all(np.isfinite(arr)):
            problems.append(f"steady_alpha has shape {arr.shape}; expected (N, "
                            f"{self.structure.m}) finite numbers")
            return np.empty((0, self.structure.m))
        return arr

    # ------------------------------------------------------------------ file I/O
    @classmethod
    def load(cls, path):
        """Load and validate a model file (see :mod:`.model_file`).

        Raises
        ------
        ModelFileError
            Naming every bad field.
        """
        from .model_file import load_model
        return load_model(path)

    def save(self, path):
        """Write the model file (JSON); refuses non-finite coefficients."""
        from .model_file import save_model
        save_model(self, path)

    # ------------------------------------------------------------------ evaluation
    @property
    def variables(self):
        """Every variable: states, inputs, then outputs that are not states."""
        s = self.structure
        return s.z_names + s.output_only

    def scheduling(self, x_n, u_n):
        """``alpha = h(x, u)``: the scheduling components of ``[x, u]``.

        Parameters
        ----------
        x_n : array_like
            States ``(n,)``, normalised.
        u_n : array_like
            Inputs ``(m,)``, normalised.
        """
        z = np.concatenate([np.asarray(x_n, dtype=float), np.asarray(u_n, dtype=float)])
        return z[self._alpha_pos]

    def equilibrium(self, alpha_n):
        """Equilibrium point on the manifold at *alpha_n*.

        Parameters
        ----------
        alpha_n : array_like
            Scheduling variables ``(m,)``, normalised, in :attr:`alpha` order.

        Returns
        -------
        dict
            ``name -> value`` (normalised) for every state, input and output.
        """
        alpha_n = np.asarray(alpha_n, dtype=float)
        em = self._P @ polynomial.monomials(alpha_n, self._exps)
        out = dict(zip(self.alpha, alpha_n.tolist()))
        out.update(zip(self.structure.em_vars, em.tolist()))
        return out

    def equilibria(self, alphas):
        """Manifold values at every row of *alphas*, vectorised :meth:`equilibrium`.

        Parameters
        ----------
        alphas : array_like
            ``(N, m)`` scheduling points, normalised.

        Returns
        -------
        numpy.ndarray
            ``(N, len(em_vars))``, normalised, in :attr:`Structure.em_vars` order.
        """
        alphas = np.asarray(alphas, dtype=float).reshape(-1, self.structure.m)
        return polynomial.monomials(alphas, self._exps) @ self._P.T

    def em_gradient(self, alpha_n):
        """``d v_e / d alpha`` of every manifold variable, shape ``(len(em_vars), m)``."""
        grads = polynomial.monomial_gradients(np.asarray(alpha_n, dtype=float), self._exps)
        return self._P @ grads.T

    def _parts(self, x_n, u_n):
        """``alpha``, manifold values, free deviations and the dynamic basis at (x, u)."""
        z = np.concatenate([np.asarray(x_n, dtype=float), np.asarray(u_n, dtype=float)])
        alpha = z[self._alpha_pos]
        em = self._P @ polynomial.monomials(alpha, self._exps)
        dz = z[self._free_pos] - em[:len(self._free_pos)]
        phi = self.structure.dynamic_basis(alpha)
        return alpha, em, dz, phi

    def state_derivative(self, x_n, u_n):
        """``x' = A(alpha) dx + B(alpha) du`` [1/s], normalised.

        Parameters
        ----------
        x_n, u_n : array_like
            States ``(n,)`` and inputs ``(m,)``, normalised.

        Returns
        -------
        numpy.ndarray
            ``(n,)``.
        """
        _, _, dz, phi = self._parts(x_n, u_n)
        return (self._Kg @ phi) @ dz

    def output(self, x_n, u_n):
        """Outputs in :attr:`outputs` order (normalised): states as they are, others
        ``y_e(alpha) + C dx + D du``.

        Parameters
        ----------
        x_n : array_like
            States ``(n,)``, normalised.
        u_n : array_like
            Inputs ``(m,)``, normalised.
        """
        x_n = np.asarray(x_n, dtype=float)
        _, em, dz, phi = self._parts(x_n, u_n)
        y_only = em[len(self._free_pos):] + (self._Kh @ phi) @ dz
        values = dict(zip(self.structure.output_only, y_only))
        values.update(zip(self.states, x_n))
        return np.array([values[o] for o in self.outputs])

    def outputs_along(self, states, inputs):
        """:meth:`output` for every row of *states* ``(N, n)`` and *inputs* ``(N, m)``,
        vectorised; returns ``(N, r)``.

        Parameters
        ----------
        states : numpy.ndarray
            States ``(N, n)``, normalised.
        inputs : numpy.ndarray
            Inputs ``(N, m)``, normalised.
        """
        z = np.column_stack([states, inputs])
        alpha = z[:, self._alpha_pos]
        em = polynomial.monomials(alpha, self._exps) @ self._P.T
        nf = len(self._free_pos)
        dz = z[:, self._free_pos] - em[:, :nf]
        phi = self.structure.dynamic_basis(alpha)
        h = np.einsum("rjt,kt->krj", self._Kh, phi)
        y_only = em[:, nf:] + np.einsum("krj,kj->kr", h, dz)
        s = self.structure
        cols = [states[:, s.states.index(o)] if o in s.states
                else y_only[:, s.output_only.index(o)] for o in self.outputs]
        return np.column_stack(cols) if cols else np.zeros((len(states), 0))

    def step(self, x_n, u_n, dt_s):
        """One classical fixed-step RK4 step with the inputs held.

        Parameters
        ----------
        x_n : array_like
            States at the start (normalised).
        u_n : array_like
            Inputs held over the step (normalised).
        dt_s : float
            Step [s].

        Returns
        -------
        numpy.ndarray
            States at the end of the step.
        """
        x = [float(v) for v in np.ravel(x_n)]
        u = [float(v) for v in np.ravel(u_n)]
        return np.array(self._kernel.rk4(x, u, float(dt_s)))

    def step_floats(self, x_n, u_n, dt_s, n_steps=1):
        """:meth:`step` on plain floats, *n_steps* times: the FMUs' per-step path.

        The same RK4 kernel as :meth:`step` (bit for bit), without numpy: for a few states
        and inputs, converting to and from arrays costs more than the arithmetic.

        Parameters
        ----------
        x_n : list of float
            States at the start (normalised).
        u_n : list of float
            Inputs held over the steps (normalised).
        dt_s : float
            Length of each step [s].
        n_steps : int
            Number of equal steps.

        Returns
        -------
        list of float
            States at the end.
        """
        rk4 = self._kernel.rk4
        for _ in range(n_steps):
            x_n = rk4(x_n, u_n, dt_s)
        return x_n

    def output_floats(self, x_n, u_n):
        """:meth:`output` on plain floats (lists in, list in :attr:`outputs` order out).

        Equal to :meth:`output` to rounding (the float kernel sums in another order).

        Parameters
        ----------
        x_n : list of float
            States, normalised.
        u_n : list of float
            Inputs, normalised.
        """
        return self._kernel.output(x_n, u_n)

    # ------------------------------------------------------------------ domain
    def domain_excess(self, alpha_n):
        """How far *alpha_n* lies outside :attr:`domain`, as the largest fraction of a range.

        Returns 0 inside the domain.
        """
        worst = 0.0
        for a, value in zip(self.alpha, np.asarray(alpha_n, dtype=float)):
            low, high = self.domain[a]
            excess = max(low - value, value - high, 0.0) / (high - low)
            worst = max(worst, excess)
        return worst

    def domain_excess_rows(self, alphas):
        """:meth:`domain_excess` of every row of *alphas* ``(N, m)``, vectorised."""
        lows = np.array([self.domain[a][0] for a in self.alpha])
        highs = np.array([self.domain[a][1] for a in self.alpha])
        alphas = np.asarray(alphas, dtype=float).reshape(-1, len(self.alpha))
        excess = np.maximum(np.maximum(lows - alphas, alphas - highs), 0.0) / (highs - lows)
        return excess.max(axis=1)

    def check_domain(self, alpha_n, context="alpha"):
        """Apply the domain policy at *alpha_n* (see the module docstring).

        Parameters
        ----------
        alpha_n : array_like
            Scheduling point ``(m,)``, normalised.
        context : str, optional
            What is being evaluated, the start of the warning or error message (e.g. ``"row 3"``).

        Returns
        -------
        float
            :meth:`domain_excess`.

        Raises
        ------
        OutOfDomainError
            If alpha lies more than :data:`DOMAIN_MARGIN` of a range outside the domain.
        """
        excess = self.domain_excess(alpha_n)
        if excess > DOMAIN_MARGIN:
            raise OutOfDomainError(
                f"{context}: scheduling variables {self._alpha_text(alpha_n)} lie "
                f"{excess:.3g} of a range outside the identified domain {self._domain_text()}; "
                f"expected at most {DOMAIN_MARGIN} (extrapolation limit)")
        if excess > 0 and not self._warned_domain:
            LOG.warning("%s: scheduling variables %s outside the identified domain %s; "
                        "extrapolating the manifold polynomials", context,
                        self._alpha_text(alpha_n), self._domain_text())
            self._warned_domain = True
        return excess

    def _alpha_text(self, alpha_n):
        return ", ".join(f"{a}={v:.6g}" for a, v in zip(self.alpha, np.asarray(alpha_n)))

    def _domain_text(self):
        return ", ".join(f"{a} in [{lo:.6g}, {hi:.6g}]" for a, (lo, hi) in self.domain.items())

    # ------------------------------------------------------------------ steady state
    def steady_state(self, u_n, guess=None):
        """Equilibrium states for given inputs.

        When alpha holds only inputs this is the manifold itself; when it holds p states,
        the p inputs that are not scheduling variables must satisfy ``u_j = u_je(alpha)``:
        Newton's method from a grid of starts over the (margin-extended) domain, keeping the
        root nearest to *guess* (default the domain centre).

        Parameters
        ----------
        u_n : array_like
            Inputs ``(m,)``, normalised.
        guess : array_like, optional
            States ``(n,)`` near the wanted equilibrium.

        Returns
        -------
        numpy.ndarray
            States ``(n,)``, normalised.

        Raises
        ------
        OutOfDomainError
            If no equilibrium with alpha within :data:`DOMAIN_MARGIN` of the domain exists.
        """
        alpha = self.steady_alpha_for_inputs(u_n, guess=guess)
        eq = self.equilibrium(alpha)
        return np.array([eq[x] for x in self.states])

    def steady_alpha_for_inputs(self, u_n, guess=None):
        """Scheduling point of the equilibrium for inputs *u_n* (see :meth:`steady_state`),
        under the domain policy (:meth:`check_domain`).

        Parameters
        ----------
        u_n : array_like
            Inputs ``(m,)``, normalised.
        guess : array_like, optional
            States ``(n,)`` near the wanted equilibrium: among several roots, the one whose
            scheduling point is nearest (by default the one nearest the domain centre).
        """
        best = self.equilibrium_alpha(u_n, guess=guess)
        self.check_domain(best, context="steady state")
        return best

    def equilibrium_alpha(self, u_n, guess=None):
        """:meth:`steady_alpha_for_inputs` without the domain policy: the root itself,
        searched within :data:`DOMAIN_MARGIN` of a range of the domain (identification uses
        it to find the model's own equilibria, :func:`.identify.with_model_equilibria`).

        Parameters
        ----------
        u_n : array_like
            Inputs ``(m,)``, normalised.
        guess : array_like, optional
            As :meth:`steady_alpha_for_inputs`.

        Raises
        ------
        OutOfDomainError
            If there is no root within the margin.
        """
        u_n = np.asarray(u_n, dtype=float)
        s = self.structure
        n = s.n
        alpha = np.zeros(s.m)
        unknown = []  # positions in alpha of the scheduling states
        for k, pos in enumerate(s.alpha_pos):
            if pos >= n:
                alpha[k] = u_n[pos - n]
            else:
                unknown.append(k)
        if not unknown:
            return alpha
        # the free inputs give the equations; their rows in the manifold table
        eq_rows = [s.em_vars.index(name) for name in s.free_vars if name in s.inputs]
        targets = np.array([u_n[s.inputs.index(s.em_vars[r])] for r in eq_rows])
        roots = self._newton_roots(alpha, unknown, eq_rows, targets)
        if not roots:
            given = ", ".join(f"{name}={v:.6g}" for name, v in zip(self.inputs, u_n))
            raise OutOfDomainError(
                f"steady state: no equilibrium for inputs {given} with scheduling variables "
                f"within {DOMAIN_MARGIN} of a range of the domain {self._domain_text()}")
        if guess is not None:
            ref = self.scheduling(guess, u_n)
        else:
            ref = np.array([0.5 * sum(self.domain[a]) for a in self.alpha])
        return min(roots, key=lambda r: float(np.sum((r - ref) ** 2)))

    def _newton_roots(self, alpha, unknown, eq_rows, targets):
        lows = np.array([self.domain[self.alpha[k]][0] for k in unknown])
        highs = np.array([self.domain[self.alpha[k]][1] for k in unknown])
        span = highs - lows
        lo_ext, hi_ext = lows - DOMAIN_MARGIN * span, highs + DOMAIN_MARGIN * span
        per_dim = newton.starts_per_dim(len(unknown))
        grids = np.meshgrid(*[np.linspace(lo, hi, per_dim) for lo, hi in zip(lo_ext, hi_ext)],
                            indexing="ij")
        starts = np.column_stack([g.ravel() for g in grids])
        roots = []
        for start in starts:
            a = alpha.copy()
            a[unknown] = start
            for _ in range(newton.STEADY_MAX_ITER):
                resid = self._P[eq_rows] @ polynomial.monomials(a, self._exps) - targets
                if np.max(np.abs(resid)) < newton.STEADY_TOL:
                    break
                grads = polynomial.monomial_gradients(a, self._exps)
                jac = (self._P[eq_rows] @ grads.T)[:, unknown]
                try:
                    delta = np.linalg.solve(jac, -resid)
                except np.linalg.LinAlgError:
                    break
                # damp so one step never jumps more than a domain width
                scale = min(1.0, float(np.min(span / np.maximum(np.abs(delta),
                                                                 newton.STEP_FLOOR))))
                a[unknown] = a[unknown] + scale * delta
            else:
                continue
            resid = self._P[eq_rows] @ polynomial.monomials(a, self._exps) - targets
            slack = newton.STEADY_INSIDE_SLACK
            inside = (np.all(a[unknown] >= lo_ext - slack)
                      and np.all(a[unknown] <= hi_ext + slack))
            if np.max(np.abs(resid)) < newton.STEADY_TOL * newton.STEADY_ACCEPT and inside:
                if not any(np.allclose(a, r, rtol=newton.ROOT_RTOL, atol=newton.ROOT_ATOL)
                           for r in roots):
                    roots.append(a.copy())
        return roots

    # ------------------------------------------------------------------ linearization
    def linearize(self, alpha_n):
        """Completed linear model at *alpha_n* (Property 2, Eq. 6; see :mod:`.completion`).

        Returns
        -------
        LinearModel
        """
        alpha_n = np.asarray(alpha_n, dtype=float)
        phi = self.structure.dynamic_basis(alpha_n)
        A, B, C, D = completion.complete(self.structure, self._Kg @ phi, self._Kh @ phi,
                                         self.em_gradient(alpha_n))
        return LinearModel(alpha_n, A, B, C, D, self.states, self.inputs, self.outputs)

    def linearize_many(self, alphas):
        """:meth:`linearize` at every row of *alphas*, vectorised.

        Parameters
        ----------
        alphas : array_like
            ``(N, m)`` scheduling points, normalised.

        Returns
        -------
        tuple of numpy.ndarray
            ``A (N, n, n), B (N, n, m), C (N, r, n), D (N, r, m)`` (equal to the pointwise
            matrices to rounding).
        """
        alphas = np.asarray(alphas, dtype=float).reshape(-1, self.structure.m)
        phi = self.structure.dynamic_basis(alphas)
        g = np.einsum("ijt,kt->kij", self._Kg, phi)
        h = np.einsum("ijt,kt->kij", self._Kh, phi)
        grads = polynomial.monomial_gradients(alphas, self._exps)       # (N, m, K)
        em_grad = np.einsum("vk,nsk->nvs", self._P, grads)
        return completion.complete(self.structure, g, h, em_grad)

    # ------------------------------------------------------------------ use policy
    def survey(self):
        """The :class:`.stability.Survey` of this model (eigenvalues and manifold values
        over its domain grid), computed once."""
        if self._survey is None:
            self._survey = stability.survey(self)
        return self._survey

    def check_usable(self, allow_unstable=False, context=None):
        """Refuse a model that would give garbage (see :func:`.stability.usability`).

        Parameters
        ----------
        allow_unstable : bool
            Accept an unstable model, or one whose manifold is far outside its data's range,
            with a loud warning instead of an error (``--allow-unstable``). A model whose
            matrices or manifold overflow on its domain is refused regardless.
        context : str, optional
            What the model is used for, prefixed to the messages.

        Raises
        ------
        ModelFileError
            Naming the worst point, the eigenvalue or the value, and what was expected.
        """
        if self._usable_checked is not None and (allow_unstable or not self._usable_checked):
            return
        fatal, unsafe = stability.usability(self, self.survey())
        head = f"{context}: " if context else ""
        if fatal:
            raise model_file_error([head + p for p in fatal])
        if unsafe and not allow_unstable:
            raise model_file_error(
                [head + p for p in unsafe]
                + ["refused: pass --allow-unstable (allow_unstable=True) to use it anyway"])
        for text in unsafe:
            LOG.warning("UNSAFE EME MODEL (used because --allow-unstable was given): %s%s; "
                        "its results may be meaningless", head, text)
        self._usable_checked = bool(allow_unstable)

    def default_dt_max(self):
        """Default largest RK4 step of :meth:`simulate` [s]: :data:`DEFAULT_DT_MAX_S`, less
        for a model with fast eigenvalues (:func:`.stability.stable_step`)."""
        return stability.stable_step(self.survey(), DEFAULT_DT_MAX_S)

    # ------------------------------------------------------------------ simulation
    def to_norm(self, name, value):
        """Physical value(s) of *name* to the model's normalised units.

        Parameters
        ----------
        name : str
            A variable of the model.
        value : float or array_like
            Physical value(s).
        """
        return np.asarray(value, dtype=float) if self.scaling is None else \
            self.scaling.to_norm(name, value)

    def to_phys(self, name, value_n):
        """Normalised value(s) of *name* to physical units.

        Parameters
        ----------
        name : str
            A variable of the model.
        value_n : float or array_like
            Normalised value(s).
        """
        return np.asarray(value_n, dtype=float) if self.scaling is None else \
            self.scaling.to_phys(name, value_n)

    def simulate(self, table, dt_max_s=None, allow_unstable=False, integrator=None):
        """Simulate from an input table (physical units in and out).

        Starts on the manifold at the first input row (:meth:`steady_state`); each row's
        inputs are held until the next row (zero-order hold) and integrated with
        ``ceil(interval / dt_max_s)`` equal RK4 sub-steps, so a sparse path (a row where an
        input changes) gives the same result as the same path sampled densely.

        Checks, in this order: the model (:meth:`check_usable`), every input row (the hard
        and soft ranges of :func:`.domain.input_ranges`, as the FMUs), then, after
        integrating, divergence (a state or output not finite or beyond
        :func:`.stability.divergence_bands`) and the scheduling domain.

        Parameters
        ----------
        table : mapping
            Columns ``time`` [s] and every input, physical units.
        dt_max_s : float, optional
            Largest RK4 step [s]; default :meth:`default_dt_max` (0.01 s, the FMUs'
            default, or less for a model with eigenvalues faster than 100 1/s).
        allow_unstable : bool
            Simulate an unstable model (or one whose manifold is far outside its data's
            range) with a loud warning instead of refusing it; divergence is still an error.
        integrator : callable, optional
            Where the integration loop runs: ``integrator(model, x0, u, dt, n_sub)`` returns
            ``(states, outputs)``, normalised, ``(N, n)`` and ``(N, r)`` or ``None`` (then
            :meth:`outputs_along` computes them), as :func:`python_integrator` (the default,
            :mod:`.integrate`). The compiled backend and the ``"auto"`` choice are
            :func:`eme_cosim.fmu.native_sim.simulate`; every integrator gets the same checks,
            warnings and errors, which stay here.

        Returns
        -------
        Table
            ``time``, the inputs, then every output, one row per input row, physical units.

        Raises
        ------
        InputDataError
            On a missing column, a non-finite value, a bad *dt_max_s*, or more
            than :data:`MAX_SUBSTEPS` RK4 steps.
        ModelFileError
            If the model is not usable (:meth:`check_usable`).
        OutOfDomainError
            If an input row lies outside its allowed range, the scheduling variables leave
            the domain by more than :data:`DOMAIN_MARGIN`, or the states diverge (naming the
            row, its time and the RK4 step).
        """
        if self.correction is not None:
            # corrected variables: the conversion at the boundary, per row (see .corrected)
            from .corrected import simulate_corrected
            return simulate_corrected(self, table, dt_max_s=dt_max_s,
                                      allow_unstable=allow_unstable)
        if integrator is None:
            integrator = python_integrator
        missing = [c for c in ("time",) + self.inputs if c not in table]
        if missing:
            raise InputDataError(f"simulate: input table lacks column(s) {', '.join(missing)}; "
                                 f"expected time, {', '.join(self.inputs)}")
        time_s = np.asarray(table["time"], dtype=float)
        raw = [np.asarray(table[name], dtype=float) for name in self.inputs]
        if not all(np.all(np.isfinite(c)) for c in raw) or not np.all(np.isfinite(time_s)):
            raise InputDataError("simulate: input table has non-finite values")
        if dt_max_s is not None and not (isinstance(dt_max_s, numbers.Real)
                                         and not isinstance(dt_max_s, bool)
                                         and math.isfinite(dt_max_s) and dt_max_s > 0):
            raise InputDataError(f"simulate: dt_max_s is {dt_max_s!r}; expected a finite "
                                 f"step > 0 s")
        dt = np.diff(time_s)
        if np.any(dt <= 0):
            k = int(np.flatnonzero(dt <= 0)[0])
            raise InputDataError(f"simulate: time is not increasing at row {k + 2} "
                                 f"({time_s[k + 1]!r} s after {time_s[k]!r} s)")
        self.check_usable(allow_unstable=allow_unstable, context="simulate")
        self._check_input_rows(time_s, raw)
        u = np.column_stack([self.to_norm(name, c) for name, c in zip(self.inputs, raw)])
        x0 = self.steady_state(u[0])
        h_max = self.default_dt_max() if dt_max_s is None else float(dt_max_s)
        with np.errstate(over="ignore"):    # an infinite count is refused just below
            counts = substep_counts(dt, h_max)    # float: no int overflow
            total = float(np.sum(counts))
        if not total <= MAX_SUBSTEPS:
            k = int(np.argmax(dt))
            raise InputDataError(
                f"simulate: {total:.3g} RK4 steps of at most {h_max:.3g} s needed (largest "
                f"interval {dt[k]:.6g} s, rows {k + 1}-{k + 2}); expected at most "
                f"{MAX_SUBSTEPS} (use a larger dt_max or split the path)")
        n_sub = counts.astype(np.int64)
        with np.errstate(over="ignore", invalid="ignore"):   # divergence is checked below
            states, y = integrator(self, x0, u, dt, n_sub)
            if y is None:
                y = self.outputs_along(states, u)
        self._check_divergence(time_s, dt, n_sub, states, y)
        alphas = np.column_stack([states, u])[:, self._alpha_pos]
        excess = self.domain_excess_rows(alphas)
        worst = int(np.argmax(excess))
        self.check_domain(alphas[worst], context=f"simulate at t={time_s[worst]:.6g} s")
        out = Table(time=time_s.copy())
        for name, column in zip(self.inputs, raw):
            out[name] = column.copy()
        for j, name in enumerate(self.outputs):
            out[name] = self.to_phys(name, y[:, j])
        return out

    def _check_input_rows(self, time_s, columns):
        """The input policy of :mod:`.domain` on every row: refuse the first bad value,
        warn once per input outside its soft range."""
        ranges = domain.input_ranges(self)
        bad = domain.first_refused(ranges, columns)
        if bad is not None:
            row, k = bad
            raise OutOfDomainError(f"simulate: row {row + 1} (t={time_s[row]:.6g} s): "
                                   + ranges[k].problem(float(columns[k][row])))
        for row, k in domain.outside_soft(ranges, columns):
            if self.inputs[k] in self.alpha:
                continue     # a scheduling input: check_domain warns about the same excursion
            LOG.warning("simulate: row %d (t=%.6g s): %s", row + 1, time_s[row],
                        ranges[k].warning(float(columns[k][row])))

    def _check_divergence(self, time_s, dt, n_sub, states, y):
        """Refuse a simulation whose states or outputs are not finite or beyond the
        divergence bands (:func:`.stability.divergence_bands`), naming the first such row."""
        low, high = stability.divergence_bands(self, self.survey())
        values = np.column_stack([states, y])
        with np.errstate(invalid="ignore"):
            bad = ~((values >= low) & (values <= high))
        rows = np.flatnonzero(np.any(bad, axis=1))
        if not rows.size:
            return
        row = int(rows[0])
        j = int(np.flatnonzero(bad[row])[0])
        names = tuple(self.states) + tuple(self.outputs)
        name = names[j]
        value = float(self.to_phys(name, values[row, j]))
        unit = self.units.get(name, "1")
        lo, hi = (float(self.to_phys(name, v)) for v in (low[j], high[j]))
        if row:
            step = (f"after interval {row} of {dt[row - 1]:.6g} s in {int(n_sub[row - 1])} RK4 "
                    f"step(s) of {dt[row - 1] / n_sub[row - 1]:.3g} s")
        else:
            step = "at the start"
        raise OutOfDomainError(
            f"simulate: the model diverged at row {row + 1} (t={time_s[row]:.6g} s), {step}: "
            f"{name} = {value:.6g} {unit}, expected a finite value in [{lo:.6g}, {hi:.6g}] "
            f"{unit} (its reference range widened by {stability.DIVERGENCE_SPANS:g} span); "
            f"check the model's stability or use a smaller dt_max")


def python_integrator(model, x0, u, dt, n_sub):
    """States at every row by the Python RK4 of :mod:`.integrate` (its fastest variant for
    *model*): the default integrator of :meth:`EMEModel.simulate`.

    Parameters
    ----------
    model : EMEModel
    x0 : numpy.ndarray
        ``(n,)`` states at the first row (normalised).
    u : numpy.ndarray
        ``(N, m)`` inputs (normalised).
    dt : numpy.ndarray
        ``(N - 1,)`` row intervals [s].
    n_sub : numpy.ndarray
        ``(N - 1,)`` RK4 sub-steps per interval (>= 1).

    Returns
    -------
    tuple
        ``(states, None)``: ``(N, n)`` normalised states; the outputs are left to
        :meth:`EMEModel.outputs_along`.
    """
    if model._kernel.linear:
        return integrate.linear_rk4_path(model, x0, u, dt, n_sub), None
    if model._kernel.one_state:
        return integrate.one_state_rk4_path(model, x0, u, dt, n_sub), None
    return integrate.rk4_path(model._kernel, x0, u, dt, n_sub), None
