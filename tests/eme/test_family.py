"""Envelope family: the file format and its validation, bilinear interpolation of the
coefficients, simulation with flight columns, the committed family's provenance."""

import importlib.util
import json
import math
import pathlib

import numpy as np
import pytest

from eme_cosim.data.flight import isa, similarity
from eme_cosim.data.table import Table
from eme_cosim.eme.family import (DOMAIN_BLEND_PAD, EMEFamily, family_from_dict,
                                  load_model_or_family)
from eme_cosim.eme.model_file import model_from_dict, model_to_dict
from eme_cosim.errors import InputDataError, ModelFileError, OutOfDomainError

from test_corrected import corrected_copy  # noqa: E402  (tests/eme is on sys.path)

ROOT = pathlib.Path(__file__).resolve().parents[2]
FAMILY = ROOT / "models" / "envelope" / "ncl_nhc_an_family.json"
CORRECTED = ROOT / "models" / "envelope" / "ncl_nhc_an_corrected.json"
GRID = {"T_s": [220.0, 260.0, 300.0], "Ma": [0.0, 0.8]}
#: ISA offset of the coldest day above 11 km (static temperature 200 K, the gas data's limit;
#: -16.65 K up to rounding, computed so that it is not 1 ulp below)
COLDEST_DT = 200.0 - isa(12000.0)[0]


def _member(scale):
    """The corrected SLS model with its dynamic coefficients and manifold offsets changed
    by *scale* (a distinct but usable member)."""
    data = model_to_dict(corrected_copy())
    data["dynamic_coefficients"] = {k: v * scale for k, v in data["dynamic_coefficients"].items()}
    for var in data["em_coefficients"].values():
        first = next(iter(var))
        var[first] += 0.01 * (scale - 1.0)
    return model_from_dict(data)


@pytest.fixture(scope="module")
def family():
    scales = [1.0, 1.1, 0.9, 1.2, 1.05, 0.95]
    return EMEFamily(GRID, [_member(s) for s in scales], name="synthetic")


def test_grid_points_are_the_members_and_midpoints_the_average(family):
    # T_s = 260 K is the standard day at (288.15 - 260) / 0.0065 m
    h = (288.15 - 260.0) / 0.0065
    at = family.model_at(h, 0.8, 0.0)
    member = family.members[1 * 2 + 1]
    assert np.array_equal(at._P, member._P) and np.array_equal(at._Kg, member._Kg)
    # midpoint of the cell T_s 220..260, Ma 0..0.8: ISA+10 K at the altitude of 230 K
    mid = family.model_at((288.15 - 230.0) / 0.0065, 0.4, 10.0)
    assert isa((288.15 - 230.0) / 0.0065, 10.0)[0] == pytest.approx(240.0, abs=1e-9)
    expect = sum(family.members[k]._Kg for k in (0, 1, 2, 3)) / 4.0
    assert np.max(np.abs(mid._Kg - expect)) < 1e-14
    expect = sum(family.members[k]._P for k in (0, 1, 2, 3)) / 4.0
    assert np.max(np.abs(mid._P - expect)) < 1e-14
    # named coefficients of the blend are the blend of the named coefficients
    em, dyn = family.named_coefficients(mid)
    name = "k_a11"
    assert dyn[name] == pytest.approx(np.mean([family.members[k].dynamic_coefficients[name]
                                               for k in (0, 1, 2, 3)]), rel=1e-13)
    assert set(em) == set(family.members[0].em_coefficients)


def test_outside_the_grid_is_refused(family):
    with pytest.raises(OutOfDomainError, match=r"static temperature of 216.65 K; expected "
                                               r"220..300 K"):
        family.model_at(11000.0, 0.5, 0.0)
    with pytest.raises(OutOfDomainError, match="H is 25000.0 m"):
        family.model_at(25000.0, 0.5, 0.0)


