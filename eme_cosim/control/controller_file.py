"""Controller files (JSON): layout, validation on load (every problem listed), writing.

Layout (``format_version`` 2); numbers normalised by ``scaling`` unless a unit is given::

    {
      "format": "eme-cosim-controller", "format_version": 2, "name": "...",
      "method": "lqi" | "pi", "schedule": "eme" | "fixed" | "oracle",
      "scaling": {"W_f": [low, high], "A_n": ..., "n_HC": ..., "n_LC": ..., "EPR": ...,
                  "T_t4": ...},                     # physical ranges (the EME model's)
      "units": {"W_f": "kg/s", ...},
      "setpoints": {"PLA": [0, ..., 1], "W_f": [...], "A_n": [...], "n_HC": [...],
                    "n_LC": [...], "EPR": [...]},   # the operating line, PLA increasing
      "gains": {"n_LC": [...],                      # scheduling points (measured n_LC), increasing
                "K": [[[6 numbers], [6 numbers]], ...],   # LQI gains per point (law.GAIN_STATES)
                "g_T_t4": [...], "g_n_HC": [...]},  # limit regulator gains [1/s], >= 0
      "design_models": [{"A": 2x2, "B": 2x2, "C": 2x2, "D": 2x2}, ...],  # per gain point:
                                                    # the local model the gains were designed
                                                    # on (outputs n_LC, EPR)
      "limits": {"T_t4_max": K, "n_HC_max": rpm, "W_f": [min, max] kg/s, "A_n": [min, max] m2},
      "actuators": {"W_f": {"tau_s": 0.05, "rate_per_s": kg/s per s},
                    "A_n": {"tau_s": 0.15, "rate_per_s": m2 per s}},
      "anti_windup_tau_s": 0.1, "reference_tau_s": 0.2,
      "limit_bands": {"T_t4": 0.05, "n_HC": 0.05},  # a limit regulator competes in the min
                                                    # selector only this close (normalised)
                                                    # to its limit, > 0
      "sensor_tau_s": {"n_HC": 0, "n_LC": 0, "EPR": 0, "T_t4": 0},  # first-order sensor
                                                    # lags [s], >= 0 (0: none)
      "report": {...}, "provenance": {...}          # free-form (finite numbers or null)
    }

Loading checks the layout, finiteness, monotone schedules, limits inside the model's domain
(W_f and A_n inside their scaling range, the paper's rectangle; T_t4 and n_HC maxima within
their range widened by :data:`..eme.domain.DOMAIN_MARGIN`), the set-point schedule inside the
limits, and that the gains stabilise every stored local model (with the actuator lags); it
raises one :class:`~eme_cosim.errors.ControllerFileError` listing every problem.

Version 2 added ``limit_bands`` and ``sensor_tau_s``; a version-1 file (whose limit loops
competed at any distance from their limits) is refused with the advice to design it again.
"""

import json
import math

import numpy as np

from ..data.atomic import write_json
from ..data.names import shown, text_problem
from ..data.variables import ENGINE_INPUTS
from ..eme.domain import DOMAIN_MARGIN
from ..errors import ControllerFileError
from .law import GAIN_STATES, LIMITED, MEASURED, SETPOINT_COLUMNS

FORMAT = "eme-cosim-controller"
FORMAT_VERSION = 2
METHODS = ("lqi", "pi")
SCHEDULES = ("eme", "fixed", "oracle")
SCALED = ("W_f", "A_n", "n_HC", "n_LC", "EPR", "T_t4")
#: Largest real part [1/s] a local closed-loop eigenvalue may have (strictly stable).
STABILITY_BOUND = 0.0


def augmented(A, B, C, D, tau_s):
    """The LQI design plant: plant states, actuator lags and the two tracking integrators.

    Parameters
    ----------
    A, B : array_like
        2 x 2 local plant matrices (states n_HC, n_LC; inputs W_f, A_n), normalised.
    C, D : array_like
        2 x 2 rows of the tracked outputs (n_LC, EPR).
    tau_s : sequence of float
        Actuator time constants (W_f, A_n) [s].

    Returns
    -------
    tuple of numpy.ndarray
        ``(Aa, Ba)``, 6 x 6 and 6 x 2, state order :data:`.law.GAIN_STATES`, input the two
        actuator commands; ``z' = r - y`` (the integrators' rows are ``-C``, ``-D``).
    """
    A, B, C, D = (np.asarray(m, dtype=float) for m in (A, B, C, D))
    lag = np.diag([1.0 / float(t) for t in tau_s])
    Aa = np.zeros((6, 6))
    Aa[0:2, 0:2] = A
    Aa[0:2, 2:4] = B
    Aa[2:4, 2:4] = -lag
    Aa[4:6, 0:2] = -C
    Aa[4:6, 2:4] = -D
    Ba = np.zeros((6, 2))
    Ba[2:4, :] = lag
    return Aa, Ba


