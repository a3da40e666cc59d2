"""Identification on synthetic plants: exact recovery, reproduction, noise, bad input.

The plants are known EME models (the paper presets and a third scheduling kind); their steady
points are exact manifold points and their dynamic data are RK4 simulations with a 4x finer
internal step than the 0.01-s sampling (integration error ~1e-12, negligible).

Tolerances:
- manifold coefficients: ``EM_TOL = 1e-9`` absolute. The steady data are exact polynomial
  values, so the least-squares fit is exact up to the conditioning of the order-4 design
  (~1e3) times round-off; observed ~3e-14.
- dynamic coefficients: ``DYN_TOL = 2e-4`` absolute (~1e-4 of the largest coefficient,
  which is ~2-4). The only error source is the derivative estimate: the one-sided
  Savitzky-Golay fits right after each step have a truncation error ~1e-5 of x'; observed
  3e-5 (alpha = n_HC, A_n) and 1e-6 (alpha = W_f, A_n). The output rows (C, D) need no
  derivative and are exact: ``OUT_TOL = 1e-9``.
"""

import logging
import os

import numpy as np
import pytest

from eme_cosim.data.paths import normalised_path
from eme_cosim.data.table import Table
from eme_cosim.eme import metrics, stability
from eme_cosim.eme.identify import identify
from eme_cosim.eme.model_file import model_from_dict, model_to_dict
from eme_cosim.errors import IdentificationError
from tests.eme.conftest import grid, load_preset, nlc_an_model

EM_TOL = 1e-9
DYN_TOL = 2e-4
OUT_TOL = 1e-9


def path_table(name, **kw):
    t, wf, an = normalised_path(name, **kw)
    return Table(time=t, W_f=wf, A_n=an)


def steady_of(plant, points=10):
    """Exact steady points of *plant* on a grid over its alpha domain."""
    alphas = grid(points)
    return Table((v, np.array([plant.equilibrium(a)[v] for a in alphas]))
                 for v in plant.variables)


def dynamic_of(plant, name, **kw):
    return plant.simulate(path_table(name, **kw), dt_max_s=0.0025)


PLANTS = {"paper_nhc_an": lambda: load_preset("paper_nhc_an"),
          "paper_wf_an": lambda: load_preset("paper_wf_an"),
          "synthetic_nlc_an": nlc_an_model}


@pytest.fixture(scope="module", params=sorted(PLANTS))
def identified(request):
    plant = PLANTS[request.param]()
    model = identify(steady_of(plant), [dynamic_of(plant, "path12")], alpha=plant.alpha,
                     em_order=plant.em_order, scaling="none", validate=False)
    return plant, model


def test_manifold_is_recovered_exactly(identified):
    plant, model = identified
    for var, coefs in plant.em_coefficients.items():
        for name, value in coefs.items():
            assert abs(model.em_coefficients[var][name] - value) < EM_TOL, name


def test_dynamic_coefficients_are_recovered(identified):
    plant, model = identified
    for name, value in plant.dynamic_coefficients.items():
        tol = OUT_TOL if name[2] in "cd" else DYN_TOL
        assert abs(model.dynamic_coefficients[name] - value) < tol, name


def test_identified_model_reproduces_the_plant_on_another_path(identified):
    """path3 (ramps and off-diagonal plateaus) was not used for identification."""
    plant, model = identified
    table = path_table("path3")
    ref, sim = plant.simulate(table), model.simulate(table)
    for out in plant.outputs:
        assert metrics.max_abs(ref[out], sim[out]) < 1e-4, out


def test_fit_report_has_the_papers_quantities(identified):
    _, model = identified
    em = model.fit["manifold"]
    for var in model.structure.em_vars:
        assert set(em["variables"][var]) == {"rmse", "error_min", "error_max", "max_abs"}
        assert em["variables"][var]["max_abs"] < 1e-10
    assert model.fit["dynamics"]["condition_number"] > 1
    assert model.fit["stability"]["stable"]
    assert model.fit["stability"]["dense_points"] == 41 * 41


def test_noisy_input_data_still_give_a_good_model():
    """Paper Section 3.4: noise (std 0.01) on both inputs at every sample of path12; the
    model identified from it still has R^2 > 0.99 on the clean path12."""
    plant = load_preset("paper_nhc_an")
    noisy = dynamic_of(plant, "path12-noise", seed=3)
    model = identify(steady_of(plant), [noisy], alpha=plant.alpha, scaling="none",
                     validate=False)
    clean = path_table("path12")
    ref, sim = plant.simulate(clean), model.simulate(clean)
    for out in plant.outputs:
        assert metrics.r2(ref[out], sim[out]) > 0.99, out