def test_simulate_at_a_grid_condition_equals_the_member(family):
    h = (288.15 - 260.0) / 0.0065
    t = np.arange(0.0, 20.0001, 0.05)
    n = len(t)
    theta, delta = similarity(h, 0.0)
    wf = np.where(t < 5.0, 1.7, 2.2) * delta * math.sqrt(theta)
    table = Table(time=t, W_f=wf, A_n=np.full(n, 0.3), H=np.full(n, h), Ma=np.zeros(n),
                  dT_ISA=np.zeros(n))
    a = family.simulate(table)
    b = family.members[2].simulate(table)
    for name in ("n_HC", "n_LC", "EPR"):
        assert np.max(np.abs(a[name] - b[name])) < 1e-9 * np.max(np.abs(b[name])), name
    del table["Ma"]
    with pytest.raises(InputDataError, match="envelope family synthetic: a corrected model "
                                             "needs the flight-condition columns H, Ma, "
                                             "dT_ISA; missing Ma"):
        family.simulate(table)


def test_family_file_round_trip_and_validation(family, tmp_path):
    path = tmp_path / "f.json"
    family.save(path)
    back = load_model_or_family(path)
    assert isinstance(back, EMEFamily)
    assert np.array_equal(back._Kg, family._Kg)
    data = json.loads(path.read_text())
    bad = json.loads(json.dumps(data))
    bad["grid"]["T_s"] = [300.0, 260.0, 220.0]
    bad["interpolation"] = "cubic"
    bad["members"][3]["em_order"] = 3
    with pytest.raises(ModelFileError) as info:
        family_from_dict(bad)
    text = "; ".join(info.value.problems)
    for words in ("grid.T_s is [300.0, 260.0, 220.0]; expected 2..32 strictly increasing",
                  "interpolation is 'cubic'", "members[3]: "):
        assert words in text, words
    bad = json.loads(json.dumps(data))
    bad["members"] = bad["members"][:5]
    with pytest.raises(ModelFileError, match=r"members has 5 models; expected 3 x 2 = 6"):
        family_from_dict(bad)
    bad = json.loads(json.dumps(data))
    physical = model_to_dict(model_from_dict(bad["members"][0]))
    physical.pop("correction")
    physical["format_version"] = 2
    bad["members"][0] = physical
    with pytest.raises(ModelFileError, match=r"members\[0\] .* is not a corrected model"):
        family_from_dict(bad)
    bad = json.loads(json.dumps(data))
    bad["members"][4]["scaling"]["n_HC"] = [1.0, 2.0]
    with pytest.raises(ModelFileError, match=r"members\[4\] .* differs from members\[0\]"):
        family_from_dict(bad)


def _state_scheduled_member(scale, n_hc_domain):
    """The corrected copy of the physical alpha = (n_HC, A_n) model, coefficients scaled as
    :func:`_member` and its n_HC domain replaced (corrected n_HC spans another range at each
    flight condition)."""
    data = model_to_dict(corrected_copy(ROOT / "models" / "identified" / "ncl_nhc_an.json"))
    data["dynamic_coefficients"] = {k: v * scale for k, v in data["dynamic_coefficients"].items()}
    data["domain"]["n_HC"] = list(n_hc_domain)
    return model_from_dict(data)


