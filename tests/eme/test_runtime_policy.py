"""Runtime policies of EMEModel.simulate (issue 15): sub-stepping of sparse paths to a stable
default step, divergence detection, the one input-range rule (eme/domain.py) and the
usability check of a model (stable, finite, sane manifold) with its explicit override."""

import copy
import json
import logging
import pathlib
import sys

import numpy as np
import pytest

from eme_cosim.data.paths import standard_path
from eme_cosim.data.table import Table
from eme_cosim.eme import domain, integrate, stability
from eme_cosim.eme.model import DEFAULT_DT_MAX_S, EMEModel
from eme_cosim.eme.model_file import model_from_dict, model_to_dict
from eme_cosim.errors import InputDataError, ModelFileError, OutOfDomainError
from eme_cosim.fmu import native_sim
from tests.eme.conftest import load_preset, nlc_an_model
from tests.fmu.test_native_sim import needs_cc

IDENTIFIED = pathlib.Path(__file__).resolve().parents[2] / "models" / "identified"
MODELS = ("ncl_nhc_an", "ncl_wf_an")
BACKENDS = ("python", pytest.param("native", marks=needs_cc))


def identified(name):
    return EMEModel.load(IDENTIFIED / f"{name}.json")


def tampered(name, change):
    """The committed model *name* with its file dict changed by *change(data)*."""
    data = model_to_dict(identified(name))
    change(data)
    return model_from_dict(copy.deepcopy(data))


def normalised(model, table):
    return np.column_stack([model.to_norm(o, table[o]) for o in model.outputs])


def held_densely(table, dt_s=0.01):
    """*table*'s inputs held between its rows, sampled every *dt_s* (the same ZOH path)."""
    time_s = np.asarray(table["time"])
    dense_t = np.round(np.arange(0.0, time_s[-1] + dt_s / 2, dt_s), 9)
    rows = np.searchsorted(time_s, dense_t + 1e-9, side="right") - 1
    out = Table(time=dense_t)
    for name in table:
        if name != "time":
            out[name] = np.asarray(table[name])[rows]
    return out


# --------------------------------------------------------------------------- sub-stepping
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("name", MODELS)
def test_sparse_path_equals_the_same_path_held_densely(name, backend):
    """Issue 15: ``paths path12 --dt 10`` then ``simulate`` gave n_HC -1.6e7 rpm at 20 s
    (one RK4 step of 10 s per row). By default each row is sub-stepped at 0.01 s, so the
    result equals the same zero-order-hold path sampled every 0.01 s."""
    model = identified(name)
    sparse = standard_path("path12", dt_s=10.0)
    dense = held_densely(sparse)
    got = native_sim.simulate(model, sparse, backend=backend)
    ref = native_sim.simulate(model, dense, backend=backend)
    at = np.searchsorted(dense["time"], got["time"])
    np.testing.assert_array_equal(dense["time"][at], got["time"])
    diff = np.max(np.abs(normalised(model, got) - normalised(model, ref)[at]))
    assert diff < 1e-9, diff
    assert 12700 < np.min(got["n_HC"]) and np.max(got["n_HC"]) < 13500


@pytest.mark.parametrize("name", MODELS)
def test_dense_path_results_are_unchanged(name):
    """On a 0.01-s path the default is one RK4 step per row, as before the default changed:
    bit for bit the old loop (rk4_path, one sub-step per row, outputs_along)."""
    model = identified(name)
    table = standard_path("path12")
    got = model.simulate(table)
    u = np.column_stack([model.to_norm(n, table[n]) for n in model.inputs])
    dt = np.diff(table["time"])
    states = integrate.rk4_path(model._kernel, model.steady_state(u[0]), u, dt,
                                np.ones(dt.size, dtype=int))
    old = model.outputs_along(states, u)
    np.testing.assert_allclose(normalised(model, got), old, rtol=0, atol=1e-13)
    assert model.default_dt_max() == DEFAULT_DT_MAX_S


def test_rk4_stability_region_contains_the_default_step_disc():
    """The justification of RK4_STEP_FACTOR: |R(z)| <= 1 on the left half-disc of radius
    2.6 (so |h lambda| <= 1 keeps a factor 2.6), not at 2.7."""
    def worst(radius):
        z = np.linspace(0, radius, 300)[:, None] * np.exp(
            1j * np.linspace(np.pi / 2, 3 * np.pi / 2, 4001))[None, :]
        return np.max(np.abs(1 + z + z ** 2 / 2 + z ** 3 / 6 + z ** 4 / 24))
    assert worst(2.6) <= 1 + 1e-12
    assert worst(2.7) > 1.05
    assert stability.RK4_STEP_FACTOR <= 1.0


