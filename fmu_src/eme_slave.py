"""pythonfmu slave of an EME turbofan model (FMI 2.0 Co-Simulation).

The builder (:mod:`eme_cosim.fmu.pythonfmu_build`) copies this script into the FMU under a
unique module name (pythonfmu issue 228) and puts beside it, in ``resources/``:

- ``slave.json``: the model file name (and the vendored package's name, for a reader),
- ``interface.json``: every FMI variable (:mod:`eme_cosim.fmu.interface`),
- ``model.json``: the EME model file,
- the vendored package (``errors``, ``data``, ``eme``, ``fmu_runtime``) under a unique name.

What both slaves do the same way (the constructor head, fmi2GetReal/SetReal, logging, the
fmi2DoStep guard, the FMU state identity check) is ``fmu_runtime.SlaveSkeleton``.

Behaviour (docs/fmu.md):

- initialisation: at exit_initialization_mode the state settles on the model's steady state
  for the inputs held then, so constant inputs give constant outputs;
- each communication step of h seconds is ceil(h / dt_max) equal RK4 steps with the inputs
  held (``EMEModel.step_floats``, the kernel of ``EMEModel.step``); outputs are evaluated from
  the state and the inputs currently set, exactly as ``EMEModel.simulate`` records a row;
- before fmi2ExitInitializationMode the outputs are those of the steady state of the inputs
  set so far (what the end of initialisation will settle on), so a master propagating
  initial values sees a consistent point;
- bad inputs (not finite, negative fuel or area, beyond the domain margin), scheduling
  variables leaving the domain by more than ``DOMAIN_MARGIN``, a step needing more than
  ``fmu_runtime.MAX_SUBSTEPS`` internal steps and bad parameter values are logged as errors
  (never raised); the guard layer (``native/pythonfmu_shim.c``) turns such a call into
  fmi2Error (docs/fmu.md, "FMU error policy"); the state is kept unchanged. Inside the margin the
  model extrapolates with a warning (the EME domain policy);
- fmi2GetFMUstate/SetFMUstate save and restore the whole state (states, inputs,
  coefficients, warnings already given) as plain JSON-able data, so pythonfmu's
  fmi2SerializeFMUstate works too; a state of another FMU is refused.

The per-step path (fmi2SetReal, fmi2GetReal, fmi2DoStep) works on plain Python floats: for two
states and two inputs numpy's per-call overhead costs more than the arithmetic. States,
inputs and cached outputs are lists, checks are float comparisons, and ``get_real`` /
``set_real`` go straight to per-value-reference getters and setters.

Held inputs of a model scheduled on inputs only (alpha = W_f, A_n): alpha, the manifold point
``x_e``, ``A(alpha)`` and ``C(alpha)`` are then fixed and the model is linear in x,
``x' = A (x - x_e)``, ``y = y_e + C (x - x_e)``, so one RK4 step is exactly
``x + Q (x - x_e)`` with ``Q = M (I + M/2 + M^2/6 + M^3/24)``, ``M = h A`` (the same identity
``integrate.linear_rk4_path`` uses for ``EMEModel.simulate``). When the inputs of a step or an
output read equal the last accepted ones (part of the FMU state, so a rolled-back run takes
the same path), the slave uses these constants (from ``EMEModel.equilibrium`` and
``EMEModel.linearize``, computed once per held input); otherwise the general float kernel.
Both agree to rounding (~1e-16 per step).
"""

import copy
import math

# {{SLAVE_HEAD}} (the builder writes the bootstrap here: fmu_src/slave_head.py.in)


