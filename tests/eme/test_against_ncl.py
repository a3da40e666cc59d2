"""EME identification against the NCL engine (ground truth the paper did not have).

Findings these tests pin down (numbers in docs/identification.md and the closing note):
- the derivative estimator and the dynamic regression reproduce the NCL's finite-difference
  Jacobian when the data are local (small steps around one point): ``LOCAL_TOL``;
- the models identified as the paper does (steady grid + path12) fit the responses very well
  (R^2 > 0.999) but their completed linearizations differ from the NCL Jacobian by tens of
  percent in A and B: the affine A(alpha) is fitted to large-signal data and the manifold
  polynomials' error (~0.005 normalised) is of the size of small-signal deviations, so the EME
  captures the dominant slow mode (``SLOW_EIG_TOL``) and C, D (``CD_TOL``) but puts the fast
  mode at about half the NCL's rate.
"""

import numpy as np
import pytest

from eme_cosim.data.paths import standard_path
from eme_cosim.eme import derivatives, metrics
from eme_cosim.eme.identify import identify

engine_mod = pytest.importorskip("eme_cosim.engine")
grid_mod = pytest.importorskip("eme_cosim.engine.grid")

#: Local regression vs NCL Jacobian: 0.02-normalised steps leave second-order terms of ~1 %
#: of the first-order ones, the NCL differences are Richardson-extrapolated (1e-8).
LOCAL_TOL = 0.03
#: Slow (dominant) eigenvalue of the identified models vs the NCL, relative. A measured
#: characteristic of the method on this engine, not a precision claim: observed 4-23 %
#: (alpha = n_HC, A_n) and 7-31 % (alpha = W_f, A_n, worst at W_f 0.75, A_n 0.4); a sign or
#: scaling error in the completion would give > 100 %.
SLOW_EIG_TOL = 0.35
#: Largest entry error of C and D relative to the largest entry (observed <= 0.2).
CD_TOL = 0.25
POINTS = [(0.25, 0.25), (0.5, 0.5), (0.75, 0.4), (0.4, 0.8)]


@pytest.fixture(scope="module")
def ncl():
    engine = engine_mod.load_turbofan()
    steady = grid_mod.steady_grid(engine)
    path = standard_path("path12")
    dyn = engine.simulate(path["time"], path["W_f"], path["A_n"])
    return engine, steady, dyn


@pytest.fixture(scope="module")
def models(ncl):
    _, steady, dyn = ncl
    return {alpha: identify(steady, [dyn], alpha=alpha) for alpha in
            (("n_HC", "A_n"), ("W_f", "A_n"))}


def test_local_regression_reproduces_the_ncl_jacobian(ncl):
    engine = ncl[0]
    sc = engine.scaling
    centre = np.array([0.5, 0.5])
    moves = [(0, 0), (0.02, 0), (0, 0), (0, 0.02), (0, 0), (-0.02, 0.02), (0, 0),
             (0.02, -0.02), (0, 0), (-0.02, -0.02), (0, 0), (0.02, 0.02)]
    levels = centre + np.array(moves)
    per = 200                                            # 2-s plateaus at 0.01 s
    u = np.repeat(levels, per, axis=0)
    t = np.arange(len(u)) * 0.01
    sim = engine.simulate(t, sc.to_phys("W_f", u[:, 0]), sc.to_phys("A_n", u[:, 1]))
    x = np.column_stack([sc.to_norm(v, sim[v]) for v in ("n_HC", "n_LC")])
    xdot, ok = derivatives.plateau_derivatives(t, x, u)
    regress = np.column_stack([x - x[per - 1], u - centre])[ok]
    coef, *_ = np.linalg.lstsq(regress, xdot[ok], rcond=None)
    lin = engine.linearize(float(sc.to_phys("W_f", 0.5)), float(sc.to_phys("A_n", 0.5)))
    ab_ncl = np.hstack([lin["A_norm"], lin["B_norm"]])
    err = np.max(np.abs(coef.T - ab_ncl)) / np.max(np.abs(ab_ncl))
    assert err < LOCAL_TOL


def test_identified_models_use_the_engine_normalisation(ncl, models):
    """min-max of the steady data = the engine's stored normalisation (the same grid,
    re-solved: equal to the steady solver's tolerance, ~1e-11 relative)."""
    engine = ncl[0]
    for model in models.values():
        for name in ("W_f", "A_n", "n_HC", "n_LC", "EPR"):
            np.testing.assert_allclose(model.scaling.ranges[name], engine.scaling.ranges[name],
                                       rtol=1e-9)


