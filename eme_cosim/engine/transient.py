"""Transient simulation: rotor dynamics with a per-step component match.

States are the spool speeds. At every evaluation of the state derivative the four match
unknowns (fan and HPC R-lines, HPT and LPT pressure ratios) are solved by the same
Newton-Broyden solver as the steady state, warm-started from the previous match with its
inverse Jacobian kept; the speeds then follow from each shaft's power imbalance::

    dn/dt = (P_turb eta_mech - P_comp) / (J omega) * 60 / (2 pi)

Integration uses a fixed internal step of at most ``dt_max_s``. The default ``"ab2"`` is the
second-order Adams-Bashforth method, which needs one match per step (the derivative one step
back is reused); after every input jump it restarts with one step of Heun's method (explicit
trapezoidal, second order, two matches), since the old derivative belongs to other inputs.
``"heun"`` and ``"rk4"`` are available as references. Each match is warm-started by a
secant (Broyden) model of how the match unknowns move with speeds and inputs. With the
compiled cycle the whole match runs in C (:mod:`.compiled_match`, the same bits); the Python
here is the reference and runs every match the C leaves to it.

Two properties make the simulator usable behind an FMI interface:

- the start is an equilibrium of the transient to round-off (see
  :meth:`TransientSimulator._polish_start`), not only to the steady solver's tolerance;
- reading (:attr:`~TransientSimulator.outputs`, :attr:`~TransientSimulator.derivatives`)
  never changes later results: the warm start moves only when a step uses a match, so an
  importer may read whenever it likes (a read's match is kept *pending* and reused by the
  next step if the inputs are then the same).
"""

import math

from ..data.stepping import substep_counts, substeps
from ..data.table import Table
from ..errors import ConvergenceError, InputDataError, OutOfDomainError
from .compiled_match import CompiledMatch
from .solver import BroydenNewton, InfeasibleIterate, dot, invert
from .turbofan import MATCH_UNKNOWNS, OUTPUTS, _MAX_STEP

#: Integration methods: "ab2" (default) is the second-order Adams-Bashforth method with one
#: match per step, restarted with a Heun step whenever an input jumps; "heun" is the explicit
#: trapezoidal rule (two matches per step); "rk4" the classical fourth-order method.
METHODS = ("ab2", "heun", "rk4")

#: Newton iterations allowed in each stage of the start polish (each stage stops as soon as
#: an iteration no longer lowers its residual: from the steady solver's 1e-9 the round-off
#: floor is reached in one to four).
POLISH_MAX_ITER = 8
#: Relative speed step of the polish's 2x2 finite-difference Jacobian of dn/dt: 1e-3 rpm,
#: large against the round-off of dn/dt (~1e-10 rpm/s against a change of ~1e-2 rpm/s).
POLISH_REL_STEP = 1e-7
#: Forward-difference step of the six-unknown polish stage, as the steady solver's.
POLISH_FD_STEP = 1e-6

_EVALUATION_ERRORS = (InfeasibleIterate, OutOfDomainError, ZeroDivisionError, OverflowError,
                      ValueError)


def _newton_to_roundoff(fun, x, steps, max_iter=POLISH_MAX_ITER):
    """Newton iterations on ``fun(x) = 0`` while they lower ``max |fun|``.

    Parameters
    ----------
    fun : callable
        ``fun(list_of_float) -> list_of_float``, as many values as unknowns.
    x : sequence of float
        Start point (already close to the root).
    steps : sequence of float
        Forward-difference step of each unknown for the Jacobian.
    max_iter : int
        Newton iterations allowed.

    Returns
    -------
    tuple
        ``(x, f)``: the point with the smallest ``max |fun|`` met and its values. An
        iteration that cannot be evaluated (or a singular Jacobian) ends the polish there.
    """
    x = list(x)
    f = fun(x)
    norm = max(abs(v) for v in f)
    size = len(x)
    for _ in range(max_iter):
        if norm == 0.0:
            break
        try:
            cols = []
            for j in range(size):
                xp = list(x)
                xp[j] += steps[j]
                cols.append([(a - b) / steps[j] for a, b in zip(fun(xp), f)])
            jinv = invert([[cols[j][i] for j in range(size)] for i in range(size)])
            xn = [a - dot(row, f) for a, row in zip(x, jinv)]
            fn = fun(xn)
        except _EVALUATION_ERRORS:
            break
        nn = max(abs(v) for v in fn)
        if not nn < norm:       # round-off floor reached (or NaN): keep the best point
            break
        x, f, norm = xn, fn, nn
    return x, f


