"""Bad inputs: clear errors naming the variable, value and allowed range."""

import math

import pytest

from eme_cosim.errors import ConvergenceError, EmeCosimError, OutOfDomainError


@pytest.mark.parametrize("w_f,a_n,name", [(math.nan, 0.29, "W_f"), (math.inf, 0.29, "W_f"),
                                          (-1.0, 0.29, "W_f"), (2.0, math.nan, "A_n"),
                                          (2.0, -0.2, "A_n"), (2.0, 5.0, "A_n"),
                                          ("abc", 0.29, "W_f")])
def test_invalid_inputs_raise_out_of_domain(engine, w_f, a_n, name):
    with pytest.raises(OutOfDomainError) as info:
        engine.steady_state(w_f, a_n)
    msg = str(info.value)
    assert name in msg and "expected" in msg


def test_far_outside_rectangle_is_a_clear_error_or_a_valid_point(engine):
    for w_f, a_n in [(0.5, 0.29), (3.8, 0.29), (2.0, 0.12), (2.0, 0.55)]:
        try:
            op = engine.steady_state(w_f, a_n)
        except EmeCosimError as exc:
            assert isinstance(exc, (ConvergenceError, OutOfDomainError))
            assert "W_f" in str(exc)
        else:
            # a returned point is converged and on the maps
            assert max(abs(r) for r in op.residuals) < 1e-9
            assert not any(op.info["off_map"].values())


def test_convergence_error_carries_facts():
    from eme_cosim.engine.solver import BroydenNewton

    solver = BroydenNewton(1, max_iter=5)
    with pytest.raises(ConvergenceError) as info:
        solver.solve(lambda x: [x[0] ** 2 + 1.0], [1.0], {"W_f": 1.0})
    err = info.value
    assert err.inputs == {"W_f": 1.0}
    assert err.iterations >= 1 and len(err.residuals) == 1
