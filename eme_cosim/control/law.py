"""The reference control law (the spec of the controller FMU's C code).

Everything inside is normalised by the controller's scaling (``x_n = (x - low)/(high - low)``,
the EME model's); inputs and outputs are physical. One call of :meth:`ControlLaw.step`
advances the controller by one sample period ``h`` with its inputs held (sample and hold);
``h`` is the step of that call, as the controller FMU takes each doStep's (lags and rate
limits recomputed when it changes: :meth:`ControlLaw._use_step`):

0. sensors: each measurement passes a first-order lag (time constant ``sensor_tau_s[name]``,
   exact discretisation ``1 - exp(-h / tau)``, :func:`exp_libc`; 0 s: none), started at the measured values;
   everything below uses the lagged measurements ``y``;
1. set points from the power lever: ``PLA`` (clamped to [0, 1]) interpolated in the set-point
   schedule gives the feed-forward inputs ``u_ff = (W_f, A_n)``, the state ``n_HC_ref`` and the
   references ``r = (n_LC_ref, EPR_ref + EPR_offset)``;
2. gains interpolated (piecewise linear, clamped) in the gain schedule at the *measured*
   ``n_LC`` (the scheduling variable): ``K`` (2 x 6, LQI on ``xi = (n_HC - n_HC_ref, n_LC -
   n_LC_ref, a_W_f - W_f_ff, a_A_n - A_n_ff, z_n_LC, z_EPR)``, ``z' = r - y``) and the limit
   regulator gains ``g_T_t4``, ``g_n_HC``;
3. main commands ``u_main = u_ff + v - K[:, :4] dev`` (``v`` the integrators, integrated
   *after* the gain so that changing gains does not bump the command);
4. limit protection on W_f: incremental integral limit regulators ``c_k = b + h g_k
   (limit_k - y_k)`` (T_t4 max, n_HC max), integrating from ``b = min(c_prev, a_W_f)`` (the
   last command or, when the command ran ahead of the rate-limited actuator, the fuel flow
   delivered), a min selector ``min(u_main_W_f, c_T_t4, c_n_HC)`` and the W_f / A_n range
   clamps; the selected loop is reported (0 main, 1 T_t4, 2 n_HC). A limit regulator is a
   candidate of the selector only while its output is within ``limit_bands[name]``
   (normalised) of its limit: an incremental integral regulator caps the *rate* of the W_f
   rise at ``g_k (limit_k - y_k)``, so without the band it took over during any fast enough
   fuel rise however far from its limit (a 5 % PLA step at mid power was capped by the n_HC
   loop with n_HC 300 rpm below its maximum, which doubled the settling time);
5. integrators ``v += h (-K[:, 4:] e + (c - u_main) / tau_aw)`` with ``e = r_m - y``, the
   error from a reference model ``r_m`` (first-order lag of ``r``, time constant
   ``reference_tau_s``: a two-degree-of-freedom design, the feed-forward takes the raw set
   points, the integrators the lagged ones, so they do not wind up on a ramp), and
   back-calculation anti-windup, which also makes the transfer between the main loop and a
   limit loop bumpless;
6. actuators: first-order lags (time constant ``tau``, exact discretisation ``1 - exp(-h /
   tau)``) with a rate limit and the position limits (the range); their positions are the
   outputs ``W_f``, ``A_n``.

Runtime module: standard library only (plain floats, the order of operations the C follows).
"""

import math

from ..data.variables import ENGINE_INPUTS
from ..errors import OutOfDomainError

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
#: The limit regulators (limited output, the order of the W_f_loop codes 1, 2).
LIMITED = ("T_t4", "n_HC")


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


#: exp() without libm (the controller FMU's library depends on libc only: a host that does
#: not link libm cannot load a library with an unresolved ``exp``, which is what ``fmpy
#: compile``'s CMake build gives). fdlibm's split of ln 2 and a degree-14 Taylor series on
#: ``|r| <= ln(2)/2`` (truncation 4e-18) by multiplications with the reciprocals
#: :data:`EXP_INVERSES` (no divisions: an importer whose step sizes differ by round-off
#: makes the FMU recompute its lag coefficients every step): within 1 ulp of ``math.exp``;
#: the C repeats it operation by operation, so the law and the FMU stay bit-identical.
LN2_HI = 6.93147180369123816490e-01
LN2_LO = 1.90821492927058770002e-10
INV_LN2 = 1.44269504088896338700e+00
EXP_TERMS = 14
EXP_INVERSES = tuple(1.0 / n if n else 0.0 for n in range(EXP_TERMS + 1))


def exp_libc(x):
    """``exp(x)`` for ``x <= 0`` as the controller FMU computes it (see :data:`EXP_TERMS`).

    Parameters
    ----------
    x : float
        <= 0 (the lags' ``-h / tau``); below -745 the result is 0.
    """
    if x < -745.0:
        return 0.0
    k = int(x * INV_LN2 - 0.5)
    r = (x - k * LN2_HI) - k * LN2_LO
    p = 1.0
    n = EXP_TERMS
    while n > 0:
        p = 1.0 + r * p * EXP_INVERSES[n]
        n -= 1
    while k < 0:
        p = p * 0.5
        k += 1
    return p


def _clamp(x, low, high):
    return low if x < low else (high if x > high else x)


