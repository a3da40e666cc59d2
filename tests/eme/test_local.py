"""Local-model identification (issue 9, ``identify --method local``): recovery on synthetic
plants of dynamic degree 1, 2, 3, refusal of data that are not local-step data, and the
engine's Jacobian at a point between the base points.

Recovery tolerance (the issue's 1e-6): the local models are exact up to the Taylor remainder
of their quadratic fit (relative O(amplitude^2), cubic terms aliasing into the linear part) and
the Savitzky-Golay derivative estimate (O(dt^5) of the fastest response). Measured on the
degree-3 plants: with the path command's smallest steps (0.1 %) and 0.01-s samples the
coefficients come out within 7e-5 and the completed A..D within 2.8e-6 of the largest entry
(the remainder: 0.03 % steps give 1e-5, 0.01 % steps 4e-7, both at 0.005-s samples; 0.01 %
steps at 0.01-s samples stay at 1e-5, the derivative estimate). The recovery test therefore
shrinks the design's steps to 0.01 % of the range (:func:`tiny_steps`), samples every 5 ms
and holds 4 s (at 3 s the n_HC,A_n plant's slow state moves too little per step: 3.7e-6):
measured coefficients within 4.2e-7 and Jacobians within 3.1e-8, so ``COEF_TOL = JAC_TOL =
1e-6`` is the issue's figure with a margin of 2.4 on the worst case.
"""

import json

import numpy as np
import pytest

from eme_cosim.cli import main
from eme_cosim.data.paths import local_steps_path, normalised_path
from eme_cosim.data.table import Table
from eme_cosim.eme import local_fit
from eme_cosim.eme.identify import identify
from eme_cosim.eme.model_file import model_from_dict, model_to_dict
from eme_cosim.eme.structure import Structure
from eme_cosim.errors import IdentificationError
from tests.eme.conftest import load_preset
from tests.eme.test_identify import steady_of

JAC_TOL = 1e-6
COEF_TOL = 1e-6
UNIT = {"W_f": (0.0, 1.0), "A_n": (0.0, 1.0)}
POINTS = ([0.3, 0.4], [0.7, 0.6], [0.5, 0.5], [0.45, 0.8])


def plant_of(name, degree, seed=1):
    """A paper preset with terms of degree 2..*degree* added to every G and H entry."""
    doc = model_to_dict(load_preset(name))
    s = Structure(doc["states"], doc["inputs"], doc["outputs"], doc["alpha"], degree)
    rng = np.random.default_rng(seed)
    doc["dynamic_coefficients"] = {
        n: doc["dynamic_coefficients"].get(n, float(rng.uniform(-0.1, 0.1)))
        for n in s.dynamic_names()}
    doc["dynamic_degree"] = degree
    return model_from_dict(doc)


def tiny_steps(shrink=10, hold_s=4.0, dt_s=0.005):
    """The local-steps design on unit ranges with its 0.1 % steps shrunk *shrink* times
    around the base levels (below what the path command allows: a test-only design whose
    Taylor remainder is below 1e-8)."""
    path = local_steps_path(base=4, amplitude=0.001, hold_s=hold_s, dt_s=dt_s,
                            input_ranges=UNIT)
    levels = np.linspace(0.001, 0.999, 4)
    for name in ("W_f", "A_n"):
        values = np.asarray(path[name], dtype=float)
        base = levels[np.argmin(np.abs(values[:, None] - levels[None, :]), axis=1)]
        path[name] = base + (values - base) / shrink
    return path


@pytest.mark.parametrize("degree", [1, 2, 3])
@pytest.mark.parametrize("name", ["paper_wf_an", "paper_nhc_an"])
def test_local_mode_recovers_polynomial_dynamics(name, degree):
    plant = plant_of(name, degree)
    record = plant.simulate(tiny_steps(), dt_max_s=0.005)
    model = identify(steady_of(plant), [record], alpha=plant.alpha, em_order=plant.em_order,
                     scaling="none", validate=False, method="local", dynamic_degree=degree)
    assert model.dynamic_degree == degree
    assert model.fit["dynamics"]["local"]["groups"] == 16
    for key, value in plant.dynamic_coefficients.items():
        assert abs(model.dynamic_coefficients[key] - value) < COEF_TOL, key
    for alpha in POINTS:
        got, want = model.linearize(alpha), plant.linearize(alpha)
        for mat in "ABCD":
            ref = getattr(want, mat)
            assert np.max(np.abs(getattr(got, mat) - ref)) <= JAC_TOL * np.max(np.abs(ref)), \
                (mat, alpha)


