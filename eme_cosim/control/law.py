"""The reference control law (the spec of the controller FMU's C code).

Everything inside is normalised by the controller's scaling (``x_n = (x - low)/(high - low)``,
the EME model's); inputs and outputs are physical. One call of :meth:`ControlLaw.step`
advances the controller by one sample period ``h`` with its inputs held (sample and hold):

1. set points from the power lever: ``PLA`` (clamped to [0, 1]) interpolated in the set-point
   schedule gives the feed-forward inputs ``u_ff = (W_f, A_n)``, the state ``n_HC_ref`` and the
   references ``r = (n_LC_ref, EPR_ref + EPR_offset)``;
2. gains interpolated (piecewise linear, clamped) in the gain schedule at the *measured*
   ``n_LC`` (the scheduling variable): ``K`` (2 x 6, LQI on ``xi = (n_HC - n_HC_ref, n_LC -
   n_LC_ref, a_W_f - W_f_ff, a_A_n - A_n_ff, z_n_LC, z_EPR)``, ``z' = r - y``) and the limit
   regulator gains ``g_T_t4``, ``g_n_HC``;
3. main commands ``u_main = u_ff + v - K[:, :4] dev`` (``v`` the integrators, integrated
   *after* the gain so that changing gains does not bump the command);
4. limit protection on W_f: incremental integral limit regulators ``c_k = c_prev + h g_k
   (limit_k - y_k)`` (T_t4 max, n_HC max), a min selector ``min(u_main_W_f, c_T_t4, c_n_HC)``
   and the W_f / A_n range clamps; the selected loop is reported (0 main, 1 T_t4, 2 n_HC);
5. integrators ``v += h (-K[:, 4:] e + (c - u_main) / tau_aw)`` with ``e = r_m - y``, the
   error from a reference model ``r_m`` (first-order lag of ``r``, time constant
   ``reference_tau_s``: a two-degree-of-freedom design, the feed-forward takes the raw
   set points, the integrators the lagged ones, so they do not wind up on a ramp);: back-calculation anti-windup,
   back-calculation anti-windup, which also makes the transfer between the main loop and a
   limit loop bumpless;
6. actuators: first-order lags (time constant ``tau``, exact discretisation ``1 - exp(-h /
   tau)``) with a rate limit and the position limits (the range); their positions are the
   outputs ``W_f``, ``A_n``.

Runtime module: standard library only (plain floats, the order of operations the C follows).
"""

import math

from ..data.variables import ENGINE_INPUTS

#: Columns of the gain matrix K (the LQI state, in this order).
GAIN_STATES = ("n_HC", "n_LC", "act_W_f", "act_A_n", "int_n_LC", "int_EPR")
#: Columns of the set-point schedule besides PLA (normalised).
SETPOINT_COLUMNS = ("W_f", "A_n", "n_HC", "n_LC", "EPR")
#: Inputs of the law (physical), in the controller FMU's order.
LAW_INPUTS = ("PLA", "EPR_offset", "n_HC", "n_LC", "EPR", "T_t4")
#: Outputs (physical actuator positions), then the selected W_f loop.
LAW_OUTPUTS = ("W_f", "A_n", "W_f_loop", "n_LC_ref", "EPR_ref")
#: Measured plant outputs the law reads.
MEASURED = ("n_HC", "n_LC", "EPR", "T_t4")


def _interp(xs, ys, x):
    """Piecewise-linear interpolation in increasing *xs*, clamped at the ends."""
    if x <= xs[0]:
        return ys[0]
    last = len(xs) - 1
    if x >= xs[last]:
        return ys[last]
    k = 0
    while xs[k + 1] < x:
        k += 1
    w = (x - xs[k]) / (xs[k + 1] - xs[k])
    return ys[k] + w * (ys[k + 1] - ys[k])


def _clamp(x, low, high):
    return low if x < low else (high if x > high else x)


