"""Envelope family: corrected EME models on a grid of flight conditions, interpolated.

Why the grid is in (T_s, Ma) and not in (H, Ma): in corrected variables (:mod:`.corrected`)
the NCL engine does not depend on the ambient pressure at all (no Reynolds effects are
modelled; ``tests/engine/test_ambient.py`` shows a 4.5x pressure change at the same inlet
temperature moves the corrected outputs by < 1e-6). What remains is the ambient static
temperature ``T_s`` (gas properties, through theta) and the flight Mach number (ram: the
nozzle pressure ratio over the ambient). So a corrected model is a function of ``(T_s, Ma)``
only, and a grid in those two covers every ``(H, Ma, dT_ISA)`` of the envelope, hot and cold
days included; ``H`` and ``dT_ISA`` enter through ``T_s = T_ISA(H) + dT_ISA`` and through
theta, delta of the boundary conversion.

Interpolation: **bilinear in (T_s, Ma) of every coefficient** (manifold polynomials and the
dynamic-matrix polynomials). All members share the structure, orders, normalisation,
correction and identification domain (checked on load), and the model is linear in each
coefficient family separately, so the interpolated manifold at a scheduling point is the
bilinear blend of the members' manifolds there (its steady states lie between theirs) and
``A(alpha)``, ``B(alpha)`` are the blends of theirs: manifold and dynamics stay consistent,
and at a grid point the family is that member exactly.

File (JSON, validated on load, every problem listed)::

    {"format": "eme-cosim-family", "format_version": 1, "name": "...",
     "coordinates": ["T_s", "Ma"], "interpolation": "bilinear",
     "grid": {"T_s": [K, ...], "Ma": [...]},         # strictly increasing, >= 2 each
     "members": [model, ...],                         # corrected model dicts (format 3),
                                                      # T_s-major: members[i * len(Ma) + j]
     "provenance": {...}}

Runtime module: numpy and the standard library only (vendored into the family FMU).
"""

import copy
import json
import math

import numpy as np

from ..data.atomic import write_text
from ..data.flight import FLIGHT_COLUMNS, atmosphere_problem, isa
from ..data.names import shown
from ..errors import ModelFileError, OutOfDomainError
from . import integrate
from .corrected import flight_ratios, simulate_corrected
from .model_file import MAX_FILE_BYTES as MODEL_FILE_BYTES
from .model_file import file_error, model_from_dict, model_to_dict, read_json_document

FORMAT = "eme-cosim-family"
FORMAT_VERSION = 1
COORDINATES = ("T_s", "Ma")
#: Largest family file read [bytes] (the committed 5 x 4 family of order-6 members is ~0.5 MB).
MAX_FILE_BYTES = 64 * 2 ** 20
#: Most grid points per coordinate.
MAX_LEVELS = 32
#: Relative slack of the grid range (a condition computed on a grid line is inside).
GRID_SLACK = 1e-9
#: Members' input domains may differ by rounding only.
DOMAIN_TOLERANCE = 1e-9
#: A blended model's domain in a scheduling STATE (e.g. corrected n_HC, which spans another
#: range at each condition) is the blend of its corner members' domains widened on each side
#: by this fraction of the corner ends' weighted mean distance from the blend. Each member's
#: domain holds its own equilibria (:func:`.identify.with_model_equilibria`), but the blended
#: model's equilibria at the input rectangle's edge lie beyond the blended ends by up to
#: 0.036 of that distance (5.5e-4 of the n_HC range; 200 random conditions over the committed
#: family, measured), which reported steady states at the edge as extrapolations.
DOMAIN_BLEND_PAD = 0.1


def _signature(model):
    """Everything members must share."""
    return (model.states, model.inputs, model.outputs, model.alpha, model.em_order,
            model.dynamic_degree, None if model.scaling is None else
            json.dumps(model.scaling.to_dict(), sort_keys=True),
            json.dumps(model.correction.to_dict(), sort_keys=True), dict(model.units))