def _unit_path(name):
    t, wf, an = normalised_path(name)
    return Table(time=t, W_f=wf, A_n=an)


def test_large_steps_only_are_no_local_data():
    plant = load_preset("paper_wf_an")
    record = plant.simulate(_unit_path("path12"), dt_max_s=0.0025)
    with pytest.raises(IdentificationError, match=r"dynamic data 1: no small steps \(input "
                       r"jumps of at most 0\.06 of the steady data's range\)"):
        identify(steady_of(plant), [record], alpha=plant.alpha, em_order=4, scaling="none",
                 validate=False, method="local")


def test_steps_between_the_limits_name_the_row_and_both_limits():
    plant = load_preset("paper_wf_an")
    path = local_steps_path(amplitude=0.001, input_ranges=UNIT)
    wf = np.asarray(path["W_f"]).copy()
    wf[4000:4300] += 0.08                     # one 8 % step: neither local nor a base move
    path["W_f"] = wf
    record = plant.simulate(path, dt_max_s=0.0025)
    with pytest.raises(IdentificationError) as info:
        identify(steady_of(plant), [record], alpha=plant.alpha, em_order=4, scaling="none",
                 validate=False, method="local")
    text = str(info.value)
    assert "row 4001 (t = 40 s): input 1 jumps by 0.08" in text
    assert "at most 0.06 (local)" in text and "0.1 or more as moves" in text


@pytest.mark.parametrize("amplitude", [7e-5, 2e-5])
def test_steps_below_the_plateau_threshold_are_refused(amplitude):
    """Steps smaller than SEGMENT_FLOOR of the record's range cut no plateau: they used to
    be fitted as held inputs (coefficients 98 % off, no error). Now refused, naming the row."""
    plant = load_preset("paper_wf_an")
    path = local_steps_path(amplitude=0.001, input_ranges=UNIT)
    wf = np.asarray(path["W_f"]).copy()
    wf[2000:2400] += amplitude                # one step far below the 1e-4 floor
    path["W_f"] = wf
    record = plant.simulate(path, dt_max_s=0.0025)
    with pytest.raises(IdentificationError) as info:
        identify(steady_of(plant), [record], alpha=plant.alpha, em_order=4, scaling="none",
                 validate=False, method="local")
    text = str(info.value)
    assert "row 2001 (t = 20 s): input 1 moves by" in text and "within a plateau" in text
    assert "needs inputs held between steps" in text


def test_too_few_base_points_for_the_degree():
    plant = load_preset("paper_wf_an")
    record = plant.simulate(local_steps_path(base=3, amplitude=0.001, input_ranges=UNIT),
                            dt_max_s=0.0025)
    with pytest.raises(IdentificationError, match=r"9 distinct base point\(s\); dynamic "
                       r"degree 3 has 10 coefficients per entry and needs at least 10"):
        identify(steady_of(plant), [record], alpha=plant.alpha, em_order=4, scaling="none",
                 validate=False, method="local", dynamic_degree=3)
    # degree 2 (6 coefficients) is identifiable from the same 9 base points
    model = identify(steady_of(plant), [record], alpha=plant.alpha, em_order=4,
                     scaling="none", validate=False, method="local", dynamic_degree=2)
    assert model.fit["dynamics"]["local"]["groups"] == 9


