"""Metrics and tolerance bands of a side-by-side run: which outputs, in which units, how close.

**Compared outputs** of a candidate: the reference's outputs it also has, by common name
(the name maps applied), or the *outputs* asked for; the EME FMUs' local-linear-model outputs
(``A_1_2``), their scheduling variables (``alpha_*``) and an ``X_norm`` whose ``X`` is
compared anyway are left out. A normalised-only candidate (a paper preset) contributes
``X_norm`` for the reference's ``X``.

**Units**: a candidate's value is expressed in the reference's unit (:mod:`.units`: equal
units as they are, convertible ones converted, others refused with the output's name).

**Normalisation** (the metrics are in normalised units ``(y - low) / (high - low)``), per
output and in the reference's unit: the range of ``--ranges FILE`` (:func:`read_ranges`),
else the range the reference FMU carries (``norm.X.low/high``), else the reference run's
min..max; a constant reference run leaves the values as they are. Each output's
``"normalisation"`` entry says which was used.

**Band** (:class:`Band`, after fmpy's ``validate_signal``): around the reference, at each
sample, ``abs + rel * |reference value| / (high - low)`` (abs in normalised units, rel a
fraction of the reference's own value), widened over ``+-shift_s`` seconds (the min and max
of the reference within that window) so a step a little early or late stays inside; the
candidate samples outside are counted (:func:`band_check`).
"""

import dataclasses
import json
import math
import pathlib

import numpy as np

from ..data.names import shown
from ..data.table import Table
from ..errors import InputDataError
from .sidebyside import LINEAR_OUTPUT, NORM_SUFFIX
from .units import conversion

#: Where an output's normalisation range came from (``metrics.json`` ``normalisation.source``).
FROM_FILE, FROM_FMU, FROM_RUN, FROM_NORM_OUTPUTS, NOT_NORMALISED = (
    "ranges file", "reference FMU norm.* range", "reference run min..max",
    "FMU _norm outputs", "none (constant reference run): reference units")

#: Accepted band settings (inclusive): abs [normalised], rel [fraction], shift [s].
BAND_BOUNDS = {"abs": (0.0, 10.0), "rel": (0.0, 10.0), "shift_s": (0.0, 1e4)}


@dataclasses.dataclass(frozen=True)
class Band:
    """A tolerance band around the reference (see the module docstring).

    Parameters
    ----------
    abs : float
        Half-width in normalised units.
    rel : float
        Extra half-width as a fraction of ``|reference value|``.
    shift_s : float
        Time-shift tolerance [s]: the band holds the reference's extremes within this window.
    """

    abs: float = 0.02
    rel: float = 0.0
    shift_s: float = 0.1

    def __post_init__(self):
        for key, (low, high) in BAND_BOUNDS.items():
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
                    or not (math.isfinite(value) and low <= value <= high):
                raise InputDataError(f"band {key} = {shown(value)}; expected a number in "
                                     f"{low:g}..{high:g}")

    def as_dict(self):
        """``{"abs", "rel", "shift_s"}``."""
        return dataclasses.asdict(self)


def parse_band(text):
    """Parse ``abs=0.02,rel=0.01,shift=0.5`` (any subset; ``shift`` in seconds) into a Band.

    Parameters
    ----------
    text : str
        The ``--band`` value.

    Returns
    -------
    Band

    Raises
    ------
    InputDataError
        Naming every bad item.
    """
    keys = {"abs": "abs", "rel": "rel", "shift": "shift_s", "shift_s": "shift_s"}
    values, problems = {}, []
    for item in str(text).split(","):
        key, sep, value = (part.strip() for part in item.partition("="))
        if not sep or key not in keys:
            problems.append(f"{shown(item.strip())} is not abs=, rel= or shift=VALUE")
            continue
        try:
            number = float(value)
        except ValueError:
            problems.append(f"{shown(value)} for {key} is not a number")
            continue
        low, high = BAND_BOUNDS[keys[key]]
        if not (math.isfinite(number) and low <= number <= high):
            problems.append(f"{key} = {shown(value)} is out of range {low:g}..{high:g}")
            continue
        values[keys[key]] = number
    if problems:
        raise InputDataError(f"band {shown(text)}: {'; '.join(problems)}; expected "
                             f"abs=A,rel=R,shift=S (any of them)")
    return Band(**values)


