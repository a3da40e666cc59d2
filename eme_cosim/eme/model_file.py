"""EME model files (JSON): layout, validation on load, writing.

Layout (``format_version`` 2)::

    {
      "format": "eme-cosim-model", "format_version": 2, "name": "...",
      "states": ["n_HC", "n_LC"], "inputs": ["W_f", "A_n"],
      "outputs": ["n_HC", "n_LC", "EPR"], "alpha": ["n_HC", "A_n"],
      "units": {"W_f": "kg/s", ...},                 # physical units of the data
      "scaling": {"W_f": [low, high], ...} | null,   # normalisation; null = data as given
      "em_order": 4,
      "dynamic_degree": 1,                           # total degree of G, H entries (1..3)
      "em_coefficients": {"n_LC": {"k_l00": ..., ...}, "W_f": {...}, "EPR": {...}},
      "dynamic_coefficients": {"k_a21": ..., ...},
      "domain": {"n_HC": [0, 1], "A_n": [0, 1]},     # normalised alpha ranges identified on
      "steady_alpha": [[a1, a2], ...],               # normalised steady points (lin. grid)
      "fit": {...},                                  # fit report (free-form, finite or null)
      "provenance": {...}                            # data SHA-256, tool version, date, ...
    }

Version 3 (written only for a model in corrected variables, so that older readers refuse it
instead of running it as physical) adds ``"correction"``: ``{"rule": "similarity",
"reference": {"T_K": 288.15, "p_Pa": 101325.0}, "exponents": {name: [a, b], ...},
"time": [0.5, -1]}``, the conversion of :mod:`.corrected` (``x_c = x / (theta^a delta^b)``),
validated on load. Version 1 files (written before ``dynamic_degree`` existed, always the paper's affine form) are
read as ``dynamic_degree`` 1 and must not carry the field; version 2 files must carry it.

Loading collects every problem (missing or mistyped field, wrong coefficient set, non-finite
value, inconsistent roles) and raises one :class:`ModelFileError` naming the fields; its
``problems`` attribute holds the list. Writing refuses a model with a non-finite coefficient
(the model cannot even be constructed with one) and writes non-finite report numbers as
``null``.

Runtime module: standard library, numpy, ``..errors`` and ``..data`` only.
"""

import json
import math

from ..data.atomic import write_text
from ..data.names import (MAX_DERIVED_NAME_LENGTH, MAX_NAME_LENGTH, name_problem, shown,
                          text_problem, unit_problem)
from ..data.scaling import Normalisation
from ..errors import ModelFileError
from .corrected import Correction
from .model import DOMAIN_MARGIN, EMEModel, model_file_error
from .polynomial import MAX_DYNAMIC_DEGREE
from .structure import (MAX_EM_ORDER, MAX_EM_TERMS, MAX_ROLE_NAMES,  # noqa: F401 (re-exported)
                        Structure, size_problems)

FORMAT = "eme-cosim-model"
FORMAT_VERSION = 2
#: Version of a model file in corrected variables (the ``correction`` field).
CORRECTED_FORMAT_VERSION = 3
#: Versions :func:`model_from_dict` reads (1: affine dynamics only, no ``dynamic_degree``;
#: 3: version 2 plus ``correction``).
READABLE_VERSIONS = (1, 2, 3)



#: Largest model file read [bytes]; a paper model is ~10 kB, order 10 with 32 outputs < 2 MB.
MAX_FILE_BYTES = 16 * 2 ** 20

_LIST_FIELDS = ("states", "inputs", "outputs", "alpha")
_DICT_FIELDS = ("units", "em_coefficients", "dynamic_coefficients", "domain")


def model_to_dict(model):
    """JSON-ready dict of *model* (see the module docstring)."""
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "name": model.name,
        "states": list(model.states),
        "inputs": list(model.inputs),
        "outputs": list(model.outputs),
        "alpha": list(model.alpha),
        "units": dict(model.units),
        "scaling": None if model.scaling is None else model.scaling.to_dict(),
        "em_order": model.em_order,
        "dynamic_degree": model.dynamic_degree,
        "em_coefficients": {v: dict(c) for v, c in model.em_coefficients.items()},
        "dynamic_coefficients": dict(model.dynamic_coefficients),
        "domain": {a: list(r) for a, r in model.domain.items()},
        "steady_alpha": model.steady_alpha.tolist(),
        "fit": _finite_or_null(model.fit),
        "provenance": _finite_or_null(model.provenance),
    } | ({} if model.correction is None else
         {"format_version": CORRECTED_FORMAT_VERSION, "correction": model.correction.to_dict()})


