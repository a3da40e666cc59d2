"""Hermite (value and gradient) manifold fit: exact recovery, the weight's pull on the slope,
the held-out errors against brute-force refits, the order and weight selection."""

import numpy as np
import pytest

from eme_cosim.eme import manifold_fit as mf
from eme_cosim.eme import polynomial
from eme_cosim.errors import IdentificationError

NAMES = ("W_f", "A_n")
GRID = np.array([[w, a] for w in np.linspace(0, 1, 10) for a in np.linspace(0, 1, 10)])
BASES = np.random.default_rng(3).uniform(0.05, 0.95, size=(11, 2))


def poly(order, seed=0):
    """A random polynomial of total degree *order*: (values at x, gradients at x)."""
    exps = polynomial.exponents(2, order)
    coef = np.random.default_rng(seed).uniform(-1, 1, len(exps))
    return (coef, lambda x: polynomial.monomials(x, exps) @ coef,
            lambda x: polynomial.monomial_gradients(x, exps) @ coef)


@pytest.mark.parametrize("weight", [0.0, 0.05, 0.5, 5.0])
@pytest.mark.parametrize("order", [4, 6, 8])
def test_polynomial_of_the_fit_order_is_recovered_with_and_without_gradients(order, weight):
    coef, f, grad = poly(order)
    grads = mf.GradientData(BASES, {"v": grad(BASES)})
    got, rep = mf.fit_manifold(GRID, {"v": f(GRID)}, order, NAMES, grads, weight)
    np.testing.assert_allclose(list(got["v"].values()), coef, rtol=0, atol=1e-9)
    assert rep["variables"]["v"]["gradient_rmse"] < 1e-9
    assert rep["gradient_weight"] == weight and rep["gradient_points"] == len(BASES)


def test_gradient_data_pull_the_slope_toward_the_given_gradients():
    # values of a function an order-4 polynomial cannot follow, gradients of another
    f = lambda x: np.sin(4 * x[:, 0]) * np.cos(3 * x[:, 1])           # noqa: E731
    given = np.column_stack([np.full(len(BASES), 0.7), np.full(len(BASES), -0.4)])
    grads = mf.GradientData(BASES, {"v": given})
    errors, value_rmse = [], []
    for weight in (0.0, 0.05, 0.2, 1.0, 10.0):
        coef, rep = mf.fit_manifold(GRID, {"v": f(GRID)}, 4, NAMES, grads, weight)
        p = np.array(list(coef["v"].values()))
        slope = mf.gradient_design(BASES, 4) @ p
        errors.append(np.sqrt(np.mean((slope - given.ravel()) ** 2)))
        value_rmse.append(rep["variables"]["v"]["rmse"])
        assert rep["variables"]["v"]["gradient_rmse"] == pytest.approx(errors[-1], rel=1e-12)
    assert all(b < a for a, b in zip(errors, errors[1:]))              # monotone pull
    assert errors[-1] < 0.2 * errors[0]
    assert all(b > a for a, b in zip(value_rmse, value_rmse[1:]))      # bought with values
    # weight 0 is the values-only fit
    plain, _ = mf.fit_manifold(GRID, {"v": f(GRID)}, 4, NAMES)
    zero, _ = mf.fit_manifold(GRID, {"v": f(GRID)}, 4, NAMES, grads, 0.0)
    np.testing.assert_allclose(list(zero["v"].values()), list(plain["v"].values()), atol=1e-12)


