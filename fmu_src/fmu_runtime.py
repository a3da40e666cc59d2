"""Run-time helpers shared by the pythonfmu slaves (vendored into every FMU's package).

The builder copies this file into the FMU's uniquely named package next to the vendored
``errors``, ``data`` and ``eme``/``engine`` copies, so it may use only the standard library,
numpy and relative imports. It holds what both slaves do the same way:

- register the variables listed in ``interface.json`` with pythonfmu, in value-reference
  order, with getters that never raise (a Python exception inside pythonfmu's C layer is
  turned into fmi2Fatal and destroys the instance, so every failure is handled here),
- check input values (finite, non-negative physical fuel and area, inside the allowed range)
  and describe what is wrong with a message naming variable, value, unit and range,
- split a communication step into equal sub-steps of at most ``dt_max``, refusing a step
  that would need more than :data:`MAX_SUBSTEPS` of them (it would not return for minutes),
- check parameter values when they are set (:func:`parameter_problem`),
- turn serialised FMU state bytes back into a state without raising (:func:`state_from_bytes`),
- the slave skeleton (:class:`SlaveSkeleton`): the constructor head, fmi2GetReal/SetReal by
  value reference, error and warning logging, the fmi2DoStep guard and the FMU state
  identity check, written once for both slaves.

A value or step the slave refuses is logged as an error and never raised: the FMU's guard
layer (``native/pythonfmu_shim.c``) turns a call during which an error was logged into
fmi2Error, as the native FMU returns (docs/fmu.md, "FMU error policy").
"""

import importlib
import json
import math
import os

#: Values the harness and the tests use to recognise a message as ours.
MESSAGE_PREFIX = "eme-cosim FMU"

#: Largest number of internal steps in one communication step of a Python FMU. Python takes
#: ~1-150 us per internal step, so this bounds one fmi2DoStep to seconds (the native FMU,
#: ~0.1 us per step, allows 1e7); a 1000-s step at the default dt_max = 0.01 s fits.
MAX_SUBSTEPS = 100_000


def read_json(resources, name):
    """Parse ``resources/name`` (JSON)."""
    with open(os.path.join(resources, name)) as handle:
        return json.load(handle)


def step_problem(step_size_s, dt_max_s):
    """A message if a communication step of *step_size_s* cannot be taken, else None.

    Parameters
    ----------
    step_size_s : float
        The communication step size [s].
    dt_max_s : float
        The largest internal step [s].
    """
    if not (isinstance(step_size_s, float) and math.isfinite(step_size_s)
            and step_size_s > 0.0):
        return f"communicationStepSize is {step_size_s!r}; expected a finite value > 0 s"
    if not step_size_s / dt_max_s <= MAX_SUBSTEPS:
        return (f"a step of {step_size_s!r} s needs more than {MAX_SUBSTEPS} internal steps "
                f"of dt_max = {dt_max_s!r} s; expected a step of at most "
                f"{MAX_SUBSTEPS * dt_max_s:.6g} s")
    return None


def parameter_problem(name, value, unit, positive=False):
    """A message if parameter *name* must not take *value*, else None.

    Parameters
    ----------
    name : str
        FMI variable name.
    value : float
        The value an importer set.
    unit : str
        Its unit, for the message.
    positive : bool
        The value must also be > 0 (a step size).
    """
    if not isinstance(value, float) or not math.isfinite(value):
        expected = "a finite value > 0" if positive else "a finite value"
        return f"parameter {name} = {value!r} {unit} rejected; expected {expected} {unit}"
    if positive and not value > 0.0:
        return f"parameter {name} = {value!r} {unit} rejected; expected a finite value > 0 {unit}"
    return None