def test_cli_refuses_path12_for_the_local_method_and_writes_nothing(tmp_path, capsys):
    from eme_cosim.data.table import write_table
    plant = load_preset("paper_wf_an")
    steady = steady_of(plant)
    write_table(tmp_path / "steady.csv", steady)
    write_table(tmp_path / "dyn.csv", plant.simulate(_unit_path("path12"), dt_max_s=0.0025))
    out = tmp_path / "m.json"
    status = main(["identify", "--steady", str(tmp_path / "steady.csv"), "--dynamic",
                   str(tmp_path / "dyn.csv"), "--alpha", "W_f,A_n", "--scaling", "none",
                   "--method", "local", "--out", str(out)])
    err = capsys.readouterr().err
    assert status == 2 and "no small steps" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_local_steps_path_command(tmp_path):
    out = tmp_path / "ls.csv"
    assert main(["paths", "local-steps", "--out", str(out), "--base", "2", "--hold", "1"]) == 0
    from eme_cosim.data.table import read_table
    table = read_table(out)
    expected = local_steps_path(base=2, hold_s=1.0)
    assert len(table["time"]) == len(expected["time"]) == 4 * 11 * 100 + 1
    assert np.allclose(table["W_f"], expected["W_f"]) and np.allclose(table["A_n"],
                                                                       expected["A_n"])
    assert main(["paths", "local-steps", "--out", str(out), "--amplitude", "0.2"]) == 2


@pytest.mark.slow
def test_engine_jacobian_between_base_points():
    """Degree 3 from 4 x 4 base points (2-s holds, 352 s of engine time): at two points that
    are no base point both eigenvalues within 5 % of ``engine.linearize`` (measured <= 2.7 %)."""
    from eme_cosim.engine import load_turbofan
    from eme_cosim.engine.grid import steady_grid
    from eme_cosim.study.jacobian_check import compare_point
    engine = load_turbofan()
    steady = steady_grid(engine)
    path = local_steps_path(base=4, hold_s=2.0)
    record = engine.simulate(path["time"], path["W_f"], path["A_n"])
    for alpha in (["n_HC", "A_n"], ["W_f", "A_n"]):
        model = identify(steady, [record], alpha, method="local", dynamic_degree=3,
                         validate=False)
        for w, a in ((0.35, 0.6), (0.6, 0.3)):
            lin = engine.linearize(engine.scaling.to_phys("W_f", w),
                                   engine.scaling.to_phys("A_n", a))
            errors = compare_point(model, lin, engine.scaling)["eigenvalue_relative_error"]
            assert max(errors) < 0.05, (alpha, w, a, errors)


def test_rank_deficiency_advice_names_what_the_base_points_miss():
    """Base points on a line (A_n's base level the same everywhere): enough of them for the
    count check, but stage 2 cannot separate the A_n terms; the advice is about base points,
    not the paper method's paths."""
    plant = load_preset("paper_wf_an")
    path = local_steps_path(base=3, amplitude=0.001, hold_s=1.0, input_ranges=UNIT)
    an = np.asarray(path["A_n"], dtype=float)
    levels = np.linspace(0.001, 0.999, 3)
    path["A_n"] = 0.5 + an - levels[np.argmin(np.abs(an[:, None] - levels), axis=1)]
    record = plant.simulate(path, dt_max_s=0.0025)
    with pytest.raises(IdentificationError) as info:
        identify(steady_of(plant), [record], alpha=plant.alpha, em_order=4, scaling="none",
                 validate=False, method="local", dynamic_degree=1)
    text = str(info.value)
    assert "rank deficient" in text and "dn_HC*A_n" in text
    assert "no two base points differ in A_n" in text and "--dynamic-degree" in text
    assert "path1" not in text