class EMEFamily:
    """Corrected EME models on a (T_s, Ma) grid, bilinearly interpolated (module docstring).

    Parameters
    ----------
    grid : mapping
        ``{"T_s": [K, ...], "Ma": [...]}``, strictly increasing, at least 2 levels each.
    members : sequence of EMEModel
        ``len(T_s) * len(Ma)`` corrected models, T_s-major.
    name : str
    provenance : dict, optional
    """

    def __init__(self, grid, members, name="family", provenance=None):
        problems = grid_problems(grid)
        if problems:
            raise _error(problems, "family")
        self.t_levels = np.array(grid["T_s"], dtype=float)
        self.ma_levels = np.array(grid["Ma"], dtype=float)
        n_t, n_m = len(self.t_levels), len(self.ma_levels)
        members = list(members)
        if len(members) != n_t * n_m:
            raise _error([f"members has {len(members)} models; expected {n_t} x {n_m} = "
                          f"{n_t * n_m} (T_s-major)"], "family")
        problems = []
        for k, m in enumerate(members):
            if m.correction is None:
                problems.append(f"members[{k}] ({m.name}) is not a corrected model; expected "
                                f"every member in corrected variables")
        if problems:
            raise _error(problems, "family")
        ref = _signature(members[0])
        for k, m in enumerate(members[1:], start=1):
            if _signature(m) != ref:
                problems.append(f"members[{k}] ({m.name}) differs from members[0] in its "
                                f"structure, orders, units, scaling or correction; expected "
                                f"members identified alike")
                continue
            for a in m.alpha:
                if a in m.inputs and not np.allclose(m.domain[a], members[0].domain[a],
                                                     rtol=0.0, atol=DOMAIN_TOLERANCE):
                    problems.append(f"members[{k}].domain.{a} is {list(m.domain[a])}; "
                                    f"expected members[0]'s {list(members[0].domain[a])} "
                                    f"(an input scheduling variable's domain is the scaled "
                                    f"input rectangle, the same at every condition)")
        if problems:
            raise _error(problems, "family")
        self.members = members
        self.name = name
        self.provenance = dict(provenance or {})
        self.template = members[0]
        shape = (n_t, n_m)
        self._P = np.array([m._P for m in members]).reshape(shape + members[0]._P.shape)
        self._Kg = np.array([m._Kg for m in members]).reshape(shape + members[0]._Kg.shape)
        self._Kh = np.array([m._Kh for m in members]).reshape(shape + members[0]._Kh.shape)
        # (n_t, n_m, m, 2): each member's identified domain; a state scheduling variable's
        # (e.g. corrected n_HC) differs from condition to condition and is blended too
        self._domain = np.array([[m.domain[a] for a in m.alpha] for m in members],
                                dtype=float).reshape(shape + (len(self.template.alpha), 2))
        self._cache = (None, None)

    # ------------------------------------------------------------------ properties
    @property
    def inputs(self):
        """Model inputs (the flight columns come on top)."""
        return self.template.inputs

    @property
    def outputs(self):
        """Model outputs."""
        return self.template.outputs

    @property
    def units(self):
        """Physical units of the variables."""
        return self.template.units

    def t_s_range(self):
        """Lowest and highest static temperature of the grid [K]."""
        return float(self.t_levels[0]), float(self.t_levels[-1])

    def ma_range(self):
        """Lowest and highest Mach number of the grid."""
        return float(self.ma_levels[0]), float(self.ma_levels[-1])

    # ------------------------------------------------------------------ interpolation
    def condition_problem(self, h_m, mach, dt_isa_k):
        """Why the family cannot run at a flight condition, or None (the atmosphere model,
        then the grid's T_s and Ma ranges).

        Parameters
        ----------
        h_m, mach, dt_isa_k : float
            Flight condition (H [m], Ma, dT_ISA [K]).
        """
        problem = atmosphere_problem(h_m, mach, dt_isa_k)
        if problem is not None:
            return problem
        t_s = isa(h_m, dt_isa_k)[0]
        lo, hi = self.t_s_range()
        slack = GRID_SLACK * (hi - lo)
        if not lo - slack <= t_s <= hi + slack:
            return (f"flight condition H={h_m!r} m, dT_ISA={dt_isa_k!r} K has a static "
                    f"temperature of {t_s:.6g} K; expected {lo:.6g}..{hi:.6g} K (the grid of "
                    f"envelope family {self.name})")
        lo, hi = self.ma_range()
        if not lo - GRID_SLACK <= mach <= hi + GRID_SLACK:
            return (f"flight condition Ma is {mach!r}; expected {lo:.6g}..{hi:.6g} (the grid "
                    f"of envelope family {self.name})")
        return None

    def weights(self, t_s, mach):
        """``(i, j, w)``: the cell's lower grid indices and the 2 x 2 bilinear weights.

        Parameters
        ----------
        t_s : float
            Static temperature [K], inside the grid.
        mach : float
            Flight Mach number, inside the grid.
        """
        def locate(levels, v):
            i = int(np.clip(np.searchsorted(levels, v, side="right") - 1, 0, len(levels) - 2))
            f = (v - levels[i]) / (levels[i + 1] - levels[i])
            return i, min(max(f, 0.0), 1.0)

        i, ft = locate(self.t_levels, t_s)
        j, fm = locate(self.ma_levels, mach)
        w = np.array([[(1 - ft) * (1 - fm), (1 - ft) * fm], [ft * (1 - fm), ft * fm]])
        return i, j, w

    def model_at(self, h_m, mach, dt_isa_k=0.0):
        """The interpolated corrected model at a flight condition (cached for the last one).

        Parameters
        ----------
        h_m : float
            Altitude [m].
        mach : float
            Flight Mach number.
        dt_isa_k : float
            ISA offset [K].

        Returns
        -------
        EMEModel
            Shares the members' structure; its coefficient arrays are the blend (the named
            coefficient dicts are those of the blend too).

        Raises
        ------
        OutOfDomainError
            Outside the atmosphere model or the grid.
        """
        key = (float(h_m), float(mach), float(dt_isa_k))
        if self._cache[0] == key:
            return self._cache[1]
        problem = self.condition_problem(*key)
        if problem is not None:
            raise OutOfDomainError(problem)
        m = self._blend(isa(key[0], key[2])[0], key[1])
        m.name = f"{self.name} at H={key[0]:g} m, Ma={key[1]:g}, dT_ISA={key[2]:g} K"
        self._cache = (key, m)
        return m

    def _blend(self, t_s, mach):
        """The bilinear blend of the members at (*t_s*, *mach*), inside the grid: every
        coefficient array, and the domain (an end the four corner members share is taken
        as is, so an input's domain stays exactly the members'; others are widened by
        :data:`DOMAIN_BLEND_PAD`)."""
        i, j, w = self.weights(t_s, mach)

        def blend(arr):
            return np.tensordot(w, arr[i:i + 2, j:j + 2], axes=([0, 1], [0, 1]))

        corners = self._domain[i:i + 2, j:j + 2]
        blended = blend(self._domain)
        # the blended manifold's equilibria are not the blend of the members' (the blend
        # of their roots is weighted by the manifolds' slopes): widen by a fraction of the
        # corner ends' weighted spread about the blend (0 at a grid point)
        spread = np.tensordot(w, np.abs(corners - blended), axes=([0, 1], [0, 1]))
        widened = blended + DOMAIN_BLEND_PAD * spread * np.array([-1.0, 1.0])
        flat = corners.reshape((4,) + corners.shape[2:])
        ends = np.where(np.all(flat == flat[0], axis=0), flat[0], widened)
        m = copy.copy(self.template)
        m._P, m._Kg, m._Kh = blend(self._P), blend(self._Kg), blend(self._Kh)
        m.domain = {a: (float(lo), float(hi)) for a, (lo, hi) in zip(m.alpha, ends)}
        m._kernel = integrate.Kernel(m)
        m._survey = None
        return m

    def named_coefficients(self, model):
        """``(em_coefficients, dynamic_coefficients)`` dicts of an interpolated *model*
        (for show / a model file of one condition).

        Parameters
        ----------
        model : EMEModel
            A :meth:`model_at` result.
        """
        t = self.template
        s = t.structure
        em = {var: dict(zip(s.em_coefficient_names(var, t.em_order), model._P[k].tolist()))
              for k, var in enumerate(s.em_vars)}
        g_names, h_names = s.dynamic_names_grid()
        dyn = {}
        for names, arr in ((g_names, model._Kg), (h_names, model._Kh)):
            for r, row in enumerate(names):
                for c, entry in enumerate(row):
                    for q, name in enumerate(entry):
                        dyn[name] = float(arr[r, c, q])
        return em, dyn

    def check_usable(self, allow_unstable=False):
        """Refuse a family with an unusable member or an unusable blend at a cell centre.

        Parameters
        ----------
        allow_unstable : bool
            As :meth:`EMEModel.check_usable`.
        """
        for m in self.members:
            m.check_usable(allow_unstable=allow_unstable, context=f"family member {m.name}")
        tc = 0.5 * (self.t_levels[:-1] + self.t_levels[1:])
        mc = 0.5 * (self.ma_levels[:-1] + self.ma_levels[1:])
        for t_s in tc:
            for ma in mc:
                # a standard-day altitude is not needed: T_s alone selects the blend
                m = self._blend(float(t_s), float(ma))
                m._usable_checked = None
                m.check_usable(allow_unstable=allow_unstable,
                               context=f"family {self.name} at T_s={t_s:.5g} K, Ma={ma:.4g}")

    # ------------------------------------------------------------------ simulation
    def simulate(self, table, dt_max_s=None, allow_unstable=False):
        """Simulate on a physical input table with ``H``, ``Ma``, ``dT_ISA`` columns (the
        flight condition of each row held to the next, like the inputs).

        Parameters
        ----------
        table : mapping
            ``time``, the inputs, ``H``, ``Ma``, ``dT_ISA``.
        dt_max_s : float, optional
            Largest RK4 step in corrected time [s].
        allow_unstable : bool
            As :meth:`EMEModel.simulate`.

        Returns
        -------
        Table
        """
        self.check_usable(allow_unstable=allow_unstable)
        # the flight columns and the atmosphere (one rule, .corrected), then the grid
        flight_ratios(table, f"simulate: envelope family {self.name}")
        cols = [np.asarray(table[c], dtype=float) for c in FLIGHT_COLUMNS]
        for k, cond in enumerate(zip(*(c.tolist() for c in cols))):
            problem = self.condition_problem(*cond)
            if problem is not None:
                raise OutOfDomainError(f"simulate: row {k + 1}: {problem}")
        first = self.model_at(*(float(c[0]) for c in cols))
        first._usable_checked = self.template._usable_checked
        return simulate_corrected(first, table, model_at=self.model_at, dt_max_s=dt_max_s,
                                  allow_unstable=True)

    # ------------------------------------------------------------------ files
    def to_dict(self):
        """JSON-ready dict (module docstring)."""
        return {"format": FORMAT, "format_version": FORMAT_VERSION, "name": self.name,
                "coordinates": list(COORDINATES), "interpolation": "bilinear",
                "grid": {"T_s": self.t_levels.tolist(), "Ma": self.ma_levels.tolist()},
                "members": [model_to_dict(m) for m in self.members],
                "provenance": self.provenance}

    def save(self, path):
        """Write the family file atomically.

        Parameters
        ----------
        path : path-like
        """
        write_text(path, json.dumps(self.to_dict(), indent=1, allow_nan=False) + "\n")

    @classmethod
    def load(cls, path):
        """Read and validate a family file (every problem listed in one error).

        Parameters
        ----------
        path : path-like
        """
        data = read_json_document(path, MAX_FILE_BYTES, "an eme-cosim envelope family file")
        return family_from_dict(data, str(path))