def test_several_dynamic_records_and_minmax_scaling():
    """Physical-looking data: the min-max normalisation is stored and round-trips; two
    records (path1, path2) together identify what path12 does."""
    plant = load_preset("paper_wf_an")
    ranges = {"W_f": (1.5906, 2.4060), "A_n": (0.2577, 0.3144), "n_HC": (9000.0, 12000.0),
              "n_LC": (6000.0, 9500.0), "EPR": (1.2, 2.8)}

    def phys(table):
        return Table((k, v if k == "time" else ranges[k][0] + v * (ranges[k][1] - ranges[k][0]))
                     for k, v in table.items())

    steady = phys(steady_of(plant))
    model = identify(steady, [phys(dynamic_of(plant, "path1")), phys(dynamic_of(plant, "path2"))],
                     alpha=["W_f", "A_n"], validate=False)
    assert model.scaling.ranges["W_f"] == pytest.approx(ranges["W_f"], abs=1e-12)
    ref, sim = phys(plant.simulate(path_table("path3"))), model.simulate(
        phys(path_table("path3")))
    for out in plant.outputs:
        err = metrics.max_abs(model.scaling.to_norm(out, ref[out]),
                              model.scaling.to_norm(out, sim[out]))
        assert err < 1e-4, out
    again = model_from_dict(model_to_dict(model))
    assert again.scaling.ranges == model.scaling.ranges


def test_cross_validation_picks_the_true_order():
    plant = nlc_an_model()          # order 2
    model = identify(steady_of(plant), [dynamic_of(plant, "path12", dt_s=0.02)],
                     alpha=plant.alpha, scaling="none", cv_order=True, validate=False)
    assert model.em_order == 2
    assert "cv_loo_rmse" in model.fit["manifold"]


def _near_unstable_plant():
    data = model_to_dict(load_preset("paper_wf_an"))
    data["dynamic_coefficients"]["k_a43"] = -1.76     # det A(0, 0) -> ~0: slow mode ~ -0.01
    return model_from_dict(data)


def test_enforce_stability_keeps_a_margin():
    plant = _near_unstable_plant()
    worst_plant = stability.stability_report(plant)["dense_worst_real"]
    assert -0.05 < worst_plant < 0
    steady = steady_of(plant)
    dyn = [dynamic_of(plant, "path12", dt_s=0.02)]
    free = identify(steady, dyn, alpha=plant.alpha, scaling="none", validate=False)
    assert free.fit["stability"]["dense_worst_real"] > -0.05
    forced = identify(steady, dyn, alpha=plant.alpha, scaling="none", validate=False,
                      enforce_stability=True)
    assert forced.fit["stability"]["dense_worst_real"] < -0.05 + 1e-6
    assert forced.fit["dynamics"]["enforce_stability"]["violations_before"] >= 1


def test_unstable_model_gets_a_loud_warning(caplog):
    data = model_to_dict(load_preset("paper_wf_an"))
    data["dynamic_coefficients"]["k_a13"] = 1.0
    model = model_from_dict(data)
    with caplog.at_level(logging.WARNING):
        report = stability.stability_report(model)
    assert not report["stable"] and report["dense_worst_real"] > 0
    assert "UNSTABLE EME MODEL" in caplog.text


# ------------------------------------------------------------------------- bad input
@pytest.fixture(scope="module")
def wf_data():
    plant = load_preset("paper_wf_an")
    return plant, steady_of(plant), dynamic_of(plant, "path12", dt_s=0.02)


def test_too_few_steady_points(wf_data):
    plant, _, dyn = wf_data
    steady = steady_of(plant, points=3)          # 9 points < 15 coefficients
    with pytest.raises(IdentificationError, match="9 point.*at least 15"):
        identify(steady, [dyn], alpha=plant.alpha, scaling="none")


def test_alpha_not_among_states_or_inputs(wf_data):
    plant, steady, dyn = wf_data
    with pytest.raises(IdentificationError, match="EPR are neither states nor inputs"):
        identify(steady, [dyn], alpha=["EPR", "A_n"], scaling="none")
    with pytest.raises(IdentificationError, match="alpha has 1 name"):
        identify(steady, [dyn], alpha=["W_f"], scaling="none")


def test_nan_row_is_named(wf_data):
    plant, steady, dyn = wf_data
    bad = Table((k, v.copy()) for k, v in steady.items())
    bad["EPR"][4] = np.nan
    with pytest.raises(IdentificationError, match="column EPR, row 5.*not finite"):
        identify(bad, [dyn], alpha=plant.alpha, scaling="none")