def save_model(model, path):
    """Write *model* to *path* as JSON.

    Parameters
    ----------
    model : EMEModel
        The model to write.
    path : path-like
        The JSON file (written atomically).

    Raises
    ------
    ModelFileError
        If a coefficient is not finite (never written).
    """
    data = model_to_dict(model)
    named = _name_problems(data)
    if named:  # a model file that load_model would refuse is never written
        raise model_file_error(named, f"{path}: refusing to write")
    bad = [f"{v}.{k}" for v, c in data["em_coefficients"].items() for k, x in c.items()
           if not math.isfinite(x)]
    bad += [k for k, x in data["dynamic_coefficients"].items() if not math.isfinite(x)]
    if bad:
        raise ModelFileError(f"{path}: refusing to write non-finite coefficient(s) "
                             f"{', '.join(bad)}")
    # atomic (temp file + rename): a failure or a concurrent writer never leaves a partial file
    write_text(path, json.dumps(data, indent=1, allow_nan=False) + "\n")


def load_model(path):
    """Read and validate a model file.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    EMEModel

    Raises
    ------
    ModelFileError
        If the file is not JSON or any field is missing, mistyped or inconsistent; the
        message (and ``problems``) names every bad field.
    """
    return model_from_dict(read_json_document(path), source=str(path))


def read_json_document(path, max_bytes=MAX_FILE_BYTES, what="an eme-cosim model file"):
    """The parsed JSON of a model (or family) file, refusing what is not a JSON document.

    Parameters
    ----------
    path : str or path-like
    max_bytes : int
        Largest file read.
    what : str
        What the file should be, for messages.

    Raises
    ------
    ModelFileError
        Too large, not UTF-8, not JSON (naming line and column).
    """
    path = str(path)
    with open(path, "rb") as handle:
        raw = handle.read(max_bytes + 1)
    if len(raw) > max_bytes:
        raise ModelFileError(f"{path}: larger than {max_bytes} bytes; expected {what} (JSON)")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ModelFileError(f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset "
                             f"{exc.start}); expected {what} (JSON)") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ModelFileError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno}, "
                             f"column {exc.colno})") from None
    except (ValueError, RecursionError) as exc:   # 5000-digit integers, nesting 1e5 deep
        raise ModelFileError(f"{path}: not a usable JSON document "
                             f"({shown(str(exc), 80)})") from None
    return data


