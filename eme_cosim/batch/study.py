"""The batch study file (TOML): loading, validation (every problem at once) and cases.

A study names its FMUs (``[fmus.NAME]``: an ``fmu`` file, an EME ``model`` file exported on
the fly, or ``builtin = "ncl"``), its scenarios (``[scenarios.NAME]``, kinds in
:data:`eme_cosim.batch.scenarios.SCENARIO_KINDS`), its parameter axes (``[axes.NAME]``:
``values``, a ``range`` or seeded ``random`` draws, applied to a ``target``), the metrics
per case (``[metrics]``) and the outputs to keep (``[outputs]``). The cases are the
Cartesian product of the scenarios and every axis, in file order; case ``c000000`` is the
first. docs/batch.md ("The study file") documents every key; ``eme-cosim batch --example FILE``
writes a commented example.

:func:`load_study` reads and validates a file and raises one
:class:`eme_cosim.errors.ValidationError` listing every problem; nothing is built or
written before the file is valid. :func:`prepare_study` then builds the FMUs exported on
the fly (into a folder the caller names) and reads every FMU's interface.
"""

import dataclasses
import hashlib
import itertools
import math
import pathlib

import numpy as np

from ..cosim.report import METRIC_COLUMNS
from ..data.names import name_problem, shown
from ..errors import ValidationError
from .scenarios import SCENARIO_KINDS, ScenarioSpec, base_dir_of

TOP_KEYS = {"study", "fmus", "scenarios", "axes", "metrics", "outputs"}
STUDY_KEYS = {"name", "step", "timeout", "reference", "hard_timeout"}
FMU_KEYS = {"fmu", "model", "native", "dt", "builtin", "linear_outputs"}
AXIS_KEYS = {"target", "values", "range", "random"}
RANGE_KEYS = {"start", "stop", "num", "step"}
RANDOM_KEYS = {"distribution", "low", "high", "mean", "std", "draws", "seed"}
METRICS_KEYS = {"outputs", "compare", "final", "peak", "map"}
MAP_KEYS = {"x", "y", "metric"}
OUTPUTS_KEYS = {"series"}
#: Axis targets that act on the inputs rather than on an FMU parameter.
INPUT_TARGETS = ("input.noise", "input.seed", "input.scale.W_f", "input.scale.A_n")
BUILTINS = ("ncl",)
#: Communication step [s] and per-case wall-time limit [s] accepted in ``[study]``.
STEP_S = (1e-4, 10.0)
TIMEOUT_S = (0.1, 86400.0)
#: Most cases of one study (the case table and the task graph are held in memory).
MAX_CASES = 1_000_000
#: Most values of one axis.
MAX_AXIS_VALUES = 100_000


@dataclasses.dataclass(frozen=True)
class FmuEntry:
    """One ``[fmus.NAME]`` entry: where the FMU comes from.

    Attributes
    ----------
    name : str
        The FMU's name (``[fmus.NAME]``).
    fmu : pathlib.Path or None
        A ready FMU file.
    model : pathlib.Path or None
        An EME model file, exported on the fly.
    native : bool
        Export *model* as the native C FMU (else pythonfmu).
    dt : float
        The exported FMU's default ``dt_max`` [s].
    builtin : str or None
        ``"ncl"``: the NCL FMU, built on the fly.
    linear_outputs : bool
        Whether the exported EME FMU has the local linear model outputs.
    """

    name: str
    fmu: pathlib.Path = None
    model: pathlib.Path = None
    native: bool = True
    dt: float = 0.01
    builtin: str = None
    linear_outputs: bool = False


@dataclasses.dataclass(frozen=True)
class Axis:
    """One parameter axis: its name, target and values (Python numbers, in order).

    Attributes
    ----------
    name : str
        The axis name (``[axes.NAME]``).
    target : str
        What it sets: ``input.noise``, ``input.seed``, ``input.scale.W_f``/``A_n`` or
        ``FMU.PARAMETER``.
    values : tuple
        The values, Python numbers, in order.
    """

    name: str
    target: str
    values: tuple