@pytest.mark.parametrize("weight", [0.0, 0.3])
def test_held_out_errors_equal_brute_force_refits(weight):
    f = lambda x: np.exp(x[:, 0]) * (1 + x[:, 1] ** 3)                  # noqa: E731
    given = np.random.default_rng(5).normal(size=BASES.shape)
    grads = mf.GradientData(BASES, {"v": given})
    cv = mf.hermite_cv(GRID, {"v": f(GRID)}, grads, 5, weight, NAMES)["v"]
    v_err, g_err = [], []
    n, b_count = len(GRID), len(BASES)
    # the held-out rows leave the other rows' weights as they were: the refit's weight
    # compensates the mean over one row (point) fewer
    for i in range(n):
        keep = np.arange(n) != i
        coef, _ = mf.fit_manifold(GRID[keep], {"v": f(GRID[keep])}, 5, NAMES, grads,
                                  weight * np.sqrt(n / (n - 1)))
        p = np.array(list(coef["v"].values()))
        v_err.append(mf.design(GRID[i:i + 1], 5) @ p - f(GRID[i:i + 1]))
    for b in range(len(BASES)):
        keep = np.arange(len(BASES)) != b
        coef, _ = mf.fit_manifold(GRID, {"v": f(GRID)}, 5, NAMES, grads.subset(keep),
                                  weight * np.sqrt((b_count - 1) / b_count))
        p = np.array(list(coef["v"].values()))
        g_err.append(mf.gradient_design(BASES[b:b + 1], 5) @ p - given[b])
    assert cv["value"] == pytest.approx(np.sqrt(np.mean(np.square(v_err))), rel=1e-8)
    assert cv["gradient"] == pytest.approx(np.sqrt(np.mean(np.square(g_err))), rel=1e-8)


def test_selection_recovers_a_polynomial_and_scores_every_candidate():
    coef, f, grad = poly(6, seed=2)
    grads = mf.GradientData(BASES, {"v": grad(BASES), "w": 2 * grad(BASES)})
    values = {"v": f(GRID), "w": 2 * f(GRID)}
    order, weight, table = mf.select_hermite(GRID, values, grads, NAMES)
    assert order >= 6                      # orders 4, 5 leave errors of the coefficients' size
    assert len(table) == len(mf.HERMITE_ORDERS) * len(mf.GRADIENT_WEIGHTS)
    best = min(table, key=lambda r: r["score"])
    assert (best["order"], best["weight"]) == (order, weight)
    low = [r for r in table if r["order"] < 6]
    assert min(r["value"] for r in low) > 1e6 * max(r["value"] for r in table
                                                    if r["order"] >= 6)
    got, _ = mf.fit_manifold(GRID, values, order, NAMES, grads, weight)
    x = mf.design(GRID, order)
    np.testing.assert_allclose(x @ np.array(list(got["v"].values())), f(GRID), atol=1e-9)


def test_selection_skips_orders_the_steady_points_cannot_carry():
    few = GRID[::4]                                     # 25 points: order 6 has 28 terms
    _, f, grad = poly(4)
    grads = mf.GradientData(BASES, {"v": grad(BASES)})
    order, _, table = mf.select_hermite(few, {"v": f(few)}, grads, NAMES)
    assert order == 4 and 4 in {r["order"] for r in table} <= {4, 5}
    with pytest.raises(IdentificationError, match="no manifold order"):
        mf.select_hermite(few, {"v": f(few)}, grads, NAMES, orders=(7, 8))


@pytest.mark.parametrize("weight", [-0.5, float("nan"), float("inf"), "0.1"])
def test_a_bad_gradient_weight_is_refused_not_taken_as_zero(weight):
    """A negative or NaN weight used to fit the values alone, silently."""
    _, f, grad = poly(4)
    grads = mf.GradientData(BASES, {"v": grad(BASES)})
    with pytest.raises(IdentificationError, match="gradient_weight is .*; expected 'auto' or "
                                                  "a finite number >= 0"):
        mf.fit_manifold(GRID, {"v": f(GRID)}, 4, NAMES, grads, weight)


def test_gradients_missing_a_variable_are_named():
    _, f, grad = poly(4)
    grads = mf.GradientData(BASES, {"v": grad(BASES)})
    with pytest.raises(IdentificationError, match=r"no gradients of \['u'\]"):
        mf.fit_manifold(GRID, {"v": f(GRID), "u": f(GRID)}, 4, NAMES, grads, 0.1)