def model_from_dict(data, source="model"):
    """Validate a parsed model file and build the :class:`EMEModel` (see :func:`load_model`).

    Parameters
    ----------
    data : dict
        The parsed JSON of a model file.
    source : str, optional
        Name of the file, used in the error messages.
    """
    if not isinstance(data, dict):
        raise model_file_error([f"top level is {type(data).__name__}; expected an object"],
                               source)
    problems = []
    if data.get("format") != FORMAT:
        problems.append(f"format is {shown(data.get('format'))}; expected {FORMAT!r}")
    version = data.get("format_version")
    if isinstance(version, bool) or version not in READABLE_VERSIONS:
        problems.append(f"format_version is {shown(version)}; expected one of "
                        f"{', '.join(map(str, READABLE_VERSIONS))}")
        version = None
    degree = 1
    if version == 1 and "dynamic_degree" in data:
        problems.append("dynamic_degree is given in a format_version 1 file; expected it "
                        "only from format_version 2 (version 1 is affine)")
    elif version in (2, 3):
        degree = data.get("dynamic_degree")
        if (isinstance(degree, bool) or not isinstance(degree, int)
                or not 1 <= degree <= MAX_DYNAMIC_DEGREE):
            problems.append(f"dynamic_degree is {shown(degree)}; expected an integer "
                            f"1..{MAX_DYNAMIC_DEGREE}")
            degree = 1
    if version in (1, 2) and "correction" in data:
        problems.append(f"correction is given in a format_version {version} file; expected it only "
                        "from format_version 3 (models in corrected variables)")
    elif version == 3 and "correction" not in data:
        problems.append("correction is missing; expected it in a format_version 3 file")
    lists_ok = True
    for field in _LIST_FIELDS:
        value = data.get(field)
        if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
            problems.append(f"{field} is {shown(value)}; expected a list of names")
            lists_ok = False
    for field in _DICT_FIELDS:
        if not isinstance(data.get(field), dict):
            problems.append(f"{field} is {shown(data.get(field))}; expected an object")
    order = data.get("em_order")
    if isinstance(order, bool) or not isinstance(order, int) or order < 0:
        problems.append(f"em_order is {shown(order)}; expected an integer >= 0")
    elif lists_ok:
        problems.extend(size_problems(len(data["states"]), len(data["inputs"]),
                                      len(data["outputs"]), order))
    if lists_ok and not problems:
        # the name grammar first: nothing below prints or uses a name before it is checked
        problems.extend(Structure(data["states"], data["inputs"], data["outputs"],
                                  data["alpha"]).problems())
    for field in ("fit", "provenance"):
        if field in data and not isinstance(data[field], dict):
            problems.append(f"{field} is {shown(data[field])}; expected an object")
    problems.extend(_name_problems(data))
    scaling = None
    if "scaling" not in data:
        problems.append("scaling is missing; expected {name: [low, high]} or null")
    elif problems:
        pass  # bad names (or other fields): the ranges are not read, to keep messages clean
    elif data["scaling"] is not None:
        try:
            scaling = Normalisation.from_dict(data["scaling"])
        except ModelFileError as exc:
            problems.append(str(exc))
    units = data.get("units")
    if isinstance(units, dict):
        bad = [shown(k) for k, v in units.items() if not isinstance(v, str)]
        if bad:
            problems.append(f"units of {', '.join(bad[:10])} are not strings")
    problems.extend(_steady_alpha_problems(data))
    if isinstance(data.get("domain"), dict):
        for name, pair in data["domain"].items():
            if (isinstance(pair, list) and len(pair) == 2
                    and all(isinstance(v, float) and math.isfinite(v) for v in pair)
                    and not math.isfinite(pair[1] - pair[0])):
                label = name if name_problem(name) is None else shown(name)
                problems.append(f"domain.{label} is {pair!r}; expected a finite span")
    correction = None
    if version == 3 and "correction" in data and lists_ok:
        variables = list(dict.fromkeys(data["states"] + data["inputs"] + data["outputs"]))
        correction, bad = Correction.from_dict(data["correction"], variables)
        problems.extend(bad)
    if problems:
        raise file_error(problems, source)
    expected_units = set(data["states"]) | set(data["inputs"]) | set(data["outputs"])
    missing_units = sorted(expected_units - set(units))
    if missing_units:
        problems.append(f"units lacks {', '.join(missing_units)}")
    extra_units = sorted(set(units) - expected_units)
    if extra_units:
        problems.append(f"units has {', '.join(extra_units)}, which are not variables of the "
                        f"model")
    if scaling is not None:
        extra_ranges = sorted(set(scaling.ranges) - expected_units)
        if extra_ranges:
            problems.append(f"scaling has {', '.join(extra_ranges)}, which are not variables "
                            f"of the model")
    try:
        model = EMEModel(
            states=data["states"], inputs=data["inputs"], outputs=data["outputs"],
            alpha=data["alpha"], em_order=order, em_coefficients=data["em_coefficients"],
            dynamic_coefficients=data["dynamic_coefficients"], domain=data["domain"],
            units=units, scaling=scaling, steady_alpha=data.get("steady_alpha"),
            fit=data.get("fit"), provenance=data.get("provenance"),
            name=data.get("name", "eme"), dynamic_degree=degree, correction=correction)
    except ModelFileError as exc:
        problems.extend(getattr(exc, "problems", [str(exc)]))
        model = None
    if problems:
        raise file_error(problems, source)
    return model


