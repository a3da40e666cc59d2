"""EME runtime: completion (Eq. 6), Jacobian, RK4 accuracy, steady state, domain policy."""

import logging

import numpy as np
import pytest

from eme_cosim.data.paths import normalised_path
from eme_cosim.data.table import Table
from eme_cosim.eme import completion
from eme_cosim.errors import InputDataError, ModelFileError, OutOfDomainError
from tests.eme.conftest import grid

#: Eq. 6 holds to round-off: the completion is solved in closed form, so the residual is a few
#: ulps of the largest product (coefficients and gradients are O(1..10)).
EQ6_TOL = 1e-12
#: Central differences with h = 1e-6 on an O(1) smooth polynomial system: truncation O(h^2)
#: ~ 1e-12, round-off ~ eps/h ~ 1e-10.
JACOBIAN_TOL = 1e-7


def test_completion_satisfies_equation6_everywhere(any_model):
    for alpha in grid(11):
        lin = any_model.linearize(alpha)
        r_ab, r_cd = completion.equation6_residual(any_model.structure, lin.A, lin.B, lin.C,
                                                   lin.D, any_model.em_gradient(alpha))
        assert np.max(np.abs(r_ab)) < EQ6_TOL
        assert np.max(np.abs(r_cd)) < EQ6_TOL


def test_completion_is_the_jacobian_of_the_eme_system(any_model):
    """Property 1 for the EME model itself: the completed A, B, C, D equal the
    finite-difference Jacobian of x' = f(x, u), y = g(x, u) at the equilibrium."""
    h = 1e-6
    for alpha in grid(4):
        eq = any_model.equilibrium(alpha)
        x0 = np.array([eq[v] for v in any_model.states])
        u0 = np.array([eq[v] for v in any_model.inputs])
        lin = any_model.linearize(alpha)
        for j in range(len(x0)):
            dx = np.zeros_like(x0)
            dx[j] = h
            col_f = (any_model.state_derivative(x0 + dx, u0)
                     - any_model.state_derivative(x0 - dx, u0)) / (2 * h)
            col_g = (any_model.output(x0 + dx, u0) - any_model.output(x0 - dx, u0)) / (2 * h)
            np.testing.assert_allclose(lin.A[:, j], col_f, atol=JACOBIAN_TOL)
            np.testing.assert_allclose(lin.C[:, j], col_g, atol=JACOBIAN_TOL)
        for j in range(len(u0)):
            du = np.zeros_like(u0)
            du[j] = h
            col_f = (any_model.state_derivative(x0, u0 + du)
                     - any_model.state_derivative(x0, u0 - du)) / (2 * h)
            col_g = (any_model.output(x0, u0 + du) - any_model.output(x0, u0 - du)) / (2 * h)
            np.testing.assert_allclose(lin.B[:, j], col_f, atol=JACOBIAN_TOL)
            np.testing.assert_allclose(lin.D[:, j], col_g, atol=JACOBIAN_TOL)


def test_state_outputs_have_unit_rows(preset_nhc):
    lin = preset_nhc.linearize([0.3, 0.6])
    np.testing.assert_array_equal(lin.C[:2], np.eye(2))
    np.testing.assert_array_equal(lin.D[:2], np.zeros((2, 2)))
    assert lin.to_dict()["eigenvalues"][0] == [lin.eigenvalues[0].real, lin.eigenvalues[0].imag]