def test_constant_column_is_named(wf_data):
    plant, steady, dyn = wf_data
    bad = Table((k, v.copy()) for k, v in steady.items())
    bad["EPR"][:] = 1.0
    with pytest.raises(IdentificationError, match="column EPR is constant"):
        identify(bad, [dyn], alpha=plant.alpha, scaling="minmax")
    bad = Table((k, v.copy()) for k, v in steady.items())
    bad["A_n"][:] = 0.5
    with pytest.raises(IdentificationError, match="A_n is constant"):
        identify(bad, [dyn], alpha=plant.alpha, scaling="none")


def test_missing_column_is_named(wf_data):
    plant, steady, dyn = wf_data
    short = Table((k, v) for k, v in dyn.items() if k != "n_LC")
    with pytest.raises(IdentificationError, match="dynamic data 1: missing column.*n_LC"):
        identify(steady, [short], alpha=plant.alpha, scaling="none")


def test_a_single_diagonal_is_rank_deficient(wf_data):
    """Along path1 W_f = A_n, so the alpha_1 and alpha_2 terms cannot be told apart (the
    paper: "neither Path 1 nor Path 2 alone can identify stable dynamic parameters")."""
    plant, steady, _ = wf_data
    dyn = dynamic_of(plant, "path1", dt_s=0.02)
    expected = r"rank deficient.*2 unexcited.*dn_HC\*W_f, dn_HC\*A_n.*k_a11, k_a12"
    with pytest.raises(IdentificationError, match=expected):
        identify(steady, [dyn], alpha=plant.alpha, scaling="none")


def test_stability_survey_stays_inside_the_steady_hull():
    """With states in alpha the steady points do not fill their bounding box; corners
    outside their convex hull are not surveyed."""
    domain = {"n_HC": (0.0, 1.0), "A_n": (0.0, 1.0)}
    triangle = np.array([[0, 0], [1, 0], [0, 1], [0.2, 0.2]], dtype=float)
    grid = stability.survey_grid(domain, ("n_HC", "A_n"), triangle, points=11)
    assert len(grid) == 66                      # points with i + j <= 10 on the 11 x 11 grid
    assert np.all(grid.sum(axis=1) <= 1 + 1e-12)
    full = stability.survey_grid(domain, ("n_HC", "A_n"), None, points=11)
    assert len(full) == 121


def test_near_rank_deficiency_warns_with_the_condition_number(caplog):
    """Regressors that are nearly but not exactly collinear: a warning naming the condition
    number, not an error."""
    from eme_cosim.eme import dynamic_fit
    from eme_cosim.eme.structure import Structure
    s = Structure(["n_HC", "n_LC"], ["W_f", "A_n"], ["n_HC", "n_LC", "EPR"], ["W_f", "A_n"])
    rng = np.random.default_rng(0)
    alpha = rng.uniform(0, 1, (500, 2))
    alpha[:, 1] = alpha[:, 0] + 1e-7 * rng.standard_normal(500)   # almost one diagonal
    dz = rng.standard_normal((500, 2))
    with caplog.at_level(logging.WARNING):
        cond = dynamic_fit._check_rank(dynamic_fit.regressors(alpha, dz), s)
    assert 1e6 < cond < 1e10
    assert "ill conditioned (condition number" in caplog.text


# ----------------------------------------------------------------- plateau-end correction
def _long_plateau_path(hold_s=40.0, dt_s=0.01):
    """path12's levels with plateaus long enough for the presets' slow modes to settle."""
    levels = np.arange(9) / 8.0
    wf = np.concatenate([levels, levels])
    an = np.concatenate([levels, levels[::-1]])
    n = int(round(hold_s / dt_s))
    wf, an = np.append(np.repeat(wf, n), wf[-1]), np.append(np.repeat(an, n), an[-1])
    return Table(time=np.arange(wf.size) * dt_s, W_f=wf, A_n=an)