def test_eigen_weighted_stage2_trades_entries_for_eigenvalues():
    """Stage 2's eigenvalue term: local models whose G is not affine in alpha, fitted at
    degree 1. Plain least squares of the entries leaves the base points' eigenvalues off;
    the weighted refit brings the worst one down, and weight 0 is the plain fit."""
    from eme_cosim.eme import local_fit
    s = Structure(("n_HC", "n_LC"), ("W_f", "A_n"), ("n_HC", "n_LC", "EPR"), ("W_f", "A_n"), 1)
    grid = np.array([[a, b] for a in (0.0, 0.5, 1.0) for b in (0.0, 0.5, 1.0)])
    models = [{"alpha": a, "G": np.array([[-8.0 - 3.0 * a[0] ** 2, 2.0],
                                           [1.7, -4.0 + 2.5 * a[0] * a[1]]])} for a in grid]
    phi = s.dynamic_basis(grid)
    flat, *_ = np.linalg.lstsq(phi, np.array([m["G"].ravel() for m in models]), rcond=None)
    kg = flat.T.reshape(2, 2, -1)
    grads = np.zeros((len(grid), 3, 2))         # alpha = the inputs: A is G's state columns

    def worst(k):
        g = np.einsum("ijt,bt->bij", k, phi)
        got = np.sort(np.linalg.eigvals(g).real, axis=1)
        want = np.sort(np.linalg.eigvals(np.array([m["G"] for m in models])).real, axis=1)
        return np.max(np.abs(got - want) / np.abs(want))

    refit = local_fit.eigen_weighted(s, kg, models, grads, weight=5.0)
    assert worst(refit) < 0.5 * worst(kg), (worst(refit), worst(kg))
    assert local_fit.eigen_weighted(s, kg, models, grads, weight=0) is kg


def _segment_steps(plant_alpha_is_inputs, shrink=10, hold_s=4.0, dt_s=0.005):
    """Tiny local steps around 5 base points on a diagonal segment (unit ranges)."""
    path = local_steps_path(amplitude=0.001, hold_s=hold_s, dt_s=dt_s, input_ranges=UNIT,
                            segment=[0.1, 0.7, 0.9, 0.3], segment_points=5)
    from eme_cosim.data.paths import segment_base_points
    bases = segment_base_points([0.1, 0.7, 0.9, 0.3], 5)
    w, a = (np.asarray(path[n], dtype=float) for n in ("W_f", "A_n"))
    k = np.argmin(np.abs(w[:, None] - bases[None, :, 0]) + np.abs(a[:, None] - bases[None, :, 1]),
                  axis=1)
    path["W_f"] = bases[k, 0] + (w - bases[k, 0]) / shrink
    path["A_n"] = bases[k, 1] + (a - bases[k, 1]) / shrink
    return path


@pytest.mark.parametrize("weight", [0.0, 0.5, "auto"])
@pytest.mark.parametrize("name", ["paper_wf_an", "paper_nhc_an"])
def test_gradient_steps_recover_a_polynomial_manifold(name, weight):
    """The local DC gains of a plant whose manifold is a polynomial of the fit's order are
    its gradient: the Hermite fit recovers the manifold with and without them (the DC gains
    are within ~1e-7, the Taylor remainder of the tiny steps)."""
    plant = plant_of(name, 1)
    steps = plant.simulate(_segment_steps(True), dt_max_s=0.005)
    model = identify(steady_of(plant), [plant.simulate(tiny_steps(), dt_max_s=0.005)],
                     alpha=plant.alpha, em_order=plant.em_order, scaling="none",
                     validate=False, method="local", gradient_steps=[steps],
                     gradient_weight=weight)
    rep = model.fit["manifold"]
    assert rep["gradient_points"] == 5 and len(rep["gradient_base_points"]) == 5
    assert (rep["gradient_selection"] is None) == (weight != "auto")
    for var in model.structure.em_vars:
        assert rep["variables"][var]["gradient_rmse"] < 1e-6, var
    if weight != "auto":
        assert model.em_order == plant.em_order
        for var, table in plant.em_coefficients.items():
            for key, value in table.items():
                assert abs(model.em_coefficients[var][key] - value) < 1e-6, key
    for alpha in POINTS:
        np.testing.assert_allclose(model.em_gradient(alpha), plant.em_gradient(alpha),
                                   atol=1e-6)
        got, want = model.equilibrium(alpha), plant.equilibrium(alpha)
        assert max(abs(got[v] - want[v]) for v in want) < 1e-7


def test_gradient_weight_is_checked():
    plant = plant_of("paper_wf_an", 1)
    record = plant.simulate(tiny_steps(), dt_max_s=0.005)
    with pytest.raises(IdentificationError, match="gradient_weight is -1.0; expected 'auto' "
                                                  "or a finite number >= 0"):
        identify(steady_of(plant), [record], alpha=plant.alpha, scaling="none",
                 validate=False, method="local", gradient_steps=[record],
                 gradient_weight=-1.0)