def test_fast_kernel_equals_the_numpy_equations(any_model):
    rng = np.random.default_rng(1)
    for _ in range(20):
        x, u = rng.uniform(0, 1, 2), rng.uniform(0, 1, 2)
        np.testing.assert_allclose(any_model._kernel.derivative(x.tolist(), u.tolist()),
                                   any_model.state_derivative(x, u), rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(any_model._kernel.output(x.tolist(), u.tolist()),
                                   any_model.output(x, u), rtol=1e-13, atol=1e-15)


def test_rk4_converges_at_fourth_order(any_model):
    """Halving the step divides the error by ~16 (classical RK4), and at the default step
    (one step per 0.01-s row) the error against a 1/8-step reference is below 1e-9."""
    t, wf, an = normalised_path("path12", dt_s=0.05)
    table = Table(time=t, W_f=wf, A_n=an)
    runs = {h: any_model.simulate(table, dt_max_s=h) for h in (0.05, 0.025, 0.0125, 0.05 / 16)}
    ref = runs[0.05 / 16]
    err = {h: max(np.max(np.abs(runs[h][o] - ref[o])) for o in any_model.outputs)
           for h in (0.05, 0.025, 0.0125)}
    assert 10 < err[0.05] / err[0.025] < 22
    assert 10 < err[0.025] / err[0.0125] < 22
    assert err[0.0125] < 1e-8


def test_steady_state_solves_the_manifold_for_scheduling_states(preset_nhc):
    u = np.array([0.37, 0.81])
    x = preset_nhc.steady_state(u)
    eq = preset_nhc.equilibrium([x[0], u[1]])
    assert abs(eq["W_f"] - u[0]) < 1e-11
    assert abs(eq["n_LC"] - x[1]) < 1e-15
    np.testing.assert_allclose(preset_nhc.state_derivative(x, u), 0.0, atol=1e-10)


def test_steady_state_without_root_in_the_domain_fails_clearly(preset_nhc):
    with pytest.raises(OutOfDomainError, match="no equilibrium for inputs W_f=5"):
        preset_nhc.steady_state([5.0, 0.5])


def test_steady_state_for_input_scheduling_is_the_manifold(preset_wf):
    x = preset_wf.steady_state([0.2, 0.4])
    eq = preset_wf.equilibrium([0.2, 0.4])
    assert x.tolist() == [eq["n_HC"], eq["n_LC"]]


def test_domain_policy_extrapolates_with_warning_then_fails(preset_wf, caplog):
    t = np.arange(0, 2.0, 0.01)
    slightly = Table(time=t, W_f=np.full(t.size, 1.05), A_n=np.full(t.size, 0.5))
    with caplog.at_level(logging.WARNING):
        preset_wf._warned_domain = False
        result = preset_wf.simulate(slightly)
    assert "outside the identified domain" in caplog.text
    assert np.all(np.isfinite(result["EPR"]))
    far = Table(time=t, W_f=np.full(t.size, 1.5), A_n=np.full(t.size, 0.5))
    with pytest.raises(OutOfDomainError, match=r"row 1 \(t=0 s\): input W_f = 1.5 "):
        preset_wf.simulate(far)


def test_simulate_rejects_bad_tables(preset_wf):
    with pytest.raises(InputDataError, match="lacks column.*A_n"):
        preset_wf.simulate(Table(time=np.arange(3.0), W_f=np.zeros(3)))
    with pytest.raises(InputDataError, match="non-finite"):
        preset_wf.simulate(Table(time=np.arange(3.0), W_f=np.array([0, np.nan, 0]),
                                 A_n=np.zeros(3)))


def test_simulate_holds_inputs_and_keeps_rows(preset_wf):
    t, wf, an = normalised_path("path1", dt_s=0.1)
    result = preset_wf.simulate(Table(time=t, W_f=wf, A_n=an))
    assert list(result) == ["time", "W_f", "A_n", "n_HC", "n_LC", "EPR"]
    assert result.n_rows == t.size
    np.testing.assert_array_equal(result["W_f"], wf)


@pytest.mark.parametrize("n_sub", [1, 3])
def test_vectorised_linear_path_equals_step_by_step_rk4(preset_wf, n_sub):
    """alpha = W_f, A_n takes the vectorised path; it must equal model.step repeated."""
    from eme_cosim.eme import integrate
    t, wf, an = normalised_path("path12-noise", dt_s=0.05)
    u = np.column_stack([wf, an])
    x0 = preset_wf.steady_state(u[0])
    dt = np.diff(t)
    fast = integrate.linear_rk4_path(preset_wf, x0, u, dt, np.full(dt.size, n_sub))
    x, slow = x0, [x0]
    for k in range(dt.size):
        for _ in range(n_sub):
            x = preset_wf.step(x, u[k], dt[k] / n_sub)
        slow.append(x)
    np.testing.assert_allclose(fast, np.array(slow), rtol=0, atol=1e-13)
    assert preset_wf._kernel.linear


def test_vectorised_outputs_equal_pointwise_outputs(any_model):
    rng = np.random.default_rng(2)
    x, u = rng.uniform(0, 1, (30, 2)), rng.uniform(0, 1, (30, 2))
    batch = any_model.outputs_along(x, u)
    for k in range(30):
        np.testing.assert_allclose(batch[k], any_model.output(x[k], u[k]), rtol=1e-13,
                                   atol=1e-15)


@pytest.mark.parametrize("n_sub", [1, 3])
@pytest.mark.parametrize("which", ["preset", "synthetic"])
def test_one_state_path_equals_step_by_step_rk4(preset_nhc, which, n_sub):
    """alpha = n_HC, A_n and n_LC, A_n take the row-collapsed path; it must equal
    model.step repeated."""
    from eme_cosim.eme import integrate
    from tests.eme.conftest import nlc_an_model
    model = preset_nhc if which == "preset" else nlc_an_model()
    assert model._kernel.one_state and not model._kernel.linear
    t, wf, an = normalised_path("path12-noise", dt_s=0.05)
    u = np.column_stack([wf, an])
    x0 = model.steady_state(u[0])
    dt = np.diff(t)
    fast = integrate.one_state_rk4_path(model, x0, u, dt, np.full(dt.size, n_sub))
    x, slow = x0, [x0]
    for k in range(dt.size):
        for _ in range(n_sub):
            x = model.step(x, u[k], dt[k] / n_sub)
        slow.append(x)
    np.testing.assert_allclose(fast, np.array(slow), rtol=0, atol=1e-13)


def test_a_diverging_model_fails_clearly():
    from eme_cosim.eme.model_file import model_from_dict, model_to_dict
    from tests.eme.conftest import load_preset
    data = model_to_dict(load_preset("paper_wf_an"))
    data["dynamic_coefficients"]["k_a13"] = 400.0        # violently unstable
    model = model_from_dict(data)
    t, wf, an = normalised_path("path1", dt_s=0.1)
    table = Table(time=t, W_f=wf, A_n=an)
    with pytest.raises(ModelFileError, match=r"unstable on its domain: A\(alpha\) has the "
                       r"eigenvalue 400\.\d+\+0j 1/s at alpha = \(W_f=1, A_n=0\)"):
        model.simulate(table)
    with pytest.raises(OutOfDomainError, match=r"the model diverged at row \d+ \(t=\S+ s\), "
                       r"after interval \d+ of 0\.1 s in 41 RK4 step\(s\) of 0\.00244 s: n_HC = "):
        model.simulate(table, allow_unstable=True)   # |lambda| 410 1/s: default step 1/410 s