class TransientSimulator:
    """Time stepping of the turbofan from a steady start.

    Parameters
    ----------
    engine : Turbofan
    W_f0, A_n0 : float
        Initial inputs [kg/s, m²]; the simulator starts on their steady state, polished to
        an equilibrium of the transient to round-off (:meth:`_polish_start`).
    dt_max_s : float
        Largest internal step [s].
    method : {"ab2", "heun", "rk4"}
    """

    def __init__(self, engine, W_f0, A_n0, dt_max_s=0.01, method="ab2"):
        if not (isinstance(dt_max_s, (int, float)) and math.isfinite(dt_max_s) and dt_max_s > 0):
            raise InputDataError(f"dt_max_s is {dt_max_s!r}; expected a positive step [s]")
        if method not in METHODS:
            raise InputDataError(f"method is {method!r}; expected one of {', '.join(METHODS)}")
        self.engine = engine
        self.dt_max_s = float(dt_max_s)
        self.method = method
        op = engine.steady_state(W_f0, A_n0)
        self.time_s = 0.0
        self.u = [op.inputs["W_f"], op.inputs["A_n"]]
        self.solver = BroydenNewton(4, tol=1e-9, max_step=_MAX_STEP[:4], names=MATCH_UNKNOWNS)
        x4, self.n = self._polish_start(op)
        self.solver.x = x4
        self._net = [0.0, 0.0]
        # secant predictor of the match unknowns (see _predict); z = normalised (n, u)
        sc = engine.scaling
        self._zs = (1.0 / engine.hp_shaft.n_design, 1.0 / engine.lp_shaft.n_design,
                    1.0 / sc.span("W_f"), 1.0 / sc.span("A_n"))
        self._sens = [[0.0] * 4 for _ in range(4)]
        self._z_last = None
        self._x_last = None
        # Every cache below belongs to the current speeds and names the inputs it was made
        # for, so set_inputs only changes self.u, and setting inputs back undoes a change.
        self._k = None          # (k, x, u): committed match at the current speeds, inputs u
        self._pending = None    # (k, x, u, match state after it): a read's match, uncommitted
        self._outputs = None    # (u, outputs)
        self._k_prev = None     # derivative one step back (Adams-Bashforth), None to restart
        self._h_prev = None
        self._u_end = None      # inputs at the end of the last sub-step (AB2 continues there)
        self.matches = 0
        self._cmatch = None     # the compiled match (.compiled_match), made on first use
        self._current_k()       # also checks the start on the maps

    def _polish_start(self, op):
        """Match unknowns and speeds of an equilibrium of the transient itself, next to *op*.

        The steady solve stops at max |residual| < 1e-9, which leaves |dn/dt| up to 1.9e-5
        rpm/s: a transient held at the start inputs drifted by up to 6.4e-9 (normalised) in
        20 s over the 10 x 10 grid. Two Newton stages take the start to round-off. First the
        six steady residuals (match and shaft power balances) to their floor (~1e-14). Then
        the speeds alone, with the match unknowns held, on dn/dt itself (the transient's own
        derivative, 2x2 finite-difference Jacobian): the match residual stays ~1e-14, far
        below the match tolerance, so the first match accepts the unknowns as they are, and
        |dn/dt| ends at the round-off of the cycle evaluation (~1e-10 rpm/s; the
        thermodynamic inversions are not smoother than that). A 0.01-s step then moves a
        speed by at most about an ulp (held 20 s: ~1e-13 normalised at most; measured in
        tests/engine/test_transient.py).

        Parameters
        ----------
        op : OperatingPoint
            The steady state of the start inputs (with ``op.unknowns``).

        Returns
        -------
        tuple
            ``(x4, n)``: the four match unknowns and the speeds ``[n_HC, n_LC]`` [rpm].
        """
        eng = self.engine
        w_f, a_n = self.u
        x6 = list(op.unknowns)
        x6, _ = _newton_to_roundoff(eng.steady_residuals(w_f, a_n), x6,
                                    [POLISH_FD_STEP * max(1.0, abs(v)) for v in x6])
        x4 = x6[:4]
        n = [x6[4] * eng.hp_shaft.n_design, x6[5] * eng.lp_shaft.n_design]
        match = [0.0]

        def dn_dt(speeds):
            res, net_hp, net_lp, _ = eng.evaluate(x4, w_f, a_n, speeds[0], speeds[1])
            match[0] = max(abs(v) for v in res)
            return [eng.hp_shaft.speed_derivative_net(speeds[0], net_hp),
                    eng.lp_shaft.speed_derivative_net(speeds[1], net_lp)]

        polished, _ = _newton_to_roundoff(dn_dt, n, [POLISH_REL_STEP * v for v in n])
        dn_dt(polished)
        # keep the speeds only if the held unknowns still match there with a wide margin
        # (always so far: ~1e-14), so that the first match takes them without iterating
        if match[0] < 1e-3 * self.solver.tol:
            n = polished
        return x4, n

    def __getstate__(self):
        """Picklable state (copy, deepcopy): the compiled match holds ctypes buffers, so it is
        left out and made again on first use."""
        state = self.__dict__.copy()
        state["_cmatch"] = None
        return state

    # -- core ---------------------------------------------------------------------------
    def _derivative(self, n, u):
        """dn/dt at speeds *n* and inputs *u*; solves the match (warm start)."""
        eng = self.engine
        w_f, a_n = u
        n_hc, n_lc = n
        net = self._net
        eng._sync_data()     # a change of the engine's data renews its copies (.watched)
        compiled = eng._compiled
        if compiled is not None:
            cm = self._cmatch
            if cm is None or cm.compiled is not compiled:
                cm = self._cmatch = CompiledMatch(self, compiled)
            got = cm.match(self, w_f, a_n, n_hc, n_lc)
            if got is not None:
                # the whole match in C, the same bits and counts as the Python below
                net[0], net[1] = got
                self.matches += 1
                return (eng.hp_shaft.speed_derivative_net(n_hc, got[0]),
                        eng.lp_shaft.speed_derivative_net(n_lc, got[1]))
            # left to the Python (a fresh Jacobian, a refused point, ...): nothing changed

        def fun(x):
            res, net_hp, net_lp, _ = eng.evaluate(x, w_f, a_n, n_hc, n_lc)
            net[0], net[1] = net_hp, net_lp
            return res

        inputs = {"W_f": w_f, "A_n": a_n, "n_HC": n_hc, "n_LC": n_lc, "time_s": self.time_s}
        z = (n_hc * self._zs[0], n_lc * self._zs[1], w_f * self._zs[2], a_n * self._zs[3])
        x_guess = self._predict(z)
        try:
            x, _, _ = self.solver.solve(fun, x_guess, inputs)
        except ConvergenceError:
            if self._x_last is None:
                raise
            # the secant prediction can be poor after a large input jump: restart from the
            # last converged match with a fresh Jacobian
            self.solver.jinv = None
            try:
                x, _, _ = self.solver.solve(fun, list(self._x_last), inputs)
            except ConvergenceError as exc:
                self._diagnose(exc, inputs)
                raise
        self._check_on_map(inputs)
        self._learn(z, x)
        # the solver's last evaluation is the converged point, so net[] belongs to it
        self.matches += 1
        return (eng.hp_shaft.speed_derivative_net(n_hc, net[0]),
                eng.lp_shaft.speed_derivative_net(n_lc, net[1]))

    def _diagnose(self, exc, inputs):
        """Raise OutOfDomainError when a failed match stalled beyond the maps."""
        x = exc.unknowns
        if not x:
            return
        try:
            self.engine.evaluate(x, inputs["W_f"], inputs["A_n"], inputs["n_HC"],
                                 inputs["n_LC"])
        except (InfeasibleIterate, OutOfDomainError, ValueError, OverflowError,
                ZeroDivisionError):
            return      # diagnosis only; the ConvergenceError stands
        try:
            self._check_on_map(inputs)
        except OutOfDomainError as off:
            raise off from exc

    def _check_on_map(self, inputs):
        """Refuse a match that used bounded extrapolation beyond a map (or a choked mixer)."""
        offs, mixer_sup = self.engine.last_off_map()
        if any(offs) or mixer_sup:
            names = [n for n, f in zip(("fan", "HPC", "HPT", "LPT"), offs) if f]
            if mixer_sup:
                names.append("mixer (choked inlet)")
            raise OutOfDomainError(
                f"transient at t={self.time_s:.4f} s left the map(s) of {', '.join(names)} "
                f"at {inputs}; expected operation inside the tabulated maps (no extrapolation)")

    def _predict(self, z):
        """Start point of the next match: last solution + secant sensitivity x (dn, du)."""
        x = self.solver.x
        if self._z_last is None:
            return list(x)
        dz = [a - b for a, b in zip(z, self._z_last)]
        return [xi + dot(row, dz) for xi, row in zip(x, self._sens)]

    def _learn(self, z, x):
        """Broyden (secant) update of d(match unknowns)/d(normalised speeds, inputs).

        The matrix is rebuilt, not changed in place: :meth:`_match_state` keeps references.
        """
        if self._z_last is not None:
            dz = [a - b for a, b in zip(z, self._z_last)]
            zz = dot(dz, dz)
            if zz > 1e-24:
                new = []
                for row, xi, xl in zip(self._sens, x, self._x_last):
                    f = ((xi - xl) - dot(row, dz)) / zz
                    new.append([mij + f * dj for mij, dj in zip(row, dz)])
                self._sens = new
        self._z_last = z
        self._x_last = list(x)

    # -- the match state: what a match reads and updates -------------------------------------
    def _match_state(self):
        """Snapshot of the warm start, by reference: a match replaces the solver's ``x`` and
        ``jinv`` and the predictor's parts with new lists and never changes them in place (a
        snapshot a step would corrupt shows in the bit-identity tests of reads)."""
        solver = self.solver
        return ((solver.x, solver.jinv), self._sens, self._z_last, self._x_last)

    def _restore_match_state(self, state):
        (self.solver.x, self.solver.jinv), self._sens, self._z_last, self._x_last = state

    @staticmethod
    def _copy_match_state(state):
        (x, jinv), sens, z_last, x_last = state
        return ((None if x is None else list(x),
                 None if jinv is None else [list(r) for r in jinv]),
                [list(r) for r in sens], None if z_last is None else tuple(z_last),
                None if x_last is None else list(x_last))

    def _current_k(self):
        """Derivative at the current state and inputs, committed to the match state.

        Matched lazily: after a step it is only needed if the next step keeps the inputs or
        the outputs are read, so an input jump right after a step costs no wasted match. A
        pending read at these inputs is committed instead of matching again, which is exactly
        the match this call would have made (same warm start, same inputs).
        """
        k = self._k
        if k is not None and k[2] == self.u:
            return k[0]
        pending = self._pending
        if pending is not None and pending[2] == self.u:
            self._restore_match_state(pending[3])
            k, x = pending[0], pending[1]
        else:
            k = self._derivative(self.n, self.u)
            x = list(self.solver.x)
        # a pending read at other inputs started from the warm start this commit replaced
        self._pending = None
        self._k = (k, x, list(self.u))
        return k

    def _peek(self):
        """``(k, x)`` at the current state and inputs without moving the warm start.

        A read that needs a match solves it from the committed warm start, keeps the result
        and the warm start after it as pending (see :meth:`_current_k`) and restores the
        warm start: whether and when an importer reads cannot change later results.
        """
        k = self._k
        if k is not None and k[2] == self.u:
            return k[0], k[1]
        pending = self._pending
        if pending is not None and pending[2] == self.u:
            return pending[0], pending[1]
        before = self._match_state()
        try:
            k = self._derivative(self.n, self.u)
            self._pending = (k, list(self.solver.x), list(self.u), self._match_state())
        finally:
            self._restore_match_state(before)
        return k, self._pending[1]

    def _substep(self, h, u0, u1):
        n, k1 = self.n, self._current_k()
        if (self.method == "ab2" and self._k_prev is not None and self._u_end == self.u
                and u0 == self.u):
            # variable-step Adams-Bashforth 2: one match per step
            r = 0.5 * h / self._h_prev
            kp = self._k_prev
            new = [n[i] + h * ((1.0 + r) * k1[i] - r * kp[i]) for i in range(2)]
        elif self.method in ("heun", "ab2"):
            n_p = [n[0] + h * k1[0], n[1] + h * k1[1]]
            k2 = self._derivative(n_p, u1)
            new = [n[0] + 0.5 * h * (k1[0] + k2[0]), n[1] + 0.5 * h * (k1[1] + k2[1])]
        else:
            um = [0.5 * (a + b) for a, b in zip(u0, u1)]
            k2 = self._derivative([n[0] + 0.5 * h * k1[0], n[1] + 0.5 * h * k1[1]], um)
            k3 = self._derivative([n[0] + 0.5 * h * k2[0], n[1] + 0.5 * h * k2[1]], um)
            k4 = self._derivative([n[0] + h * k3[0], n[1] + h * k3[1]], u1)
            new = [n[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]) for i in range(2)]
        self.n = new
        self.u = list(u1)
        self._u_end = list(u1)
        self._k_prev, self._h_prev = k1, h
        self._k = self._pending = self._outputs = None     # all belonged to the old speeds

    def set_inputs(self, W_f, A_n):
        """Change the inputs at the current instant (speeds continuous).

        The match at new inputs is solved lazily, when a step or a read needs it. Inputs that
        differ from those the last sub-step ended with restart the multistep method (an input
        jump); setting them back before the next step undoes the jump.

        Parameters
        ----------
        W_f : float
            Fuel flow [kg/s].
        A_n : float
            Nozzle throat area [m²].
        """
        self.u = list(self.engine.check_inputs(W_f, A_n))

    @property
    def flight(self):
        """The flight condition (:class:`~.ambient.FlightCondition`) of the engine now."""
        return self.engine.flight

    def set_flight_condition(self, flight, W_f=None, A_n=None):
        """Change the flight condition at the current instant (speeds continuous).

        Everything cached for the old condition is dropped and the multistep method restarts
        (the derivative jumps with the ambient); the inputs are checked again, since the
        fuel-flow limits scale with the condition.

        Parameters
        ----------
        flight : FlightCondition or dict
            The new condition (see :meth:`Turbofan.set_flight_condition`).
        W_f, A_n : float, optional
            Inputs set at the same instant (as :meth:`set_inputs`, but checked at the new
            condition only: a fuel flow valid at the new condition may lie outside the old
            one's limits, and the old one inside the new one's). Default: keep that input
            (each on its own).
        """
        eng = self.engine
        before = eng.flight
        fc = eng.set_flight_condition(flight)
        if fc != before or W_f is not None or A_n is not None:
            given = (self.u[0] if W_f is None else W_f, self.u[1] if A_n is None else A_n)
            try:
                u = list(eng.check_inputs(*given))
            except Exception:
                eng.set_flight_condition(before)
                raise
            if fc != before:
                self._k = self._pending = self._outputs = None
                self._k_prev = self._h_prev = self._u_end = None
                self.solver.jinv = None
            self.u = u
        return fc

    def step(self, W_f, A_n, dt_s):
        """Advance by *dt_s* [s] with the inputs held at (W_f, A_n), in sub-steps <= dt_max_s.

        Parameters
        ----------
        W_f : float
            Fuel flow [kg/s], held over the step.
        A_n : float
            Nozzle throat area [m²], held over the step.
        dt_s : float
            Step [s], positive.
        """
        self.advance(W_f, A_n, W_f, A_n, dt_s)

    def advance(self, W_f0, A_n0, W_f1, A_n1, dt_s):
        """Advance by *dt_s* [s] with inputs ramping linearly from (W_f0, A_n0) to (W_f1, A_n1).

        Parameters
        ----------
        W_f0, A_n0 : float
            Inputs at the start of the interval [kg/s, m²].
        W_f1, A_n1 : float
            Inputs at its end [kg/s, m²].
        dt_s : float
            Interval [s], positive.
        """
        if not (math.isfinite(dt_s) and dt_s > 0):
            raise InputDataError(f"dt_s is {dt_s!r}; expected a positive time step [s]")
        u0 = list(self.engine.check_inputs(W_f0, A_n0))
        # held inputs (every step of a ZOH run) are checked once
        u1 = u0 if (W_f1 is W_f0 and A_n1 is A_n0) else list(self.engine.check_inputs(W_f1, A_n1))
        self.u = list(u0)       # what set_inputs(*u0) would set, without a third check
        n_sub, h = substeps(dt_s, self.dt_max_s)
        for i in range(n_sub):
            f0, f1 = i / n_sub, (i + 1) / n_sub
            ua = [a + f0 * (b - a) for a, b in zip(u0, u1)]
            ub = [a + f1 * (b - a) for a, b in zip(u0, u1)]
            self._substep(h, ua, ub)
        self.time_s += dt_s

    # -- results ------------------------------------------------------------------------
    @property
    def outputs(self):
        """Output name -> value (physical units) at the current time, states and inputs.

        Reading has no effect on later results (see :meth:`_peek`).
        """
        return dict(self._output_row())

    def _output_row(self):
        """The outputs (:attr:`outputs`), cached for the current inputs; not to be changed."""
        cached = self._outputs
        if cached is None or cached[0] != self.u:
            _, x = self._peek()
            cached = self._outputs = (list(self.u), self.engine.last_outputs(
                x, self.u[0], self.u[1], self.n[0], self.n[1]))
        return cached[1]

    @property
    def derivatives(self):
        """(dn_HC/dt, dn_LC/dt) [rpm/s] at the current state and inputs (a read, as
        :attr:`outputs`)."""
        return tuple(self._peek()[0])

    def get_state(self):
        """Complete state (time, speeds, inputs, solver warm start, pending read):
        :meth:`set_state` repeats bit for bit. Everything is a fresh copy (tuples of floats
        aside), so the simulator can go on while the state is kept."""
        k, pending = self._k, self._pending
        return {"time_s": self.time_s, "n": list(self.n), "u": list(self.u),
                "flight": self.engine.flight.as_dict(),
                "u_end": None if self._u_end is None else list(self._u_end),
                "k": None if k is None else (tuple(k[0]), list(k[1]), list(k[2])),
                "solver": self.solver.get_state(),
                "k_prev": None if self._k_prev is None else tuple(self._k_prev),
                "h_prev": self._h_prev,
                "predictor": ([list(r) for r in self._sens], self._z_last,
                              None if self._x_last is None else list(self._x_last)),
                "pending": None if pending is None else (
                    tuple(pending[0]), list(pending[1]), list(pending[2]),
                    self._copy_match_state(pending[3]))}

    def set_state(self, state):
        """Restore a state from :meth:`get_state`."""
        self.engine.set_flight_condition(state["flight"])
        self.time_s = state["time_s"]
        self.n = list(state["n"])
        self.u = list(state["u"])
        self._u_end = None if state["u_end"] is None else list(state["u_end"])
        k = state["k"]
        self._k = None if k is None else (tuple(k[0]), list(k[1]), list(k[2]))
        self._k_prev = None if state["k_prev"] is None else tuple(state["k_prev"])
        self._h_prev = state["h_prev"]
        self.solver.set_state(state["solver"])
        sens, z_last, x_last = state["predictor"]
        self._sens = [list(r) for r in sens]
        self._z_last = None if z_last is None else tuple(z_last)
        self._x_last = None if x_last is None else list(x_last)
        pending = state["pending"]
        self._pending = None if pending is None else (
            tuple(pending[0]), list(pending[1]), list(pending[2]),
            self._copy_match_state(pending[3]))
        self._outputs = None


