"""pythonfmu slave of the NCL turbofan (FMI 2.0 Co-Simulation).

The builder (:mod:`eme_cosim.fmu.pythonfmu_build`) copies this script into the FMU under a
unique module name (pythonfmu issue 228) and puts beside it, in ``resources/``:

- ``slave.json``: the data folder (``models``) (and the vendored package's name, for a reader),
- ``interface.json``: every FMI variable (:mod:`eme_cosim.fmu.interface`),
- ``models/engine`` and ``models/maps``: the engine definition and component maps,
- the vendored package (``errors``, ``data``, ``engine``, ``fmu_runtime``) under a unique name.

What both slaves do the same way (the constructor head, fmi2GetReal/SetReal, logging, the
fmi2DoStep guard, the FMU state identity check) is ``fmu_runtime.SlaveSkeleton``.

Behaviour (docs/fmu.md):

- initialisation: at exit_initialization_mode the engine settles on the steady state of the
  inputs held then (``engine.transient``, which polishes it to an equilibrium of the
  transient to round-off: |dn/dt| <= ~5e-10 rpm/s). At that level a 0.01-s step still moves
  a spool speed by one ulp now and then at some inputs (outputs within ~1e-13 normalised
  over 20 s), so the outputs would not be exactly constant. While the inputs keep their
  initial values the FMU therefore reports the initial outputs, so a run with constant
  inputs stays exactly constant; it integrates underneath, so from the first input change
  on its outputs are those of ``engine.simulate`` bit for bit (the hold is part of the FMU
  state);
- each communication step is one ``TransientSimulator.step`` with the inputs held, which
  integrates in sub-steps of at most ``dt_max`` (the FMU parameter); outputs are evaluated
  at the current speeds with the inputs currently set (``TransientSimulator.set_inputs``,
  the engine's direct feedthrough), as ``engine.simulate`` records a row. Reading the
  simulator has no side effects, so the importer may read whenever and as often as it
  likes, also at inputs it then changes, without changing the results;
- before fmi2ExitInitializationMode the outputs are those of the steady state of the inputs
  and flight condition set so far (what the end of initialisation settles on; solved once per
  change); the held initial outputs are reported while both keep their initial values;
- bad inputs (not finite, negative, outside the engine's hard input limits), a step needing
  more than ``fmu_runtime.MAX_SUBSTEPS`` internal steps, bad parameter values and solver
  failures are logged as errors (never raised); the guard layer (``native/pythonfmu_shim.c``)
  turns such a call into fmi2Error (docs/fmu.md, "FMU error policy"); the state is restored to the
  start of the step, so fmi2SetFMUstate or fmi2Reset can continue;
- flight condition ``H`` [m], ``Ma``, ``dT_ISA`` [K]: fixed parameters (default 0, SLS) set
  before initialisation, or, in an FMU exported with ``--flight-inputs``, inputs held over
  each step and, as W_f and A_n, reflected by the outputs read after they are set (a read
  gives the simulator the new condition and keeps its state from before, which the step
  restores unless it runs at that condition: reads keep having no side effects, see
  ``_apply_flight``); a non-finite value is refused when set, a condition outside the
  envelope (``engine.ambient``: box, ceiling and floor lines, cold-day limit) at
  initialisation or at the step: fmi2Error, state unchanged;
- fmi2GetFMUstate/SetFMUstate save and restore the whole simulator state, including the
  solver's warm start, so a rolled-back run repeats exactly; states are plain JSON-able
  data, so pythonfmu's fmi2SerializeFMUstate works too; a state of another FMU is refused.
"""

import copy
import math
import os

# {{SLAVE_HEAD}} (the builder writes the bootstrap here: fmu_src/slave_head.py.in)


