"""pythonfmu slave of an EME turbofan model (FMI 2.0 Co-Simulation).

The builder (:mod:`eme_cosim.fmu.pythonfmu_build`) copies this script into the FMU under a
unique module name (pythonfmu issue 228) and puts beside it, in ``resources/``:

- ``slave.json``: the name of the vendored eme-cosim package copy and the model file name,
- ``interface.json``: every FMI variable (:mod:`eme_cosim.fmu.interface`),
- ``model.json``: the EME model file,
- the vendored package (``errors``, ``data``, ``eme``, ``fmu_runtime``) under a unique name.

Behaviour (README "FMUs and the validation harness"):

- initialisation: at exit_initialization_mode the state settles on the model's steady state
  for the inputs held then, so constant inputs give constant outputs;
- each communication step of h seconds is ceil(h / dt_max) equal RK4 steps with the inputs
  held (``EMEModel.step``); outputs are evaluated from the state and the inputs currently set,
  exactly as ``EMEModel.simulate`` records a row;
- bad inputs (not finite, negative fuel or area, beyond the domain margin) and scheduling
  variables leaving the domain by more than ``DOMAIN_MARGIN`` make the step return
  fmi2Discard with an error message in the FMI log; the state is kept unchanged. Inside the
  margin the model extrapolates with a warning (the EME domain policy);
- fmi2GetFMUstate/SetFMUstate save and restore the whole state (states, inputs,
  coefficients, warnings already given) as plain JSON-able data, so pythonfmu's
  fmi2SerializeFMUstate works too; a state of another FMU is refused.
"""

import copy
import importlib
import json
import math
import os

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Status


