"""Linearisation: consistency with steady-state gains, step check, stability."""

import numpy as np
import pytest

from eme_cosim.engine.linearize import LIN_OUTPUTS


@pytest.fixture(scope="module")
def lin(engine):
    return engine.linearize(2.0, 0.29)


def test_shapes_and_names(lin):
    assert lin["A"].shape == (2, 2) and lin["B"].shape == (2, 2)
    assert lin["C"].shape == (len(LIN_OUTPUTS), 2) and lin["D"].shape == (len(LIN_OUTPUTS), 2)
    assert lin["states"] == ("n_HC", "n_LC") and lin["inputs"] == ("W_f", "A_n")
    assert lin["outputs"][:3] == ("EPR", "n_HC", "n_LC")


def test_state_outputs_are_identity(lin):
    assert np.allclose(lin["C"][1:3], np.eye(2), atol=1e-9)
    assert np.allclose(lin["D"][1:3], 0.0, atol=1e-9)


def test_step_check_passed(lin):
    assert all(v < 1e-3 for v in lin["step_check"].values())


def test_stable(lin):
    assert np.all(lin["eigenvalues"].real < 0)


def test_dc_gain_matches_steady_state_differences(engine, lin):
    """-A^-1 B (+D) must equal the finite-difference sensitivity of the steady states."""
    gain_x = -np.linalg.solve(lin["A"], lin["B"])
    gain_y = lin["C"] @ gain_x + lin["D"]
    h = np.array([1e-3, 1e-4])
    for j, (dw, da) in enumerate([(h[0], 0.0), (0.0, h[1])]):
        p = engine.steady_state(2.0 + dw, 0.29 + da)
        m = engine.steady_state(2.0 - dw, 0.29 - da)
        step = h[j]
        for i, name in enumerate(LIN_OUTPUTS):
            fd = (p[name] - m[name]) / (2 * step)
            assert gain_y[i, j] == pytest.approx(fd, rel=2e-3, abs=1e-6 * abs(p[name])), name


def test_normalised_matrices(engine, lin):
    sc = engine.scaling
    sx = np.array([sc.span("n_HC"), sc.span("n_LC")])
    assert np.allclose(lin["A_norm"], lin["A"] * sx[None, :] / sx[:, None])
    assert np.allclose(np.sort(np.linalg.eigvals(lin["A_norm"]).real),
                       np.sort(lin["eigenvalues"].real))
