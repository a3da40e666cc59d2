"""EME model files (JSON): layout, validation on load, writing.

Layout (``format_version`` 1)::

    {
      "format": "eme-cosim-model", "format_version": 1, "name": "...",
      "states": ["n_HC", "n_LC"], "inputs": ["W_f", "A_n"],
      "outputs": ["n_HC", "n_LC", "EPR"], "alpha": ["n_HC", "A_n"],
      "units": {"W_f": "kg/s", ...},                 # physical units of the data
      "scaling": {"W_f": [low, high], ...} | null,   # normalisation; null = data as given
      "em_order": 4,
      "em_coefficients": {"n_LC": {"k_l00": ..., ...}, "W_f": {...}, "EPR": {...}},
      "dynamic_coefficients": {"k_a21": ..., ...},
      "domain": {"n_HC": [0, 1], "A_n": [0, 1]},     # normalised alpha ranges identified on
      "steady_alpha": [[a1, a2], ...],               # normalised steady points (lin. grid)
      "fit": {...},                                  # fit report (free-form, finite or null)
      "provenance": {...}                            # data SHA-256, tool version, date, ...
    }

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
from ..data.scaling import Normalisation
from ..errors import ModelFileError
from .model import EMEModel, model_file_error

FORMAT = "eme-cosim-model"
FORMAT_VERSION = 1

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
        "em_coefficients": {v: dict(c) for v, c in model.em_coefficients.items()},
        "dynamic_coefficients": dict(model.dynamic_coefficients),
        "domain": {a: list(r) for a, r in model.domain.items()},
        "steady_alpha": model.steady_alpha.tolist(),
        "fit": _finite_or_null(model.fit),
        "provenance": _finite_or_null(model.provenance),
    }


def save_model(model, path):
    """Write *model* to *path* as JSON.

    Raises
    ------
    ModelFileError
        If a coefficient is not finite (never written).
    """
    data = model_to_dict(model)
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
    path = str(path)
    try:
        with open(path) as handle:
            data = json.load(handle)
    except json.JSONDecodeError as exc:
        raise ModelFileError(f"{path}: not valid JSON ({exc.msg} at line {exc.lineno}, "
                             f"column {exc.colno})") from None
    return model_from_dict(data, source=path)


def model_from_dict(data, source="model"):
    """Validate a parsed model file and build the :class:`EMEModel` (see :func:`load_model`)."""
    if not isinstance(data, dict):
        raise model_file_error([f"top level is {type(data).__name__}; expected an object"],
                               source)
    problems = []
    if data.get("format") != FORMAT:
        problems.append(f"format is {data.get('format')!r}; expected {FORMAT!r}")
    if data.get("format_version") != FORMAT_VERSION:
        problems.append(f"format_version is {data.get('format_version')!r}; expected "
                        f"{FORMAT_VERSION}")
    for field in _LIST_FIELDS:
        value = data.get(field)
        if not (isinstance(value, list) and all(isinstance(v, str) for v in value)):
            problems.append(f"{field} is {value!r}; expected a list of names")
    for field in _DICT_FIELDS:
        if not isinstance(data.get(field), dict):
            problems.append(f"{field} is {data.get(field)!r}; expected an object")
    order = data.get("em_order")
    if isinstance(order, bool) or not isinstance(order, int) or order < 0:
        problems.append(f"em_order is {order!r}; expected an integer >= 0")
    for field in ("fit", "provenance"):
        if field in data and not isinstance(data[field], dict):
            problems.append(f"{field} is {data[field]!r}; expected an object")
    scaling = None
    if "scaling" not in data:
        problems.append("scaling is missing; expected {name: [low, high]} or null")
    elif data["scaling"] is not None:
        try:
            scaling = Normalisation.from_dict(data["scaling"])
        except ModelFileError as exc:
            problems.append(str(exc))
    units = data.get("units")
    if isinstance(units, dict):
        bad = [k for k, v in units.items() if not isinstance(v, str)]
        if bad:
            problems.append(f"units of {', '.join(bad)} are not strings")
    if problems:
        raise model_file_error(problems, source)
    expected_units = set(data["states"]) | set(data["inputs"]) | set(data["outputs"])
    missing_units = sorted(expected_units - set(units))
    if missing_units:
        problems.append(f"units lacks {', '.join(missing_units)}")
    try:
        model = EMEModel(
            states=data["states"], inputs=data["inputs"], outputs=data["outputs"],
            alpha=data["alpha"], em_order=order, em_coefficients=data["em_coefficients"],
            dynamic_coefficients=data["dynamic_coefficients"], domain=data["domain"],
            units=units, scaling=scaling, steady_alpha=data.get("steady_alpha"),
            fit=data.get("fit"), provenance=data.get("provenance"),
            name=str(data.get("name", "eme")))
    except ModelFileError as exc:
        problems.extend(getattr(exc, "problems", [str(exc)]))
        model = None
    if problems:
        raise model_file_error(problems, source)
    return model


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
