"""The FMI variables of the eme-cosim FMUs, as data.

An :class:`FmuInterface` lists every scalar variable of one FMU (name, value reference,
causality, variability, initial, unit, description, start) plus the facts the
modelDescription needs (model name and identifier, default experiment). It is built once
from a model, written as ``interface.json`` into the FMU resources, and read back by

- the pythonfmu slave scripts in ``fmu_src/`` (which register exactly these variables, in
  this order, so pythonfmu's value references equal ours),
- :mod:`eme_cosim.fmu.model_description` (which writes modelDescription.xml from it),
- the native C generator (issue 5), which reuses the same list,
- the co-simulation harness, which finds inputs, outputs and normalisation ranges by the
  ``role`` and ``source`` of each variable.

Value references are the position in the list (0, 1, 2, ...), so the same model always gets
the same references.

Variable roles
--------------
``input``
    A model input (``W_f`` [kg/s], ``A_n`` [m2]; ``W_f_norm`` [1] for a normalised-only model).
``output``
    A model output in physical units (``n_HC`` [rpm] ...).
``output_norm``
    The same output normalised, ``x_n = (x - low) / (high - low)`` (``n_HC_norm`` [1]).
``alpha``
    A scheduling variable of the EME model, normalised (``alpha_n_HC_norm`` [1]).
``linear``
    An entry of the local linear model at the current alpha, normalised units,
    ``A_1_2`` = A[0, 1] (1-based row/column).
``coefficient``
    A model coefficient (``k_l00``, ``k_a21``); causality parameter, variability tunable.
``step``
    The internal integration step ``dt_max`` [s] (NCL only); parameter, fixed.
``scale_low`` / ``scale_high``
    The normalisation range of ``source`` in physical units, constants (``norm.W_f.low``).
    The harness reads them so normalisation comes from the FMU, not from guesses.
"""

import dataclasses
import json
import math
import re

from ..data.names import MAX_DERIVED_NAME_LENGTH, MAX_NAME_LENGTH, name_problem, shown, \
    text_problem
from ..data.variables import DESCRIPTIONS, ENGINE_INPUTS, FLIGHT_COLUMNS, KNOWN_UNITS, VARIABLES
from ..errors import FMUBuildError

# KNOWN_UNITS (units with a modelDescription UnitDefinition) and DESCRIPTIONS (of the
# engine variables) come from the variable registry, eme_cosim.data.variables.

CAUSALITIES = ("input", "output", "parameter", "calculatedParameter", "local")
VARIABILITIES = ("constant", "fixed", "tunable", "continuous")
INITIALS = (None, "exact", "approx", "calculated")
ROLES = ("input", "output", "output_norm", "alpha", "linear", "coefficient", "step",
         "scale_low", "scale_high", "flight")

NORM_SUFFIX = "_norm"

#: Longest model name, model description or variable description of an interface
#: [characters] (they are made of a model file's name and up to a few variable names).
MAX_INTERFACE_TEXT = 1000

#: ``source`` of a ``linear`` variable: the 0-based matrix entry.
LINEAR_SOURCE = re.compile(r"[ABCD]\[[0-9]+,[0-9]+\]\Z")


def fmi_name_problem(name, what="FMU variable name"):
    """The problem with *name* as an FMU variable name, or ``None`` when it is valid.

    FMU variable names are names built from variable names (:mod:`eme_cosim.data.names`,
    at most ``MAX_DERIVED_NAME_LENGTH`` characters: ``alpha_n_HC_norm``), or such names
    joined by ``.`` (``norm.W_f.low``: the structured naming convention).

    Parameters
    ----------
    name : object
        The candidate name.
    what : str
        How the message refers to it.

    Returns
    -------
    str or None
        A one-line message, or ``None``.
    """
    if isinstance(name, str) and len(name) <= MAX_DERIVED_NAME_LENGTH and all(
            name_problem(part, max_length=MAX_DERIVED_NAME_LENGTH) is None
            for part in name.split(".")):
        return None
    return (f"{what} is {shown(name)}; expected identifiers joined by '.', at most "
            f"{MAX_DERIVED_NAME_LENGTH} characters")


