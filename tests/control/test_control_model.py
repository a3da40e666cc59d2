"""The committed control-design EMEs (models/control/ncl_wf_an_t4.json, the paper's method, and
ncl_local_wf_an_t4.json, the local method) are current and have T_t4 as an output."""

import numpy as np
import pytest

from eme_cosim.data.locations import models_dir
from eme_cosim.data.paths import standard_path
from eme_cosim.eme.identify import identify
from eme_cosim.eme.model import EMEModel

engine_mod = pytest.importorskip("eme_cosim.engine")
grid_mod = pytest.importorskip("eme_cosim.engine.grid")

MODEL = models_dir() / "control" / "ncl_wf_an_t4.json"
LOCAL_MODEL = models_dir() / "control" / "ncl_local_wf_an_t4.json"


@pytest.mark.parametrize("path", [MODEL, LOCAL_MODEL], ids=["paper", "local"])
def test_control_model_has_t4_as_an_output(path):
    model = EMEModel.load(path)
    assert list(model.outputs) == ["n_HC", "n_LC", "EPR", "T_t4"]
    assert list(model.alpha) == ["W_f", "A_n"]
    assert model.units["T_t4"] == "K"
    assert model.fit["stability"]["stable"]
    # T_t4 rises with fuel at any nozzle area (the limit loop relies on the sign)
    lo = model.equilibrium([0.2, 0.5])["T_t4"]
    hi = model.equilibrium([0.8, 0.5])["T_t4"]
    assert hi > lo + 0.3


def test_committed_control_model_is_not_stale():
    """The same tolerances as tests/eme/test_against_ncl.py (the engine's solver history)."""
    engine = engine_mod.load_turbofan()
    steady = grid_mod.steady_grid(engine)
    path = standard_path("path12")
    dyn = engine.simulate(path["time"], path["W_f"], path["A_n"])
    fresh = identify(steady, [dyn], alpha=("W_f", "A_n"), outputs=("EPR", "T_t4"),
                     validate=False)
    committed = EMEModel.load(MODEL)
    for var, table in fresh.em_coefficients.items():
        for name, value in table.items():
            assert committed.em_coefficients[var][name] == pytest.approx(value, abs=1e-8), name
    for name, value in fresh.dynamic_coefficients.items():
        assert committed.dynamic_coefficients[name] == pytest.approx(value, abs=1e-5), name
    np.testing.assert_allclose(committed.scaling.ranges["T_t4"], fresh.scaling.ranges["T_t4"],
                               rtol=1e-9)


def line_segment_of(model):
    """The ``--segment`` of the committed local model's gradient steps (its provenance)."""
    command = next(c for c in model.provenance["regenerate"] if "--segment" in c).split()
    return [float(v) for v in command[command.index("--segment") + 1].split(",")]


def test_local_control_model_gradients_are_measured_on_the_design_line():
    """The DC gains the manifold fits are measured at the controller's design points: the
    default operating line from PLA 0 to 1 (11 points, as the gain schedule's alpha grid)."""
    from eme_cosim.control.design import line_inputs

    model = EMEModel.load(LOCAL_MODEL)
    seg = line_segment_of(model)
    np.testing.assert_allclose(seg, np.concatenate([line_inputs(0.0), line_inputs(1.0)]),
                               atol=1e-12)
    rep = model.fit["manifold"]
    np.testing.assert_allclose(sorted(p[0] for p in rep["gradient_base_points"]),
                               line_inputs(np.linspace(0, 1, 11))[:, 0], atol=1e-3)
    assert model.provenance["settings"]["gradient_weight"] == "auto"
    best = min(rep["gradient_selection"], key=lambda r: r["score"])
    assert (best["order"], best["weight"]) == (model.em_order, rep["gradient_weight"])


@pytest.mark.slow
def test_committed_local_control_model_is_not_stale():
    """The local-method model (local-steps design, dynamic degree 3, the manifold a Hermite
    fit with the DC gains of local steps on the operating line) as
    tests/eme/test_against_ncl.py checks models/identified/ncl_local_*.json, plus T_t4."""
    from eme_cosim.data.paths import local_steps_path

    engine = engine_mod.load_turbofan()
    steady = grid_mod.steady_grid(engine)
    path = local_steps_path()
    record = engine.simulate(path["time"], path["W_f"], path["A_n"])
    committed = EMEModel.load(LOCAL_MODEL)
    line = local_steps_path(segment=line_segment_of(committed))
    line_record = engine.simulate(line["time"], line["W_f"], line["A_n"])
    fresh = identify(steady, [record], alpha=("W_f", "A_n"), outputs=("EPR", "T_t4"),
                     method="local", dynamic_degree=3, validate=False,
                     gradient_steps=[line_record])
    assert committed.dynamic_degree == 3 and committed.alpha == fresh.alpha
    assert committed.em_order == fresh.em_order
    # the manifold itself, not its coefficients: the order-8 coefficients partly cancel, so
    # the CSV round trip of the records moves them by up to 2.4e-6 while the manifold's
    # values move by 2e-10 and its gradient by 7e-9 (measured)
    grid = [[w, a] for w in np.linspace(0, 1, 11) for a in np.linspace(0, 1, 11)]
    for point in grid:
        got, want = committed.equilibrium(point), fresh.equilibrium(point)
        assert max(abs(got[v] - want[v]) for v in want) < 1e-8, point
        np.testing.assert_allclose(committed.em_gradient(point), fresh.em_gradient(point),
                                   rtol=0, atol=1e-7)
    for name, value in fresh.dynamic_coefficients.items():
        # degree-3 coefficients are larger than the affine ones (up to ~30): relative
        assert committed.dynamic_coefficients[name] == pytest.approx(
            value, abs=1e-5 * max(1.0, abs(value))), name
