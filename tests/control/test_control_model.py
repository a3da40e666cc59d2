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


@pytest.mark.slow
def test_committed_local_control_model_is_not_stale():
    """The local-method model (local-steps design, dynamic degree 3) as
    tests/eme/test_against_ncl.py checks models/identified/ncl_local_*.json, plus T_t4."""
    from eme_cosim.data.paths import local_steps_path

    engine = engine_mod.load_turbofan()
    steady = grid_mod.steady_grid(engine)
    path = local_steps_path()
    record = engine.simulate(path["time"], path["W_f"], path["A_n"])
    fresh = identify(steady, [record], alpha=("W_f", "A_n"), outputs=("EPR", "T_t4"),
                     method="local", dynamic_degree=3, validate=False)
    committed = EMEModel.load(LOCAL_MODEL)
    assert committed.dynamic_degree == 3 and committed.alpha == fresh.alpha
    for var, table in fresh.em_coefficients.items():
        for name, value in table.items():
            assert committed.em_coefficients[var][name] == pytest.approx(value, abs=1e-8), name
    for name, value in fresh.dynamic_coefficients.items():
        # degree-3 coefficients are larger than the affine ones (up to ~30): relative
        assert committed.dynamic_coefficients[name] == pytest.approx(
            value, abs=1e-5 * max(1.0, abs(value))), name