@dataclasses.dataclass
class Study:
    """A validated study (see the module docstring).

    Attributes
    ----------
    path : pathlib.Path
        The study file.
    text : str
        Its content (its digest identifies the study for ``--resume``).
    name, step_s, timeout_s, hard_timeout, reference
        ``[study]`` settings (``reference`` is an FMU name or ``None``).
    fmus : dict
        ``name -> FmuEntry`` in file order.
    scenarios : dict
        ``name -> ScenarioSpec`` in file order.
    axes : list of Axis
        The parameter axes (the scenarios form the first, implicit axis ``scenario``).
    metrics : dict
        ``outputs`` (list or ``None`` for all shared ones), ``compare``, ``final``,
        ``peak`` (lists), ``map`` (dict or ``None``).
    series : list of str
        Outputs kept as per-case time series (empty: none; ``["*"]``: all).
    """

    path: pathlib.Path
    text: str
    name: str
    step_s: float
    timeout_s: float
    hard_timeout: bool
    reference: str
    fmus: dict
    scenarios: dict
    axes: list
    metrics: dict
    series: list

    @property
    def digest(self):
        """SHA-256 of the study file's text (a changed study cannot be resumed)."""
        return hashlib.sha256(self.text.encode("utf-8")).hexdigest()

    @property
    def n_cases(self):
        """Number of cases."""
        return len(self.scenarios) * math.prod(len(a.values) for a in self.axes)

    def cases(self):
        """Every case as ``(case id, {"scenario": name, axis name: value, ...})``, in order."""
        names = ["scenario"] + [a.name for a in self.axes]
        grids = [list(self.scenarios)] + [list(a.values) for a in self.axes]
        width = max(6, len(str(self.n_cases - 1)))
        for k, combo in enumerate(itertools.product(*grids)):
            yield f"c{k:0{width}d}", dict(zip(names, combo))


def _is_number(value):
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))


def _unknown(where, table, allowed, problems):
    for key in table:
        if key not in allowed:
            problems.append(f"{where}: unknown key {shown(key)}; expected one of "
                            f"{', '.join(sorted(allowed))}")


def _table(doc, key, problems, where=None):
    value = doc.get(key, {})
    if not isinstance(value, dict):
        problems.append(f"{where or key} is {shown(value)}; expected a table")
        return {}
    return value


def load_study(path):
    """Read and validate the study file at *path*.

    Parameters
    ----------
    path : path-like
        A TOML study file.

    Returns
    -------
    Study

    Raises
    ------
    eme_cosim.errors.ValidationError
        Listing every problem of the file (unreadable TOML is one problem).
    """
    import tomllib

    path = pathlib.Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ValidationError([f"study file {str(path)!r}: cannot read it ({exc})"]) from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValidationError([f"study file {str(path)!r} is not valid TOML: {exc}"]) from None
    base = base_dir_of(path)
    problems = []
    _unknown("top level", doc, TOP_KEYS, problems)

    settings = _table(doc, "study", problems)
    _unknown("[study]", settings, STUDY_KEYS, problems)
    name = settings.get("name", path.stem)
    if not isinstance(name, str) or not name.strip():
        problems.append(f"[study].name is {shown(name)}; expected a non-empty string")
    step = settings.get("step", 0.01)
    if not (_is_number(step) and STEP_S[0] <= step <= STEP_S[1]):
        problems.append(f"[study].step is {shown(step)}; expected a communication step in "
                        f"{STEP_S[0]:g}..{STEP_S[1]:g} s")
    timeout = settings.get("timeout", 600.0)
    if not (_is_number(timeout) and TIMEOUT_S[0] <= timeout <= TIMEOUT_S[1]):
        problems.append(f"[study].timeout is {shown(timeout)}; expected a per-case limit in "
                        f"{TIMEOUT_S[0]:g}..{TIMEOUT_S[1]:g} s")

    hard_timeout = settings.get("hard_timeout", False)
    if not isinstance(hard_timeout, bool):
        problems.append(f"[study].hard_timeout is {shown(hard_timeout)}; expected true or false")
    fmus = _fmus(_table(doc, "fmus", problems), base, problems)
    reference = settings.get("reference")
    if reference is not None and reference not in fmus:
        problems.append(f"[study].reference is {shown(reference)}; expected one of the FMUs "
                        f"({', '.join(fmus) or 'none defined'})")

    raw_scenarios = _table(doc, "scenarios", problems)
    scenarios = _scenarios(raw_scenarios, base, problems)
    axes = _axes(_table(doc, "axes", problems), fmus, problems)
    metrics = _metrics(_table(doc, "metrics", problems), axes, reference, problems)
    # by the entries' kind, so a closed-loop entry with other problems still counts
    closed = [n for n, e in raw_scenarios.items()
              if isinstance(e, dict) and e.get("kind") == "closed-loop"]
    for axis in axes:
        if closed and axis.target.startswith("input."):
            problems.append(f"[axes.{axis.name}].target {axis.target!r} acts on input tables; "
                            f"the closed-loop scenario(s) {', '.join(closed)} have none (their "
                            f"controller sets the inputs); expected FMU.PARAMETER targets "
                            f"only, or the closed-loop scenarios in a study of their own")
    outputs = _table(doc, "outputs", problems)
    _unknown("[outputs]", outputs, OUTPUTS_KEYS, problems)
    series = outputs.get("series", [])
    if series is True:
        series = ["*"]
    elif series is False:
        series = []
    if not (isinstance(series, list) and all(isinstance(s, str) for s in series)):
        problems.append(f"[outputs].series is {shown(series)}; expected true, false or a list "
                        f"of output names")
        series = []

    n_cases = len(scenarios) * math.prod(len(a.values) for a in axes)
    if n_cases > MAX_CASES:
        problems.append(f"the study has {n_cases} cases; expected at most {MAX_CASES} "
                        f"(split it into several studies)")
    if problems:
        raise ValidationError(_headed(path, problems))
    return Study(path=path, text=text, name=name, step_s=float(step),
                 timeout_s=float(timeout), hard_timeout=hard_timeout, reference=reference,
                 fmus=fmus,
                 scenarios=scenarios, axes=axes, metrics=metrics, series=series)