def closed_loop_eigenvalues(model, K, tau_s):
    """Eigenvalues of the local closed loop ``Aa - Ba K``.

    Parameters
    ----------
    model : mapping
        ``{"A", "B", "C", "D"}`` (a ``design_models`` entry).
    K : array_like
        2 x 6 gains.
    tau_s : sequence of float
        Actuator time constants (W_f, A_n) [s].
    """
    Aa, Ba = augmented(model["A"], model["B"], model["C"], model["D"], tau_s)
    return np.linalg.eigvals(Aa - Ba @ np.asarray(K, dtype=float))


class Controller:
    """A validated controller file's content (attributes = the fields of the layout).

    Parameters
    ----------
    data : dict
        The parsed controller file (validated here; every problem is listed in one error).
    source : str, optional
        Name of the file, used in the error messages.
    """

    def __init__(self, data, source="controller"):
        problems = _problems(data)
        if problems:
            raise ControllerFileError([f"{source}: {p}" for p in problems])
        self.name = data["name"]
        self.method = data["method"]
        self.schedule = data["schedule"]
        self.scaling = {k: [float(x) for x in v] for k, v in data["scaling"].items()}
        self.units = dict(data.get("units", {}))
        self.setpoints = {k: [float(x) for x in v] for k, v in data["setpoints"].items()}
        self.gains = data["gains"]
        self.design_models = data["design_models"]
        self.limits = data["limits"]
        self.actuators = data["actuators"]
        self.anti_windup_tau_s = float(data["anti_windup_tau_s"])
        self.reference_tau_s = float(data["reference_tau_s"])
        self.limit_bands = {n: float(data["limit_bands"][n]) for n in LIMITED}
        self.sensor_tau_s = {n: float(data["sensor_tau_s"][n]) for n in MEASURED}
        self.report = data.get("report", {})
        self.provenance = data.get("provenance", {})

    def to_dict(self):
        """JSON-ready dict (the layout of the module docstring)."""
        return {"format": FORMAT, "format_version": FORMAT_VERSION, "name": self.name,
                "method": self.method, "schedule": self.schedule, "scaling": self.scaling,
                "units": self.units, "setpoints": self.setpoints, "gains": self.gains,
                "design_models": self.design_models, "limits": self.limits,
                "actuators": self.actuators, "anti_windup_tau_s": self.anti_windup_tau_s,
                "reference_tau_s": self.reference_tau_s, "limit_bands": self.limit_bands,
                "sensor_tau_s": self.sensor_tau_s,
                "report": self.report, "provenance": self.provenance}

    def norm(self, name, value):
        """*value* of *name* normalised by the controller's scaling.

        Parameters
        ----------
        name : str
        value : float
        """
        low, high = self.scaling[name]
        return (float(value) - low) / (high - low)

    def phys(self, name, value_n):
        """Normalised *value_n* of *name* in physical units.

        Parameters
        ----------
        name : str
        value_n : float
        """
        low, high = self.scaling[name]
        return low + float(value_n) * (high - low)

    def save(self, path):
        """Write the controller file atomically (non-finite numbers refused).

        Parameters
        ----------
        path : str or path-like
        """
        write_json(path, self.to_dict())

    @classmethod
    def load(cls, path):
        """Read and validate a controller file.

        Parameters
        ----------
        path : str or path-like

        Raises
        ------
        ControllerFileError
            Listing every problem (unreadable file, not JSON, each bad field).
        """
        try:
            with open(path, encoding="utf-8") as handle:
                text = handle.read()
        except (OSError, UnicodeDecodeError) as exc:
            raise ControllerFileError([f"controller file {path}: cannot read: {exc}"]) from None
        try:
            data = json.loads(text, parse_constant=_refuse_constant)
        except ValueError as exc:
            raise ControllerFileError([f"controller file {path}: not JSON: {exc}"]) from None
        return cls(data, source=f"controller file {path}")


def _refuse_constant(name):
    raise ValueError(f"{name} is not a standard JSON number")


def _finite(x):
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _vector(value, field, problems, length=None):
    if not isinstance(value, list) or not all(_finite(x) for x in value):
        problems.append(f"{field} is {shown(value)}; expected a list of finite numbers")
        return None
    if length is not None and len(value) != length:
        problems.append(f"{field} has {len(value)} numbers; expected {length}")
        return None
    return [float(x) for x in value]


