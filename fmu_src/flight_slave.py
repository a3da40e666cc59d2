"""pythonfmu slave of a corrected EME model or an envelope family, with the flight condition
as inputs (FMI 2.0 Co-Simulation).

The builder (:func:`eme_cosim.fmu.pythonfmu_build.build_flight_fmu`) puts beside it, in
``resources/``: ``slave.json``, ``interface.json``, ``model.json`` (a corrected model file or
an ``eme-cosim-family`` file) and the vendored package (``errors``, ``data``, ``eme``,
``fmu_runtime``). The life cycle, fmi2GetReal/SetReal, logging, the fmi2DoStep guard and the
FMU state identity check are ``fmu_runtime.SlaveSkeleton``, as in the other slaves.

Behaviour (docs/envelope.md "Envelope family FMU"): the same computation as
``EMEFamily.simulate`` / ``eme.corrected.simulate_corrected`` at the communication points.
Inputs ``W_f``, ``A_n`` (physical) and ``H``, ``Ma``, ``dT_ISA`` set before a step are held
over it; the step integrates the model of that flight condition (``EMEFamily.model_at``) over
the corrected duration (``fmu_runtime.substeps``) from the PHYSICAL states re-corrected
with that condition's theta, delta. Outputs are evaluated from the physical state at the
inputs and flight condition now set. Bad inputs (not finite, a flight condition outside the
atmosphere model or the family's grid, corrected inputs outside the model's domain policy,
``eme.domain``) are logged as errors and the guard layer returns fmi2Error; the state is kept.
"""

import math

# {{SLAVE_HEAD}} (the builder writes the bootstrap here: fmu_src/slave_head.py.in)