def test_fast_model_gets_a_smaller_default_step():
    """Dynamics 100 times faster (|lambda| up to ~650 1/s): 0.01 s would be unstable for
    RK4 (|h lambda| 6.5 > 2.78); the default step becomes 1 / max|lambda| and a sparse path
    still equals the dense reference."""
    base = identified("ncl_wf_an")
    fast = tampered("ncl_wf_an", lambda d: d["dynamic_coefficients"].update(
        {k: 100 * v for k, v in d["dynamic_coefficients"].items() if k.startswith("k_a")}))
    fastest = fast.survey().fastest()
    assert fastest > 100 * base.survey().fastest() * 0.99
    assert fast.default_dt_max() == pytest.approx(1.0 / fastest, rel=1e-12)
    sparse = standard_path("path1", dt_s=5.0)
    got = fast.simulate(sparse)
    ref = fast.simulate(held_densely(sparse, 0.001), dt_max_s=0.001)
    at = np.searchsorted(ref["time"], got["time"])
    assert np.max(np.abs(normalised(fast, got) - normalised(fast, ref)[at])) < 1e-6
    with pytest.raises(OutOfDomainError, match="diverged"):   # what the old default did
        fast.simulate(held_densely(sparse), dt_max_s=0.01)


def test_a_huge_time_gap_is_refused_not_run():
    model = identified("ncl_wf_an")
    table = Table(time=np.array([0.0, 1.0, 1e9]), W_f=np.full(3, 2.0), A_n=np.full(3, 0.3))
    with pytest.raises(InputDataError, match=r"1e\+11 RK4 steps.*rows 2-3.*at most 10000000"):
        model.simulate(table)
    with pytest.raises(InputDataError, match="time is not increasing at row 3"):
        model.simulate(Table(time=np.array([0.0, 1.0, 1.0]), W_f=np.full(3, 2.0),
                             A_n=np.full(3, 0.3)))
    with pytest.raises(InputDataError, match="dt_max_s is inf"):
        model.simulate(table, dt_max_s=float("inf"))
    # issue 15: --dt-max 1e-300 was silently ignored, 1e-7 ran for minutes
    path = standard_path("path1")
    for tiny, count in ((1e-7, r"9e\+08"), (1e-300, r"9e\+301"), (1e-320, "inf")):
        with pytest.raises(InputDataError, match=count + " RK4 steps"):
            model.simulate(path, dt_max_s=tiny)


# --------------------------------------------------------------------------- input rule
@pytest.mark.parametrize("backend", BACKENDS)
def test_an_input_beyond_its_allowed_range_is_refused(backend):
    """Issue 15: one W_f = 12 kg/s sample gave EPR 7.59 (range 2.87-4.11) with exit 0; the
    FMUs refuse it. W_f 1.5906..2.406 kg/s widened by 0.1 of its span."""
    model = identified("ncl_wf_an")
    table = Table(time=np.arange(4.0), W_f=np.array([2.0, 12.0, 2.0, 2.0]),
                  A_n=np.full(4, 0.3))
    with pytest.raises(OutOfDomainError) as info:
        native_sim.simulate(model, table, backend=backend)
    assert str(info.value) == ("simulate: row 2 (t=1 s): input W_f = 12.0 kg/s is outside "
                               "the allowed range [1.50906, 2.48754] kg/s")