def _matrix(value, field, problems, rows, cols):
    if (not isinstance(value, list) or len(value) != rows
            or not all(isinstance(r, list) and len(r) == cols and all(_finite(x) for x in r)
                       for r in value)):
        problems.append(f"{field} is {shown(value)}; expected {rows} x {cols} finite numbers")
        return None
    return np.array(value, dtype=float)


def _increasing(values, field, problems):
    if values is not None and (len(values) < 2
                               or any(b <= a for a, b in zip(values, values[1:]))):
        problems.append(f"{field} is {shown(values)}; expected at least 2 strictly increasing "
                        f"numbers")
        return False
    return values is not None


def _problems(data):
    """Every problem of a controller dict (empty when valid)."""
    if not isinstance(data, dict):
        return [f"the file holds {shown(data)}; expected a JSON object"]
    problems = []
    if data.get("format") == FORMAT and data.get("format_version") == 1:
        return [f"format_version is 1 (limit loops without bands, no sensor lags); expected "
                f"{FORMAT_VERSION}: design it again (eme-cosim control design)"]
    required = ("format", "format_version", "name", "method", "schedule", "scaling",
                "setpoints", "gains", "design_models", "limits", "actuators",
                "anti_windup_tau_s", "reference_tau_s", "limit_bands", "sensor_tau_s")
    missing = [k for k in required if k not in data]
    if missing:
        return [f"missing field(s) {', '.join(missing)}"]
    if data["format"] != FORMAT:
        problems.append(f"format is {shown(data['format'])}; expected {FORMAT!r}")
    if data["format_version"] != FORMAT_VERSION:
        problems.append(f"format_version is {shown(data['format_version'])}; expected "
                        f"{FORMAT_VERSION}")
    if not isinstance(data["name"], str) or text_problem(data["name"], "name"):
        problems.append(text_problem(data["name"], "name") if isinstance(data["name"], str)
                        else f"name is {shown(data['name'])}; expected text")
    for field, allowed in (("method", METHODS), ("schedule", SCHEDULES)):
        if data[field] not in allowed:
            problems.append(f"{field} is {shown(data[field])}; expected one of "
                            f"{', '.join(allowed)}")
    scaling = {}
    sc = data["scaling"]
    if not isinstance(sc, dict):
        problems.append(f"scaling is {shown(sc)}; expected an object")
        sc = {}
    for name in SCALED:
        if name not in sc:
            problems.append(f"scaling.{name} is missing; expected [low, high]")
            continue
        v = _vector(sc[name], f"scaling.{name}", problems, 2)
        if v is not None and not v[0] < v[1]:
            problems.append(f"scaling.{name} is {shown(sc[name])}; expected low < high")
        elif v is not None:
            scaling[name] = v
    _setpoint_problems(data["setpoints"], problems)
    n_points = _gain_problems(data["gains"], problems)
    tau = _actuator_problems(data["actuators"], problems)
    for key in ("anti_windup_tau_s", "reference_tau_s"):
        if not _finite(data[key]) or data[key] <= 0:
            problems.append(f"{key} is {shown(data[key])}; expected a positive number of "
                            f"seconds")
    _limit_problems(data["limits"], scaling, data["setpoints"], problems)
    _named_numbers(data["limit_bands"], "limit_bands", LIMITED, problems, "a positive "
                   "number (normalised)", lambda x: x > 0)
    _named_numbers(data["sensor_tau_s"], "sensor_tau_s", MEASURED, problems, "a number of "
                   "seconds >= 0 (0: no lag)", lambda x: x >= 0)
    models = data["design_models"]
    if not isinstance(models, list) or (n_points is not None and len(models) != n_points):
        problems.append(f"design_models has {len(models) if isinstance(models, list) else shown(models)} "
                        f"entries; expected one per gain point ({n_points})")
    elif n_points is not None and tau is not None:
        for k, (model, K) in enumerate(zip(models, data["gains"]["K"])):
            mats = {}
            for key in "ABCD":
                mats[key] = _matrix(model.get(key) if isinstance(model, dict) else None,
                                    f"design_models[{k}].{key}", problems, 2, 2)
            if any(m is None for m in mats.values()):
                continue
            eig = closed_loop_eigenvalues(mats, K, tau)
            worst = eig[np.argmax(eig.real)]
            if not np.all(np.isfinite(eig)) or worst.real >= STABILITY_BOUND:
                problems.append(f"gains.K[{k}] (n_LC = {data['gains']['n_LC'][k]:.4g}) "
                                f"destabilise their local model: closed-loop eigenvalue "
                                f"{complex(worst):.4g}; expected every real part < 0")
    return problems