def state_from_bytes(data):
    """The FMU state serialised in *data* (JSON), or ``{"invalid": reason}``; never raises.

    pythonfmu calls this without an instance to log to: the instance's fmi2SetFMUstate
    refuses the ``invalid`` state with the reason.

    Parameters
    ----------
    data : bytes
        What fmi2DeSerializeFMUstate received (after the guard layer's header).
    """
    try:
        state = json.loads(bytes(data).decode("utf-8"))
    except Exception as exc:  # noqa: BLE001 - an exception here would be fmi2Fatal
        return {"invalid": f"not a serialised state of an eme-cosim FMU ({exc})"}
    if not isinstance(state, dict):
        return {"invalid": f"not a serialised state of an eme-cosim FMU (a {type(state).__name__})"}
    return state


def substeps(step_size_s, dt_max_s):
    """Number and size [s] of equal sub-steps of at most *dt_max_s* covering *step_size_s*:
    the rule of the vendored ``data/stepping.py`` (one copy for the models, the NCL transient
    and the slaves).

    Parameters
    ----------
    step_size_s : float
        The interval [s].
    dt_max_s : float
        The largest internal step [s].
    """
    # imported here, not at module level: the FMU builder also loads this file alone (no
    # package around it) for step_problem
    from .data.stepping import substeps as rule
    return rule(step_size_s, dt_max_s)


class InputRule:
    """What one input may be.

    Parameters
    ----------
    name : str
        FMI variable name (``W_f`` or ``W_f_norm``).
    unit : str
        Unit for messages.
    hard_low, hard_high : float
        Values outside are rejected (the step is not taken).
    soft_low, soft_high : float
        Values outside (but inside the hard range) are accepted with a warning.
    physical : bool
        The value is a physical amount that cannot be negative (fuel flow, area).
    soft_label : str
        What the soft range is, for the warning.
    """

    def __init__(self, name, unit, hard_low, hard_high, soft_low, soft_high, physical,
                 soft_label="identified range"):
        self.name, self.unit = name, unit
        self.hard_low, self.hard_high = hard_low, hard_high
        self.soft_low, self.soft_high = soft_low, soft_high
        self.physical = physical
        self.soft_label = soft_label
        # accepted values: [low, high] of the hard range, cut at 0 for a physical amount
        self._accept_low = max(hard_low, 0.0) if physical else hard_low

    def accepts(self, value):
        """True when :meth:`problem` would find nothing (its fast path, no message built)."""
        return (isinstance(value, float) and math.isfinite(value)
                and self._accept_low <= value <= self.hard_high)

    def problem(self, value):
        """A message if *value* must be rejected, else None."""
        if not isinstance(value, float) or not math.isfinite(value):
            return (f"input {self.name} = {value!r} {self.unit} is not finite; expected a "
                    f"finite value in [{self.hard_low:.6g}, {self.hard_high:.6g}] {self.unit}")
        if self.physical and value < 0.0:
            return (f"input {self.name} = {value!r} {self.unit} is negative; expected a "
                    f"value in [{self.hard_low:.6g}, {self.hard_high:.6g}] {self.unit}")
        if not self.hard_low <= value <= self.hard_high:
            return (f"input {self.name} = {value!r} {self.unit} is outside the allowed range "
                    f"[{self.hard_low:.6g}, {self.hard_high:.6g}] {self.unit}")
        return None

    def warning(self, value):
        """A message if *value* is accepted but outside the identified range, else None."""
        if self.soft_low <= value <= self.soft_high:
            return None
        return (f"input {self.name} = {value!r} {self.unit} is outside the {self.soft_label} "
                f"[{self.soft_low:.6g}, {self.soft_high:.6g}] {self.unit}; extrapolating")


class InputGuard:
    """Checks every input at once and remembers which ones were already warned about.

    A warning is logged once when an input leaves its identified range and again only after
    it has come back inside, so a long excursion does not flood the log.
    """

    def __init__(self, rules):
        self.rules = list(rules)
        self.warned = set()

    def accepts(self, values):
        """True when :meth:`problems` would be empty (the per-step fast path)."""
        for rule, value in zip(self.rules, values):
            if not rule.accepts(value):
                return False
        return True

    def problems(self, values):
        """Messages of every rejected input (empty list when all are acceptable)."""
        found = []
        for rule, value in zip(self.rules, values):
            text = rule.problem(value)
            if text:
                found.append(text)
        return found

    def new_warnings(self, values):
        """Warnings for inputs that have just left their identified range."""
        found = []
        for rule, value in zip(self.rules, values):
            text = rule.warning(value)
            if text is None:
                self.warned.discard(rule.name)
            elif rule.name not in self.warned:
                self.warned.add(rule.name)
                found.append(text)
        return found


