"""The engine's optimised hot paths against their reference formulations and against results
recorded before the optimisation (issue 13, NCL speed).

The fast paths (inlined Newton loops, the in-grid map lookup, generator-free products) must do
the same floating-point operations as the plain formulations they replace: an ulp anywhere
moves the converged transient by ~3e-8 of the output ranges (the solver stops at 1e-9 on its
residuals, and a different last digit can take another iteration), so "unchanged to 1e-9" means
"the same arithmetic". ``ncl_reference.json`` holds outputs computed before the optimisation;
regenerate it with ``python tests/engine/test_speed_equality.py`` only for an intended change
of results (and say so).
"""

import json
import math
import os
import pathlib
import random
import shutil

import numpy as np
import pytest

from eme_cosim.data.paths import standard_path
from eme_cosim.engine import flow, load_turbofan, thermo
from eme_cosim.engine.solver import dot
from eme_cosim.engine.turbofan import OUTPUTS

REFERENCE = pathlib.Path(__file__).with_name("ncl_reference.json")
#: Rows of path12-noise in the reference (every row an input jump: two matches per step).
NOISE_ROWS = 201
STEADY_POINTS = ((1.6, 0.26), (2.0, 0.29), (2.4, 0.314))


def _reference_outputs(cycle="python"):
    """The recorded quantities, computed by the engine as it is now (cycle backend *cycle*)."""
    engine = load_turbofan(cycle=cycle)
    path = standard_path("path12-noise")
    table = engine.simulate(path["time"][:NOISE_ROWS], path["W_f"][:NOISE_ROWS],
                            path["A_n"][:NOISE_ROWS])
    steady = [[engine.steady_state(w, a)[c] for c in OUTPUTS] for w, a in STEADY_POINTS]
    lin = engine.linearize(2.0, 0.29)
    return {"path12-noise": {c: [float(v) for v in table[c]] for c in OUTPUTS},
            "steady": steady,
            "linearize": {k: np.asarray(lin[k]).tolist() for k in ("A", "B", "C", "D")},
            "design": {k: v for k, v in engine.design_point.items() if isinstance(v, float)}}