def read_ranges(path):
    """Read a ranges file: JSON ``{"output": [low, high], ...}`` in the reference's units.

    Parameters
    ----------
    path : path-like
        The JSON file.

    Returns
    -------
    dict
        ``{name: (low, high)}``.

    Raises
    ------
    InputDataError
        Listing every entry that is not two finite numbers with ``low < high``.
    """
    try:
        data = json.loads(pathlib.Path(path).read_text())
    except json.JSONDecodeError as exc:
        raise InputDataError(f"{path}: not JSON ({exc.msg} at line {exc.lineno}); expected "
                             f'{{"OUTPUT": [low, high], ...}}') from None
    return check_ranges(data, str(path))


def check_ranges(data, source="ranges"):
    """Validate ``{name: [low, high]}`` (finite numbers, ``low < high``), every problem listed.

    Parameters
    ----------
    data : object
        The parsed ranges.
    source : str
        Names the origin in messages.

    Returns
    -------
    dict
        ``{name: (low, high)}`` as floats.
    """
    if not isinstance(data, dict) or not data:
        raise InputDataError(f'{source}: expected a non-empty object {{"OUTPUT": [low, high], '
                             f"...}}, got {shown(data)}")
    problems, ranges = [], {}
    for name, value in data.items():
        ok = (isinstance(value, (list, tuple)) and len(value) == 2
              and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                      and math.isfinite(v) for v in value) and value[0] < value[1])
        if ok:
            ranges[name] = (float(value[0]), float(value[1]))
        else:
            problems.append(f"{shown(name)}: {shown(value)}")
    if problems:
        raise InputDataError(f"{source}: bad range(s) {'; '.join(problems)}; expected "
                             f"[low, high] with finite low < high")
    return ranges


@dataclasses.dataclass
class Compared:
    """One output of one candidate against the reference, in normalised units.

    Attributes
    ----------
    name : str
        Common output name.
    reference, candidate : numpy.ndarray
        Normalised values.
    reference_abs : numpy.ndarray
        ``|reference value|`` in normalised units per unit of value (for the band's rel).
    info : dict
        ``{"unit": {...}, "normalisation": {...}}`` for the report.
    """

    name: str
    reference: np.ndarray
    candidate: np.ndarray
    reference_abs: np.ndarray
    info: dict


def _candidates_of(ref):
    """``[(output, reference key)]`` of the reference in report order (see module docstring)."""
    out = []
    for name in ref.outputs:
        if LINEAR_OUTPUT.match(name) or name.startswith("alpha_"):
            continue
        if name.endswith(NORM_SUFFIX):
            base = name[:-len(NORM_SUFFIX)]
            if base in ref.outputs:
                continue
            out.append((base, name))
        else:
            out.append((name, name))
    return out


def compared_outputs(ref, cand, outputs=None, ranges=None):
    """Every output of *cand* compared with *ref*, converted and normalised.

    Parameters
    ----------
    ref, cand : FmuRun
        Reference and candidate runs.
    outputs : sequence of str, optional
        Only these outputs (each must be compared, else :class:`InputDataError`).
    ranges : mapping, optional
        ``{output: (low, high)}`` in the reference's units, preferred over the FMU's.

    Returns
    -------
    list of Compared

    Raises
    ------
    InputDataError
        When nothing is shared, an asked-for output is not shared, or a unit is incompatible.
    """
    ranges = ranges or {}
    found = []
    for base, ref_key in _candidates_of(ref):
        if outputs is not None and base not in outputs:
            continue
        item = _pair(ref, cand, base, ref_key, ranges)
        if item is not None:
            found.append(item)
    names = [c.name for c in found]
    if outputs is not None:
        missing = [o for o in outputs if o not in names]
        if missing:
            raise InputDataError(f"output(s) {', '.join(shown(m) for m in missing)} not in both "
                                 f"the reference {pathlib.Path(ref.fmu).name} and the candidate "
                                 f"{pathlib.Path(cand.fmu).name}; shared: "
                                 f"{', '.join(shared_outputs(ref, cand)) or 'none'}")
    if not found:
        raise InputDataError(f"candidate {cand.fmu} shares no output with the reference "
                             f"{ref.fmu}; expected e.g. n_HC or n_HC_norm (or a name map)")
    return found