def register_interface(slave, interface, real_cls, enums, getter_for, setter_for):
    """Register every variable of *interface* with pythonfmu, in value-reference order.

    Parameters
    ----------
    slave : pythonfmu.Fmi2Slave
    interface : dict
        Parsed ``interface.json``.
    real_cls : type
        ``pythonfmu.Real``.
    enums : tuple
        ``(Fmi2Causality, Fmi2Variability, Fmi2Initial)``.
    getter_for, setter_for : callable
        ``f(variable_dict) -> callable or None``.

    Raises
    ------
    RuntimeError
        If pythonfmu assigns a value reference other than the interface's (it numbers by
        registration order; the builder then refuses the FMU).
    """
    causality_enum, variability_enum, initial_enum = enums
    for var in interface["variables"]:
        initial = var["initial"]
        real = real_cls(
            var["name"], causality=causality_enum[var["causality"]],
            variability=variability_enum[var["variability"]],
            initial=initial_enum[initial] if initial else None,
            description=var["description"], getter=getter_for(var), setter=setter_for(var))
        slave.register_variable(real, nested=False)
        if real.value_reference != var["value_reference"]:
            raise RuntimeError(f"variable {var['name']}: pythonfmu value reference "
                               f"{real.value_reference}; expected {var['value_reference']}")


def safe_getter(function, fallback):
    """Wrap *function* so it never raises: on failure it returns ``fallback()``."""
    def getter():
        try:
            return float(function())
        except Exception:  # noqa: BLE001 - an exception here would kill the FMU instance
            return float(fallback())
    return getter


def fmi_text(message):
    """*message* made safe for pythonfmu's logger, which passes it as a printf format.

    A literal ``%`` (the unit of the surge margins) would otherwise be read as a conversion;
    ``%%`` prints one ``%`` in every importer that formats the message (fmpy, libcosim).
    """
    return message.replace("%", "%%")


def instance_message(instance_name, text):
    """The text an FMU instance logs: the FMU prefix, the instance name and *text*, made
    safe for pythonfmu's logger (:func:`fmi_text`).

    Parameters
    ----------
    instance_name : str
        The FMU instance's name.
    text : str
        The message.
    """
    return fmi_text(f"{MESSAGE_PREFIX} {instance_name}: {text}")


def not_settable_message(vr):
    """fmi2SetReal's refusal of a value reference that is not an input or a parameter.

    Parameters
    ----------
    vr : int
        The value reference.
    """
    return (f"fmi2SetReal: value reference {vr!r} is not an input or a parameter; it "
            f"cannot be set")

def require_packages(names):
    """Import *names* (``numpy``, ``scipy``) or raise ImportError naming the missing one.

    Called first in a slave's constructor: pythonfmu turns the exception into a failed
    fmi2Instantiate, and the guard layer forwards this message to the importer.

    Parameters
    ----------
    names : sequence of str
        Top-level packages the slave needs in the Python that loads the FMU.

    Raises
    ------
    ImportError
        If one cannot be imported.
    """
    for name in names:
        try:
            __import__(name)
        except ImportError as exc:
            raise ImportError(f"{MESSAGE_PREFIX}: this FMU needs the Python package {name!r} "
                              f"in the Python that loads it ({exc}); install it there, e.g. "
                              f"`python -m pip install {name}`") from None