class FlightSlave(Fmi2Slave):
    """One corrected-model or envelope-family instance; variables from ``interface.json``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        config = self._start(("numpy",))
        family_mod = self._module("eme.family")
        self._flight_mod = self._module("data.flight")
        data = _rt.read_json(self.resources, config["model_file"])
        if isinstance(data, dict) and data.get("format") == family_mod.FORMAT:
            family = family_mod.family_from_dict(data, "model.json")
            self._model_at = family.model_at
            self._condition_problem = family.condition_problem
            template = family.template
        else:
            template = self._module("eme.model_file").model_from_dict(data, "model.json")
            self._model_at = lambda h_m, mach, dt_isa_k: template
            self._condition_problem = self._flight_mod.atmosphere_problem
        self._template = template
        self._corr = template.correction
        self._margin = self._module("eme.model").DOMAIN_MARGIN
        variables = self._itf["variables"]
        self._inputs = [v for v in variables if v["role"] == "input"]
        if [v["source"] for v in self._inputs] != list(template.inputs):
            raise RuntimeError(f"interface inputs differ from the model's {template.inputs}")
        self._u_raw = [float(v["start"]) for v in self._inputs]
        flight = [v for v in variables if v["role"] == "flight"]
        self._flight_names = [v["source"] for v in flight]
        if self._flight_names != list(self._flight_mod.FLIGHT_COLUMNS):
            raise RuntimeError(f"interface flight inputs {self._flight_names}")
        self._flight = [float(v["start"]) for v in flight]
        self._dt_max = float(next(v["start"] for v in variables if v["role"] == "step"))
        # the EME input policy (eme.domain, as simulate_corrected) on the CORRECTED inputs
        self._guard = _rt.InputGuard(self._module("eme.domain").input_ranges(
            template, names=[f"{v['name']} (corrected)" for v in self._inputs]))
        m = template
        self._x_lo = [float(m.to_phys(x, 0.0)) for x in m.states]
        self._x_span = [float(m.to_phys(x, 1.0)) - v for x, v in zip(m.states, self._x_lo)]
        self._y_lo = [float(m.to_phys(y, 0.0)) for y in m.outputs]
        self._y_span = [float(m.to_phys(y, 1.0)) - v for y, v in zip(m.outputs, self._y_lo)]
        self._specs = []   # (value reference, role, index)
        for v in variables:
            if v["role"] in ("output", "output_norm"):
                self._specs.append((v["value_reference"], v["role"],
                                    list(m.outputs).index(v["source"])))
            elif v["role"] == "alpha":
                self._specs.append((v["value_reference"], "alpha",
                                    list(m.alpha).index(v["source"])))
        self._row = [0.0] * len(variables)
        self._x_phys = None          # physical states (None: not initialised)
        self._x_start = None         # (condition, normalised steady state) of initialisation
        self._time = 0.0
        self._initialized = False
        self._domain_warned = False
        self._version = 0            # changes with every input, state or step
        self._cache_version = -1
        self._register(self._getter_for, self._setter_for)

    # ---------------------------------------------------------------- variables
    def _getter_for(self, var):
        role, source = var["role"], var["source"]
        if role == "input":
            k = self._inputs.index(var)
            return lambda: self._u_raw[k]
        if role == "flight":
            k = self._flight_names.index(source)
            return lambda: self._flight[k]
        if role == "step":
            return lambda: self._dt_max
        if role in ("scale_low", "scale_high"):
            value = float(var["start"])
            return lambda: value
        vr = var["value_reference"]

        def get_output():
            if self._cache_version != self._version:
                self._evaluate()      # never raises; keeps the last finite values
            return self._row[vr]
        return get_output

    def _setter_for(self, var):
        role, name = var["role"], var["name"]
        if role in ("input", "flight"):
            values = self._u_raw if role == "input" else self._flight
            k = (self._inputs.index(var) if role == "input"
                 else self._flight_names.index(var["source"]))

            def set_value(value):
                # checked where used (output read, initialisation, step): the step says why
                values[k] = float(value)
                self._version += 1
            return set_value
        if role == "step":
            return self._step_setter(name)
        return None

    # ---------------------------------------------------------------- the model at a point
    def _point(self):
        """``(model, theta, delta, normalised corrected inputs)`` at the inputs and flight
        condition now set, or ``(None, problems)`` naming every refused value."""
        cond = tuple(self._flight)
        problems = [f"input {n} = {v!r} {self._flight_mod.FLIGHT_UNITS[n]} is not finite"
                    for n, v in zip(self._flight_names, cond) if not math.isfinite(v)]
        if not problems:
            problem = self._condition_problem(*cond)
            if problem is not None:
                problems.append(problem)
        if problems:
            return None, problems
        theta, delta = self._flight_mod.similarity(*cond)
        m = self._model_at(*cond)
        corrected = [u / self._corr.factor(n, theta, delta)
                     for n, u in zip(m.inputs, self._u_raw)]
        problems = self._guard.problems(corrected)
        if problems:
            return None, [f"{p} at H={cond[0]!r} m, Ma={cond[1]!r}, dT_ISA={cond[2]!r} K"
                          for p in problems]
        u_n = [float(m.to_norm(n, c)) for n, c in zip(m.inputs, corrected)]
        return (m, theta, delta, u_n, corrected), None

    def _state_factors(self, theta, delta):
        return [self._corr.factor(s, theta, delta) for s in self._template.states]

    def _physical(self, x_n, theta, delta):
        """Physical states of normalised corrected states *x_n* at (theta, delta)."""
        f = self._state_factors(theta, delta)
        return [(lo + span * xn) * fj for xn, fj, lo, span in zip(x_n, f, self._x_lo,
                                                                   self._x_span)]

    def _x_n(self, m, theta, delta, u_n):
        """Normalised corrected states at this point: the initial steady state before the
        first step at its own condition, else the physical states re-corrected (as
        ``simulate_corrected`` does at every row after the first)."""
        if self._x_start is not None and self._x_start[0] == tuple(self._flight):
            return self._x_start[1]
        if self._x_phys is None:
            return m.steady_state(u_n).tolist()   # before initialisation: its steady state
        f = self._state_factors(theta, delta)
        return [(xp / fj - lo) / span
                for xp, fj, lo, span in zip(self._x_phys, f, self._x_lo, self._x_span)]

    def _evaluate(self):
        try:
            point, _ = self._point()
            if point is None:
                return
            m, theta, delta, u_n, _ = point
            x_n = self._x_n(m, theta, delta, u_n)
            y_n = m.output_floats(x_n, u_n)
            alpha = [float(a) for a in m.scheduling(x_n, u_n)]
            values = []
            for _, role, k in self._specs:
                if role == "output":
                    values.append((self._y_lo[k] + self._y_span[k] * y_n[k])
                                  * self._corr.factor(m.outputs[k], theta, delta))
                elif role == "output_norm":
                    values.append(y_n[k])
                else:
                    values.append(alpha[k])
        except Exception:  # noqa: BLE001 - an exception here would kill the FMU instance
            return
        if all(map(math.isfinite, values)):
            for (vr, _, _), v in zip(self._specs, values):
                self._row[vr] = float(v)
            self._cache_version = self._version

    # ---------------------------------------------------------------- FMI
    def exit_initialization_mode(self):
        try:
            point, problems = self._point()
            if self._refuse_init(problems or []):
                return
            m, theta, delta, u_n, corrected = point
            for text in self._guard.new_warnings(corrected):
                self._warning(f"at initialisation: {text}")
            x_n = m.steady_state(u_n).tolist()
            self._x_start = (tuple(self._flight), x_n)
            # a condition changed before the first step re-corrects these physical states
            self._x_phys = self._physical(x_n, theta, delta)
            self._initialized = True
            self._version += 1
        except Exception as exc:  # noqa: BLE001 - never let an exception reach pythonfmu
            self._error(f"at initialisation: no steady state for the inputs: {exc}")

    def _step(self, current_time, step_size):
        if not self._initialized:
            return self._refuse_step(current_time, ["the model has no valid initial state "
                                                    "(see the initialisation error)"])
        point, problems = self._point()
        if problems:
            return self._refuse_step(current_time, [f"{p}; state unchanged" for p in problems])
        m, theta, delta, u_n, corrected = point
        self._warn_step(current_time, self._guard.new_warnings(corrected))
        x_n = self._x_n(m, theta, delta, u_n)
        # the sub-step rule of fmu_runtime.substeps on the corrected duration: the same
        # float operations as the interval loop of corrected.simulate_corrected
        n_sub, h_c = _rt.substeps(step_size / self._corr.time_factor(theta, delta),
                                  self._dt_max)
        if n_sub > _rt.MAX_SUBSTEPS:
            return self._refuse_step(current_time, [
                f"{n_sub} RK4 steps of at most dt_max = {self._dt_max!r} s (corrected time) "
                f"needed; expected at most {_rt.MAX_SUBSTEPS}; state unchanged"])
        x_n = m.step_floats(x_n, u_n, h_c, n_sub)
        if not all(map(math.isfinite, x_n)):
            return self._refuse_step(current_time, [f"the state became non-finite {x_n}"])
        alpha = m.scheduling(x_n, u_n)
        excess = m.domain_excess(alpha)
        if excess > self._margin:
            return self._refuse_step(current_time, [
                f"scheduling variables {m._alpha_text(alpha)} (normalised) would lie "
                f"{excess:.3g} of a range outside the identified domain {m._domain_text()}; "
                f"allowed at most {self._margin}; state unchanged"])
        if excess > 0 and not self._domain_warned:
            self._warn_step(current_time, [f"scheduling variables {m._alpha_text(alpha)} "
                                           f"outside the identified domain; extrapolating"])
        self._domain_warned = excess > 0
        self._x_phys = self._physical(x_n, theta, delta)
        self._x_start = None
        self._time = current_time + step_size
        self._version += 1
        return True

    # ---------------------------------------------------------------- state
    def _state(self):
        # plain JSON-able data (pythonfmu serialises states with JSON, floats exact)
        return {"x_phys": self._x_phys,
                "x_start": None if self._x_start is None else [list(self._x_start[0]),
                                                               list(self._x_start[1])],
                "u_raw": list(self._u_raw), "flight": list(self._flight),
                "dt_max": self._dt_max, "time": self._time, "initialized": self._initialized,
                "warned": sorted(self._guard.warned), "domain_warned": self._domain_warned}

    def _restore(self, state):
        self._x_phys = None if state["x_phys"] is None else [float(v) for v in state["x_phys"]]
        start = state["x_start"]
        self._x_start = None if start is None else (tuple(start[0]), [float(v) for v in start[1]])
        self._u_raw[:] = [float(v) for v in state["u_raw"]]
        self._flight[:] = [float(v) for v in state["flight"]]
        self._dt_max = float(state["dt_max"])
        self._time = float(state["time"])
        self._initialized = bool(state["initialized"])
        self._guard.warned = set(state["warned"])
        self._domain_warned = bool(state["domain_warned"])
        self._version += 1