def test_a_state_scheduling_variables_domain_is_blended_and_an_inputs_is_shared():
    lows = [0.0, 0.02, -0.1, 0.05, 0.01, -0.05]
    members = [_state_scheduled_member(1.0 + 0.02 * k, (lo, 1.0 + lo))
               for k, lo in enumerate(lows)]
    family = EMEFamily(GRID, members, name="state-scheduled")
    h = (288.15 - 260.0) / 0.0065                    # T_s 260 K: the grid line, Ma 0.8
    at = family.model_at(h, 0.8, 0.0)
    assert at.domain == members[3].domain            # a grid point is its member exactly
    mid = family.model_at((288.15 - 230.0) / 0.0065, 0.4, 10.0)   # T_s 240, Ma 0.4
    mean = np.mean(lows[:4])
    pad = DOMAIN_BLEND_PAD * np.mean(np.abs(np.array(lows[:4]) - mean))
    assert mid.domain["n_HC"] == pytest.approx((mean - pad, 1.0 + mean + pad), abs=1e-15)
    assert mid.domain["A_n"] == members[0].domain["A_n"]           # shared: not re-rounded
    # the blend's domain is what its domain policy uses
    x = np.array([mean - pad - 0.001, 0.5])
    assert mid.domain_excess(mid.scheduling(x, np.array([0.5, 0.5]))) > 0
    # an input scheduling variable's domain is the scaled input rectangle: members must share it
    data = [model_to_dict(m) for m in members]
    data[2]["domain"]["A_n"] = [0.0, 0.95]
    with pytest.raises(ModelFileError, match=r"members\[2\]\.domain\.A_n is \[0\.0, 0\.95\]; "
                                             r"expected members\[0\]'s"):
        EMEFamily(GRID, [model_from_dict(d) for d in data])