def test_negative_and_slightly_outside_inputs():
    """W_f is not a scheduling variable of ncl_nhc_an: its range is the steady data's,
    widened by 0.1 of its span; a negative physical amount is named as such; inside the
    margin a warning and a finite result."""
    model = identified("ncl_nhc_an")
    t = np.arange(0.0, 3.0, 0.01)
    negative = Table(time=t, W_f=np.where(t < 2, 2.0, -0.1), A_n=np.full(t.size, 0.3))
    with pytest.raises(OutOfDomainError, match=r"row 201 \(t=2 s\): input W_f = -0.1 kg/s "
                       r"is negative; expected a value in \[1.50906, 2.48754\] kg/s"):
        model.simulate(negative)
    slightly = Table(time=t, W_f=np.where(t < 1, 2.0, 2.45), A_n=np.full(t.size, 0.3))
    logger = logging.getLogger("eme_cosim.eme.model")
    records = []
    handler = logging.Handler()
    handler.emit = records.append
    logger.addHandler(handler)
    try:
        result = model.simulate(slightly)
    finally:
        logger.removeHandler(handler)
    texts = [r.getMessage() for r in records]
    assert any("row 101 (t=1 s): input W_f = 2.45 kg/s is outside the identified range "
               "[1.5906, 2.406] kg/s; extrapolating" in m for m in texts), texts
    assert np.all(np.isfinite(result["EPR"]))


def test_input_ranges_are_the_domain_policy():
    """hard = domain +- DOMAIN_MARGIN * span, soft = domain widened by a rounding
    (DOMAIN_ROUNDING_ULPS); the unit interval for an input that is not scheduling;
    normalised and not 'physical' for an unscaled preset."""
    preset = load_preset("paper_wf_an")
    w, a = domain.input_ranges(preset)
    rounding = domain.DOMAIN_ROUNDING_ULPS * sys.float_info.epsilon
    assert (w.hard_low, w.hard_high, w.soft_low, w.soft_high) == (-0.1, 1.1, -rounding,
                                                                  1.0 + rounding)
    # a value one rounding of a correction off the domain end is not an extrapolation ...
    assert w.warning(float(np.nextafter(0.0, -1.0))) is None
    assert w.warning(float(np.nextafter(1.0, 2.0))) is None
    # ... a value 1e-12 beyond it is
    assert "outside the identified range" in w.warning(1.0 + 1e-12)
    assert not w.physical and w.unit == "(normalised)" and w.accepts(-0.05)
    model = identified("ncl_nhc_an")
    w, a = domain.input_ranges(model, names=["W_f_in", "A_n_in"], units=["kg/s", "m2"])
    assert w.name == "W_f_in" and w.physical and not w.accepts(-0.0001)
    assert w.problem(float("nan")).startswith("input W_f_in = nan kg/s is not finite")
    low, high = model.scaling.ranges["W_f"]
    assert w.soft_low == pytest.approx(low, rel=1e-15)
    assert w.hard_high == pytest.approx(high + domain.DOMAIN_MARGIN * (high - low), rel=1e-15)


def test_native_codegen_takes_the_input_numbers_from_the_policy():
    from eme_cosim.fmu import native_codegen
    from eme_cosim.fmu.interface import model_interface
    model = identified("ncl_wf_an")
    source = native_codegen.generate_model_source(
        model, model_interface(model, "EME_x", linear_outputs=False), "guid")
    for rng in domain.input_ranges(model):
        for value in (rng.hard_low, rng.hard_high, rng.soft_low, rng.soft_high):
            assert native_codegen.c_double(value) in source


# --------------------------------------------------------------------------- usability
def flip_a11(data):
    data["dynamic_coefficients"]["k_a13"] = -data["dynamic_coefficients"]["k_a13"]


@pytest.mark.parametrize("name", MODELS)
def test_committed_models_are_usable_and_agree_with_their_reports(name):
    model = identified(name)
    model.check_usable()
    report = stability.stability_report(model, warn=False)
    saved = model.fit["stability"]
    assert report["stable"] and saved["stable"]
    assert report["dense_points"] == saved["dense_points"]
    assert report["dense_worst_real"] == pytest.approx(saved["dense_worst_real"], abs=1e-12)
    assert report["steady_worst_real"] == pytest.approx(saved["steady_worst_real"], abs=1e-12)


@pytest.mark.parametrize("make", [lambda: load_preset("paper_nhc_an"),
                                  lambda: load_preset("paper_wf_an"), nlc_an_model])
def test_batched_linearization_equals_the_pointwise_one(make):
    model = make()
    found = model.survey()
    mats = model.linearize_many(found.alphas[::37])
    for k, alpha in enumerate(found.alphas[::37]):
        lin = model.linearize(alpha)
        for batch, single in zip(mats, (lin.A, lin.B, lin.C, lin.D)):
            np.testing.assert_allclose(batch[k], single, rtol=1e-13, atol=1e-14)
        assert np.max(lin.eigenvalues.real) == pytest.approx(found.worst_real[::37][k],
                                                             abs=1e-12)
    model.check_usable()