class EmeSlave(Fmi2Slave):
    """One EME model instance; every variable comes from ``interface.json``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        resources = self.resources
        config = self._start(("numpy",))
        self._model_file = self._module("eme.model_file")
        self._model_module = self._module("eme.model")
        # sums left to right, as the vendored model's kernels add (data.summation)
        self._dot = self._module("data.summation").dot
        self._data = _rt.read_json(resources, config["model_file"])
        self._model = self._model_file.model_from_dict(self._data, source="model.json")
        self._margin = self._model_module.DOMAIN_MARGIN
        self._setup_variables()
        self._guard = _rt.InputGuard(self._input_rules())
        self._time = 0.0
        self._model_dirty = False
        self._domain_warned = False
        self._version = 0
        self._cache_version = -1
        self._alpha = None
        self._linear_version = -1
        self._linear_cache = {}
        self._warned_inputs = None   # inputs the guard's warnings were last updated for
        self._inputs_version = 0     # changes whenever an input is set or restored
        self._checked = (-1, False, None)   # (inputs version, acceptable, normalised)
        self._substeps = (None, None, None)  # (step size, dt_max, (n, h))
        self._held = None            # linear-in-x constants of the last held inputs
        self._initialized = False    # fmi2ExitInitializationMode done
        self._init_point = (None, None, None)  # (inputs version, model, steady x) in init mode
        self._u_used = self._normalised(self._u_raw)
        try:
            self._x = self._model.steady_state(self._u_used).tolist()
        except Exception:  # noqa: BLE001 - start values off the manifold: init will say so
            self._x = [0.0] * len(self._model.states)
        self._register(self._getter_for, self._setter_for)

    # ---------------------------------------------------------------- variables
    def _setup_variables(self):
        variables = self._itf["variables"]
        self._inputs = [v for v in variables if v["role"] == "input"]
        order = [v["source"] for v in self._inputs]
        if order != list(self._model.inputs):
            raise RuntimeError(f"interface inputs {order}; expected {list(self._model.inputs)}")
        self._u_raw = [float(v["start"]) for v in self._inputs]
        self._input_index = {v["name"]: k for k, v in enumerate(self._inputs)}
        self._coeffs = {v["name"]: float(v["start"]) for v in variables
                        if v["role"] == "coefficient"}
        steps = [v for v in variables if v["role"] == "step"]
        self._dt_max = float(steps[0]["start"]) if steps else float("inf")
        self._normalised_only = bool(self._itf["normalised_only"])
        if not self._normalised_only:
            self._input_maps = [(self._model.scaling.ranges[n][0], self._model.scaling.span(n))
                                for n in self._model.inputs]
        outputs, alpha = list(self._model.outputs), list(self._model.alpha)
        # (value reference, index, low, span): the same affine map as Normalisation.to_phys
        self._phys_specs = []
        for v in variables:
            if v["role"] == "output":
                low, high = self._model.scaling.ranges[v["source"]]
                self._phys_specs.append((v["value_reference"], outputs.index(v["source"]), low,
                                         high - low))
        self._norm_specs = [(v["value_reference"], outputs.index(v["source"]))
                            for v in variables if v["role"] == "output_norm"]
        self._alpha_specs = [(v["value_reference"], alpha.index(v["source"]))
                             for v in variables if v["role"] == "alpha"]
        # cached outputs by value reference (None: not an output, or never evaluated)
        self._row = [None] * len(variables)
        self._row_vrs = ([vr for vr, _, _, _ in self._phys_specs]
                         + [vr for vr, _ in self._norm_specs]
                         + [vr for vr, _ in self._alpha_specs])
        self._set_domain_tables()
        self._linear_specs = []
        for v in variables:
            if v["role"] == "linear":
                # source "A[i,j]" (0-based)
                i, j = (int(t) for t in v["source"][2:-1].split(","))
                self._linear_specs.append((v["name"], v["source"][0], i, j))

    def _input_rules(self):
        """Allowed and identified ranges of every input: the EME domain policy of the
        vendored ``eme.domain`` (the same function ``EMEModel.simulate`` applies)."""
        domain = self._module("eme.domain")
        return domain.input_ranges(self._model, names=[v["name"] for v in self._inputs],
                                   units=[v["unit"] if not self._normalised_only
                                          else "(normalised)" for v in self._inputs])

    def _set_domain_tables(self):
        """Positions of alpha in ``z = x + u`` and the domain, as plain numbers.

        ``(position, low, high, span)`` per scheduling variable gives the model's
        ``scheduling`` and ``domain_excess`` with the same float operations, without numpy.
        """
        structure = self._model.structure
        self._alpha_pos = list(structure.alpha_pos)
        self._domain_rows = [(structure.z_names.index(a), lo, hi, hi - lo)
                             for a, (lo, hi) in self._model.domain.items()]
        n = len(structure.states)
        #: every scheduling variable is an input: linear in x while the inputs are held
        self._linear_in_x = all(p >= n for p in structure.alpha_pos)
        # where each output comes from: (True, state index) or (False, output-only index)
        self._out_src = [(True, structure.states.index(o)) if o in structure.states
                         else (False, structure.output_only.index(o))
                         for o in structure.outputs]

    def _normalised(self, raw):
        """Normalised inputs (list): ``(x - low) / (high - low)`` as Normalisation.to_norm."""
        if self._normalised_only:
            return [float(value) for value in raw]
        return [(value - low) / span for value, (low, span) in zip(raw, self._input_maps)]

    def _domain_excess(self, z):
        """``EMEModel.domain_excess`` of the scheduling variables of ``z = x + u``."""
        worst = 0.0
        for pos, low, high, span in self._domain_rows:
            value = z[pos]
            excess = max(low - value, value - high, 0.0) / span
            if excess > worst:
                worst = excess
        return worst

    def _getter_for(self, var):
        role, name = var["role"], var["name"]
        if role == "input":
            k = self._input_index[name]
            return lambda: self._u_raw[k]
        if role == "coefficient":
            return lambda: self._coeffs[name]
        if role == "step":
            return lambda: self._dt_max
        if role in ("scale_low", "scale_high"):
            value = float(var["start"])
            return lambda: value
        # outputs: evaluated lazily from the state and the inputs now set; never raise
        if role == "linear":
            return _rt.safe_getter(lambda: self._linear()[name],
                                        lambda: self._linear_cache.get(name, 0.0))
        vr = var["value_reference"]

        def get_output():
            if self._cache_version != self._version:
                self._evaluate()            # never raises; keeps the last finite values
            value = self._row[vr]
            return 0.0 if value is None else value
        return get_output

    def _setter_for(self, var):
        role, name = var["role"], var["name"]
        if role == "input":
            k = self._input_index[name]

            def set_input(value):
                self._u_raw[k] = float(value)
                self._inputs_version += 1
                self._version += 1
            return set_input
        if role == "coefficient":
            def set_coefficient(value):
                value = float(value)
                problem = _rt.parameter_problem(name, value, var["unit"])
                if problem:
                    self._error(f"fmi2SetReal: {problem} (keeping {self._coeffs[name]!r})")
                    return
                self._coeffs[name] = value
                self._model_dirty = True
                self._version += 1
            return set_coefficient
        if role == "step":
            return self._step_setter(name)
        return None


    # ---------------------------------------------------------------- evaluation
    def _checked_inputs(self):
        """``(acceptable, normalised)`` of the inputs now set (normalised None when not
        acceptable); computed once per input change, since an output read and the step
        after it both need them."""
        version, ok, u_n = self._checked
        if version != self._inputs_version:
            ok = self._guard.accepts(self._u_raw)
            u_n = self._normalised(self._u_raw) if ok else None
            self._checked = (self._inputs_version, ok, u_n)
        return ok, u_n

    def _current_inputs(self):
        """Normalised inputs now set, or the last accepted ones when those are invalid."""
        ok, u_n = self._checked_inputs()
        return u_n if ok else self._u_used

    def _held_constants(self, u_n):
        """Constants of a model linear in x at held inputs *u_n*, or None.

        ``(x_e, y_e, C, A, Q by step size)``: ``x_e`` and ``y_e`` (the outputs that are not
        states) as lists, the rows of ``C`` for those outputs as lists, ``A`` as an array and
        a dict filled by :meth:`_held_step_matrix`; cached for the last inputs. None when the
        model is not linear in x or *u_n* are not the last accepted inputs: the choice
        depends on the FMU state only, so a rolled-back run takes the same path.
        """
        if not self._linear_in_x or u_n != self._u_used:
            return None
        held = self._held
        if held is not None and held[0] is self._model and held[1] == u_n:
            return held[2]
        model = self._model
        structure = model.structure
        alpha = [u_n[p - len(structure.states)] for p in structure.alpha_pos]
        point = model.equilibrium(alpha)
        lin = model.linearize(alpha)
        # all states are free variables here, so A and the state columns of C are the
        # identified G(alpha) and H(alpha) themselves (no completion terms)
        only = [structure.outputs.index(o) for o in structure.output_only]
        constants = ([float(point[x]) for x in structure.states],
                     [float(point[o]) for o in structure.output_only],
                     lin.C[only].tolist(), lin.A, {})
        self._held = (model, list(u_n), constants)
        return constants

    def _held_step_matrix(self, constants, h):
        """``Q = M (I + M/2 + M^2/6 + M^3/24)``, ``M = h A``, as row lists (cached per h):
        one RK4 step of ``x' = A (x - x_e)`` is ``x + Q (x - x_e)``."""
        by_h = constants[4]
        q = by_h.get(h)
        if q is None:
            m = h * constants[3]
            m2 = m @ m
            q = (m + m2 / 2.0 + (m2 @ m) / 6.0 + (m2 @ m2) / 24.0).tolist()
            by_h[h] = q
        return q

    def _outputs(self, x, u_n):
        """Outputs in model order (normalised), from the held-input constants when they
        apply, else from the general float kernel."""
        constants = self._held_constants(u_n)
        if constants is None:
            return self._model.output_floats(x, u_n)
        x_e, y_e, c_rows, _, _ = constants
        d = [xi - ei for xi, ei in zip(x, x_e)]
        dot = self._dot
        y_only = [e + dot(row, d) for e, row in zip(y_e, c_rows)]
        return [x[i] if is_state else y_only[i] for is_state, i in self._out_src]

    def _advance(self, x, u_n, h, n_steps):
        """*n_steps* RK4 steps of *h* seconds with *u_n* held (see the module docstring)."""
        constants = self._held_constants(u_n)
        if constants is None:
            return self._model.step_floats(x, u_n, h, n_steps)
        x_e = constants[0]
        q = self._held_step_matrix(constants, h)
        dot = self._dot
        for _ in range(n_steps):
            d = [xi - ei for xi, ei in zip(x, x_e)]
            x = [xi + dot(row, d) for xi, row in zip(x, q)]
        return x

    def _evaluate(self):
        """Outputs, normalised outputs and alpha at the current state and inputs, cached by
        value reference in ``self._row``; never raises (the last finite values stay)."""
        if self._cache_version == self._version:
            return self._row
        try:
            self._ensure_model()
            x = self._x if self._initialized else self._initial_state()
            u_n = self._current_inputs()
            y_n = self._outputs(x, u_n)
            z = x + u_n
            alpha = [z[p] for p in self._alpha_pos]
            # in the order of self._row_vrs
            values = [low + y_n[k] * span for _, k, low, span in self._phys_specs]
            values += [y_n[k] for _, k in self._norm_specs]
            values += [alpha[k] for _, k in self._alpha_specs]
        except Exception:  # noqa: BLE001 - an exception here would kill the FMU instance
            return self._row
        if all(map(math.isfinite, values)):
            row = self._row
            for vr, v in zip(self._row_vrs, values):
                row[vr] = v
            self._cache_version = self._version
            self._alpha = alpha
        return self._row

    def _initial_state(self):
        """State in initialization mode: the steady state of the inputs now set (what
        fmi2ExitInitializationMode will settle on), or ``self._x`` when they are not
        acceptable or have none; cached per input change and model."""
        version, model, x = self._init_point
        if version != self._inputs_version or model is not self._model:
            x = self._x
            ok, u_n = self._checked_inputs()
            if ok:
                try:
                    steady = self._model.steady_state(u_n).tolist()
                    if all(map(math.isfinite, steady)):
                        x = steady
                except Exception:  # noqa: BLE001 - no steady state: exit will say so
                    pass
            self._init_point = (self._inputs_version, self._model, x)
        return x

    def _linear(self):
        """Entries of the local linear model at the current alpha, computed only on demand
        (``linearize`` costs more than a step, and most importers never read them)."""
        self._evaluate()
        if self._linear_version != self._cache_version:
            lin = self._model.linearize(self._alpha)
            values = {name: float(getattr(lin, letter)[i, j])
                      for name, letter, i, j in self._linear_specs}
            if all(math.isfinite(v) for v in values.values()):
                self._linear_cache = values
                self._linear_version = self._cache_version
        return self._linear_cache

    def _ensure_model(self):
        """Rebuild the model after a coefficient was set (tunable parameters)."""
        if not self._model_dirty:
            return
        self._model_dirty = False
        data = copy.deepcopy(self._data)
        for var, table in data["em_coefficients"].items():
            for key in table:
                table[key] = self._coeffs[key]
        for key in data["dynamic_coefficients"]:
            data["dynamic_coefficients"][key] = self._coeffs[key]
        try:
            self._model = self._model_file.model_from_dict(data, source="tuned coefficients")
            self._data = data
        except Exception as exc:  # noqa: BLE001
            self._error(f"coefficients rejected, keeping the previous ones: {exc}")


    # ---------------------------------------------------------------- FMI
    def exit_initialization_mode(self):
        try:
            if self._refuse_init(self._guard.problems(self._u_raw)):
                return
            for text in self._guard.new_warnings(self._u_raw):
                self._warning(f"at initialisation: {text}")
            self._warned_inputs = list(self._u_raw)
            self._ensure_model()
            u_n = self._normalised(self._u_raw)
            self._x = self._model.steady_state(u_n).tolist()
            self._u_used = u_n
            self._initialized = True
            self._version += 1
        except Exception as exc:  # noqa: BLE001 - never let an exception reach pythonfmu
            self._error(f"at initialisation: no steady state for the inputs: {exc}")

    def _step(self, current_time, step_size):
        u_raw = self._u_raw
        ok, u_n = self._checked_inputs()
        if not ok:
            return self._refuse_step(current_time, self._guard.problems(u_raw))
        if u_raw != self._warned_inputs:
            # the warnings depend on the input values only: same values, nothing new to say
            self._warn_step(current_time, self._guard.new_warnings(u_raw))
            self._warned_inputs = list(u_raw)
        self._ensure_model()
        size, dt_max, split = self._substeps
        if size != step_size or dt_max != self._dt_max:
            split = _rt.substeps(step_size, self._dt_max)
            self._substeps = (step_size, self._dt_max, split)
        n, h = split
        x = self._advance(self._x, u_n, h, n)
        if not all(map(math.isfinite, x)):
            return self._refuse_step(current_time, [f"the state became non-finite {x}"])
        z = x + u_n
        excess = self._domain_excess(z)
        if excess > 0:
            alpha = [z[p] for p in self._alpha_pos]
            if excess > self._margin:
                return self._refuse_step(current_time, [
                    f"scheduling variables {self._alpha_text(alpha)} (normalised) would lie "
                    f"{excess:.3g} of a range outside the identified domain "
                    f"{self._domain_text()}; allowed at most {self._margin}"])
            if not self._domain_warned:
                self._warn_step(current_time, [
                    f"scheduling variables {self._alpha_text(alpha)} outside the identified "
                    f"domain {self._domain_text()}; extrapolating"])
        self._domain_warned = excess > 0
        self._x = x
        self._u_used = u_n
        self._time = current_time + step_size
        self._version += 1
        return True

    def _alpha_text(self, alpha):
        return ", ".join(f"{a}={v:.6g}" for a, v in zip(self._model.alpha, alpha))

    def _domain_text(self):
        return ", ".join(f"{a} in [{lo:.6g}, {hi:.6g}]"
                         for a, (lo, hi) in self._model.domain.items())

    # ---------------------------------------------------------------- state
    def _state(self):
        # plain lists and numbers: pythonfmu serialises states with JSON, which keeps floats
        # exact (17 significant digits)
        return {"x": [float(v) for v in self._x], "u_raw": list(self._u_raw),
                "u_used": [float(v) for v in self._u_used], "coeffs": dict(self._coeffs),
                "dt_max": self._dt_max, "time": self._time,
                "warned": sorted(self._guard.warned), "domain_warned": self._domain_warned,
                "initialized": self._initialized}

    def _restore(self, state):
        if state["coeffs"] != self._coeffs:
            self._coeffs = dict(state["coeffs"])
            self._model_dirty = True
        self._x = [float(v) for v in state["x"]]
        self._u_raw = list(state["u_raw"])
        self._inputs_version += 1
        self._u_used = [float(v) for v in state["u_used"]]
        self._dt_max = state["dt_max"]
        self._time = state["time"]
        self._guard.warned = set(state["warned"])
        self._warned_inputs = None
        self._domain_warned = state["domain_warned"]
        self._initialized = state["initialized"]
        self._version += 1