def _headed(path, problems):
    """*problems* with the first one naming the file and the count (one message, short)."""
    return [f"study file {str(path)!r}: {len(problems)} problem(s): {problems[0]}",
            *problems[1:]]


def _fmus(table, base, problems):
    fmus = {}
    if not table:
        problems.append("[fmus] is missing or empty; expected at least one [fmus.NAME] entry")
    for name, entry in table.items():
        where = f"[fmus.{name}]"
        bad = name_problem(name)
        if bad or "." in name:
            problems.append(f"{where}: FMU name {shown(name)} is not a plain variable-like "
                            f"name ({bad or 'contains a dot'})")
        if not isinstance(entry, dict):
            problems.append(f"{where} is {shown(entry)}; expected a table")
            continue
        _unknown(where, entry, FMU_KEYS, problems)
        sources = [k for k in ("fmu", "model", "builtin") if k in entry]
        if len(sources) != 1:
            problems.append(f"{where}: expected exactly one of fmu, model, builtin; found "
                            f"{', '.join(sources) or 'none'}")
            continue
        kind = sources[0]
        fields = {"name": name}
        if kind in ("fmu", "model"):
            value = entry[kind]
            if not isinstance(value, str):
                problems.append(f"{where}.{kind} is {shown(value)}; expected a path")
                continue
            file = (base / value).resolve()
            if not file.is_file():
                problems.append(f"{where}.{kind}: {value!r} does not exist")
            fields[kind] = file
        else:
            if entry["builtin"] not in BUILTINS:
                problems.append(f"{where}.builtin is {shown(entry['builtin'])}; expected one "
                                f"of {', '.join(BUILTINS)}")
            fields["builtin"] = entry["builtin"]
        if kind == "fmu":
            for key in ("native", "dt", "linear_outputs"):
                if key in entry:
                    problems.append(f"{where}.{key} applies to model or builtin entries, not "
                                    f"to a ready FMU")
        for key in ("native", "linear_outputs"):
            if key in entry:
                if not isinstance(entry[key], bool):
                    problems.append(f"{where}.{key} is {shown(entry[key])}; expected true or "
                                    f"false")
                else:
                    fields[key] = entry[key]
        if "dt" in entry:
            dt = entry["dt"]
            if not (_is_number(dt) and 1e-4 <= dt <= 1.0):
                problems.append(f"{where}.dt is {shown(dt)}; expected 0.0001..1 s")
            else:
                fields["dt"] = float(dt)
        fmus[name] = FmuEntry(**fields)
    return fmus


def _scenarios(table, base, problems):
    scenarios = {}
    if not table:
        problems.append("[scenarios] is missing or empty; expected at least one "
                        "[scenarios.NAME] entry")
    for name, entry in table.items():
        where = f"[scenarios.{name}]"
        if not isinstance(entry, dict):
            problems.append(f"{where} is {shown(entry)}; expected a table")
            continue
        kind = SCENARIO_KINDS.get(entry.get("kind"))
        if kind is None:
            problems.append(f"{where}.kind is {shown(entry.get('kind'))}; expected one of "
                            f"{', '.join(SCENARIO_KINDS)}")
            continue
        _unknown(where, entry, kind.keys, problems)
        found = kind.problems(where, entry, base)
        problems.extend(found)
        if not found:
            params = kind.spec_params(entry, base)
            scenarios[name] = ScenarioSpec(name, entry["kind"], tuple(sorted(params.items())))
    return scenarios