#: Most internal steps one :func:`simulate` call takes (about 20 min of CPU at ~0.13 ms a
#: step): a CSV whose time column spans 1e7 s would otherwise run for days without a word.
MAX_TRANSIENT_STEPS = 10_000_000


def simulate(engine, time_s, W_f, A_n, dt_max_s=0.01, interp="zoh", progress=None,
             method="ab2"):
    """Transient response to sampled input histories.

    Parameters
    ----------
    engine : Turbofan
    time_s, W_f, A_n : array-like
        Sample times [s] (strictly increasing) and inputs [kg/s, m²].
    dt_max_s : float
        Largest internal step [s].
    interp : {"zoh", "linear"}
        Inputs held from one sample to the next, or interpolated linearly.
    progress : eme_cosim.progress.Progress-like, optional
        Object with ``update(n)``; called once per row.
    method : str
        Integration method, see :data:`METHODS`.

    Returns
    -------
    Table
        ``time, W_f, A_n`` and every output, one row per input row, physical units. The
        first row is the steady state of the first inputs.
    """
    import numpy as np

    t = np.asarray(time_s, dtype=float)
    wf = np.asarray(W_f, dtype=float)
    an = np.asarray(A_n, dtype=float)
    if not (t.ndim == wf.ndim == an.ndim == 1 and t.size == wf.size == an.size and t.size):
        raise InputDataError(f"time_s, W_f, A_n must be 1-D of equal non-zero length; got "
                             f"{t.shape}, {wf.shape}, {an.shape}")
    if interp not in ("zoh", "linear"):
        raise InputDataError(f"interp is {interp!r}; expected 'zoh' or 'linear'")
    steps = np.diff(t)
    if np.any(~(steps > 0)):
        r = int(np.flatnonzero(~(steps > 0))[0]) + 1
        raise InputDataError(f"time_s row {r + 1}: {t[r]!r} does not exceed {t[r - 1]!r}; "
                             f"expected strictly increasing time")
    sim = TransientSimulator(engine, float(wf[0]), float(an[0]), dt_max_s=dt_max_s,
                             method=method)
    with np.errstate(over="ignore"):    # an infinite count is refused just below
        total = float(np.sum(substep_counts(steps, sim.dt_max_s)))
    if not total <= MAX_TRANSIENT_STEPS:
        k = int(np.argmax(steps))
        raise InputDataError(
            f"time_s: {total:.3g} internal steps of at most {sim.dt_max_s:.3g} s needed (span "
            f"{t[-1] - t[0]:.6g} s, largest interval {steps[k]:.6g} s at rows {k + 1}-{k + 2}); "
            f"expected at most {MAX_TRANSIENT_STEPS} (use a larger dt_max or split the path)")
    # Python floats and lists in the loop (numpy scalar indexing costs more than a step's
    # bookkeeping); the same values as indexing the arrays
    tl, wl, al = t.tolist(), wf.tolist(), an.tolist()
    columns = [[] for _ in OUTPUTS]

    def record():
        row = sim._output_row()
        for column, name in zip(columns, OUTPUTS):
            column.append(row[name])
        if progress is not None:
            progress.update(1)

    record()
    for i in range(1, t.size):
        dt = tl[i] - tl[i - 1]
        if interp == "zoh":
            sim.step(wl[i - 1], al[i - 1], dt)
            sim.set_inputs(wl[i], al[i])
        else:
            sim.advance(wl[i - 1], al[i - 1], wl[i], al[i], dt)
        record()
    out = {name: np.array(column, dtype=float) for name, column in zip(OUTPUTS, columns)}
    table = Table(time=t, W_f=wf, A_n=an)
    for name in OUTPUTS:
        table[name] = out[name]
    return table