class EmeSlave(Fmi2Slave):
    """One EME model instance; every variable comes from ``interface.json``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        resources = self.resources
        with open(os.path.join(resources, "slave.json")) as handle:
            config = json.load(handle)
        package = config["package"]
        self._rt = importlib.import_module(package + ".fmu_runtime")
        self._model_file = importlib.import_module(package + ".eme.model_file")
        self._model_module = importlib.import_module(package + ".eme.model")
        self._itf = self._rt.read_json(resources, "interface.json")
        self._data = self._rt.read_json(resources, config["model_file"])
        self.modelName = self._itf["model_identifier"]
        self.description = self._itf["description"]
        self._model = self._model_file.model_from_dict(self._data, source="model.json")
        self._margin = self._model_module.DOMAIN_MARGIN
        self._setup_variables()
        self._guard = self._rt.InputGuard(self._input_rules())
        self._time = 0.0
        self._model_dirty = False
        self._domain_warned = False
        self._version = 0
        self._cache_version = -1
        self._cache = {}
        self._alpha = None
        self._linear_version = -1
        self._linear_cache = {}
        self._u_used = self._normalised(self._u_raw)
        try:
            self._x = self._model.steady_state(self._u_used)
        except Exception:  # noqa: BLE001 - start values off the manifold: init will say so
            self._x = np.zeros(len(self._model.states))
        self._rt.register_interface(
            self, self._itf, Real, (Fmi2Causality, Fmi2Variability, Fmi2Initial),
            self._getter_for, self._setter_for)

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
        # (name, index, low, span): the same affine map as Normalisation.to_phys
        self._phys_specs = []
        for v in variables:
            if v["role"] == "output":
                low, high = self._model.scaling.ranges[v["source"]]
                self._phys_specs.append((v["name"], outputs.index(v["source"]), low,
                                         high - low))
        self._norm_specs = [(v["name"], outputs.index(v["source"]))
                            for v in variables if v["role"] == "output_norm"]
        self._alpha_specs = [(v["name"], alpha.index(v["source"]))
                             for v in variables if v["role"] == "alpha"]
        self._linear_specs = []
        for v in variables:
            if v["role"] == "linear":
                # source "A[i,j]" (0-based)
                i, j = (int(t) for t in v["source"][2:-1].split(","))
                self._linear_specs.append((v["name"], v["source"][0], i, j))

    def _input_rules(self):
        """Allowed and identified ranges of every input (EME domain policy)."""
        model, rules = self._model, []
        for var in self._inputs:
            name = var["source"]
            low, high = model.domain[name] if name in model.alpha else (0.0, 1.0)
            span = high - low
            hard = (low - self._margin * span, high + self._margin * span)
            if self._normalised_only:
                rules.append(self._rt.InputRule(var["name"], "(normalised)", *hard, low, high,
                                                physical=False))
            else:
                phys = [float(model.to_phys(name, v)) for v in (*hard, low, high)]
                rules.append(self._rt.InputRule(var["name"], var["unit"], *phys,
                                                physical=True))
        return rules

    def _normalised(self, raw):
        """Normalised inputs: ``(x - low) / (high - low)`` as Normalisation.to_norm."""
        if self._normalised_only:
            return np.array(raw, dtype=float)
        return np.array([(value - low) / span for value, (low, span)
                         in zip(raw, self._input_maps)])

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
            return self._rt.safe_getter(lambda: self._linear()[name],
                                        lambda: self._linear_cache.get(name, 0.0))
        return self._rt.safe_getter(lambda: self._evaluate()[name],
                                    lambda: self._cache.get(name, 0.0))

    def _setter_for(self, var):
        role, name = var["role"], var["name"]
        if role == "input":
            k = self._input_index[name]

            def set_input(value):
                self._u_raw[k] = float(value)
                self._version += 1
            return set_input
        if role == "coefficient":
            def set_coefficient(value):
                self._coeffs[name] = float(value)
                self._model_dirty = True
                self._version += 1
            return set_coefficient
        if role == "step":
            def set_step(value):
                value = float(value)
                if value > 0 and np.isfinite(value):
                    self._dt_max = value
                else:
                    self.log(f"{self._rt.MESSAGE_PREFIX}: parameter dt_max = {value!r} s "
                             f"rejected; expected a finite step > 0 s", Fmi2Status.error)
            return set_step
        return None

    # ---------------------------------------------------------------- evaluation
    def _current_inputs(self):
        """Normalised inputs now set, or the last accepted ones when those are invalid."""
        if self._guard.problems(self._u_raw):
            return self._u_used
        return self._normalised(self._u_raw)

    def _evaluate(self):
        """Outputs, normalised outputs and alpha at the current state and inputs (cached)."""
        if self._cache_version == self._version:
            return self._cache
        self._ensure_model()
        model = self._model
        u_n = self._current_inputs()
        y_n = model.output(self._x, u_n)
        alpha = model.scheduling(self._x, u_n)
        values = {}
        for name, k, low, span in self._phys_specs:
            values[name] = low + float(y_n[k]) * span
        for name, k in self._norm_specs:
            values[name] = float(y_n[k])
        for name, k in self._alpha_specs:
            values[name] = float(alpha[k])
        if all(math.isfinite(v) for v in values.values()):
            self._cache = values
            self._cache_version = self._version
            self._alpha = alpha
        return self._cache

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

    def _error(self, text):
        self.log(self._rt.fmi_text(f"{self._rt.MESSAGE_PREFIX} {self.instance_name}: {text}"),
                 Fmi2Status.error)

    def _warning(self, text):
        self.log(self._rt.fmi_text(f"{self._rt.MESSAGE_PREFIX} {self.instance_name}: {text}"),
                 Fmi2Status.warning)

    # ---------------------------------------------------------------- FMI
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._time = float(start_time)

    def exit_initialization_mode(self):
        try:
            problems = self._guard.problems(self._u_raw)
            if problems:
                for text in problems:
                    self._error(f"at initialisation: {text}; staying on the steady state of "
                                f"the start values until valid inputs arrive")
                return
            for text in self._guard.new_warnings(self._u_raw):
                self._warning(f"at initialisation: {text}")
            self._ensure_model()
            u_n = self._normalised(self._u_raw)
            self._x = self._model.steady_state(u_n)
            self._u_used = u_n
            self._version += 1
        except Exception as exc:  # noqa: BLE001 - never let an exception reach pythonfmu
            self._error(f"at initialisation: no steady state for the inputs: {exc}")

    def do_step(self, current_time, step_size):
        try:
            return self._step(current_time, step_size)
        except Exception as exc:  # noqa: BLE001 - never let an exception reach pythonfmu
            self._error(f"step at t={current_time!r} s failed: {exc!r}")
            return False

    def _step(self, current_time, step_size):
        problems = self._guard.problems(self._u_raw)
        if problems:
            for text in problems:
                self._error(f"step at t={current_time!r} s rejected: {text}")
            return False
        for text in self._guard.new_warnings(self._u_raw):
            self._warning(f"at t={current_time!r} s: {text}")
        self._ensure_model()
        model = self._model
        u_n = self._normalised(self._u_raw)
        n, h = self._rt.substeps(step_size, self._dt_max)
        x = self._x
        for _ in range(n):
            x = model.step(x, u_n, h)
        if not all(math.isfinite(v) for v in x):
            self._error(f"step at t={current_time!r} s rejected: the state became "
                        f"non-finite {x.tolist()}")
            return False
        alpha = model.scheduling(x, u_n)
        excess = model.domain_excess(alpha)
        if excess > self._margin:
            self._error(f"step at t={current_time!r} s rejected: scheduling variables "
                        f"{self._alpha_text(alpha)} (normalised) would lie {excess:.3g} of a "
                        f"range outside the identified domain {self._domain_text()}; allowed "
                        f"at most {self._margin}")
            return False
        if excess > 0 and not self._domain_warned:
            self._warning(f"at t={current_time!r} s: scheduling variables "
                          f"{self._alpha_text(alpha)} outside the identified domain "
                          f"{self._domain_text()}; extrapolating")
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
    def _get_fmu_state(self):
        # plain lists and numbers: pythonfmu serialises states with JSON, which keeps floats
        # exact (17 significant digits)
        return {"x": [float(v) for v in self._x], "u_raw": list(self._u_raw),
                "u_used": [float(v) for v in self._u_used], "coeffs": dict(self._coeffs),
                "dt_max": self._dt_max, "time": self._time,
                "warned": sorted(self._guard.warned), "domain_warned": self._domain_warned,
                "guid": self._itf["model_identifier"]}

    def _set_fmu_state(self, state):
        try:
            self._restore(state)
        except Exception as exc:  # noqa: BLE001 - never let an exception reach pythonfmu
            self._error(f"fmi2SetFMUstate: not a state of this FMU ({exc!r}); state unchanged")

    def _restore(self, state):
        if state.get("guid") != self._itf["model_identifier"]:
            raise ValueError(f"state of FMU {state.get('guid')!r}")
        if state["coeffs"] != self._coeffs:
            self._coeffs = dict(state["coeffs"])
            self._model_dirty = True
        self._x = np.array(state["x"], dtype=float)
        self._u_raw = list(state["u_raw"])
        self._u_used = np.array(state["u_used"], dtype=float)
        self._dt_max = state["dt_max"]
        self._time = state["time"]
        self._guard.warned = set(state["warned"])
        self._domain_warned = state["domain_warned"]
        self._version += 1