def _axes(table, fmus, problems):
    axes = []
    for name, entry in table.items():
        where = f"[axes.{name}]"
        if name == "scenario":
            problems.append(f"{where}: the name scenario is taken (the scenarios are the "
                            f"first axis)")
        if not isinstance(entry, dict):
            problems.append(f"{where} is {shown(entry)}; expected a table")
            continue
        _unknown(where, entry, AXIS_KEYS, problems)
        target = entry.get("target")
        _check_target(where, target, fmus, problems)
        kinds = [k for k in ("values", "range", "random") if k in entry]
        if len(kinds) != 1:
            problems.append(f"{where}: expected exactly one of values, range, random; found "
                            f"{', '.join(kinds) or 'none'}")
            continue
        values = {"values": _values, "range": _range, "random": _random}[kinds[0]](
            where, entry[kinds[0]], problems)
        if values is None:
            continue
        if target == "input.seed" and not all(isinstance(v, int) and v >= 0 for v in values):
            problems.append(f"{where}: seeds must be integers >= 0; found "
                            f"{shown(values[:5])}")
            continue
        if target == "input.noise" and not all(v >= 0 for v in values):
            problems.append(f"{where}: noise levels must be >= 0")
            continue
        axes.append(Axis(name, target, tuple(values)))
    return axes


def _check_target(where, target, fmus, problems):
    if not isinstance(target, str):
        problems.append(f"{where}.target is {shown(target)}; expected {', '.join(INPUT_TARGETS)}"
                        f" or FMU.PARAMETER")
    elif target.startswith("input."):
        if target not in INPUT_TARGETS:
            problems.append(f"{where}.target is {shown(target)}; expected one of "
                            f"{', '.join(INPUT_TARGETS)}")
    else:
        fmu, _, variable = target.partition(".")
        if fmu not in fmus or not variable:
            problems.append(f"{where}.target is {shown(target)}; expected FMU.PARAMETER with "
                            f"an FMU of [fmus] ({', '.join(fmus) or 'none'}) or one of "
                            f"{', '.join(INPUT_TARGETS)}")


def _values(where, values, problems):
    if not isinstance(values, list) or not values:
        problems.append(f"{where}.values is {shown(values)}; expected a non-empty list")
        return None
    if len(values) > MAX_AXIS_VALUES:
        problems.append(f"{where}.values has {len(values)} values; expected at most "
                        f"{MAX_AXIS_VALUES}")
        return None
    if not all(_is_number(v) for v in values):
        problems.append(f"{where}.values is {shown(values[:10])}; expected finite numbers")
        return None
    if len(set(values)) != len(values):
        problems.append(f"{where}.values repeats a value (cases would repeat)")
        return None
    return list(values)


def _range(where, spec, problems):
    if not isinstance(spec, dict):
        problems.append(f"{where}.range is {shown(spec)}; expected a table {{start, stop, "
                        f"num}} or {{start, stop, step}}")
        return None
    _unknown(f"{where}.range", spec, RANGE_KEYS, problems)
    start, stop = spec.get("start"), spec.get("stop")
    bad = len(problems)
    if not (_is_number(start) and _is_number(stop) and stop >= start):
        problems.append(f"{where}.range start {shown(start)} and stop {shown(stop)}: expected "
                        f"finite numbers with start <= stop")
    if ("num" in spec) == ("step" in spec):
        problems.append(f"{where}.range: expected exactly one of num, step")
    elif "num" in spec:
        num = spec["num"]
        if not (isinstance(num, int) and not isinstance(num, bool)
                and 1 <= num <= MAX_AXIS_VALUES):
            problems.append(f"{where}.range.num is {shown(num)}; expected an integer in "
                            f"1..{MAX_AXIS_VALUES}")
        elif num > 1 and len(problems) == bad and stop == start:
            problems.append(f"{where}.range: start equals stop with num {num} (repeated "
                            f"values)")
    else:
        step = spec["step"]
        if not (_is_number(step) and step > 0):
            problems.append(f"{where}.range.step is {shown(step)}; expected a number > 0")
        elif len(problems) == bad and (stop - start) / step + 1 > MAX_AXIS_VALUES:
            problems.append(f"{where}.range gives more than {MAX_AXIS_VALUES} values")
    if len(problems) != bad:
        return None
    ints = all(isinstance(spec.get(k, 0), int) for k in ("start", "stop", "step"))
    if "num" in spec:
        if spec["num"] == 1:
            return [start]
        values = np.linspace(start, stop, spec["num"])
        if ints and all(float(v).is_integer() for v in values):
            return [int(v) for v in values]
        return [float(v) for v in values]
    n = int(math.floor((stop - start) / spec["step"] + 1e-9)) + 1
    if ints:
        return [int(start + k * spec["step"]) for k in range(n)]
    return [float(start + k * spec["step"]) for k in range(n)]


