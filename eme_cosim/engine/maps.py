"""Component maps: loading the committed JSON data, fast scalar interpolation, scaling.

The maps are NASA/NPSS maps shipped in om-pycycle (see ``models/maps/PROVENANCE.md``).
Compressor maps are tabulated on (corrected speed Nc, R-line) and give corrected flow Wc,
efficiency and pressure ratio; turbine maps on (corrected speed Np, pressure ratio) and give
flow parameter Wp and efficiency.

Interpolation is a C1 piecewise bicubic Hermite surface: node derivatives come from
monotone (PCHIP) derivatives along each grid axis, so the surface does not overshoot the
tabulated data (the flat choked parts of the maps stay flat) and Newton iterations see a
continuous Jacobian. Coefficients are precomputed per cell once at load; a lookup is pure
scalar ``math`` code (bisection + 16-term polynomial), much cheaper than scipy's
RegularGridInterpolator per call.

Outside the grid a lookup is *bounded*: the argument is clamped to at most
:data:`EXTRAPOLATION_MARGIN` (fraction of the axis span) beyond the edge and the edge
cell's polynomial is continued linearly there. Every lookup reports whether it was off the
grid; the engine refuses to return a converged point that uses off-map values.

Scaling (standard, as pyCycle's ``MapScalars``): PR = 1 + s_PR (PR_map - 1) with
s_PR = (PR_des - 1)/(PR_map_des - 1); flow, efficiency and speed by ratios
s_W = W_des/W_map_des, s_eff = eff_des/eff_map_des, s_N = N_des/N_map_des.
"""

import bisect
import pathlib

import numpy as np

from ..data.json_file import (axis_problem, data_file_error, number_problem, read_json,
                              table_problem)
from ..data.names import name_problem, shown
from ..errors import ModelFileError
from .watched import Watched

#: How far beyond the grid a lookup may go, as a fraction of the axis span.
EXTRAPOLATION_MARGIN = 0.05

# Hermite cell matrix: coefficients a_ij of sum a_ij t^i u^j from corner values and
# derivatives (standard bicubic interpolation matrix).
_H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0],
               [-3.0, 3.0, -2.0, -1.0], [2.0, -2.0, 1.0, 1.0]])


def _pchip_node_slopes(x, f, axis):
    """Node derivatives of the monotone PCHIP interpolant of *f* along *axis* (numpy only).

    Fritsch-Carlson slopes with the weighted harmonic mean inside and the three-point
    one-sided formula at the ends, as SciPy's ``PchipInterpolator`` (identical bits:
    ``PchipInterpolator(x, f, axis).derivative()(x)``, tested). Written out so the engine,
    vendored into the NCL FMU, needs no SciPy in the importer's Python: SciPy's clean-up
    during ``Py_Finalize`` crashed C hosts at exit (docs/pythonfmu_defects.md, item 7).

    Parameters
    ----------
    x : numpy.ndarray
        Strictly increasing node coordinates along *axis*.
    f : numpy.ndarray
        Node values.
    axis : int
        Axis of *f* that *x* runs along.
    """
    f = np.moveaxis(np.asarray(f, dtype=float), axis, 0)
    x = np.asarray(x, dtype=float)
    shape = (-1,) + (1,) * (f.ndim - 1)
    h = np.diff(x).reshape(shape)
    m = np.diff(f, axis=0) / h
    if len(x) == 2:
        d = np.empty_like(f); d[0] = m[0]; d[1] = m[0]
    else:
        w1 = 2 * h[1:] + h[:-1]
        w2 = h[1:] + 2 * h[:-1]
        sm = np.sign(m)
        flat = (sm[1:] != sm[:-1]) | (m[1:] == 0) | (m[:-1] == 0)
        with np.errstate(divide="ignore", invalid="ignore"):
            whmean = (w1 / m[:-1] + w2 / m[1:]) / (w1 + w2)
        d = np.zeros_like(f)
        d[1:-1] = np.where(flat, 0.0, 1.0 / np.where(flat, 1.0, whmean))
        d[0] = _edge(h[0], h[1], m[0], m[1])
        d[-1] = _edge(h[-1], h[-2], m[-1], m[-2])
    # the last node's slope as the derivative of the last cubic at its right end (how
    # scipy's PPoly evaluates a breakpoint of the last interval)
    hl = h[-1]
    t = (d[-2] + d[-1] - 2 * m[-1]) / hl
    c0 = t / hl
    c1 = (m[-1] - d[-2]) / hl - t
    last = d[-2] + (2 * c1) * hl + (3 * c0) * (hl * hl)
    d = d.copy(); d[-1] = last
    return np.moveaxis(d, 0, axis)