def bad_references(slave, function, vrs, count):
    """Log the value references of *vrs* that are not variables; NaN for every one asked.

    The guard layer refuses unknown references before they reach the slave; this keeps the
    slave from raising into pythonfmu if it is loaded without it.

    Parameters
    ----------
    slave : pythonfmu.Fmi2Slave
        Logs the error.
    function : str
        ``fmi2GetReal``.
    vrs : sequence of int
        The references asked for.
    count : int
        Number of variables (references are 0..count-1).
    """
    bad = [vr for vr in vrs if not 0 <= vr < count]
    slave._error(f"{function}: unknown value reference(s) {bad}; expected 0..{count - 1}")
    return [float("nan")] * len(vrs)



class SlaveSkeleton:
    """What both pythonfmu slaves do the same way; a mixin placed before ``Fmi2Slave``.

    A slave script imports its FMU's vendored copy of this module when it is imported (the
    package name is in ``slave.json`` beside the script), so every FMU in a process has its
    own skeleton and modules, and derives its class from :func:`slave_base`. A slave
    provides ``_dt_max`` (the internal step [s]), ``_step(current_time, step_size)``
    (fmi2DoStep after the step size is checked), ``_state()`` and ``_restore(state)``
    (fmi2GetFMUstate/SetFMUstate without the identity).
    """
    def _start(self, needs):
        """Constructor head: check *needs* (package names, :func:`require_packages`), read
        ``interface.json`` into ``self._itf``, take the FMU's name and description; returns
        the parsed ``slave.json``."""
        require_packages(needs)
        self._itf = read_json(self.resources, "interface.json")
        self.modelName = self._itf["model_identifier"]
        self.description = self._itf["description"]
        return read_json(self.resources, "slave.json")

    @staticmethod
    def _module(name):
        """The vendored package's module *name* (``eme.model``, ``engine``)."""
        return importlib.import_module(f"{__package__}.{name}")

    def _register(self, getter_for, setter_for):
        """Register the interface's variables (:func:`register_interface`) and keep their
        getters and setters by value reference for :meth:`get_real` and :meth:`set_real`.

        Parameters
        ----------
        getter_for, setter_for : callable
            ``f(variable_dict) -> callable or None``.
        """
        from pythonfmu import Fmi2Causality, Fmi2Initial, Fmi2Variability, Real
        register_interface(self, self._itf, Real, (Fmi2Causality, Fmi2Variability, Fmi2Initial),
                           getter_for, setter_for)
        variables = [self.vars[vr] for vr in range(len(self.vars))]
        self._getters = [var.getter for var in variables]
        self._setters = [var.setter for var in variables]

    def get_real(self, vrs):
        """fmi2GetReal: the variables' getters by value reference (pythonfmu's own
        ``get_real`` looks each variable up and type-checks it on every call)."""
        getters = self._getters
        if vrs and min(vrs) < 0:
            return bad_references(self, "fmi2GetReal", vrs, len(getters))
        try:
            return [getters[vr]() for vr in vrs]
        except IndexError:
            # the guard layer refuses unknown references first; never raise into pythonfmu
            return bad_references(self, "fmi2GetReal", vrs, len(getters))

    def set_real(self, vrs, values):
        """fmi2SetReal: the variables' setters by value reference.

        Parameters
        ----------
        vrs : list of int
            Value references.
        values : list of float
            Their new values.
        """
        setters = self._setters
        for vr, value in zip(vrs, values):
            setter = setters[vr] if 0 <= vr < len(setters) else None
            if setter is None:
                # the guard layer refuses these first; never raise into pythonfmu
                self._error(not_settable_message(vr))
                return None
            setter(value)
        return None

    def _log_status(self, text, status):
        from pythonfmu.enums import Fmi2Status
        self.log(instance_message(self.instance_name, text), getattr(Fmi2Status, status))

    def _error(self, text):
        """Log *text* as an error (the guard layer then returns fmi2Error)."""
        self._log_status(text, "error")

    def _warning(self, text):
        """Log *text* as a warning."""
        self._log_status(text, "warning")

    def _refuse_init(self, texts):
        """Log each of *texts* as a reason fmi2ExitInitializationMode took no steady state;
        True when there is one."""
        for text in texts:
            self._error(f"at initialisation: {text}; no steady state taken (the instance "
                        f"needs fmi2Reset or fmi2SetFMUstate)")
        return bool(texts)

    def _refuse_step(self, current_time, texts):
        """Log each of *texts* as a reason the step at *current_time* [s] is rejected;
        returns False (what ``do_step`` then returns).

        Parameters
        ----------
        current_time : float
            The step's start [s].
        texts : sequence of str
            The reasons.
        """
        for text in texts:
            self._error(f"step at t={current_time!r} s rejected: {text}")
        return False

    def _warn_step(self, current_time, texts):
        """Log each of *texts* as a warning of the step at *current_time* [s] (the
        arguments of :meth:`_refuse_step`)."""
        for text in texts:
            self._warning(f"at t={current_time!r} s: {text}")

    def _set_dt_max(self, name, value):
        """fmi2SetReal of the internal step *name* [s]: True when *value* is taken, else
        logs why not and keeps ``self._dt_max``.

        Parameters
        ----------
        name : str
            FMI variable name.
        value : float
            The value set.
        """
        value = float(value)
        problem = parameter_problem(name, value, "s", positive=True)
        if problem:
            self._error(f"fmi2SetReal: {problem} (keeping {self._dt_max!r} s)")
            return False
        self._dt_max = value
        return True

    def _step_setter(self, name):
        """The fmi2SetReal setter of the internal step *name* for a slave that counts its
        input changes in ``self._version`` (a taken value invalidates what was computed).

        Parameters
        ----------
        name : str
            FMI variable name.
        """
        def set_step(value):
            if self._set_dt_max(name, value):
                self._version += 1
        return set_step

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        """fmi2SetupExperiment: the start time; the stop time and tolerance are not used.

        Parameters
        ----------
        start_time : float
            [s].
        stop_time, tolerance : float or None
            Ignored.
        """
        self._time = float(start_time)

    def do_step(self, current_time, step_size):
        """fmi2DoStep: refuse a step size :func:`step_problem` refuses, else ``_step``;
        never raises.

        Parameters
        ----------
        current_time : float
            The step's start [s].
        step_size : float
            The communication step [s].
        """
        try:
            problem = step_problem(step_size, self._dt_max)
            if problem:
                return self._refuse_step(current_time, [f"{problem}; state unchanged"])
            return self._step(current_time, step_size)
        except Exception as exc:  # noqa: BLE001 - never let an exception reach pythonfmu
            self._error(f"step at t={current_time!r} s failed: {exc!r}")
            return False

    def _get_fmu_state(self):
        state = self._state()
        state["guid"] = self._itf["model_identifier"]
        return state

    def _set_fmu_state(self, state):
        try:
            if "invalid" in state:
                raise ValueError(state["invalid"])
            if state.get("guid") != self._itf["model_identifier"]:
                raise ValueError(f"state of FMU {state.get('guid')!r}")
            self._restore(state)
        except Exception as exc:  # noqa: BLE001 - never let an exception reach pythonfmu
            self._error(f"fmi2SetFMUstate: not a state of this FMU ({exc!r}); state unchanged")

    #: pythonfmu's deserialiser, without raising (junk bytes become an invalid state that
    #: fmi2SetFMUstate refuses)
    _fmu_state_from_bytes = staticmethod(state_from_bytes)


def slave_base():
    """pythonfmu's ``Fmi2Slave`` with :class:`SlaveSkeleton` mixed in, for a slave class.

    pythonfmu's loader finds the slave class by the text ``class <name>(Fmi2Slave):`` in the
    script, so a slave binds this class to the name ``Fmi2Slave``; pythonfmu's builder takes
    the script's ``Fmi2Slave`` subclass with the longest MRO, which is the slave's.
    """
    from pythonfmu import Fmi2Slave
    return type("Fmi2Slave", (SlaveSkeleton, Fmi2Slave), {"__module__": __name__})