def _random(where, spec, problems):
    if not isinstance(spec, dict):
        problems.append(f"{where}.random is {shown(spec)}; expected a table")
        return None
    _unknown(f"{where}.random", spec, RANDOM_KEYS, problems)
    bad = len(problems)
    draws, seed = spec.get("draws"), spec.get("seed")
    if not (isinstance(draws, int) and not isinstance(draws, bool)
            and 1 <= draws <= MAX_AXIS_VALUES):
        problems.append(f"{where}.random.draws is {shown(draws)}; expected an integer in "
                        f"1..{MAX_AXIS_VALUES}")
    if not (isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed < 2 ** 32):
        problems.append(f"{where}.random.seed is {shown(seed)}; expected an integer in "
                        f"0..{2 ** 32 - 1} (draws are reproducible)")
    dist = spec.get("distribution", "uniform")
    if dist == "uniform":
        low, high = spec.get("low"), spec.get("high")
        if not (_is_number(low) and _is_number(high) and high > low):
            problems.append(f"{where}.random low {shown(low)} and high {shown(high)}: expected "
                            f"finite numbers with low < high")
        for key in ("mean", "std"):
            if key in spec:
                problems.append(f"{where}.random.{key} is for distribution normal")
    elif dist == "normal":
        mean, std = spec.get("mean"), spec.get("std")
        if not (_is_number(mean) and _is_number(std) and std > 0):
            problems.append(f"{where}.random mean {shown(mean)} and std {shown(std)}: expected "
                            f"finite numbers with std > 0")
        for key in ("low", "high"):
            if key in spec:
                problems.append(f"{where}.random.{key} is for distribution uniform")
    else:
        problems.append(f"{where}.random.distribution is {shown(dist)}; expected uniform or "
                        f"normal")
    if len(problems) != bad:
        return None
    rng = np.random.default_rng(seed)
    if dist == "uniform":
        values = rng.uniform(spec["low"], spec["high"], draws)
    else:
        values = rng.normal(spec["mean"], spec["std"], draws)
    return [float(v) for v in values]


def _metrics(table, axes, reference, problems):
    _unknown("[metrics]", table, METRICS_KEYS, problems)
    out = {"outputs": None, "compare": ["rmse", "r2", "max_abs"], "final": [], "peak": [],
           "map": None}
    names = table.get("outputs")
    if names is not None:
        if not (isinstance(names, list) and names and all(isinstance(n, str) for n in names)):
            problems.append(f"[metrics].outputs is {shown(names)}; expected a non-empty list "
                            f"of output names")
        else:
            out["outputs"] = names
    compare = table.get("compare", out["compare"])
    if not (isinstance(compare, list) and all(c in METRIC_COLUMNS for c in compare)):
        problems.append(f"[metrics].compare is {shown(compare)}; expected a list of "
                        f"{', '.join(METRIC_COLUMNS)}")
    else:
        out["compare"] = compare
        if compare and reference is None and "compare" in table:
            problems.append("[metrics].compare needs [study].reference (the FMU the others "
                            "are compared with)")
    for key in ("final", "peak"):
        value = table.get(key, [])
        if not (isinstance(value, list) and all(isinstance(n, str) for n in value)):
            problems.append(f"[metrics].{key} is {shown(value)}; expected a list of output "
                            f"names")
        else:
            out[key] = value
    chosen = table.get("map")
    if chosen is not None:
        if not isinstance(chosen, dict):
            problems.append(f"[metrics].map is {shown(chosen)}; expected a table")
        else:
            _unknown("[metrics].map", chosen, MAP_KEYS, problems)
            names = {"scenario"} | {a.name for a in axes}
            for key in ("x", "y"):
                if key in chosen and chosen[key] not in names:
                    problems.append(f"[metrics].map.{key} is {shown(chosen[key])}; expected an "
                                    f"axis name ({', '.join(sorted(names))})")
            if "metric" in chosen and not isinstance(chosen["metric"], str):
                problems.append(f"[metrics].map.metric is {shown(chosen['metric'])}; expected "
                                f"a metric column name")
            out["map"] = chosen
    return out