@dataclasses.dataclass(frozen=True)
class FmuVariable:
    """One FMI 2.0 scalar Real variable.

    Parameters
    ----------
    name : str
        FMI name (``W_f``, ``n_HC_norm``, ``norm.W_f.low``).
    value_reference : int
        FMI value reference (the position in the interface).
    causality, variability, initial : str
        FMI attributes; ``initial`` may be None (FMI default).
    unit : str
        One of :data:`KNOWN_UNITS`.
    description : str
        Text for the modelDescription; never empty.
    start : float or None
        Start value (required for inputs, parameters and constants).
    role : str
        What the variable is for the slave (see the module docstring).
    source : str
        The model variable it refers to (``n_HC`` for ``n_HC_norm``), or the coefficient name.
    min, max : float or None
        Inputs: the values the FMU accepts (outside, a step is refused); modelDescription
        ``min``/``max``.
    nominal : float or None
        Inputs: a typical magnitude for importers' scaling (modelDescription ``nominal``).
    """

    name: str
    value_reference: int
    causality: str
    variability: str
    initial: object
    unit: str
    description: str
    start: object
    role: str
    source: str
    min: object = None
    max: object = None
    nominal: object = None

    def to_dict(self):
        """JSON-ready dict (all fields)."""
        return dataclasses.asdict(self)