@pytest.mark.parametrize("preset", ["paper_wf_an", "paper_nhc_an"])
def test_settle_correction_removes_the_manifold_error_bias(preset):
    """A manifold of too low an order (2 for a quartic plant) leaves errors ~1e-2 at the
    plateaus' equilibria. Uncorrected, the settled rows (x' = 0 at dz = that error) bias the
    dynamic coefficients by O(1); corrected, the state rows come back to the derivative
    estimate's accuracy when alpha is constant on a plateau (W_f, A_n); when alpha moves with
    a state (n_HC, A_n) the error taken at the plateau's end is only an approximation along
    the transient (measured: 3.73 -> 1.59 for order 2, 2.38 -> 0.83 for order 3)."""
    plant = load_preset(preset)
    steady = steady_of(plant)
    dyn = plant.simulate(_long_plateau_path(), dt_max_s=0.0025)
    errors = {}
    for correction in (False, True):
        model = identify(steady, [dyn], alpha=plant.alpha, em_order=2, scaling="none",
                         validate=False, settle_correction=correction)
        errors[correction] = max(abs(model.dynamic_coefficients[k] - v)
                                 for k, v in plant.dynamic_coefficients.items()
                                 if k[2] in "ab")
        info = model.fit["dynamics"]["settle_correction"]
        assert info["enabled"] is correction
    assert info["corrected"] == info["plateaus"] == 18
    assert errors[False] > 0.5
    if preset == "paper_wf_an":
        assert errors[True] < DYN_TOL
    else:
        assert errors[True] < errors[False] / 2


def test_settle_correction_keeps_exact_data_exact():
    """With the plant's own manifold order the correction changes nothing measurable."""
    plant = load_preset("paper_wf_an")
    model = identify(steady_of(plant), [plant.simulate(_long_plateau_path(),
                                                       dt_max_s=0.0025)],
                     alpha=plant.alpha, em_order=plant.em_order, scaling="none",
                     validate=False)
    assert model.fit["dynamics"]["settle_correction"]["corrected"] == 18
    for name, value in plant.dynamic_coefficients.items():
        tol = OUT_TOL if name[2] in "cd" else DYN_TOL
        assert abs(model.dynamic_coefficients[name] - value) < tol, name


# ------------------------------------------------------------ untrusted data (issue 15)
def _copy(table):
    return Table((k, np.array(v, dtype=float)) for k, v in table.items())


@pytest.mark.parametrize("scaling", ["none", "minmax"])
@pytest.mark.parametrize("where,column", [("steady", "n_LC"), ("steady", "EPR"),
                                          ("dynamic", "n_LC"), ("dynamic", "EPR")])
def test_constant_state_or_output_column_is_refused(wf_data, scaling, where, column):
    """Used to give a model with R² -inf (or -2e31) on that column, labelled stable."""
    plant, steady, dyn = wf_data
    steady, dyn = _copy(steady), _copy(dyn)
    (steady if where == "steady" else dyn)[column][:] = 0.5
    source = "steady data" if where == "steady" else "dynamic data 1"
    with pytest.raises(IdentificationError, match=f"{source}: column {column} is constant"):
        identify(steady, [dyn], alpha=plant.alpha, scaling=scaling)


@pytest.mark.parametrize("where", ["steady", "dynamic"])
def test_duplicated_column_is_refused_by_name(wf_data, where):
    plant, steady, dyn = wf_data
    steady, dyn = _copy(steady), _copy(dyn)
    table = steady if where == "steady" else dyn
    table["n_LC"] = table["n_HC"].copy()
    with pytest.raises(IdentificationError, match="columns n_HC and n_LC are identical"):
        identify(steady, [dyn], alpha=plant.alpha, scaling="none")


@pytest.mark.parametrize("rows", [1, 2])
def test_too_short_dynamic_record_is_a_clear_error(wf_data, rows):
    """Used to be a numpy ValueError (cannot reshape array of size 0)."""
    plant, steady, dyn = wf_data
    short = Table((k, v[:rows].copy()) for k, v in dyn.items())
    with pytest.raises(IdentificationError, match=f"dynamic data 2: {rows} row"):
        identify(steady, [dyn, short], alpha=plant.alpha, scaling="none")


@pytest.mark.parametrize("order,fragment", [(11, "em_order is 11; expected at most 10"),
                                            (100000, "em_order is 100000; expected at most"),
                                            (-1, "em_order is -1; expected an integer >= 0"),
                                            (2.5, "em_order is 2.5")])
def test_em_order_is_bounded_before_fitting(wf_data, order, fragment):
    """em_order 1e5 used to exhaust memory after 13-27 s."""
    plant, steady, dyn = wf_data
    with pytest.raises(IdentificationError, match=fragment):
        identify(steady, [dyn], alpha=plant.alpha, scaling="none", em_order=order)


def test_one_scheduling_variable_survey_grid():
    """Found by tests/test_fuzz.py (identify --alpha W_f --inputs W_f): the convex hull of
    one-dimensional steady points was a scipy ValueError (Need at least 2-D data)."""
    points = np.linspace(0.2, 0.8, 7)[:, None]
    grid = stability.survey_grid({"W_f": (0.2, 0.8)}, ("W_f",), points, points=5)
    np.testing.assert_allclose(grid[:, 0], [0.2, 0.35, 0.5, 0.65, 0.8])