def shared_outputs(ref, cand):
    """Names of the outputs *ref* and *cand* share (what :func:`compared_outputs` compares).

    Parameters
    ----------
    ref, cand : FmuRun
        Reference and candidate runs.

    Returns
    -------
    list of str
    """
    shared = []
    for base, key in _candidates_of(ref):
        try:
            if _pair(ref, cand, base, key, {}) is not None:
                shared.append(base)
        except InputDataError:        # shared, but in an incompatible unit
            shared.append(base)
    return shared


def _pair(ref, cand, base, ref_key, ranges):
    y_ref = np.asarray(ref.outputs[ref_key], dtype=float)
    if ref_key != base:                       # the reference has X_norm only (a preset)
        rng = ranges.get(base) or ref.ranges.get(base)
        if base in cand.outputs and rng is not None:
            # a physical candidate on the scale of the range the reference carries
            low, high = rng
            info = {"unit": {"reference": "1 (normalised output)",
                             "candidate": cand.units.get(base, ""), "converted": False},
                    "normalisation": {"source": FROM_FILE if base in ranges else FROM_FMU,
                                      "low": float(low), "high": float(high)}}
            y = np.asarray(cand.outputs[base], dtype=float)
            return Compared(base, y_ref, (y - low) / (high - low), np.abs(y_ref), info)
        if ref_key not in cand.outputs:
            return None
        info = {"unit": {"reference": "1", "candidate": "1", "converted": False},
                "normalisation": {"source": FROM_NORM_OUTPUTS}}
        return Compared(base, y_ref, np.asarray(cand.outputs[ref_key], dtype=float),
                        np.abs(y_ref), info)
    ref_unit = ref.units.get(base, "")
    if base in cand.outputs:
        y = np.asarray(cand.outputs[base], dtype=float)
        cand_unit = cand.units.get(base, "")
        convert = conversion(cand_unit, ref_unit, cand.unit_definitions, ref.unit_definitions,
                             what=f"output {base} of {pathlib.Path(cand.fmu).name} against the "
                                  f"reference {pathlib.Path(ref.fmu).name}")
        unit = {"reference": ref_unit, "candidate": cand_unit, "converted": convert is not None}
        if convert is not None:
            y = convert[0] * y + convert[1]
            unit.update(factor=convert[0], offset=convert[1])
        normalised_candidate = False
    elif base + NORM_SUFFIX in cand.outputs and base in ref.ranges and base not in ranges:
        y = np.asarray(cand.outputs[base + NORM_SUFFIX], dtype=float)
        unit = {"reference": ref_unit, "candidate": "1 (normalised output)", "converted": False}
        normalised_candidate = True
    else:
        return None
    if base in ranges:
        (low, high), source = ranges[base], FROM_FILE
    elif base in ref.ranges:
        (low, high), source = ref.ranges[base], FROM_FMU
    elif float(np.min(y_ref)) < float(np.max(y_ref)):
        low, high, source = float(np.min(y_ref)), float(np.max(y_ref)), FROM_RUN
    else:
        low, high, source = 0.0, 1.0, NOT_NORMALISED
    span = high - low
    ref_norm = (y_ref - low) / span
    cand_norm = y if normalised_candidate else (y - low) / span
    info = {"unit": unit, "normalisation": {"source": source, "low": float(low),
                                            "high": float(high)}}
    return Compared(base, ref_norm, cand_norm, np.abs(y_ref) / span, info)


def check_comparable(outputs=None, ranges=None):
    """A ``before_run`` check for :func:`eme_cosim.cosim.sidebyside.run_side_by_side`: every
    candidate shares an output with the reference (the asked-for *outputs*, if given) in a
    convertible unit, so a mismatch is refused before the first step.

    Parameters
    ----------
    outputs : sequence of str, optional
        As for :func:`compare`.
    ranges : mapping, optional
        As for :func:`compare`.

    Returns
    -------
    callable
        ``check(reference, candidates)``, raising :class:`InputDataError`.
    """
    def check(reference, candidates):
        for cand in candidates:
            compared_outputs(reference, cand, outputs, ranges)
    return check