@pytest.fixture(scope="module", params=["python", pytest.param("c", marks=pytest.mark.skipif(
    not (os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")),
    reason="no C compiler"))])
def now(request):
    """Under both cycle backends: the compiled one must reproduce the reference too."""
    return _reference_outputs(request.param)


@pytest.fixture(scope="module")
def before():
    return json.loads(REFERENCE.read_text())


def test_path12_noise_unchanged(now, before, engine):
    for c in OUTPUTS:
        diff = np.max(np.abs(np.subtract(now["path12-noise"][c], before["path12-noise"][c])))
        assert diff / engine.scaling.span(c) < 1e-9, c


def test_steady_points_unchanged(now, before, engine):
    for row_now, row_before in zip(now["steady"], before["steady"]):
        for c, a, b in zip(OUTPUTS, row_now, row_before):
            assert abs(a - b) / engine.scaling.span(c) < 1e-9, c


def test_linearization_unchanged(now, before):
    for k, m in before["linearize"].items():
        m = np.asarray(m)
        assert np.max(np.abs(np.asarray(now["linearize"][k]) - m)) <= 1e-9 * np.max(np.abs(m)), k


def test_design_point_unchanged(now, before):
    assert now["design"].keys() == before["design"].keys()
    for k, v in before["design"].items():
        assert now["design"][k] == pytest.approx(v, rel=1e-12, abs=0.0), k


# -- the fast paths against the plain formulations -----------------------------------------

def _newton(fun, t, tol=1e-6):
    """The thermo modules' Newton loop written on the reference functions h_cp / s_cp."""
    for _ in range(30):
        dt = fun(t)
        t += dt
        if -tol < dt < tol:
            return t
    raise AssertionError("no convergence")


def _cases():
    rnd = random.Random(13)
    mixes = [thermo.AIR, thermo.mixture(0.012), thermo.mixture(0.031)]
    return [(rnd.uniform(230.0, 2400.0), rnd.uniform(0.05, 30.0), rnd.choice(mixes))
            for _ in range(400)]


def test_t_from_h_is_newton_on_h_cp_bit_for_bit():
    for t, _, mix in _cases():
        h = thermo.enthalpy(t, mix)
        for guess in (t + 40.0, t - 25.0, 1000.0):
            def step(x):
                hx, c = thermo.h_cp(x, mix)
                return (h - hx) / c
            assert thermo.t_from_h(h, mix, guess) == _newton(step, guess)


def test_t_isentropic_is_newton_on_s_cp_bit_for_bit():
    for t1, pr, mix in _cases():
        s1, c1 = thermo.s_cp(t1, mix)
        target = s1 + mix.R * math.log(pr)
        g = c1 / (c1 - mix.R)
        guess = t1 * pr ** ((g - 1.0) / g)
        if not thermo.T_MIN_K < guess < thermo.T_MAX_K:
            continue

        def step(x):
            s, c = thermo.s_cp(x, mix)
            return (target - s) * x / c
        try:
            expected = _newton(step, guess)
        except (AssertionError, ValueError):
            continue
        if thermo.T_MIN_K <= expected <= thermo.T_MAX_K:
            assert thermo.t_isentropic(t1, pr, mix) == expected


def _bounded_newton(residual_and_slope, mach, iterations):
    """The Mach inversions as written before the optimisation (a closure per step)."""
    for _ in range(iterations):
        f, df = residual_and_slope(mach)
        new = mach - f / df
        if new <= 0.0:
            new = 0.5 * mach
        elif new >= 1.0:
            new = 0.5 * (mach + 1.0)
        if abs(new - mach) < 1e-8:
            return new
        mach = new
    return mach


def test_mach_inversions_equal_the_closure_formulation_bit_for_bit():
    rnd = random.Random(5)
    for _ in range(500):
        g, m = rnd.uniform(1.25, 1.41), rnd.uniform(0.02, 0.98)
        gm = 0.5 * (g - 1.0)
        q = flow.flow_function(m, g)
        q_max = flow.flow_function(1.0, g)
        expo = -0.5 * (g + 1.0) / (g - 1.0)

        def flow_res(x):
            base = 1.0 + gm * x * x
            return x * base ** expo - q, base ** (expo - 1.0) * (base + 2.0 * expo * gm * x * x)
        start = q / q_max * 0.5 if q < 0.5 * q_max else 0.5
        assert flow.mach_from_flow(q, g) == (_bounded_newton(flow_res, start, 50), False)
        phi = (1.0 + g * m * m) / (m * math.sqrt(1.0 + gm * m * m))

        def impulse_res(x):
            b = 1.0 + gm * x * x
            sb = math.sqrt(b)
            f = (1.0 + g * x * x) / (x * sb)
            df = (2.0 * g * x * x * sb - (1.0 + g * x * x) * (sb + x * x * gm / sb)) / (x * x * b)
            return f - phi, df
        expected = _bounded_newton(impulse_res, min(0.9, 1.0 / phi * 2.0), 60)
        assert flow.mach_from_impulse(phi, g) == (expected, False)
        assert expected == pytest.approx(m, rel=1e-9)


def _grid_reference(grid, xv, yv):
    """Grid2D's lookup as written before the optimisation (clamping on every call)."""
    x, y = grid.x, grid.y
    off = False
    xb_lo, xb_hi, yb_lo, yb_hi = grid.bounds
    if xv < x[0] or xv > x[-1]:
        off = True
        xv = min(max(xv, xb_lo), xb_hi)
    if yv < y[0] or yv > y[-1]:
        off = True
        yv = min(max(yv, yb_lo), yb_hi)
    i = min(max(int(np.searchsorted(x, xv, side="right")) - 1, 0), len(x) - 2)
    j = min(max(int(np.searchsorted(y, yv, side="right")) - 1, 0), len(y) - 2)
    t = (xv - x[i]) / (x[i + 1] - x[i])
    u = (yv - y[j]) / (y[j + 1] - y[j])
    t_c, u_c = min(max(t, 0.0), 1.0), min(max(u, 0.0), 1.0)
    dt_ext, du_ext = t - t_c, u - u_c
    tp = (1.0, t_c, t_c * t_c, t_c * t_c * t_c)
    values = []
    for cells in grid._cells:
        a = cells[i][j]
        c = [a[4 * k] + u_c * (a[4 * k + 1] + u_c * (a[4 * k + 2] + u_c * a[4 * k + 3]))
             for k in range(4)]
        v = c[0] + t_c * (c[1] + t_c * (c[2] + t_c * c[3]))
        if dt_ext != 0.0:
            v += dt_ext * (c[1] + t_c * (2.0 * c[2] + 3.0 * t_c * c[3]))
        if du_ext != 0.0:
            dv_du = 0.0
            for p in range(4):
                dv_du += tp[p] * (a[4 * p + 1] + 2.0 * u_c * a[4 * p + 2]
                                  + 3.0 * u_c * u_c * a[4 * p + 3])
            v += du_ext * dv_du
        values.append(v)
    return tuple(values), off


def test_map_lookup_equals_the_clamping_formulation_bit_for_bit(engine):
    rnd = random.Random(7)
    for comp in (engine.fan, engine.hpc, engine.hpt, engine.lpt):
        grid = comp.map.grid
        x_lo, x_hi, y_lo, y_hi = grid.bounds
        wx, wy = x_hi - x_lo, y_hi - y_lo
        points = [(rnd.uniform(x_lo - 0.1 * wx, x_hi + 0.1 * wx),
                   rnd.uniform(y_lo - 0.1 * wy, y_hi + 0.1 * wy)) for _ in range(300)]
        points += [(grid.x[0], grid.y[0]), (grid.x[-1], grid.y[-1]), (grid.x[2], grid.y[-1])]
        for xv, yv in points:
            assert grid(xv, yv) == _grid_reference(grid, xv, yv)


def test_dot_adds_left_to_right():
    rnd = random.Random(3)
    for _ in range(200):
        a = [rnd.uniform(-1e3, 1e3) for _ in range(6)]
        b = [rnd.uniform(-1e-3, 1e3) for _ in range(6)]
        total = 0.0
        for p, q in zip(a, b):
            total = total + p * q
        assert dot(a, b) == total


if __name__ == "__main__":
    REFERENCE.write_text(json.dumps(_reference_outputs(), indent=1) + "\n")
    print(f"wrote {REFERENCE}")