def test_identify_compiles_nothing(tmp_path, monkeypatch):
    """identify's validation simulates with the Python integrator: with a compiler on PATH
    (a fake one that records its calls), nothing is compiled and no cache is written."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    calls = tmp_path / "calls.log"
    for name in ("cc", "gcc"):
        fake = bin_dir / name
        fake.write_text(f"#!/bin/sh\necho \"$@\" >> '{calls}'\nexit 1\n")
        fake.chmod(0o755)
    monkeypatch.setenv("CC", str(bin_dir / "cc"))
    monkeypatch.setenv("PATH", f"{bin_dir}:{os.environ['PATH']}")
    cache = tmp_path / "cache"
    monkeypatch.setenv("EME_COSIM_CACHE", str(cache))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    plant = load_preset("paper_nhc_an")
    model = identify(steady_of(plant), [dynamic_of(plant, "path12")], alpha=plant.alpha,
                     em_order=plant.em_order, scaling="none", validate=True)
    validation = model.fit["validation"]
    assert validation and "error" not in validation[0]
    assert not calls.exists(), calls.read_text()
    assert not cache.exists() and not (tmp_path / "xdg").exists()


def test_domain_ends_within_rounding_of_a_given_normalisation_are_its_ends():
    """A shared normalisation (envelope family members) meets data corrected to it: the grid's
    lowest corrected fuel flow is lo * k / k, an ulp off lo, normalised 2.7e-16; the domain
    end is then 0, not 2.7e-16 (else W_f = 0 is 'outside the identified domain')."""
    from eme_cosim.data.scaling import Normalisation
    from eme_cosim.eme.identify import identified_domain
    norm = Normalisation({"W_f": (1.5906, 2.406), "A_n": (0.2577, 0.3144)})
    lo, k = 1.5906, 0.2237
    w_f = np.array([lo * k / k, 2.0, 2.406 * k / k])
    assert norm.to_norm("W_f", w_f)[0] != 0.0          # the rounding this is about
    alpha = np.column_stack([norm.to_norm("W_f", w_f), [0.1, 0.5, 0.999999]])
    assert identified_domain(alpha, ("W_f", "A_n"), norm) == {"W_f": [0.0, 1.0],
                                                              "A_n": [0.1, 0.999999]}
    assert identified_domain(alpha, ("W_f", "A_n"), None)["W_f"][0] == alpha[0, 0]


def test_a_scheduling_states_domain_holds_the_models_own_equilibria(caplog):
    """alpha = n_HC, A_n with an inexact manifold (the steady data perturbed): the model's
    equilibrium at a steady point's inputs lies off the data's n_HC, and the domain is
    widened to hold every one of them (the envelope family's steady states at the input
    rectangle's edge were reported as extrapolations); the input A_n keeps the data's range,
    and exact data keep the data's range to the Newton tolerance."""
    plant = load_preset("paper_nhc_an")
    steady = steady_of(plant)
    rng = np.random.default_rng(4)
    perturbed = Table((c, steady[c] + (rng.normal(0.0, 2e-3, steady.n_rows)
                                       if c in ("W_f", "n_LC", "EPR") else 0.0))
                      for c in steady)
    dyn = [dynamic_of(plant, "path12")]
    model = identify(perturbed, dyn, alpha=plant.alpha, scaling="none", validate=False)
    data = (float(np.min(perturbed["n_HC"])), float(np.max(perturbed["n_HC"])))
    lo, hi = model.domain["n_HC"]
    roots = np.array([model.equilibrium_alpha(np.array([w, a]))[0]
                      for w, a in zip(perturbed["W_f"], perturbed["A_n"])])
    assert min(roots.min(), data[0]) - lo == pytest.approx(1e-12, abs=1e-14)
    assert hi - max(roots.max(), data[1]) == pytest.approx(1e-12, abs=1e-14)
    assert roots.min() < data[0] or roots.max() > data[1]      # the widening is needed here
    assert model.domain["A_n"] == (float(np.min(perturbed["A_n"])),
                                   float(np.max(perturbed["A_n"])))
    with caplog.at_level(logging.WARNING):
        for w, a in zip(perturbed["W_f"], perturbed["A_n"]):
            model.steady_state(np.array([w, a]))
    assert not [r for r in caplog.records if "outside the identified domain" in r.getMessage()]
    exact = identify(steady, dyn, alpha=plant.alpha, scaling="none", validate=False)
    assert exact.domain["n_HC"] == pytest.approx((float(np.min(steady["n_HC"])),
                                                  float(np.max(steady["n_HC"]))), abs=2e-12)
