"""Map data, interpolation and design-point scaling."""

import json
import pathlib

import numpy as np
import pytest

from eme_cosim.engine.components import Compressor, Turbine
from eme_cosim.engine.maps import CompressorMap, Grid2D, TurbineMap, load_map
from eme_cosim.engine.station import Station
from eme_cosim.engine import thermo

MAPS_DIR = pathlib.Path(__file__).resolve().parents[2] / "models" / "maps"
MAP_NAMES = ("FanMap", "HPCMap", "LPCMap", "AXI5", "HPTMap", "LPTMap", "LPT2269")


@pytest.mark.parametrize("name", MAP_NAMES)
def test_map_files_have_provenance(name):
    data = json.loads((MAPS_DIR / f"{name}.json").read_text())
    assert data["package"].startswith("om-pycycle")
    assert data["license"] == "Apache-2.0"
    assert data["source_module"].startswith("pycycle/maps/")
    assert name in (MAPS_DIR / "PROVENANCE.md").read_text()


@pytest.mark.parametrize("name", MAP_NAMES)
def test_interpolation_reproduces_every_node(name):
    data = json.loads((MAPS_DIR / f"{name}.json").read_text())
    m = load_map(MAPS_DIR, name)
    xs, ys = (data["Nc"], data["Rline"]) if data["kind"] == "compressor" else (data["Np"], data["PR"])
    tables = [np.array(data[k]) for k in m.grid.names]
    for i, x in enumerate(xs):
        for j, y in enumerate(ys):
            values, off = m.grid(x, y)
            assert not off
            for v, tab in zip(values, tables):
                assert v == pytest.approx(tab[i, j], abs=1e-9 * max(1.0, abs(tab[i, j])))


def test_interpolation_is_c1_across_cells():
    x = np.array([0.0, 1.0, 2.5, 3.0])
    y = np.array([0.0, 0.5, 1.0])
    f = np.sin(x)[:, None] * np.cos(2 * y)[None, :]
    g = Grid2D(x, y, {"f": f})
    eps = 1e-7
    for xb in (1.0, 2.5):
        left = (g(xb - eps, 0.3)[0][0] - g(xb - 2 * eps, 0.3)[0][0]) / eps
        right = (g(xb + 2 * eps, 0.3)[0][0] - g(xb + eps, 0.3)[0][0]) / eps
        assert left == pytest.approx(right, abs=1e-5)
        assert g(xb - 1e-12, 0.3)[0][0] == pytest.approx(g(xb + 1e-12, 0.3)[0][0], abs=1e-9)


def test_interpolation_between_nodes_is_bounded_by_data():
    m = load_map(MAPS_DIR, "FanMap")
    (wc, eff, pr), _ = m.grid(0.925, 2.1)
    data = json.loads((MAPS_DIR / "FanMap.json").read_text())
    wcs = np.array(data["Wc"])[8:10, 5:7]
    assert wcs.min() <= wc <= wcs.max()


def test_lookup_beyond_grid_is_flagged_and_bounded():
    m = load_map(MAPS_DIR, "HPCMap")
    inside, off = m.grid(1.15, 3.0)
    assert not off
    far, off_far = m.grid(5.0, 30.0)
    assert off_far
    # bounded: at most a 5 % axis span beyond the edge, linear continuation
    near, _ = m.grid(1.15 + 0.05 * 0.65, 3.0 + 0.05 * 2.0)
    assert far == near
    assert all(abs(a - b) < 0.5 * abs(b) + 1.0 for a, b in zip(far, inside))


def _air(w, tt, pt):
    return Station(w, tt, pt, thermo.enthalpy(tt, thermo.AIR), thermo.AIR)


def test_compressor_scaling_exact_at_design():
    comp = Compressor(CompressorMap.load(MAPS_DIR / "HPCMap.json"), "HPC")
    st = _air(80.0, 420.0, 390e3)
    comp.size(st, 5.5, 0.87, 13000.0, rline_design=2.4)
    out, power, sm, off = comp.run(st, 13000.0, 2.4)
    assert not off
    assert out.W == pytest.approx(80.0, rel=1e-14)
    assert out.Pt / st.Pt == pytest.approx(5.5, rel=1e-14)
    h_s = thermo.enthalpy(thermo.t_isentropic(st.Tt, 5.5, st.mix), st.mix)
    assert (h_s - st.ht) / (out.ht - st.ht) == pytest.approx(0.87, rel=1e-12)
    assert sm > 0