def test_an_unstable_model_is_refused_then_allowed_with_a_warning(caplog):
    """Issue 15: the A diagonal's sign flipped gave n_HC -2.6e220 rpm with exit 0."""
    model = tampered("ncl_wf_an", flip_a11)
    table = standard_path("path12")
    with pytest.raises(ModelFileError, match=r"simulate: model ncl_wf_an is unstable on its "
                       r"domain: A\(alpha\) has the eigenvalue 23\.78\+0j 1/s at alpha = "
                       r"\(W_f=1, A_n=1\).*pass --allow-unstable"):
        model.simulate(table)
    with caplog.at_level(logging.WARNING):
        with pytest.raises(OutOfDomainError, match=r"diverged at row \d+ \(t=\S+ s\).*"
                           r"n_HC = .* rpm, expected a finite value in"):
            model.simulate(table, allow_unstable=True)
    assert "UNSAFE EME MODEL" in caplog.text and "unstable on its domain" in caplog.text


def test_overflowing_coefficients_are_refused_even_when_allowed():
    """Issue 15: k_p22 = 1e308 gave EPR 9e306 and linearize wrote Infinity/NaN."""
    model = tampered("ncl_wf_an", lambda d: d["em_coefficients"]["EPR"].update(k_p22=1e308))
    for allow in (False, True):
        with pytest.raises(ModelFileError, match=r"not finite at alpha = \(W_f=\S+, A_n=\S+\)"
                           r", \d+ of \d+ points .*overflow"):
            model.check_usable(allow_unstable=allow)


def test_a_manifold_far_from_its_data_is_refused_and_never_written():
    model = tampered("ncl_wf_an", lambda d: d["em_coefficients"]["EPR"].update(k_p22=1e300))
    with pytest.raises(ModelFileError, match=r"manifold value EPR_e = 1e\+300 \(normalised\) "
                       r"at alpha = \(W_f=1, A_n=1\) is outside \[-1, 2\]"):
        model.simulate(standard_path("path12"))
    with pytest.raises(OutOfDomainError,
                       match=r"diverged at row \d+ \(t=\S+ s\).*: EPR = 3\.0\d+e\+296 1, "):
        model.simulate(standard_path("path12"), allow_unstable=True)


def test_linearize_of_an_allowed_unstable_model_is_finite_json():
    model = tampered("ncl_wf_an", flip_a11)
    model.check_usable(allow_unstable=True)
    points = json.loads(json.dumps([model.linearize(a).to_dict() for a in model.steady_alpha],
                                   allow_nan=False))
    assert max(e[0] for p in points for e in p["eigenvalues"]) > 0


def test_numpy_hull_equals_scipy_delaunay():
    """The survey grid without scipy (two scheduling variables) keeps exactly the points
    scipy's Delaunay triangulation keeps: random clouds, clouds on a lattice (grid points
    on the hull's edges), the committed models; a collinear set keeps the box."""
    from scipy.spatial import Delaunay
    rng = np.random.default_rng(0)
    dom = {"a": (0.0, 1.0), "b": (0.0, 2.0)}
    grid = stability.dense_grid(dom, ("a", "b"), 21)
    spans = np.array([1.0, 2.0])
    clouds = [rng.uniform(0, 1, (int(rng.integers(4, 60)), 2)) * spans for _ in range(60)]
    clouds += [np.round(rng.uniform(0, 1, (30, 2)) * 5) / 5 * spans for _ in range(60)]
    for cloud in clouds:
        expected = Delaunay(cloud / spans).find_simplex(grid / spans, tol=1e-9) >= 0
        np.testing.assert_array_equal(stability.survey_grid(dom, ("a", "b"), cloud, 21),
                                      grid[expected])
    for name in MODELS:
        model = identified(name)
        box = stability.dense_grid(model.domain, model.alpha)
        expected = Delaunay(model.steady_alpha).find_simplex(box, tol=1e-9) >= 0
        np.testing.assert_array_equal(model.survey().dense, box[expected])
    line = np.column_stack([np.linspace(0, 1, 9), np.linspace(0, 2, 9)])
    np.testing.assert_array_equal(stability.survey_grid(dom, ("a", "b"), line, 21), grid)