def _generator():
    spec = importlib.util.spec_from_file_location(
        "generate_family", ROOT / "models" / "envelope" / "generate_family.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_committed_envelope_models_are_not_stale():
    """The committed files record the digest of everything that defines them; a change of
    the engine data, the generator or the correction code without regenerating fails."""
    digest = _generator().inputs_digest()
    family = EMEFamily.load(FAMILY)
    assert family.provenance["inputs_sha256"] == digest, \
        "run python models/envelope/generate_family.py"
    assert load_model_or_family(CORRECTED).provenance["inputs_sha256"] == digest
    from eme_cosim.study import family as F
    assert family.t_levels.tolist() == list(F.FAMILY_T_S_K)
    assert family.ma_levels.tolist() == list(F.FAMILY_MA)
    assert len(family.members) == len(F.FAMILY_T_S_K) * len(F.FAMILY_MA) == 20
    assert {m.em_order for m in family.members} == {F.FAMILY_EM_ORDER}
    assert family.provenance["em_order"] == F.FAMILY_EM_ORDER
    assert list(family.template.alpha) == list(F.ALPHA) == family.provenance["alpha"]
    family.check_usable()


@pytest.mark.parametrize("h, ma, dt", [
    (12000.0, 0.4, COLDEST_DT),     # the coldest day at the ceiling: T_s 200 K
    (12000.0, 0.8, COLDEST_DT),
    ((288.15 - 30.0 - 200.0) / 0.0065, 0.8, -30.0),       # ISA-30 K reaches 200 K at 8.95 km
    ((288.15 - 30.0 - 200.0) / 0.0065, 0.265, -30.0),     # there at the ceiling line
    (4400.0, 0.07, -30.0),      # ISA-30 K below the former grid (216.65 K)
    (0.0, 0.6, 30.0),           # the hottest: T_s 318.15 K at the floor line
    (0.0, 0.0, 30.0),
    (12000.0, 0.4, 0.0),
    (12000.0, 0.4, 30.0),
])
def test_committed_family_covers_the_envelope(h, ma, dt):
    """Every corner of the envelope (the cold-day limit at 200 K static, ISA+30 K at sea
    level) is a condition of the committed family, so the family FMU refuses none of the
    declared envelope."""
    from eme_cosim.engine.ambient import FlightCondition
    fc = FlightCondition(h, ma, dt)             # inside the envelope
    family = EMEFamily.load(FAMILY)
    assert family.condition_problem(fc.H, fc.Ma, fc.dT_ISA) is None
    family.model_at(fc.H, fc.Ma, fc.dT_ISA)


def test_committed_family_grid_reaches_the_envelope_limits():
    from eme_cosim.engine.thermo import T_MIN_K
    family = EMEFamily.load(FAMILY)
    assert family.t_s_range() == (T_MIN_K, 288.15 + 30.0)
    assert family.ma_range() == (0.0, 0.8)
    problem = family.condition_problem(12000.0, 0.5, -17.0)       # 199.65 K
    assert problem is not None and "static temperature of 199.65 K; expected 200..318.15 K" \
        in problem


def test_committed_family_is_identified_on_its_paths_and_not_on_path3():
    """path3 validates the family between its grid points (benchmarks/envelope_eme.py), so no
    member may have seen it; every member was identified on FAMILY_PATHS."""
    from eme_cosim.study import family as F
    assert "path3" not in F.FAMILY_PATHS and "path12" in F.FAMILY_PATHS
    family = EMEFamily.load(FAMILY)
    assert family.provenance["paths"] == list(F.FAMILY_PATHS)
    assert family.provenance["path_weights"] == list(F.FAMILY_PATH_WEIGHTS)
    special = 0
    for k, m in enumerate(family.members):
        t_s = family.t_levels[k // len(family.ma_levels)]
        ma = family.ma_levels[k % len(family.ma_levels)]
        paths, weights = F.member_paths(t_s, ma)
        special += paths != F.FAMILY_PATHS
        assert "path3" not in paths
        expect = f"ncl steady (10 x 10) and {', '.join(paths)} scaled"
        assert m.provenance["data"].startswith(expect), m.name
        assert m.provenance["path_weights"] == dict(zip(paths, weights))
    # the one corner that cannot run path12 (outside the envelope)
    assert special == 1 == len(F.FAMILY_MEMBER_PATHS)
    assert F.member_paths(200.0, 0.0)[0] == ("path1", "path2", "pathnew", "pathnew2")
    assert family.provenance["member_paths"] == [
        {"T_s": 200.0, "Ma": 0.0, "paths": ["path1", "path2", "pathnew", "pathnew2"],
         "path_weights": [3, 3, 1, 1]}]


@pytest.mark.slow
def test_one_committed_member_is_reproduced():
    """Re-identify the member at T_s = 200 K, Ma = 0 (the cold corner, on its own paths,
    :data:`FAMILY_MEMBER_PATHS`) with a fresh engine and compare with the file: bit for bit,
    since each member's data start from a forgotten warm start
    (:meth:`Turbofan.forget_warm_start`; before, the generator's engine had solved the SLS
    model and the other members first, and the coefficients differed from a fresh engine's
    by 1.8e-7 relative with alpha = n_HC, A_n)."""
    from eme_cosim.engine import load_turbofan
    from eme_cosim.study import family as F
    family = EMEFamily.load(FAMILY)
    engine = load_turbofan()
    i, j = 0, 0
    t_s, ma = family.t_levels[i], family.ma_levels[j]
    paths, weights = F.member_paths(t_s, ma)
    member = F.identify_at(engine, F.condition_for(t_s, ma), scaling=family.template.scaling,
                           paths=paths, weights=weights, em_order=F.FAMILY_EM_ORDER)
    ref = family.members[i * len(family.ma_levels) + j]
    assert member.em_order == ref.em_order == F.FAMILY_EM_ORDER
    for arr in ("_P", "_Kg", "_Kh"):
        assert np.array_equal(getattr(member, arr), getattr(ref, arr)), arr
    assert member.domain == ref.domain


def test_committed_members_are_identified_over_the_whole_input_square():
    """Every member's steady grid covers the shared normalisation's unit square in A_n
    exactly, not 2.7e-16 inside it (the correction's rounding: the lowest input was an
    extrapolation and warned 4 times in a default ``eme-cosim envelope``); the domain in
    corrected n_HC is each member's own, lower on hot days (corrected speed falls with
    theta)."""
    family = EMEFamily.load(FAMILY)
    assert {tuple(m.domain["A_n"]) for m in family.members} == {(0.0, 1.0)}
    n_ma = len(family.ma_levels)
    for j in range(n_ma):
        highs = [family.members[i * n_ma + j].domain["n_HC"][1]
                 for i in range(len(family.t_levels))]
        assert all(b < a for a, b in zip(highs, highs[1:])), highs