def test_turbine_scaling_exact_at_design():
    turb = Turbine(TurbineMap.load(MAPS_DIR / "HPTMap.json"), "HPT")
    mix = thermo.mixture(0.03)
    st = Station(82.0, 1700.0, 1.3e6, thermo.enthalpy(1700.0, mix), mix)
    turb.size(st, 1.8, 0.89, 13450.0)
    out, power, w_map, off = turb.run(st, 13450.0, 1.8)
    assert not off
    assert w_map == pytest.approx(82.0, rel=1e-14)
    h_s = thermo.enthalpy(thermo.t_isentropic(st.Tt, 1 / 1.8, mix), mix)
    assert (st.ht - out.ht) / (st.ht - h_s) == pytest.approx(0.89, rel=1e-12)
    assert power == pytest.approx(82.0 * (st.ht - out.ht), rel=1e-14)


def test_surge_margin_zero_on_surge_line():
    comp = Compressor(CompressorMap.load(MAPS_DIR / "FanMap.json"), "fan")
    st = _air(120.0, 288.15, 100e3)
    comp.size(st, 3.8, 0.86, 10000.0)
    _, _, sm, _ = comp.run(st, 9500.0, comp.map.rline_stall)
    assert sm == pytest.approx(0.0, abs=1e-10)


def _pchip_cases():
    rng = np.random.default_rng(7)
    for trial in range(300):
        nx, ny = (int(v) for v in rng.integers(2, 12, 2))
        x = np.cumsum(rng.random(nx) + 0.05)
        y = np.cumsum(rng.random(ny) + 0.05)
        f = rng.standard_normal((nx, ny))
        if trial % 3 == 0:                      # monotone along x
            f = np.cumsum(np.abs(f), axis=0)
        if trial % 5 == 0:                      # flat stretches (zero secants)
            f[rng.random(f.shape) < 0.3] = 0.0
        yield x, y, f


def test_pchip_node_slopes_equal_scipy_bit_for_bit():
    """The numpy PCHIP slopes replace scipy's PchipInterpolator (so the vendored engine needs
    no scipy); every node derivative is the same double, on random, monotone and flat data
    and on every committed map."""
    from scipy.interpolate import PchipInterpolator

    from eme_cosim.engine.maps import _pchip_node_slopes
    cases = list(_pchip_cases())
    maps = sorted((pathlib.Path(__file__).parents[2] / "models" / "maps").glob("*.json"))
    for path in maps:
        data = json.loads(path.read_text())
        axes = [k for k, v in data.items() if isinstance(v, list) and np.ndim(v) == 1]
        for table in (np.asarray(v, dtype=float) for v in data.values()
                      if isinstance(v, list) and np.ndim(v) == 2):
            cases.append((np.asarray(data[axes[0]], dtype=float),
                          np.asarray(data[axes[1]], dtype=float), table))
    assert len(maps) == 7 and len(cases) > 300 + 7 * 2
    for x, y, f in cases:
        for axis, nodes in ((0, x), (1, y)):
            expected = PchipInterpolator(nodes, f, axis=axis).derivative()(nodes)
            assert np.array_equal(_pchip_node_slopes(nodes, f, axis), expected)


def test_the_engine_runs_without_scipy():
    """The NCL FMU vendors engine/: loading it and solving must not import scipy (whose
    clean-up in Py_Finalize crashed C hosts at exit)."""
    import subprocess
    import sys
    code = ("import sys; from eme_cosim.engine import load_turbofan; e = load_turbofan(); "
            "e.steady_state(2.0, 0.29); sim = e.transient(2.0, 0.29); sim.step(2.1, 0.29, 0.05); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] == 'scipy'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert out.stdout.strip() == "[]", out.stdout