def test_segment_base_points_are_visited_by_large_moves():
    from eme_cosim.data.paths import segment_base_points
    pts = segment_base_points([0.1, 0.6, 0.9, 0.4], 11)
    # every point of the line, PLA 0, 0.1, ..., 1, once
    pla = np.sort((pts[:, 0] - 0.1) / 0.8)
    np.testing.assert_allclose(pla, np.linspace(0, 1, 11), atol=1e-12)
    np.testing.assert_allclose(pts[:, 1], 0.6 - 0.2 * (pts[:, 0] - 0.1) / 0.8, atol=1e-12)
    moves = np.max(np.abs(np.diff(pts, axis=0)), axis=1)
    assert moves.min() == pytest.approx(0.4)      # 5 spacings of 0.08 in W_f
    assert len(local_steps_path(segment=[0.1, 0.6, 0.9, 0.4])["time"]) == 11 * 11 * 150 + 1
    from eme_cosim.errors import InputDataError
    with pytest.raises(InputDataError, match="segment is .*within 0.02 .. 0.98"):
        local_steps_path(segment=[0.0, 0.6, 0.9, 0.4])


def test_local_steps_segment_and_gradient_steps_commands(tmp_path, capsys):
    out = tmp_path / "line.csv"
    assert main(["paths", "local-steps", "--out", str(out), "--segment", "0.1,0.6,0.9,0.4",
                 "--segment-points", "3", "--hold", "1"]) == 0
    from eme_cosim.data.table import read_table
    expected = local_steps_path(segment=[0.1, 0.6, 0.9, 0.4], segment_points=3, hold_s=1.0)
    table = read_table(out)
    assert np.allclose(table["W_f"], expected["W_f"]) and np.allclose(table["A_n"],
                                                                       expected["A_n"])
    assert main(["paths", "local-steps", "--out", str(out), "--segment", "0.1,0.6"]) == 2
    assert main(["identify", "--steady", "s.csv", "--dynamic", "d.csv", "--alpha", "W_f,A_n",
                 "--out", str(tmp_path / "m.json"), "--gradient-weight", "-2"]) == 2
    assert "--gradient-weight" in capsys.readouterr().err


@pytest.mark.parametrize("text", ["-2", "inf", "abc"])
def test_cli_gradient_weight_takes_identify_rule(text, tmp_path, capsys):
    """``--gradient-weight`` is checked by identify's own rule: the same expectation."""
    assert main(["identify", "--steady", "s.csv", "--dynamic", "d.csv", "--alpha", "W_f,A_n",
                 "--out", str(tmp_path / "m.json"), "--gradient-weight", text]) == 2
    err = capsys.readouterr().err
    assert "--gradient-weight" in err and "expected 'auto' or a finite number >= 0" in err


def _singular_group():
    """One group whose n_HC derivative is exactly zero: an exactly singular local A."""
    s = Structure(("n_HC", "n_LC"), ("W_f", "A_n"), ("n_HC", "n_LC", "EPR"), ("W_f", "A_n"), 1)
    rng = np.random.default_rng(3)
    z = rng.normal(size=(200, 4))
    xdot = np.column_stack([np.zeros(200), z @ [0.3, -1.0, 0.5, 0.2]])
    y_only = (z @ [0.1, 0.2, 0.3, 0.4])[:, None]
    alpha = np.tile([0.4, 0.6], (200, 1))
    return s, (alpha, z, xdot, y_only, np.zeros(200, dtype=int))


def test_local_models_without_gradient_steps_do_not_need_a_regular_a():
    """A plain --method local does not use DC gains: a singular local A is no error there."""
    s, args = _singular_group()
    (model,) = local_fit.local_models(s, *args)
    assert "dc" not in model and np.all(model["G"][0] == 0.0)


def test_dc_gains_of_a_singular_local_a_name_the_base_point():
    s, args = _singular_group()
    with pytest.raises(IdentificationError, match=r"alpha = \(W_f=0.4, A_n=0.6\).*singular"):
        local_fit.local_models(s, *args, gradients=True)