def _edge(h0, h1, m0, m1):
    """End-node PCHIP slope from the two end intervals (widths h, secant slopes m)."""
    d = ((2 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
    d = np.where(np.sign(d) != np.sign(m0), 0.0, d)
    big = (np.sign(m0) != np.sign(m1)) & (np.abs(d) > 3.0 * np.abs(m0))
    return np.where((np.sign(d) == np.sign(m0)) & big, 3.0 * m0, d)


def _node_derivatives(x, y, f):
    f = np.asarray(f, dtype=float)
    fx = _pchip_node_slopes(x, f, 0)
    fy = _pchip_node_slopes(y, f, 1)
    fxy = _pchip_node_slopes(y, fx, 1)
    return f, fx, fy, fxy


def _cell_coefficients(x, y, f):
    """Per-cell 4x4 coefficients in local coordinates t, u in [0, 1]."""
    f, fx, fy, fxy = _node_derivatives(x, y, f)
    cells = []
    for i in range(len(x) - 1):
        dx = x[i + 1] - x[i]
        row = []
        for j in range(len(y) - 1):
            dy = y[j + 1] - y[j]
            m = np.array([
                [f[i, j], f[i, j + 1], fy[i, j] * dy, fy[i, j + 1] * dy],
                [f[i + 1, j], f[i + 1, j + 1], fy[i + 1, j] * dy, fy[i + 1, j + 1] * dy],
                [fx[i, j] * dx, fx[i, j + 1] * dx, fxy[i, j] * dx * dy, fxy[i, j + 1] * dx * dy],
                [fx[i + 1, j] * dx, fx[i + 1, j + 1] * dx, fxy[i + 1, j] * dx * dy,
                 fxy[i + 1, j + 1] * dx * dy]])
            a = _H @ m @ _H.T
            row.append(tuple(float(v) for v in a.ravel()))
        cells.append(row)
    return cells


class Grid2D(Watched):
    """Several tabulated functions on the same rectilinear grid, evaluated together.

    Parameters
    ----------
    x, y : sequence of float
        Strictly increasing grid axes.
    tables : mapping of str to 2-D array (len(x), len(y))
        The tabulated functions.
    """

    def __init__(self, x, y, tables):
        # tuples: the data cannot change in place (a change is an attribute set, which
        # .watched counts once the engine is built)
        self.x = tuple(float(v) for v in x)
        self.y = tuple(float(v) for v in y)
        self.names = tuple(tables)
        cells = [_cell_coefficients(np.asarray(self.x), np.asarray(self.y), tables[n])
                 for n in self.names]
        # per table, per cell, its 16 coefficients (the reference formulation's data)
        self._cells = tuple(tuple(tuple(row) for row in c) for c in cells)
        # per cell, the coefficient tuples of every table together (one lookup per call)
        self._cell_tables = tuple(tuple(tuple(c[i][j] for c in cells)
                                        for j in range(len(self.y) - 1))
                                  for i in range(len(self.x) - 1))
        # cell widths, as ``x[i + 1] - x[i]`` would compute them
        self._dx = tuple(b - a for a, b in zip(self.x, self.x[1:]))
        self._dy = tuple(b - a for a, b in zip(self.y, self.y[1:]))
        self._x_lo, self._x_hi = self.x[0], self.x[-1]
        self._y_lo, self._y_hi = self.y[0], self.y[-1]
        mx = EXTRAPOLATION_MARGIN * (self._x_hi - self._x_lo)
        my = EXTRAPOLATION_MARGIN * (self._y_hi - self._y_lo)
        self.bounds = (self._x_lo - mx, self._x_hi + mx, self._y_lo - my, self._y_hi + my)

    def __call__(self, xv, yv):
        """Values of every table at (xv, yv) and an off-grid flag.

        Returns
        -------
        tuple
            ``(values, off_grid)``: a tuple of floats in :attr:`names` order, and ``True``
            when (xv, yv) lies outside the tabulated grid (value bounded-extrapolated).
        """
        x, y = self.x, self.y
        off = not (self._x_lo <= xv <= self._x_hi and self._y_lo <= yv <= self._y_hi)
        if not off:
            # inside the grid (the common case): no clamping, no linear continuation
            i = bisect.bisect_right(x, xv) - 1
            if i > len(x) - 2:
                i = len(x) - 2
            j = bisect.bisect_right(y, yv) - 1
            if j > len(y) - 2:
                j = len(y) - 2
            t_c = (xv - x[i]) / self._dx[i]
            u_c = (yv - y[j]) / self._dy[j]
        else:
            xb_lo, xb_hi, yb_lo, yb_hi = self.bounds
            xv = xb_lo if xv < xb_lo else (xb_hi if xv > xb_hi else xv)
            yv = yb_lo if yv < yb_lo else (yb_hi if yv > yb_hi else yv)
            i = bisect.bisect_right(x, xv) - 1
            i = 0 if i < 0 else (len(x) - 2 if i > len(x) - 2 else i)
            j = bisect.bisect_right(y, yv) - 1
            j = 0 if j < 0 else (len(y) - 2 if j > len(y) - 2 else j)
            t = (xv - x[i]) / self._dx[i]
            u = (yv - y[j]) / self._dy[j]
            # outside [0, 1] continue the cubic linearly from the edge (bounded, monotone)
            t_c = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
            u_c = 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)
            dt_ext, du_ext = t - t_c, u - u_c
            t2 = t_c * t_c
            tp = (1.0, t_c, t2, t2 * t_c)
        values = []
        for a in self._cell_tables[i][j]:
            a0, a1, a2, a3, a4, a5, a6, a7, a8, a9, a10, a11, a12, a13, a14, a15 = a
            c0 = a0 + u_c * (a1 + u_c * (a2 + u_c * a3))
            c1 = a4 + u_c * (a5 + u_c * (a6 + u_c * a7))
            c2 = a8 + u_c * (a9 + u_c * (a10 + u_c * a11))
            c3 = a12 + u_c * (a13 + u_c * (a14 + u_c * a15))
            v = c0 + t_c * (c1 + t_c * (c2 + t_c * c3))
            if off:
                if dt_ext != 0.0:
                    v += dt_ext * (c1 + t_c * (2.0 * c2 + 3.0 * t_c * c3))
                if du_ext != 0.0:
                    dv_du = 0.0
                    for p in range(4):
                        dv_du += tp[p] * (a[4 * p + 1] + 2.0 * u_c * a[4 * p + 2]
                                          + 3.0 * u_c * u_c * a[4 * p + 3])
                    v += du_ext * dv_du
            values.append(v)
        return tuple(values), off


#: What each map kind must hold: (grid axes with their lower bound and whether it is
#: excluded), (tables with bounds (low, high, low excluded)), design-point keys in
#: ``defaults``. Efficiencies lie in [0, 1]; corrected flows and speeds are positive;
#: compressor pressure ratios are >= 1; turbine pressure ratios > 1. The upper bounds
#: (:data:`MAX_MAP_FLOW`, :data:`MAX_MAP_PR`) are far beyond any map and keep the cubic
#: coefficients finite.
MAX_MAP_FLOW = 1e6
MAX_MAP_PR = 1e3
MAP_LAYOUT = {
    "compressor": {"axes": (("Nc", 0.0, True), ("Rline", None, False)),
                   "tables": (("Wc", 0.0, MAX_MAP_FLOW, True), ("eff", 0.0, 1.0, False),
                              ("PR", 1.0, MAX_MAP_PR, False)),
                   "design": ("NcMap", "RlineMap")},
    "turbine": {"axes": (("Np", 0.0, True), ("PR", 1.0, True)),
                "tables": (("Wp", 0.0, MAX_MAP_FLOW, True), ("eff", 0.0, 1.0, False)),
                "design": ("NpMap", "PRmap")},
}


def map_problems(data, kind):
    """Every problem of a parsed map file of *kind* (empty list when it is usable).

    Parameters
    ----------
    data : object
        The parsed JSON.
    kind : {"compressor", "turbine"}

    Returns
    -------
    list of str
        Missing keys, wrong types, axes that are not strictly increasing, tables whose shape
        differs from the axes, non-finite or out-of-range values, design point off the grid.
    """
    if not isinstance(data, dict):
        return [f"top level is {type(data).__name__}; expected an object"]
    layout = MAP_LAYOUT[kind]
    problems = []
    if "name" in data and not isinstance(data["name"], str):
        problems.append(f"name is {shown(data['name'])}; expected a string")
    axes_ok = True
    for axis, low, low_open in layout["axes"]:
        problem = (f"{axis} is missing; expected the grid axis" if axis not in data
                   else axis_problem(data[axis], axis, low=low, low_open=low_open))
        if problem:
            problems.append(problem)
            axes_ok = False
    (x_name, _, _), (y_name, _, _) = layout["axes"]
    shape = (len(data[x_name]), len(data[y_name])) if axes_ok else None
    for table, low, high, low_open in layout["tables"]:
        if table not in data:
            problems.append(f"{table} is missing; expected a table on ({x_name}, {y_name})")
        else:
            problem = table_problem(data[table], table, shape, low=low, high=high,
                                    low_open=low_open)
            if problem:
                problems.append(problem)
    defaults = data.get("defaults")
    design = []
    if not isinstance(defaults, dict):
        problems.append(f"defaults is {shown(defaults)}; expected an object with "
                        f"{', '.join(layout['design'])}")
    else:
        for key, (axis, _, _) in zip(layout["design"], layout["axes"]):
            value = defaults.get(key)
            problem = number_problem(value, f"defaults.{key}")
            if problem is None and axes_ok:
                problem = number_problem(value, f"defaults.{key}", low=data[axis][0],
                                         high=data[axis][-1])
            if problem:
                problems.append(problem)
            design.append(value)
    if kind == "compressor":
        stall = data.get("RlineStall")
        problem = number_problem(stall, "RlineStall")
        if problem is None and axes_ok:
            problem = number_problem(stall, "RlineStall", low=data["Rline"][0],
                                     high=data["Rline"][-1])
        if problem:
            problems.append(problem)
    return problems


def _checked(data, kind, path):
    problems = map_problems(data, kind)
    if problems:
        raise data_file_error("map file", path, problems)
    return data


def _design_problems(names, values):
    """The map values at its design point must allow scaling (division by them)."""
    problems = []
    for name, value in zip(names, values):
        if name == "PR" and not value > 1.0:
            problems.append(f"PR at the design point is {value!r}; expected > 1")
        elif name != "PR" and not value > 0.0:
            problems.append(f"{name} at the design point is {value!r}; expected > 0")
    return problems


class CompressorMap(Watched):
    """Unscaled compressor map on (Nc, R-line): Wc, efficiency, PR; surge (stall) line.

    Parameters
    ----------
    data : dict
        The parsed map file (validated here; every problem is listed in one error).
    path : str or path-like, optional
        Where the data came from, used in error messages.

    Attributes
    ----------
    name : str
    nc_design, rline_design, pr_design, wc_design, eff_design : float
        The map's own design point (its ``defaults``) and the map values there.
    rline_stall : float
        R-line of the surge (stall) line.
    """

    def __init__(self, data, path="<map>"):
        data = _checked(data, "compressor", path)
        self.name = data.get("name", str(path))
        self.grid = Grid2D(data["Nc"], data["Rline"],
                           {"Wc": data["Wc"], "eff": data["eff"], "PR": data["PR"]})
        defaults = data["defaults"]
        self.nc_design = float(defaults["NcMap"])
        self.rline_design = float(defaults["RlineMap"])
        self.rline_stall = float(data["RlineStall"])
        (wc, eff, pr), _ = self.grid(self.nc_design, self.rline_design)
        problems = _design_problems(("Wc", "eff", "PR"), (wc, eff, pr))
        if problems:
            raise data_file_error("map file", path, problems)
        self.wc_design, self.eff_design, self.pr_design = wc, eff, pr
        self.provenance = {k: data.get(k) for k in ("package", "source_module", "license")}

    @classmethod
    def load(cls, path):
        """Read a compressor map JSON file (see ``models/maps``)."""
        return cls(read_json(path, "map file"), path)


class TurbineMap(Watched):
    """Unscaled turbine map on (Np, PR): flow parameter Wp and efficiency.

    Parameters
    ----------
    data : dict
        The parsed map file (validated here; every problem is listed in one error).
    path : str or path-like, optional
        Where the data came from, used in error messages.
    """

    def __init__(self, data, path="<map>"):
        data = _checked(data, "turbine", path)
        self.name = data.get("name", str(path))
        self.grid = Grid2D(data["Np"], data["PR"], {"Wp": data["Wp"], "eff": data["eff"]})
        defaults = data["defaults"]
        self.np_design = float(defaults["NpMap"])
        self.pr_design = float(defaults["PRmap"])
        (wp, eff), _ = self.grid(self.np_design, self.pr_design)
        problems = _design_problems(("Wp", "eff"), (wp, eff))
        if problems:
            raise data_file_error("map file", path, problems)
        self.wp_design, self.eff_design = wp, eff
        self.provenance = {k: data.get(k) for k in ("package", "source_module", "license")}

    @classmethod
    def load(cls, path):
        """Read a turbine map JSON file (see ``models/maps``)."""
        return cls(read_json(path, "map file"), path)


def load_map(maps_dir, name, kind=None):
    """Load the map ``<maps_dir>/<name>.json`` as a Compressor- or TurbineMap by its kind.

    Parameters
    ----------
    maps_dir : path-like
        Folder of the map files.
    name : str
        The map's name: a plain name (:mod:`eme_cosim.data.names`), so it cannot point
        outside *maps_dir*.
    kind : {"compressor", "turbine"}, optional
        The kind the caller needs; a map of the other kind is refused.
    """
    problem = name_problem(name, "map name")
    if problem:
        raise ModelFileError(f"map {problem}")
    path = pathlib.Path(maps_dir) / f"{name}.json"
    data = read_json(path, "map file")
    found = data.get("kind") if isinstance(data, dict) else None
    if not isinstance(found, str) or found not in MAP_LAYOUT or (kind and found != kind):
        expected = repr(kind) if kind else "'compressor' or 'turbine'"
        raise ModelFileError(f"map file {path}: kind is {shown(found)}; expected {expected}")
    return (CompressorMap if found == "compressor" else TurbineMap)(data, path)