@pytest.mark.parametrize("alpha", [("n_HC", "A_n"), ("W_f", "A_n")])
def test_completed_linearization_vs_ncl_jacobian(ncl, models, alpha):
    engine, model = ncl[0], models[alpha]
    sc = engine.scaling
    for wf_n, an_n in POINTS:
        lin = engine.linearize(float(sc.to_phys("W_f", wf_n)), float(sc.to_phys("A_n", an_n)))
        eme = model.linearize(model.steady_alpha_for_inputs([wf_n, an_n]))
        rows = [list(lin["outputs"]).index(o) for o in model.outputs]
        c_ncl, d_ncl = np.asarray(lin["C_norm"])[rows], np.asarray(lin["D_norm"])[rows]
        assert np.all(eme.eigenvalues.real < 0)
        slow_eme = np.max(eme.eigenvalues.real)
        slow_ncl = np.max(np.asarray(lin["eigenvalues"]).real)
        assert abs(slow_eme / slow_ncl - 1) < SLOW_EIG_TOL
        for mine, theirs in ((eme.C, c_ncl), (eme.D, d_ncl)):
            assert np.max(np.abs(mine - theirs)) / np.max(np.abs(theirs)) < CD_TOL


def test_identified_models_fit_the_ncl_responses(ncl, models):
    """Table 3 on our engine (path12) and the off-design validation (path3, Figure 16)."""
    engine, _, dyn = ncl
    path3 = standard_path("path3")
    ref3 = engine.simulate(path3["time"], path3["W_f"], path3["A_n"])
    for model in models.values():
        assert model.fit["stability"]["stable"]
        for ref, bound in ((dyn, 0.999), (ref3, 0.998)):
            sim = model.simulate(ref)
            for out in model.outputs:
                r2 = metrics.r2(model.scaling.to_norm(out, ref[out]),
                                model.scaling.to_norm(out, sim[out]))
                assert r2 > bound, (model.alpha, out)


def test_a_third_scheduling_choice_works_on_the_engine(ncl):
    """alpha = n_LC, A_n goes through the same code and fits the off-design path."""
    engine, steady, dyn = ncl
    model = identify(steady, [dyn], alpha=("n_LC", "A_n"), validate=False)
    assert model.fit["stability"]["stable"]
    path3 = standard_path("path3", dt_s=0.02)
    ref = engine.simulate(path3["time"], path3["W_f"], path3["A_n"])
    sim = model.simulate(ref)
    for out in model.outputs:
        r2 = metrics.r2(model.scaling.to_norm(out, ref[out]), model.scaling.to_norm(out, sim[out]))
        assert r2 > 0.998, out


@pytest.mark.parametrize("alpha,file_name", [(("n_HC", "A_n"), "ncl_nhc_an.json"),
                                             (("W_f", "A_n"), "ncl_wf_an.json")])
def test_committed_identified_models_are_not_stale(ncl, models, alpha, file_name, repo_root):
    """``models/identified/`` must be what the current engine gives (regenerate with
    ``python models/identified/generate_identified.py`` after any engine change).

    The tolerances allow for the engine's solver history only: the steady and transient
    solves converge to 1e-9 normalised residuals from warm starts, so a different call order
    moves the data by ~1e-10 and the dynamic coefficients by up to ~2e-7 (measured); an
    engine change that matters (e.g. a 0.05 % change of the grid) moves them by ~1e-3.
    """
    from eme_cosim.eme.model import EMEModel

    committed = EMEModel.load(repo_root / "models" / "identified" / file_name)
    fresh = models[alpha]
    assert committed.alpha == fresh.alpha
    for var, table in fresh.em_coefficients.items():
        for name, value in table.items():
            assert committed.em_coefficients[var][name] == pytest.approx(value, abs=1e-8), name
    for name, value in fresh.dynamic_coefficients.items():
        assert committed.dynamic_coefficients[name] == pytest.approx(value, abs=1e-5), name


@pytest.mark.slow
def test_committed_local_models_are_not_stale(ncl, repo_root):
    """``models/identified/ncl_local_*.json`` are what the current engine and the local method
    give (the default local-steps design, dynamic degree 3; regenerate with
    ``python models/identified/generate_identified.py``)."""
    from eme_cosim.data.paths import local_steps_path
    from eme_cosim.eme.model import EMEModel

    engine, steady, _ = ncl
    design = local_steps_path()
    record = engine.simulate(design["time"], design["W_f"], design["A_n"])
    for alpha, file_name in ((("n_HC", "A_n"), "ncl_local_nhc_an.json"),
                             (("W_f", "A_n"), "ncl_local_wf_an.json")):
        committed = EMEModel.load(repo_root / "models" / "identified" / file_name)
        fresh = identify(steady, [record], alpha=alpha, method="local", dynamic_degree=3,
                         validate=False)
        assert committed.dynamic_degree == 3 and committed.alpha == fresh.alpha
        for name, value in fresh.dynamic_coefficients.items():
            # degree-3 coefficients are larger than the affine ones (up to ~30): relative
            assert committed.dynamic_coefficients[name] == pytest.approx(
                value, abs=1e-5 * max(1.0, abs(value))), name