def load_model_or_family(path):
    """An :class:`EMEModel` or an :class:`EMEFamily`, by the file's ``format`` field.

    Parameters
    ----------
    path : path-like
    """
    data = read_json_document(path, max(MAX_FILE_BYTES, MODEL_FILE_BYTES))
    if isinstance(data, dict) and data.get("format") == FORMAT:
        return family_from_dict(data, str(path))
    return model_from_dict(data, source=str(path))


def grid_problems(grid):
    """Problems of a family grid (list of str).

    Parameters
    ----------
    grid : object
        The parsed ``grid`` field.
    """
    if not isinstance(grid, dict):
        return [f"grid is {shown(grid)}; expected an object with T_s and Ma"]
    problems = []
    extra = sorted(set(grid) - set(COORDINATES))
    if extra:
        problems.append(f"grid has unknown coordinate(s) {', '.join(map(shown, extra))}; "
                        f"expected {', '.join(COORDINATES)}")
    bounds = {"T_s": (1.0, 400.0), "Ma": (0.0, 1.0)}
    for c in COORDINATES:
        v = grid.get(c)
        lo, hi = bounds[c]
        if not (isinstance(v, list) and 2 <= len(v) <= MAX_LEVELS
                and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                        and math.isfinite(x) and lo <= x <= hi for x in v)
                and all(b > a for a, b in zip(v, v[1:]))):
            problems.append(f"grid.{c} is {shown(v)}; expected 2..{MAX_LEVELS} strictly "
                            f"increasing numbers in {lo:g}..{hi:g}")
    return problems