@dataclasses.dataclass(frozen=True)
class FmuInterface:
    """Every variable of one FMU and the model-level facts of its modelDescription.

    Parameters
    ----------
    kind : str
        ``"eme"`` or ``"ncl"``.
    model_name : str
        Human model name (modelDescription ``modelName``).
    model_identifier : str
        C identifier of the FMU (binary name, unique per model content).
    description : str
        One-line model description.
    variables : tuple of FmuVariable
        In value-reference order.
    start_time_s, stop_time_s, step_size_s : float
        The DefaultExperiment.
    normalised_only : bool
        True when the model has no physical scaling (paper presets): inputs and outputs are
        the ``_norm`` ones only.
    """

    kind: str
    model_name: str
    model_identifier: str
    description: str
    variables: tuple
    start_time_s: float = 0.0
    stop_time_s: float = 180.0
    step_size_s: float = 0.01
    normalised_only: bool = False

    def __post_init__(self):
        problems = []
        for problem in (name_problem(self.model_identifier, "model_identifier"),
                        text_problem(self.model_name, "model_name", MAX_INTERFACE_TEXT),
                        text_problem(self.description, "description", MAX_INTERFACE_TEXT)):
            if problem is not None:
                problems.append(problem)
        if problems:
            raise FMUBuildError("FMU interface is inconsistent: " + "; ".join(problems))
        check_variables(self.variables)

    def by_role(self, *roles):
        """The variables whose role is in *roles*, in value-reference order."""
        return [v for v in self.variables if v.role in roles]

    def by_name(self, name):
        """The variable called *name*; :class:`KeyError` if none."""
        for v in self.variables:
            if v.name == name:
                return v
        raise KeyError(name)

    @property
    def input_names(self):
        """Names of the input variables."""
        return [v.name for v in self.by_role("input")]

    @property
    def output_names(self):
        """Names of every output variable (causality output)."""
        return [v.name for v in self.variables if v.causality == "output"]

    def normalisation_ranges(self):
        """``{source: (low, high)}`` from the ``scale_low``/``scale_high`` constants."""
        lows = {v.source: v.start for v in self.by_role("scale_low")}
        highs = {v.source: v.start for v in self.by_role("scale_high")}
        return {name: (lows[name], highs[name]) for name in lows if name in highs}

    def to_dict(self):
        """JSON-ready dict; :meth:`from_dict` inverts it."""
        data = dataclasses.asdict(self)
        data["variables"] = [v.to_dict() for v in self.variables]
        return data

    def to_json(self):
        """The interface as indented JSON text (what goes into the FMU resources)."""
        return json.dumps(self.to_dict(), indent=1, sort_keys=True)

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`to_dict`."""
        fields = dict(data)
        fields["variables"] = tuple(FmuVariable(**v) for v in data["variables"])
        return cls(**fields)


def check_variables(variables):
    """Raise :class:`FMUBuildError` listing every inconsistency in *variables*.

    Checks: names follow :func:`fmi_name_problem`, value references are 0..N-1 in order,
    names are unique, attributes are valid FMI values, units are known, descriptions are
    present and printable text, sources are variable names (or matrix entries of ``linear``
    variables), start values are finite where FMI requires a start (inputs, parameters,
    constants).

    Parameters
    ----------
    variables : sequence of FmuVariable
        In value-reference order.
    """
    problems = []
    seen = set()
    for index, v in enumerate(variables):
        bad_name = fmi_name_problem(v.name, f"variable {index} name")
        if bad_name is not None:
            problems.append(bad_name)
            continue
        where = f"variable {v.name!r}"
        if v.value_reference != index:
            problems.append(f"{where}: value_reference {v.value_reference}; expected {index}")
        if v.name in seen:
            problems.append(f"{where}: duplicate name")
        seen.add(v.name)
        if v.causality not in CAUSALITIES:
            problems.append(f"{where}: causality {v.causality!r}; expected one of {CAUSALITIES}")
        if v.variability not in VARIABILITIES:
            problems.append(f"{where}: variability {v.variability!r}; expected one of "
                            f"{VARIABILITIES}")
        if v.initial not in INITIALS:
            problems.append(f"{where}: initial {v.initial!r}; expected one of {INITIALS}")
        if v.unit not in KNOWN_UNITS:
            problems.append(f"{where}: unit {shown(v.unit)}; expected one of {KNOWN_UNITS}")
        if v.role not in ROLES:
            problems.append(f"{where}: role {v.role!r}; expected one of {ROLES}")
        if not v.description:
            problems.append(f"{where}: empty description")
        elif (bad := text_problem(v.description, "description", MAX_INTERFACE_TEXT)):
            problems.append(f"{where}: {bad}")
        if not (name_problem(v.source, max_length=MAX_DERIVED_NAME_LENGTH) is None
                or (v.role == "linear" and isinstance(v.source, str)
                    and LINEAR_SOURCE.match(v.source))):
            problems.append(f"{where}: source {shown(v.source)}; expected a variable name"
                            + (" or 'A[i,j]'..'D[i,j]'" if v.role == "linear" else ""))
        needs_start = (v.causality in ("input", "parameter") or v.variability == "constant"
                       or v.initial in ("exact", "approx"))
        if needs_start and not (isinstance(v.start, (int, float)) and math.isfinite(v.start)):
            problems.append(f"{where}: start {v.start!r}; expected a finite number")
        if not needs_start and v.start is not None:
            problems.append(f"{where}: start {v.start!r} given for initial={v.initial!r}; "
                            f"expected none")
        if v.min is not None and v.max is not None:
            if not (math.isfinite(v.min) and math.isfinite(v.max) and v.min < v.max):
                problems.append(f"{where}: min {v.min!r}, max {v.max!r}; expected finite "
                                f"min < max")
            elif v.start is not None and not v.min <= v.start <= v.max:
                problems.append(f"{where}: start {v.start!r} outside [min, max] = "
                                f"[{v.min!r}, {v.max!r}]")
    if problems:
        raise FMUBuildError("FMU interface is inconsistent: " + "; ".join(problems))


class _Builder:
    """Appends variables with consecutive value references."""

    def __init__(self):
        self.variables = []

    def add(self, name, causality, variability, initial, unit, description, start, role,
            source, limits=None, nominal=None):
        """Append one variable; its value reference is its position."""
        low, high = (None, None) if limits is None else (float(limits[0]), float(limits[1]))
        self.variables.append(FmuVariable(
            name=name, value_reference=len(self.variables), causality=causality,
            variability=variability, initial=initial, unit=unit, description=description,
            start=None if start is None else float(start), role=role, source=source,
            min=low, max=high, nominal=None if nominal is None else float(nominal)))

    def add_input(self, name, unit, description, start, source, limits=None, nominal=None):
        """A continuous input with a start value and, when known, its accepted range."""
        self.add(name, "input", "continuous", None, unit, description, start, "input", source,
                 limits, nominal)

    def add_output(self, name, unit, description, role, source):
        """A continuous output, calculated (no start value)."""
        self.add(name, "output", "continuous", "calculated", unit, description, None, role,
                 source)

    def add_ranges(self, scaling, names, units):
        """Constants ``norm.X.low`` / ``norm.X.high`` for every name with a range."""
        for name in names:
            if name not in scaling:
                continue
            low, high = scaling.ranges[name]
            for end, value in (("low", low), ("high", high)):
                self.add(f"norm.{name}.{end}", "local", "constant", "exact", units[name],
                         f"normalisation range of {name}: {end} end, "
                         f"{name}_norm = ({name} - low)/(high - low)",
                         value, f"scale_{end}", name)


def _check_names(fields):
    """Raise :class:`FMUBuildError` unless every name in *fields* is a variable name.

    Names become FMU variable names, C strings and comments of the native FMU and XML of
    the modelDescription, so the interface refuses anything but identifiers
    (:mod:`eme_cosim.data.names`) before building a single variable.

    Parameters
    ----------
    fields : mapping of str to iterable
        ``{field label: names}``, e.g. ``{"inputs": model.inputs}``; the names of the field
        ``"coefficients"`` are derived names (longer bound).
    """
    problems = [problem for field, names in fields.items()
                for i, name in enumerate(names)
                if (problem := name_problem(name, f"{field}[{i}]", max_length=(
                    MAX_DERIVED_NAME_LENGTH if field == "coefficients"
                    else MAX_NAME_LENGTH))) is not None]
    if problems:
        raise FMUBuildError("FMU interface: " + "; ".join(problems))


def _describe(name):
    return DESCRIPTIONS.get(name, name.replace("_", " "))


def _unit(units, name):
    unit = units.get(name, "1")
    if unit not in KNOWN_UNITS:
        raise FMUBuildError(f"unit of {name} is {shown(unit)}; expected one of {KNOWN_UNITS}")
    return unit


def ncl_interface(outputs, units, scaling, dt_max_s, model_identifier,
                  model_name="NCL turbofan", stop_time_s=180.0, step_size_s=0.01,
                  input_limits=None, flight_limits=None, flight_inputs=False):
    """The interface of the NCL turbofan FMU.

    Parameters
    ----------
    outputs : sequence of str
        The engine's outputs (``engine.OUTPUTS``).
    units : mapping
        ``engine.UNITS`` (name -> unit string).
    scaling : eme_cosim.data.scaling.Normalisation
        ``engine.scaling``: inputs and outputs ranges.
    dt_max_s : float
        Default internal integration step [s] (parameter ``dt_max``), > 0.
    model_identifier : str
        Unique C identifier of the FMU.
    model_name : str
        modelDescription modelName.
    stop_time_s, step_size_s : float
        DefaultExperiment stop time and communication step [s].
    input_limits : mapping, optional
        ``{input: (low, high)}`` the engine accepts anywhere in the envelope
        (``engine.turbofan.input_limits_bounds``): the inputs' ``min``/``max``; the slave
        checks the limits at the current flight condition (``input_limits_at``).
    flight_limits : mapping, optional
        ``{"H": (m, m), "Ma": (lo, hi), "dT_ISA": (K, K)}``: the envelope box
        (``engine.ambient.ENVELOPE``), the flight variables' ``min``/``max``; without it the
        FMU has no flight variables (today's SLS interface).
    flight_inputs : bool
        Flight variables ``H``, ``Ma``, ``dT_ISA`` as continuous inputs that may change
        during a run (climb, descent); default fixed parameters, set before initialisation.
        Appended after every other variable, so the value references of the SLS interface
        stay as they were.

    Returns
    -------
    FmuInterface
    """
    _check_names({"outputs": outputs})
    missing = [n for n in (*ENGINE_INPUTS, *outputs) if n not in scaling]
    if missing:
        raise FMUBuildError(f"engine scaling has no range for {', '.join(missing)}; expected "
                            f"ranges for both inputs and every output "
                            f"(models/engine/turbofan_scaling.json)")
    b = _Builder()
    for name in ENGINE_INPUTS:
        low, high = scaling.ranges[name]
        b.add_input(name, _unit(units, name), _describe(name) + "; starts at the low end of "
                    "its normalisation range", low, name,
                    limits=None if input_limits is None else input_limits[name], nominal=high)
    for name in outputs:
        b.add_output(name, _unit(units, name), _describe(name), "output", name)
    for name in outputs:
        b.add_output(name + NORM_SUFFIX, "1", f"{_describe(name)}, normalised over the "
                     f"steady grid (norm.{name}.low..high)", "output_norm", name)
    _add_step(b, dt_max_s)
    b.add_ranges(scaling, [*ENGINE_INPUTS, *outputs], units)
    if flight_limits is not None:
        _add_flight(b, flight_limits, flight_inputs)
    return FmuInterface(kind="ncl", model_name=model_name, model_identifier=model_identifier,
                        description="Nonlinear component-level two-spool mixed-flow turbofan "
                        "with variable nozzle (eme-cosim NCL reference model)",
                        variables=tuple(b.variables), stop_time_s=stop_time_s,
                        step_size_s=step_size_s)


def eme_interface(inputs, outputs, alpha, units, scaling, coefficients, model_identifier,
                  model_name="EME turbofan", n_states=None, linear_outputs=True,
                  dt_max_s=0.01, stop_time_s=180.0, step_size_s=0.01, description=None,
                  input_limits=None, flight_limits=None):
    """The interface of an EME model FMU (Python or native).

    Parameters
    ----------
    inputs, outputs, alpha : sequence of str
        ``model.inputs``, ``model.outputs``, ``model.alpha``.
    units : mapping
        ``model.units`` (physical units of each variable).
    scaling : Normalisation or None
        ``model.scaling``; None for a model in normalised units only (paper presets): then
        inputs and outputs are the ``_norm`` variables only and carry no ranges.
    coefficients : mapping of str to float
        Every model coefficient (``k_l00`` ...), exposed as tunable parameters.
    model_identifier : str
        Unique C identifier of the FMU.
    model_name : str
        modelDescription modelName.
    n_states : int, optional
        Number of states n (for the A, B, C, D entries); required with ``linear_outputs``.
    linear_outputs : bool
        Also output the local linear model A, B, C, D at the current alpha (normalised).
    dt_max_s : float
        Default largest internal RK4 step [s] (parameter ``dt_max``), > 0.
    stop_time_s, step_size_s : float
        DefaultExperiment [s].
    description : str, optional
        Model description (default names the scheduling variables).
    input_limits : mapping, optional
        ``{input: (low, high)}`` the FMU accepts (:func:`eme_input_limits`): the inputs'
        ``min``/``max``.
    flight_limits : mapping, optional
        ``{"H": (low, high), "Ma": ..., "dT_ISA": ...}``: the FMU of a corrected model or an
        envelope family, with the flight condition as inputs (role ``flight``) of these
        ``min``/``max``; without it the FMU has no flight variables.

    Returns
    -------
    FmuInterface
    """
    _check_names({"inputs": inputs, "outputs": outputs, "alpha": alpha,
                  "coefficients": list(coefficients)})
    normalised_only = scaling is None
    if not normalised_only:
        missing = [n for n in [*inputs, *outputs] if n not in scaling]
        if missing:
            raise FMUBuildError(f"model scaling has no range for {', '.join(missing)}; "
                                f"expected ranges for every input and output")
    b = _Builder()
    limits = input_limits or {}
    for name in inputs:
        if normalised_only:
            b.add_input(name + NORM_SUFFIX, "1", f"{_describe(name)}, normalised (paper "
                        f"units, 0..1 over the identification range)", 0.0, name,
                        limits=limits.get(name), nominal=1.0)
        else:
            b.add_input(name, _unit(units, name), _describe(name) + "; starts at the low end "
                        "of its normalisation range", scaling.ranges[name][0], name,
                        limits=limits.get(name), nominal=scaling.ranges[name][1])
    if flight_limits is not None:
        _add_flight(b, flight_limits, True)
    if not normalised_only:
        for name in outputs:
            b.add_output(name, _unit(units, name), _describe(name), "output", name)
    for name in outputs:
        b.add_output(name + NORM_SUFFIX, "1", f"{_describe(name)}, normalised", "output_norm",
                     name)
    for name in alpha:
        b.add_output(f"alpha_{name}{NORM_SUFFIX}", "1",
                     f"scheduling variable {name} (normalised) of the EME model", "alpha", name)
    if linear_outputs:
        if n_states is None:
            raise FMUBuildError("n_states is None; expected the number of states when "
                                "linear_outputs is set")
        _add_linear(b, n_states, len(inputs), len(outputs))
    _add_step(b, dt_max_s)
    for name, value in coefficients.items():
        b.add(name, "parameter", "tunable", "exact", "1",
              f"EME model coefficient {name} (paper notation, normalised units)", value,
              "coefficient", name)
    if not normalised_only:
        b.add_ranges(scaling, [*inputs, *outputs], units)
    alpha_text = ", ".join(alpha)
    return FmuInterface(
        kind="eme", model_name=model_name, model_identifier=model_identifier,
        description=description or f"Equilibrium manifold expansion (EME) turbofan model, "
        f"alpha = [{alpha_text}]", variables=tuple(b.variables), stop_time_s=stop_time_s,
        step_size_s=step_size_s, normalised_only=normalised_only)


def _add_flight(b, limits, as_inputs):
    """Flight variables (role ``flight``; units and descriptions from the registry): fixed
    parameters, or continuous inputs."""
    for name in FLIGHT_COLUMNS:
        unit, text = VARIABLES[name].unit, VARIABLES[name].description
        low, high = limits[name]
        start = min(max(0.0, low), high)
        if as_inputs:
            b.add(name, "input", "continuous", None, unit, text + " (an input: may change "
                  "during the run; checked against the envelope at every step)", start,
                  "flight", name, (low, high))
        else:
            b.add(name, "parameter", "fixed", "exact", unit, text + " (set before "
                  "initialisation; checked against the envelope there)", start, "flight",
                  name, (low, high))


def _add_step(b, dt_max_s):
    """Parameter ``dt_max`` [s]: the largest internal integration step."""
    if not (isinstance(dt_max_s, (int, float)) and dt_max_s > 0 and math.isfinite(dt_max_s)):
        raise FMUBuildError(f"dt_max_s is {dt_max_s!r}; expected a finite step > 0 s")
    b.add("dt_max", "parameter", "fixed", "exact", "s",
          "largest internal integration step; a communication step of h seconds is split "
          "into ceil(h/dt_max) equal sub-steps with the inputs held", dt_max_s, "step",
          "dt_max")


def _add_linear(b, n, m, r):
    """Outputs ``A_i_j`` ... of the completed local linear model (normalised units)."""
    shapes = {"A": (n, n, "1/s"), "B": (n, m, "1/s"), "C": (r, n, "1"), "D": (r, m, "1")}
    for letter, (rows, cols, unit) in shapes.items():
        for i in range(rows):
            for j in range(cols):
                b.add_output(f"{letter}_{i + 1}_{j + 1}", unit,
                             f"local linear model {letter}[{i + 1},{j + 1}] at the current "
                             f"alpha (completed, normalised units; row/column 1-based)",
                             "linear", f"{letter}[{i},{j}]")


def model_coefficients(model):
    """Every coefficient of an :class:`EMEModel` as ``{name: value}`` (manifold first)."""
    coefficients = {}
    for table in model.em_coefficients.values():
        coefficients.update(table)
    coefficients.update(model.dynamic_coefficients)
    return coefficients


def model_interface(model, model_identifier, dt_max_s=0.01, linear_outputs=True):
    """The interface of an EME model's FMU, the same for the Python and the native build.

    Parameters
    ----------
    model : EMEModel
    model_identifier : str
        Unique C identifier of the FMU.
    dt_max_s : float
        Default of the ``dt_max`` parameter [s].
    linear_outputs : bool
        Output the completed linear model A, B, C, D.

    Returns
    -------
    FmuInterface
    """
    return eme_interface(
        model.inputs, model.outputs, model.alpha, model.units, model.scaling,
        model_coefficients(model), model_identifier,
        model_name=f"EME {model.name} (alpha = {', '.join(model.alpha)})",
        n_states=len(model.states), linear_outputs=linear_outputs, dt_max_s=dt_max_s,
        input_limits=eme_input_limits(model))


def flight_input_limits(model):
    """``{input: (low, high)}``: the widest physical values the FMU of a corrected model or
    an envelope family accepts anywhere in the flight envelope, its inputs' ``min``/``max``.

    At a flight condition the FMU applies :func:`eme_input_limits` to the CORRECTED inputs
    (:mod:`eme_cosim.eme.corrected`), so the physical range is that range times the input's
    correction factor ``theta^a delta^b`` there (fuel flow: ``delta sqrt(theta)``; nozzle
    area: 1); its extremes lie on the envelope's boundary
    (:func:`eme_cosim.engine.ambient.envelope_boundary`), as for the NCL FMU.

    Parameters
    ----------
    model : EMEModel
        The corrected model (an envelope family's template: its members share the
        correction and the input domains).

    Returns
    -------
    dict
    """
    from ..data.flight import similarity
    from ..engine.ambient import envelope_boundary

    ratios = [similarity(*c) for c in envelope_boundary()]
    out = {}
    for name, (low, high) in eme_input_limits(model).items():
        factors = [model.correction.factor(name, theta, delta) for theta, delta in ratios]
        out[name] = (min(low * f for f in factors), max(high * f for f in factors))
    return out


def eme_input_limits(model):
    """``{input: (low, high)}``: the values the EME FMUs accept for each input.

    ``(accept_low, hard_high)`` of :func:`eme_cosim.eme.domain.input_ranges`, the one EME
    input-range rule the slaves and ``EMEModel.simulate`` apply; the modelDescription states
    it as ``min``/``max``.

    Parameters
    ----------
    model : EMEModel

    Returns
    -------
    dict
    """
    from ..eme.domain import input_ranges

    return {name: (rng.accept_low, rng.hard_high)
            for name, rng in zip(model.inputs, input_ranges(model))}
