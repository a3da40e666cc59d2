"""Tolerance bands, normalisation sources and the parsers of --band / --ranges."""

import numpy as np
import pytest

from eme_cosim.cosim.compare import (FROM_FMU, FROM_RUN, NOT_NORMALISED, Band, Compared,
                                     band_check, compared_outputs, parse_band)
from eme_cosim.cosim.sidebyside import FmuRun
from eme_cosim.errors import InputDataError

T = np.arange(0.0, 2.0 + 1e-9, 0.1)


def _step(at_s):
    return np.where(T < at_s - 1e-9, 0.0, 1.0)


def _pair(ref, cand):
    return Compared("y", ref, cand, np.abs(ref), {})


def test_band_shift_tolerates_a_slightly_late_step_only():
    ref = _step(1.0)
    late = _step(1.2)                             # two samples late
    assert band_check(T, _pair(ref, late), Band(abs=0.01, shift_s=0.2))[0]["passed"]
    verdict = band_check(T, _pair(ref, late), Band(abs=0.01, shift_s=0.1))[0]
    assert verdict["samples_outside"] == 1 and verdict["first_outside_s"] == pytest.approx(1.1)
    assert verdict["max_excess"] == pytest.approx(0.99)
    verdict = band_check(T, _pair(ref, late), Band(abs=0.01, shift_s=0.0))[0]
    assert verdict["samples_outside"] == 2


def test_band_abs_and_rel_half_width():
    ref = np.full(T.size, 2.0)
    cand = ref + 0.05
    assert not band_check(T, _pair(ref, cand), Band(abs=0.04, rel=0.0, shift_s=0))[0]["passed"]
    # 0.04 + 0.01 * |2.0| = 0.06 > 0.05
    assert band_check(T, _pair(ref, cand), Band(abs=0.04, rel=0.01, shift_s=0))[0]["passed"]
    _, lower, upper, outside = band_check(T, _pair(ref, cand), Band(abs=0.04, shift_s=0))
    assert np.all(upper == 2.04) and np.all(lower == 1.96) and outside.all()


def test_band_settings_are_bounded():
    with pytest.raises(InputDataError, match="band abs = -1; expected a number in 0..10"):
        Band(abs=-1)
    with pytest.raises(InputDataError, match="band shift_s = nan"):
        Band(shift_s=float("nan"))
    assert parse_band("abs=0.05,shift=0.5") == Band(abs=0.05, rel=0.0, shift_s=0.5)
    with pytest.raises(InputDataError) as info:
        parse_band("abs=x,width=3,rel=99")
    text = str(info.value)
    assert "'x' for abs is not a number" in text and "'width=3' is not" in text
    assert "rel = '99' is out of range 0..10" in text


def _run(name, outputs, ranges=None, units=None):
    return FmuRun(name, f"{name}.fmu", outputs, units or {}, ranges or {}, 1.0, 1.0, [])


def test_normalisation_sources():
    ref_y = np.array([10.0, 20.0, 30.0])
    cand = _run("c", {"y": ref_y + 1.0, "z": np.array([1.0, 1.0, 1.5])})
    ref = _run("r", {"y": ref_y, "z": np.array([1.0, 1.0, 1.0])}, ranges={"y": (0.0, 100.0)})
    y, z = compared_outputs(ref, cand)
    assert y.info["normalisation"]["source"] == FROM_FMU
    assert y.candidate.tolist() == pytest.approx([0.11, 0.21, 0.31])
    assert z.info["normalisation"]["source"] == NOT_NORMALISED       # constant reference
    assert z.candidate.tolist() == [1.0, 1.0, 1.5]
    ref.ranges.clear()
    y, _ = compared_outputs(ref, cand)
    assert y.info["normalisation"] == {"source": FROM_RUN, "low": 10.0, "high": 30.0}
    assert y.candidate.tolist() == pytest.approx([0.05, 0.55, 1.05])


def test_linear_and_alpha_outputs_are_never_compared():
    outs = {"A_1_1": np.ones(3), "alpha_n_HC_norm": np.ones(3), "y": np.arange(3.0)}
    assert [c.name for c in compared_outputs(_run("r", outs), _run("c", outs))] == ["y"]