def family_from_dict(data, source="family"):
    """Validate a parsed family file and build the :class:`EMEFamily`.

    Parameters
    ----------
    data : object
        The parsed JSON.
    source : str
        Name for messages.
    """
    if not isinstance(data, dict):
        raise _error([f"top level is {type(data).__name__}; expected an object"], source)
    problems = []
    if data.get("format") != FORMAT:
        problems.append(f"format is {shown(data.get('format'))}; expected {FORMAT!r}")
    if data.get("format_version") != FORMAT_VERSION or isinstance(data.get("format_version"),
                                                                  bool):
        problems.append(f"format_version is {shown(data.get('format_version'))}; expected "
                        f"{FORMAT_VERSION}")
    if data.get("coordinates") != list(COORDINATES):
        problems.append(f"coordinates is {shown(data.get('coordinates'))}; expected "
                        f"{list(COORDINATES)}")
    if data.get("interpolation") != "bilinear":
        problems.append(f"interpolation is {shown(data.get('interpolation'))}; expected "
                        f"'bilinear'")
    if not isinstance(data.get("name", ""), str):
        problems.append(f"name is {shown(data.get('name'))}; expected a string")
    if "provenance" in data and not isinstance(data["provenance"], dict):
        problems.append(f"provenance is {shown(data['provenance'])}; expected an object")
    problems.extend(grid_problems(data.get("grid")))
    members_raw = data.get("members")
    members = []
    if not isinstance(members_raw, list) or not members_raw:
        problems.append(f"members is {shown(members_raw)}; expected a list of model objects")
    else:
        for k, m in enumerate(members_raw):
            try:
                members.append(model_from_dict(m, f"members[{k}]"))
            except ModelFileError as exc:
                problems.extend(f"members[{k}]: {p}"
                                for p in (getattr(exc, "problems", None) or [str(exc)]))
    if problems:
        raise _error(problems, source)
    try:
        return EMEFamily(data["grid"], members, name=data.get("name", "family"),
                         provenance=data.get("provenance"))
    except ModelFileError as exc:
        raise _error(getattr(exc, "problems", None) or [str(exc)], source) from None


def _error(problems, source):
    return file_error(problems, source)