class ControlLaw:
    """The discrete control law of one controller (see the module docstring).

    Parameters
    ----------
    controller : Controller
        A validated controller (:mod:`.controller_file`).
    step_s : float
        The sample period h [s].
    """

    def __init__(self, controller, step_s):
        c = controller
        self.h = float(step_s)
        self.scaling = {k: (float(v[0]), float(v[1])) for k, v in c.scaling.items()}
        sp = c.setpoints
        self.pla = [float(x) for x in sp["PLA"]]
        self.sp = {k: [float(x) for x in sp[k]] for k in SETPOINT_COLUMNS}
        gs = c.gains
        self.sigma = [float(x) for x in gs["n_LC"]]
        self.K = [[[float(x) for x in row] for row in k] for k in gs["K"]]
        self.g_t4 = [float(x) for x in gs["g_T_t4"]]
        self.g_nhc = [float(x) for x in gs["g_n_HC"]]
        lim = c.limits
        self.t4_max = self._norm("T_t4", lim["T_t4_max"])
        self.nhc_max = self._norm("n_HC", lim["n_HC_max"])
        self.range = [(self._norm("W_f", lim["W_f"][0]), self._norm("W_f", lim["W_f"][1])),
                      (self._norm("A_n", lim["A_n"][0]), self._norm("A_n", lim["A_n"][1]))]
        act = c.actuators
        self.lag = [1.0 - math.exp(-self.h / float(act[n]["tau_s"])) for n in ENGINE_INPUTS]
        self.rate = [float(act[n]["rate_per_s"]) / self._span(n) * self.h
                     for n in ENGINE_INPUTS]
        self.tau_aw = float(c.anti_windup_tau_s)
        self.ref_lag = 1.0 - math.exp(-self.h / float(c.reference_tau_s))
        self.a = [0.0, 0.0]       # actuator positions (normalised)
        self.c = [0.0, 0.0]       # last commands (after selector and clamps)
        self.v = [0.0, 0.0]       # integrators (in command units)
        self.loop = 0
        self.refs = (0.0, 0.0)    # (n_LC_ref, EPR_ref) normalised, of the last inputs
        self.rm = [0.0, 0.0]      # reference model (the integrators' references)

    def _span(self, name):
        low, high = self.scaling[name]
        return high - low

    def _norm(self, name, value):
        low, high = self.scaling[name]
        return (float(value) - low) / (high - low)

    def _phys(self, name, value_n):
        low, high = self.scaling[name]
        return low + value_n * (high - low)

    def _setpoints(self, pla, epr_offset):
        p = _clamp(pla, 0.0, 1.0)
        s = {k: _interp(self.pla, self.sp[k], p) for k in SETPOINT_COLUMNS}
        s["EPR"] = s["EPR"] + epr_offset / self._span("EPR")
        self.refs = (s["n_LC"], s["EPR"])
        return s

    def _gains(self, n_lc):
        k = [[_interp(self.sigma, [g[i][j] for g in self.K], n_lc) for j in range(6)]
             for i in range(2)]
        return k, _interp(self.sigma, self.g_t4, n_lc), _interp(self.sigma, self.g_nhc, n_lc)

    def _main(self, s, y, K):
        dev = (y[0] - s["n_HC"], y[1] - s["n_LC"], self.a[0] - s["W_f"], self.a[1] - s["A_n"])
        ff = (s["W_f"], s["A_n"])
        return [ff[i] + self.v[i] - (K[i][0] * dev[0] + K[i][1] * dev[1] + K[i][2] * dev[2]
                                     + K[i][3] * dev[3]) for i in range(2)]

    def _measured(self, inputs):
        return [self._norm(n, inputs[n]) for n in MEASURED]

    def initialise(self, inputs, W_f, A_n):
        """Start in equilibrium with the commands (*W_f*, *A_n*) (bumpless start).

        Parameters
        ----------
        inputs : mapping
            The law's inputs (:data:`LAW_INPUTS`, physical) at the start.
        W_f, A_n : float
            The plant's inputs at the start [kg/s, m²]: actuators, commands and integrators
            are set so that the main loop commands exactly these.
        """
        u0 = [self._norm("W_f", W_f), self._norm("A_n", A_n)]
        self.a = list(u0)
        self.c = list(u0)
        self.v = [0.0, 0.0]
        y = self._measured(inputs)
        s = self._setpoints(float(inputs["PLA"]), float(inputs["EPR_offset"]))
        K, _, _ = self._gains(y[1])
        main = self._main(s, y, K)
        self.v = [u0[i] - main[i] for i in range(2)]
        self.rm = [s["n_LC"], s["EPR"]]
        self.loop = 0

    def outputs(self):
        """Actuator positions ``W_f`` [kg/s], ``A_n`` [m²], the selected loop ``W_f_loop``
        (0 main, 1 T_t4, 2 n_HC) and the references ``n_LC_ref`` [rpm], ``EPR_ref`` of the
        last inputs."""
        return {"W_f": self._phys("W_f", self.a[0]), "A_n": self._phys("A_n", self.a[1]),
                "W_f_loop": self.loop, "n_LC_ref": self._phys("n_LC", self.refs[0]),
                "EPR_ref": self._phys("EPR", self.refs[1])}

    def step(self, inputs):
        """Advance one sample period with *inputs* (physical, :data:`LAW_INPUTS`) held.

        Parameters
        ----------
        inputs : mapping
            PLA [-], EPR_offset [-] and the measurements n_HC, n_LC [rpm], EPR [-], T_t4 [K].

        Returns
        -------
        dict
            :meth:`outputs` after the step.
        """
        h = self.h
        y = self._measured(inputs)
        s = self._setpoints(float(inputs["PLA"]), float(inputs["EPR_offset"]))
        K, g_t4, g_nhc = self._gains(y[1])
        # integral action on the error from the reference model (a first-order lag of the
        # references): the integrators do not wind up while the plant follows a ramp
        self.rm = [self.rm[0] + self.ref_lag * (s["n_LC"] - self.rm[0]),
                   self.rm[1] + self.ref_lag * (s["EPR"] - self.rm[1])]
        e = (self.rm[0] - y[1], self.rm[1] - y[2])
        main = self._main(s, y, K)
        c_t4 = self.c[0] + h * g_t4 * (self.t4_max - y[3])
        c_nhc = self.c[0] + h * g_nhc * (self.nhc_max - y[0])
        sel, loop = main[0], 0
        if c_t4 < sel:
            sel, loop = c_t4, 1
        if c_nhc < sel:
            sel, loop = c_nhc, 2
        cmd = [_clamp(sel, *self.range[0]), _clamp(main[1], *self.range[1])]
        for i in range(2):
            self.v[i] += h * (-(K[i][4] * e[0] + K[i][5] * e[1])
                              + (cmd[i] - main[i]) / self.tau_aw)
        self.c = cmd
        self.loop = loop
        for i in range(2):
            d = _clamp(self.lag[i] * (cmd[i] - self.a[i]), -self.rate[i], self.rate[i])
            self.a[i] = _clamp(self.a[i] + d, *self.range[i])
        return self.outputs()

    def get_state(self):
        """The complete state (a list of floats) for :meth:`set_state`."""
        return (list(self.a) + list(self.c) + list(self.v) + list(self.rm)
                + [float(self.loop)])

    def set_state(self, state):
        """Restore a state from :meth:`get_state`.

        Parameters
        ----------
        state : sequence of float
        """
        state = [float(x) for x in state]
        self.a, self.c, self.v, self.rm = state[0:2], state[2:4], state[4:6], state[6:8]
        self.loop = int(state[8])