class NclSlave(Fmi2Slave):
    """One NCL turbofan instance; every variable comes from ``interface.json``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        resources = self.resources
        config = self._start(("numpy",))
        engine_pkg = self._module("engine")
        self._turbofan_module = self._module("engine.turbofan")
        self._ambient = self._module("engine.ambient")
        # the pure-Python cycle: an FMU needs no C compiler and writes no cache (the vendored
        # engine carries neither eme_cosim.cbuild nor the C template)
        self._engine = engine_pkg.load_turbofan(
            models_dir=os.path.join(resources, config["models_dir"]), cycle="python")
        variables = self._itf["variables"]
        self._inputs = [v for v in variables if v["role"] == "input"]
        self._u_raw = [float(v["start"]) for v in self._inputs]
        self._input_index = {v["name"]: k for k, v in enumerate(self._inputs)}
        self._dt_max = float(next(v["start"] for v in variables if v["role"] == "step"))
        # flight condition H, Ma, dT_ISA: fixed parameters, or inputs (export --flight-inputs)
        flight = [v for v in variables if v["role"] == "flight"]
        self._flight_names = [v["source"] for v in flight]
        self._flight = [float(v["start"]) for v in flight]
        self._flight_inputs = any(v["causality"] == "input" for v in flight)
        self._ranges = {v["source"]: None for v in variables if v["role"] == "output_norm"}
        for name in self._ranges:
            self._ranges[name] = self._engine.scaling.ranges[name]
        self._guard = _rt.InputGuard(self._input_rules())
        self._guard_flight = None     # the flight condition the guard's rules are for
        self._follow_flight()
        self._sim = None
        self._values = {v["source"]: 0.0 for v in variables if v["role"] == "output"}
        self._time = 0.0
        self._dirty = False
        self._rest_key = None  # inputs + flight condition of the held initial steady state
        # the simulator state before a read applied a new flight condition (see _apply_flight)
        self._before_flight = None
        self._held = dict(self._values)  # its outputs
        self._reported = self._values  # what the output getters returned last
        self._init_point = (None, None, None)  # (inputs, dt_max, simulator) in init mode
        self._register(self._getter_for, self._setter_for)

    def _input_rules(self, flight=None):
        """Hard limits of the engine model, warning outside the paper's input rectangle, both
        at *flight* (the fuel flow's scale with delta sqrt(theta): the engine's one rule,
        ``turbofan.input_limits_at``; default SLS)."""
        at = self._turbofan_module.input_limits_at
        limits = at(flight)
        soft = at(flight, {n: self._engine.scaling.ranges[n] for n in ("W_f", "A_n")})
        rules = []
        for var in self._inputs:
            name = var["source"]
            rules.append(_rt.InputRule(var["name"], var["unit"], *limits[name],
                                        *soft[name], physical=True,
                                        soft_label="paper's input range at the flight "
                                                   "condition"))
        return rules

    def _follow_flight(self):
        """Rebuild the input guard for the flight condition now set (kept when that condition
        is invalid: the step or the initialisation refuses it, naming why)."""
        key = tuple(self._flight)
        if key == self._guard_flight:
            return
        try:
            flight = self._flight_condition()
        except Exception:  # noqa: BLE001 - OutOfDomainError: reported where it is used
            return
        warned = self._guard.warned
        self._guard = _rt.InputGuard(self._input_rules(flight))
        self._guard.warned = warned
        self._guard_flight = key

    def _getter_for(self, var):
        role, name, source = var["role"], var["name"], var["source"]
        if role == "input":
            k = self._input_index[name]
            return lambda: self._u_raw[k]
        if role == "step":
            return lambda: self._dt_max
        if role == "flight":
            k = self._flight_names.index(source)
            return lambda: self._flight[k]
        if role in ("scale_low", "scale_high"):
            value = float(var["start"])
            return lambda: value
        if role == "output":
            return lambda: self._current()[source]
        if role == "output_norm":
            low, high = self._ranges[source]
            return lambda: (self._current()[source] - low) / (high - low)
        raise RuntimeError(f"variable {name}: role {role!r} is not an NCL role")

    def _setter_for(self, var):
        role, name = var["role"], var["name"]
        if role == "input":
            k = self._input_index[name]

            def set_input(value):
                self._u_raw[k] = float(value)
                self._dirty = True
            return set_input
        if role == "step":
            return lambda value: self._set_dt_max(name, value)
        if role == "flight":
            k = self._flight_names.index(var["source"])
            unit = var["unit"]

            def set_flight(value):
                value = float(value)
                if not math.isfinite(value):
                    self._error(f"fmi2SetReal: {name} is {value!r} {unit}; expected a finite "
                                f"number (keeping {self._flight[k]!r} {unit})")
                    return
                # the envelope as a whole (its lines, the cold-day limit) is checked where
                # the condition is used: at initialisation and at every step
                self._flight[k] = value
                self._dirty = True
                self._follow_flight()
            return set_flight
        return None



    def _current(self):
        """Outputs at the current speeds and the inputs now set; never raises.

        While the inputs are the initial ones the held initial outputs are reported. Else
        the simulator is evaluated once per new (speeds, inputs); its reads have no side
        effects (``set_inputs`` and ``outputs`` leave later steps unchanged), so nothing
        needs saving around them. Invalid inputs, or inputs for which the match does not
        solve, leave the outputs last reported, held or not (the next fmi2DoStep reports
        the problem).
        """
        u = self._u_raw
        if self._sim is None:
            return self._initial_outputs()
        if self._rest_key is not None and self._key() == self._rest_key:
            self._reported = self._held
        elif self._dirty and self._sim is not None and not self._guard.problems(u):
            # not dirty means this state and these inputs were tried: _reported holds the
            # outcome (so a failing match is not retried by every getter)
            self._dirty = False
            try:
                if not self._apply_flight():
                    self._sim.set_inputs(u[0], u[1])
                self._record()
                self._reported = self._values
            except Exception:  # noqa: BLE001 - reported by the next step, which re-solves
                pass
        return self._reported

    def _key(self):
        """The inputs and the flight condition now set, as one list."""
        return list(self._u_raw) + list(self._flight)

    def _apply_flight(self):
        """Give the simulator the flight condition (flight inputs) and the inputs now set.

        A direct-feedthrough output (EPR, F_n, T_t4...) read after the inputs of a point are
        set reflects all of them, the condition too, as the in-process simulator read after
        ``set_flight_condition`` and ``set_inputs``. The condition changes the simulator
        (its caches and the Jacobian are dropped, the multistep method restarts), so the
        state before the first such read is kept: the step restores it unless it runs at
        the condition the read applied, so a condition tried and replaced before the step
        changes nothing (reads have no side effects).

        Returns
        -------
        bool
            Whether the condition changed (the inputs were then set with it); raises
            OutOfDomainError for a condition outside the envelope or inputs outside the
            limits at the condition.
        """
        if not self._flight_inputs:
            return False
        flight = self._flight_condition()
        before = self._before_flight
        if before is not None and flight.as_dict() == before["flight"]:
            # the condition is set back to the simulator's own before the step: its state
            self._sim.set_state(before)
            self._before_flight = None
        if flight == self._sim.flight:
            return False
        if self._before_flight is None:
            self._before_flight = self._sim.get_state()
        self._sim.set_flight_condition(flight, self._u_raw[0], self._u_raw[1])
        return True

    def _flight_condition(self):
        """The flight condition now set (an OutOfDomainError names what is wrong)."""
        values = dict(zip(self._flight_names, self._flight))
        return self._ambient.FlightCondition(values.get("H", 0.0), values.get("Ma", 0.0),
                                             values.get("dT_ISA", 0.0))

    def _initial_simulator(self):
        """Simulator on the steady state of the inputs now set and ``dt_max`` (solved once per
        change); None when the inputs are invalid or the engine does not solve there."""
        u, dt_max, sim = self._init_point
        key = list(self._u_raw) + list(self._flight)
        if u != key or dt_max != self._dt_max:
            sim = None
            if not self._guard.problems(self._u_raw):
                try:
                    sim = self._engine.transient(self._u_raw[0], self._u_raw[1],
                                                 dt_max_s=self._dt_max,
                                                 flight=self._flight_condition())
                    outputs = sim.outputs
                    if not all(math.isfinite(float(outputs[n])) for n in self._values):
                        sim = None
                except Exception:  # noqa: BLE001 - exit_initialization_mode reports it
                    sim = None
            self._init_point = (key, self._dt_max, sim)
        return sim

    def _initial_outputs(self):
        """Outputs before the end of initialisation: the steady state of the inputs now set;
        the last ones reported when there is none (exit_initialization_mode says why)."""
        sim = self._initial_simulator()
        if sim is not None:
            outputs = sim.outputs
            self._reported = {name: float(outputs[name]) for name in self._values}
        return self._reported

    def _record(self):
        """Copy the simulator's outputs, refusing non-finite ones."""
        outputs = self._sim.outputs
        values = {name: float(outputs[name]) for name in self._values}
        bad = {k: v for k, v in values.items() if not math.isfinite(v)}
        if bad:
            raise ArithmeticError(f"non-finite engine outputs {bad}")
        self._values = values

    # ---------------------------------------------------------------- FMI
    def exit_initialization_mode(self):
        try:
            problems = self._guard.problems(self._u_raw)
            if self._refuse_init(problems):
                return
            try:
                flight = self._flight_condition()
            except Exception as exc:  # noqa: BLE001 - OutOfDomainError: reported, no state
                self._sim = None
                self._refuse_init([str(exc)])
                return
            u = self._u_raw
            for text in self._guard.new_warnings(u):
                self._warning(f"at initialisation: {text}")
            sim = self._initial_simulator()  # the one init-mode reads used, if any
            self._init_point = (None, None, None)
            self._sim = sim if sim is not None else self._engine.transient(
                u[0], u[1], dt_max_s=self._dt_max, flight=flight)
            self._record()
            self._rest_key = self._key() if not problems else None
            self._before_flight = None
            self._held = dict(self._values)
            self._reported = self._held
        except Exception as exc:  # noqa: BLE001 - never let an exception reach pythonfmu
            self._sim = None
            self._error(f"at initialisation: no steady state for W_f = {self._u_raw[0]!r} "
                        f"kg/s, A_n = {self._u_raw[1]!r} m2: {exc}")

    def _step(self, current_time, step_size):
        if self._sim is None:
            return self._refuse_step(current_time, ["the engine has no valid initial state "
                                                    "(see the initialisation error)"])
        problems = self._guard.problems(self._u_raw)
        if problems:
            return self._refuse_step(current_time, problems)
        flight = None
        if self._flight_inputs:
            try:
                flight = self._flight_condition()
            except Exception as exc:  # noqa: BLE001 - OutOfDomainError: reported, state kept
                return self._refuse_step(current_time, [f"{exc}; state unchanged"])
        self._warn_step(current_time, self._guard.new_warnings(self._u_raw))
        if flight is not None and flight != self._sim.flight and self._before_flight is not None:
            # a read applied another condition: undo it, as if that read never happened
            self._sim.set_state(self._before_flight)
        self._before_flight = None
        saved = self._sim.get_state()  # fresh copies, not shared with the simulator
        try:
            if flight is not None and flight != self._sim.flight:
                # a new condition takes effect at the start of the step (held over it)
                self._sim.set_flight_condition(flight, self._u_raw[0], self._u_raw[1])
            self._sim.step(self._u_raw[0], self._u_raw[1], step_size)
            bad = [v for v in self._sim.n if not math.isfinite(v)]
            if bad:
                raise ArithmeticError(f"non-finite spool speeds {self._sim.n}")
        except Exception as exc:  # noqa: BLE001 - solver failure: restore, report, go on
            self._sim.set_state(saved)
            return self._refuse_step(current_time, [
                f"the engine solver failed for W_f = {self._u_raw[0]!r} kg/s, A_n = "
                f"{self._u_raw[1]!r} m2 at {self._sim.flight!r}: {exc}; state restored to the "
                f"start of the step"])
        if self._rest_key is not None and self._key() != self._rest_key:
            self._rest_key = None  # the inputs moved: report the integration from now on
        self._time = current_time + step_size
        self._dirty = True  # outputs are evaluated when read (see _current)
        return True

    # ---------------------------------------------------------------- state
    def _state(self):
        # plain JSON-able data (pythonfmu serialises states with JSON); deep copies, since
        # the importer may restore one saved state several times
        return {"sim": None if self._sim is None else _plain(self._sim.get_state()),
                "u_raw": list(self._u_raw), "values": dict(self._values),
                "flight": list(self._flight),
                "dt_max": self._dt_max, "time": self._time, "warned": sorted(self._guard.warned),
                "rest_key": None if self._rest_key is None else list(self._rest_key),
                "before_flight": None if self._before_flight is None
                else _plain(self._before_flight),
                "held": dict(self._held), "reported": dict(self._reported)}

    def _restore(self, state):
        if state["sim"] is not None:
            if self._sim is None:
                u = state["u_raw"]
                self._sim = self._engine.transient(u[0], u[1], dt_max_s=state["dt_max"])
            self._sim.set_state(_from_plain(state["sim"]))
        self._u_raw = list(state["u_raw"])
        self._flight = list(state["flight"])
        self._follow_flight()
        self._values = dict(state["values"])
        self._dt_max = state["dt_max"]
        self._time = state["time"]
        self._guard.warned = set(state["warned"])
        rest = state["rest_key"]
        self._rest_key = None if rest is None else list(rest)
        before = state["before_flight"]
        self._before_flight = None if before is None else _from_plain(before)
        self._held = dict(state["held"])
        self._reported = dict(state["reported"])
        self._dirty = True


def _plain(value):
    """*value* (the simulator state: dicts, tuples, lists, numbers) as JSON-able data.

    Tuples become ``{"tuple": [...]}`` so :func:`_from_plain` gives back exactly what
    ``TransientSimulator.get_state`` returned.
    """
    if isinstance(value, dict):
        return {"dict": [[k, _plain(v)] for k, v in value.items()]}
    if isinstance(value, tuple):
        return {"tuple": [_plain(v) for v in value]}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    if hasattr(value, "tolist"):  # numpy arrays and scalars
        return _plain(value.tolist())
    return copy.deepcopy(value)


def _from_plain(value):
    """Inverse of :func:`_plain`."""
    if isinstance(value, dict):
        if "tuple" in value:
            return tuple(_from_plain(v) for v in value["tuple"])
        return {k: _from_plain(v) for k, v in value["dict"]}
    if isinstance(value, list):
        return [_from_plain(v) for v in value]
    return value
