"""Compiled transient match: one call of :meth:`TransientSimulator._derivative
<.transient.TransientSimulator._derivative>`'s match in C, bit-identical to the Python.

``eme_match`` in ``cycle.c.in`` runs the secant prediction (``_predict``), the Newton-Broyden
iterations of :meth:`.solver.BroydenNewton.solve` from the warm inverse Jacobian (step limit,
acceptance test, Broyden update), the off-map check and the secant learning (``_learn``) on
the compiled evaluation, operation by operation in the Python's order. It covers the common
path only: the warm inverse Jacobian exists and every step is accepted. Anywhere else (no
inverse Jacobian, an evaluation the C refuses, a step not accepted, the iteration limit, a
converged point off the maps) it returns non-zero without writing anything, and the Python
runs the same match from the same state; so results, counters (``solver.evaluations``,
``solver.jacobians``, ``matches``) and exceptions are those of the Python path.

The match state (solver ``x`` and ``jinv``, the predictor's ``_sens``, ``_z_last``,
``_x_last``) stays in Python objects, replaced after every match and never changed in place
(:meth:`~.transient.TransientSimulator._match_state` keeps references). The C reads it from a
buffer that is repacked only when one of those objects is not the one the last compiled match
made (another match path, a restored or set state).
"""

import ctypes

_D = ctypes.c_double
#: Layout of the state buffer (``S_*`` in ``cycle.c.in``).
S_LEN = 46
S_JINV, S_SENS, S_ZLAST, S_XLAST, S_HAS_JINV, S_HAS_ZLAST = 4, 20, 36, 40, 44, 45


class CompiledMatch:
    """The compiled match bound to one simulator and its engine's compiled cycle.

    Parameters
    ----------
    sim : TransientSimulator
        The simulator whose match this runs (solver tolerances, predictor scaling).
    compiled : CompiledCycle
        Its engine's compiled evaluation (:mod:`.compiled_cycle`).
    """

    def __init__(self, sim, compiled):
        self.compiled = compiled
        self.fn = compiled.fn.match
        self._set_params(sim)
        self.state = (_D * S_LEN)()
        self.results = (_D * 4)()
        self._held = None       # the Python objects the state buffer holds

    def _set_params(self, sim):
        """Copy the solver's settings and the predictor scaling into the parameter buffer
        (again whenever a setting of the live solver changed, :meth:`match`)."""
        solver = sim.solver
        self._settings = (solver.tol, solver.max_iter, list(solver.max_step))
        self.params = (_D * 10)(solver.tol, solver.max_iter, *solver.max_step, *sim._zs)

    def _pack(self, sim):
        solver, s = sim.solver, self.state
        s[0:4] = solver.x
        jinv = solver.jinv
        if jinv is not None:
            s[S_JINV:S_SENS] = jinv[0] + jinv[1] + jinv[2] + jinv[3]
        s[S_HAS_JINV] = 0.0 if jinv is None else 1.0
        sens = sim._sens
        s[S_SENS:S_ZLAST] = sens[0] + sens[1] + sens[2] + sens[3]
        z_last = sim._z_last
        if z_last is not None:
            s[S_ZLAST:S_XLAST] = z_last
            s[S_XLAST:S_HAS_JINV] = sim._x_last
        s[S_HAS_ZLAST] = 0.0 if z_last is None else 1.0

    def match(self, sim, w_f, a_n, n_hc, n_lc):
        """Run one match of *sim* at inputs and speeds; update its state as the Python would.

        Parameters
        ----------
        sim : TransientSimulator
            The simulator (its solver and predictor state are read and replaced).
        w_f, a_n, n_hc, n_lc : float
            Inputs [kg/s, m²] and speeds [rpm] of the match.

        Returns
        -------
        tuple or None
            ``(net_hp, net_lp)`` [W] of the converged match, or ``None`` where the C left
            the match to the Python (nothing changed then).
        """
        solver = sim.solver
        tol, max_iter, max_step = self._settings
        if solver.tol != tol or solver.max_iter != max_iter or solver.max_step != max_step:
            self._set_params(sim)
        held = self._held
        if (held is None or held[0] is not solver.x or held[1] is not solver.jinv
                or held[2] is not sim._sens or held[3] is not sim._z_last
                or held[4] is not sim._x_last):
            self._pack(sim)
        compiled = self.compiled
        buf = compiled.spare
        res = self.results
        try:
            status = self.fn(compiled.address, self.params, self.state, w_f, a_n, n_hc, n_lc,
                             res, buf)
        except ctypes.ArgumentError:    # not a float for ctypes (e.g. a numpy integer)
            return None
        if status:
            return None
        s = self.state
        x = s[0:4]
        solver.x = x
        if s[S_HAS_JINV]:
            solver.jinv = [s[4:8], s[8:12], s[12:16], s[16:20]]
        if res[3]:
            sim._sens = [s[20:24], s[24:28], s[28:32], s[32:36]]
        z_last = sim._z_last = tuple(s[S_ZLAST:S_XLAST])
        x_last = sim._x_last = s[S_XLAST:S_HAS_JINV]
        self._held = (x, solver.jinv, sim._sens, z_last, x_last)
        solver.evaluations += int(res[2])
        # the last evaluation is the converged point, as after the Python's solve
        sim.engine._keep_compiled(buf, x, w_f, a_n, n_hc, n_lc)
        return res[0], res[1]