class ControlLaw:
    """The discrete control law of one controller (see the module docstring).

    Parameters
    ----------
    controller : Controller
        A validated controller (:mod:`.controller_file`).
    step_s : float
        The nominal sample period h [s]: the step of a :meth:`step` call that gives none.

    Raises
    ------
    OutOfDomainError
        If *step_s* is not a finite number > 0 (:meth:`_use_step`, the one check).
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
        self.tau_act = [float(act[n]["tau_s"]) for n in ENGINE_INPUTS]
        self.rate_per_s = [float(act[n]["rate_per_s"]) / self._span(n) for n in ENGINE_INPUTS]
        self.band = [float(c.limit_bands[n]) for n in LIMITED]
        self.tau_sensor = [float(c.sensor_tau_s[n]) for n in MEASURED]
        self.tau_aw = float(c.anti_windup_tau_s)
        self.tau_ref = float(c.reference_tau_s)
        self._step_h = None
        self._use_step(self.h)
        self.a = [0.0, 0.0]       # actuator positions (normalised)
        self.c = [0.0, 0.0]       # last commands (after selector and clamps)
        self.v = [0.0, 0.0]       # integrators (in command units)
        self.loop = 0
        self.refs = (0.0, 0.0)    # (n_LC_ref, EPR_ref) normalised, of the last inputs
        self.rm = [0.0, 0.0]      # reference model (the integrators' references)
        self.ys = [0.0, 0.0, 0.0, 0.0]  # lagged measurements (normalised, MEASURED order)

    def _use_step(self, h):
        """The coefficients of a step of *h* seconds (recomputed only when *h* changes).

        The one rule of the law and the C FMU: every step uses its own h (an importer's
        communication steps may vary, or differ by round-off), in the lags ``1 - exp(-h /
        tau)`` and the rate limits ``rate h``. Also the one check of a step (the constructor's
        and every :meth:`step`'s): a new *h* must be a finite number > 0 (the lags would
        otherwise be 0, negative or NaN and the state wrong without an error).
        """
        if h == self._step_h:
            return
        if not (h > 0.0 and math.isfinite(h)):
            raise OutOfDomainError(f"control law step step_s is {h!r}; expected a finite "
                                   f"number > 0 [s]")
        self._step_h = h
        self.lag = [1.0 - exp_libc(-h / tau) for tau in self.tau_act]
        self.rate = [r * h for r in self.rate_per_s]
        self.sensor_lag = [1.0 - exp_libc(-h / tau) if tau > 0.0 else 1.0
                           for tau in self.tau_sensor]
        self.ref_lag = 1.0 - exp_libc(-h / self.tau_ref)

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

    def _sensed(self, inputs):
        """The sensors' lagged measurements after one sample of *inputs* (updates them)."""
        raw = self._measured(inputs)
        # tau 0 (lag coefficient 1): the raw value itself, not ys + (raw - ys) (rounding)
        self.ys = [raw[i] if self.sensor_lag[i] == 1.0
                   else self.ys[i] + self.sensor_lag[i] * (raw[i] - self.ys[i])
                   for i in range(4)]
        return list(self.ys)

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
        self.ys = list(y)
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

    def step(self, inputs, step_s=None):
        """Advance one sample period with *inputs* (physical, :data:`LAW_INPUTS`) held.

        Parameters
        ----------
        inputs : mapping
            PLA [-], EPR_offset [-] and the measurements n_HC, n_LC [rpm], EPR [-], T_t4 [K].
        step_s : float, optional
            This step's length h [s] (the communication step of the call, as the controller
            FMU takes it from each doStep); default the law's sample period.

        Returns
        -------
        dict
            :meth:`outputs` after the step.

        Raises
        ------
        OutOfDomainError
            If *step_s* is not a finite number > 0 (nothing has moved then).
        """
        h = self.h if step_s is None else float(step_s)
        self._use_step(h)
        y = self._sensed(inputs)
        s = self._setpoints(float(inputs["PLA"]), float(inputs["EPR_offset"]))
        K, g_t4, g_nhc = self._gains(y[1])
        # integral action on the error from the reference model (a first-order lag of the
        # references): the integrators do not wind up while the plant follows a ramp
        self.rm = [self.rm[0] + self.ref_lag * (s["n_LC"] - self.rm[0]),
                   self.rm[1] + self.ref_lag * (s["EPR"] - self.rm[1])]
        e = (self.rm[0] - y[1], self.rm[1] - y[2])
        main = self._main(s, y, K)
        e_t4 = self.t4_max - y[3]
        e_nhc = self.nhc_max - y[0]
        sel, loop = main[0], 0
        # a limit loop competes only near its limit (the band), and integrates from the
        # fuel flow already delivered when the command ran ahead of the actuator
        base = self.c[0] if self.c[0] < self.a[0] else self.a[0]
        if e_t4 < self.band[0]:
            c_t4 = base + h * g_t4 * e_t4
            if c_t4 < sel:
                sel, loop = c_t4, 1
        if e_nhc < self.band[1]:
            c_nhc = base + h * g_nhc * e_nhc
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
                + [float(self.loop)] + list(self.ys))

    def set_state(self, state):
        """Restore a state from :meth:`get_state`.

        Parameters
        ----------
        state : sequence of float
        """
        state = [float(x) for x in state]
        self.a, self.c, self.v, self.rm = state[0:2], state[2:4], state[4:6], state[6:8]
        self.loop = int(state[8])
        self.ys = state[9:13]