def band_check(time_s, compared, band):
    """The band around the reference and the candidate samples outside it.

    Parameters
    ----------
    time_s : array_like
        The communication grid [s] (uniform).
    compared : Compared
        One output of one candidate.
    band : Band
        The band settings.

    Returns
    -------
    tuple
        ``(verdict, lower, upper, outside)``: ``verdict`` is ``{"abs", "rel", "shift_s",
        "samples", "samples_outside", "passed", "first_outside_s", "max_excess"}`` (the
        largest distance of a sample beyond the band, normalised), ``lower``/``upper`` the
        band's arrays and ``outside`` the boolean mask.
    """
    from scipy.ndimage import maximum_filter1d, minimum_filter1d

    time_s = np.asarray(time_s, dtype=float)
    tol = band.abs + band.rel * compared.reference_abs
    lower, upper = compared.reference - tol, compared.reference + tol
    step = float(time_s[1] - time_s[0]) if time_s.size > 1 else 0.0
    half = int(math.floor(band.shift_s / step + 1e-9)) if step > 0 else 0
    if half > 0:
        size = min(2 * half + 1, 2 * time_s.size + 1)
        lower = minimum_filter1d(lower, size=size, mode="nearest")
        upper = maximum_filter1d(upper, size=size, mode="nearest")
    y = compared.candidate
    excess = np.maximum(lower - y, y - upper)
    outside = excess > 0
    n_out = int(np.count_nonzero(outside))
    verdict = {**band.as_dict(), "samples": int(y.size), "samples_outside": n_out,
               "passed": n_out == 0,
               "first_outside_s": float(time_s[np.argmax(outside)]) if n_out else None,
               "max_excess": float(np.max(excess)) if n_out else 0.0}
    return verdict, lower, upper, outside


def compare(result, outputs=None, ranges=None, band=None):
    """Per-candidate, per-output metrics and band verdicts (the ``metrics.json`` content).

    Parameters
    ----------
    result : SideBySide
        The run.
    outputs : sequence of str, optional
        Outputs to compare (default: every shared output).
    ranges : mapping, optional
        Normalisation ranges ``{output: (low, high)}`` in the reference's units.
    band : Band, optional
        The tolerance band (default :class:`Band()`).

    Returns
    -------
    dict
        ``{"reference": {...}, "candidates": {NAME: {"fmu", "wall_s", "realtime_factor",
        "outputs": {OUTPUT: {"sse", "rmse", "r2", "max_abs", "fit_percent",
        "plateau_errors", "band": {...}, "unit": {...}, "normalisation": {...}}}}},
        "settings": {...}}``.
    """
    from ..eme.metrics import compare_responses

    band = band or Band()
    ref = result.reference
    metrics = {"reference": _timing(ref), "candidates": {},
               "settings": {"step_s": result.step_s, "start_s": float(result.time_s[0]),
                            "stop_s": float(result.time_s[-1]),
                            "samples": int(len(result.time_s)),
                            "inputs": list(result.inputs),
                            "input_units": dict(result.input_units),
                            "units": "normalised (per output: see normalisation)",
                            "band": band.as_dict()}}
    input_names = list(result.inputs)
    for cand in result.candidates:
        pairs = compared_outputs(ref, cand, outputs, ranges)
        names = [p.name for p in pairs]
        reference = Table(time=result.time_s, **result.inputs,
                          **{p.name: p.reference for p in pairs})
        candidate = Table(time=result.time_s, **{p.name: p.candidate for p in pairs})
        entry = _timing(cand)
        entry["outputs"] = compare_responses(reference, candidate, names, inputs=input_names)
        for p in pairs:
            entry["outputs"][p.name]["band"] = band_check(result.time_s, p, band)[0]
            entry["outputs"][p.name].update(p.info)
        if cand.variables:
            entry["name_map"] = {v: c for c, v in cand.variables.items()}
        if cand.unset_inputs:
            entry["unset_inputs"] = list(cand.unset_inputs)
        metrics["candidates"][cand.name] = entry
    return metrics


def _timing(run):
    out = {"fmu": run.fmu, "wall_s": run.wall_s, "realtime_factor": run.realtime_factor}
    if run.variables:
        out["name_map"] = {v: c for c, v in run.variables.items()}
    return out