def _named_numbers(value, field, names, problems, expected, ok):
    """Check an object ``{name: number}`` with exactly *names*, each passing *ok*."""
    if not isinstance(value, dict):
        problems.append(f"{field} is {shown(value)}; expected an object with "
                        f"{', '.join(names)}")
        return
    extra = sorted(set(value) - set(names), key=str)
    if extra:
        problems.append(f"{field} has unknown name(s) {', '.join(map(str, extra))}; expected "
                        f"{', '.join(names)}")
    for name in names:
        x = value.get(name)
        if not _finite(x) or not ok(x):
            problems.append(f"{field}.{name} is {shown(x)}; expected {expected}")


def _setpoint_problems(sp, problems):
    if not isinstance(sp, dict):
        problems.append(f"setpoints is {shown(sp)}; expected an object")
        return
    pla = _vector(sp.get("PLA"), "setpoints.PLA", problems)
    if _increasing(pla, "setpoints.PLA", problems) and (pla[0] != 0.0 or pla[-1] != 1.0):
        problems.append(f"setpoints.PLA runs {pla[0]!r} .. {pla[-1]!r}; expected 0 .. 1")
    for name in SETPOINT_COLUMNS:
        _vector(sp.get(name), f"setpoints.{name}", problems,
                len(pla) if pla is not None else None)


def _gain_problems(gains, problems):
    if not isinstance(gains, dict):
        problems.append(f"gains is {shown(gains)}; expected an object")
        return None
    sigma = _vector(gains.get("n_LC"), "gains.n_LC", problems)
    if not _increasing(sigma, "gains.n_LC", problems):
        return None
    n = len(sigma)
    K = gains.get("K")
    if not isinstance(K, list) or len(K) != n:
        problems.append(f"gains.K is {shown(K)}; expected {n} gain matrices (one per point)")
        n = None
    else:
        for k, mat in enumerate(K):
            if _matrix(mat, f"gains.K[{k}]", problems, 2, len(GAIN_STATES)) is None:
                n = None
    for name in ("g_T_t4", "g_n_HC"):
        v = _vector(gains.get(name), f"gains.{name}", problems, len(sigma))
        if v is not None and any(x < 0 for x in v):
            problems.append(f"gains.{name} is {shown(v)}; expected numbers >= 0 [1/s]")
    return n


def _actuator_problems(act, problems):
    if not isinstance(act, dict):
        problems.append(f"actuators is {shown(act)}; expected an object")
        return None
    tau = []
    for name in ENGINE_INPUTS:
        entry = act.get(name)
        if not isinstance(entry, dict):
            problems.append(f"actuators.{name} is {shown(entry)}; expected "
                            f"{{\"tau_s\": ..., \"rate_per_s\": ...}}")
            tau = None
            continue
        for key in ("tau_s", "rate_per_s"):
            if not _finite(entry.get(key)) or entry.get(key) <= 0:
                problems.append(f"actuators.{name}.{key} is {shown(entry.get(key))}; expected "
                                f"a positive number")
                if key == "tau_s":
                    tau = None
        if tau is not None:
            tau.append(float(entry["tau_s"]))
    return tau


def _limit_problems(lim, scaling, sp, problems):
    if not isinstance(lim, dict):
        problems.append(f"limits is {shown(lim)}; expected an object")
        return
    for name, key in (("T_t4", "T_t4_max"), ("n_HC", "n_HC_max")):
        value = lim.get(key)
        if not _finite(value):
            problems.append(f"limits.{key} is {shown(value)}; expected a finite number")
        elif name in scaling:
            low, high = scaling[name]
            pad = DOMAIN_MARGIN * (high - low)
            if not low - pad <= value <= high + pad:
                problems.append(f"limits.{key} is {value!r}; expected inside the model's "
                                f"{name} range widened by {DOMAIN_MARGIN:g} of it, "
                                f"{low - pad:.6g} .. {high + pad:.6g}")
    for name in ENGINE_INPUTS:
        v = _vector(lim.get(name), f"limits.{name}", problems, 2)
        if v is None or name not in scaling:
            continue
        low, high = scaling[name]
        if not (low <= v[0] < v[1] <= high):
            problems.append(f"limits.{name} is {shown(lim.get(name))}; expected min < max "
                            f"inside the model's domain {low!r} .. {high!r}")
            continue
        column = sp.get(name) if isinstance(sp, dict) else None
        if isinstance(column, list) and all(_finite(x) for x in column):
            lo_n, hi_n = ((x - low) / (high - low) for x in v)
            bad = [x for x in column if not lo_n <= x <= hi_n]
            if bad:
                problems.append(f"setpoints.{name} has {bad[0]!r} (normalised), outside "
                                f"limits.{name} ({lo_n:.6g} .. {hi_n:.6g} normalised)")