def _name_problems(data):
    """Every field of a parsed model file that holds names or text, checked.

    Names (roles, and the keys of ``units``, ``scaling``, ``domain``, ``em_coefficients``
    and its tables, ``dynamic_coefficients``) must be variable names
    (:mod:`eme_cosim.data.names`): they become C identifiers, comments and strings of the
    native FMU, FMU variable names and CSV columns. The roles are checked by
    :meth:`Structure.problems`; the keys here, before any message prints them. ``units``
    values are unit strings, ``name`` is printable text.

    Parameters
    ----------
    data : dict
        The parsed model file (fields of the wrong type are reported elsewhere).

    Returns
    -------
    list of str
        One message per problem (empty when every name is valid).
    """
    problems = []
    name = data.get("name", "eme")
    if (problem := text_problem(name, "name")) is not None:
        problems.append(problem)
    elif not name.strip():
        problems.append(f"name is {shown(name)}; expected a non-empty model name")

    # a bad role name is reported once, as the role (Structure.problems), not as every key
    roles = {v for f in _LIST_FIELDS if isinstance(data.get(f), list) for v in data[f]
             if isinstance(v, str)}

    def keys(field, table, limit=MAX_NAME_LENGTH):
        if isinstance(table, dict):
            problems.extend(p for i, key in enumerate(table) if key not in roles
                            and (p := name_problem(key, f"{field} key {i}", limit)) is not None)

    for field in ("units", "scaling", "domain", "em_coefficients"):
        keys(field, data.get(field))
    # coefficient names are built from variable names (k_<variable>_<exponents>, k_a21)
    keys("dynamic_coefficients", data.get("dynamic_coefficients"), MAX_DERIVED_NAME_LENGTH)
    em = data.get("em_coefficients")
    if isinstance(em, dict):
        for variable, table in em.items():
            if name_problem(variable) is None:
                keys(f"em_coefficients.{variable}", table, MAX_DERIVED_NAME_LENGTH)
    units = data.get("units")
    if isinstance(units, dict):
        problems.extend(p for key, unit in units.items() if name_problem(key) is None
                        and (p := unit_problem(unit, f"units.{key}")) is not None)
    return problems


#: Longest single problem message kept [characters]; a hostile file can make a list of
#: missing or unexpected names megabytes long, and the CLI prints it on one line.
MAX_PROBLEM_CHARS = 400


def file_error(problems, source):
    """The :class:`ModelFileError` of *problems*: a bounded message, the full list in
    ``problems`` (model files and envelope family files).

    Parameters
    ----------
    problems : list of str
        Every problem found.
    source : str
        The file, prefixed to the message.
    """
    err = model_file_error(_short(problems), source)
    err.problems = list(problems)
    return err


def _short(problems):
    """Problems cut for a one-line message: each to :data:`MAX_PROBLEM_CHARS`, and no more
    once the list passes five times that."""
    kept, total = [], 0
    for k, p in enumerate(problems):
        if total > 5 * MAX_PROBLEM_CHARS:
            kept.append(f"and {len(problems) - k} more problem(s)")
            break
        if len(p) > MAX_PROBLEM_CHARS:
            p = f"{p[:MAX_PROBLEM_CHARS]}... ({len(p)} characters)"
        kept.append(p)
        total += len(p)
    return kept


def _steady_alpha_problems(data):
    """``steady_alpha`` points must lie in the domain, within the extrapolation margin.

    They are where ``linearize`` evaluates the model by default; a point like 1e308 would
    overflow every polynomial. Only checked once ``domain`` and ``alpha`` are well formed
    (otherwise their own messages say what is wrong).
    """
    points, domain, alpha = data.get("steady_alpha"), data.get("domain"), data.get("alpha")
    if not (isinstance(points, list) and isinstance(domain, dict) and isinstance(alpha, list)
            and all(isinstance(a, str) for a in alpha)):
        return []
    ranges = []
    for name in alpha:
        pair = domain.get(name)
        if not (isinstance(pair, list) and len(pair) == 2
                and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                        and math.isfinite(v) for v in pair)
                and pair[1] > pair[0] and math.isfinite(pair[1] - pair[0])):
            return []
        ranges.append((pair[0], pair[1]))
    for row, point in enumerate(points):
        if not (isinstance(point, list) and len(point) == len(ranges)
                and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in point)):
            return []                       # shape and type: the model's own check names it
        for (low, high), name, value in zip(ranges, alpha, point):
            margin = DOMAIN_MARGIN * (high - low)
            if not (low - margin <= value <= high + margin):
                return [f"steady_alpha[{row}] {name} is {shown(value)}; expected a point of "
                        f"the domain {name} in [{low!r}, {high!r}] (within the "
                        f"{DOMAIN_MARGIN:g} extrapolation margin)"]
    return []


def _finite_or_null(value):
    """Copy of a JSON-like value with non-finite floats replaced by ``None``."""
    if isinstance(value, dict):
        return {str(k): _finite_or_null(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_null(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "tolist"):          # numpy scalars/arrays from the fit report
        return _finite_or_null(value.tolist())
    return value
