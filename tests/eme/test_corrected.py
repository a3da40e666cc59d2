"""EME models in corrected variables: the conversion rule, the model file field, simulation at
flight conditions (constant and varying), the corrected input guard."""

import json
import math
import pathlib

import numpy as np
import pytest

from eme_cosim.data.flight import similarity
from eme_cosim.data.paths import standard_path
from eme_cosim.data.table import Table
from eme_cosim.eme.corrected import (Correction, correct_table, default_exponents,
                                     flight_ratios)
from eme_cosim.eme.model import EMEModel
from eme_cosim.eme.model_file import model_from_dict, model_to_dict
from eme_cosim.errors import InputDataError, ModelFileError, OutOfDomainError

MODELS = pathlib.Path(__file__).resolve().parents[2] / "models"
PHYSICAL = MODELS / "identified" / "ncl_wf_an.json"


def corrected_copy(path=PHYSICAL):
    """The physical SLS model at *path* with the default correction: the same model in
    corrected variables (equal to it at SLS)."""
    model = EMEModel.load(path)
    names = list(dict.fromkeys(model.states + model.inputs + model.outputs))
    model.correction = Correction(default_exponents(names, model.units))
    return model


def _path(fc=(0.0, 0.0, 0.0), seconds=40.0, dt=0.05):
    p = standard_path("path12", dt_s=dt)
    keep = p["time"] <= seconds
    t = Table((c, p[c][keep]) for c in p)
    theta, delta = similarity(*fc)
    t["W_f"] = t["W_f"] * delta * math.sqrt(theta)
    for c, v in zip(("H", "Ma", "dT_ISA"), fc):
        t[c] = np.full(len(t["time"]), v)
    return t


def test_default_exponents_are_the_classical_similarity_parameters():
    units = {"n_HC": "rpm", "W_f": "kg/s", "A_n": "m2", "EPR": "1", "T_t4": "K", "F_n": "N"}
    exps = default_exponents(list(units), units)
    assert exps == {"n_HC": [0.5, 0.0], "W_f": [0.5, 1.0], "A_n": [0.0, 0.0],
                    "EPR": [0.0, 0.0], "T_t4": [1.0, 0.0], "F_n": [0.0, 1.0]}
    c = Correction(exps)
    assert c.factor("W_f", 0.81, 0.25) == pytest.approx(0.25 * 0.9, rel=1e-15)
    assert c.time_factor(0.81, 0.25) == pytest.approx(0.9 / 0.25, rel=1e-15)


def test_correct_table_converts_values_and_time():
    table = Table(time=np.array([0.0, 1.0, 3.0]), n_HC=np.full(3, 9000.0),
                  W_f=np.full(3, 0.5), H=np.array([0.0, 11000.0, 11000.0]),
                  Ma=np.zeros(3), dT_ISA=np.zeros(3))
    corr = Correction({"n_HC": (0.5, 0.0), "W_f": (0.5, 1.0)})
    out = correct_table(table, corr, ["n_HC", "W_f"])
    theta, delta = similarity(11000.0, 0.0)
    assert out["n_HC"][0] == 9000.0
    assert out["n_HC"][2] == pytest.approx(9000.0 / math.sqrt(theta), rel=1e-15)
    assert out["W_f"][1] == pytest.approx(0.5 / (delta * math.sqrt(theta)), rel=1e-15)
    # first interval at SLS (factor 1), the second at 11 km: 2 s x delta / sqrt(theta)
    assert out["time"][1] == 1.0
    assert out["time"][2] == pytest.approx(1.0 + 2.0 * delta / math.sqrt(theta), rel=1e-14)


def test_flight_ratios_need_the_columns_and_a_valid_condition():
    with pytest.raises(InputDataError, match="flight-condition columns H, Ma, dT_ISA; missing"):
        flight_ratios(Table(H=np.zeros(2)))
    with pytest.raises(OutOfDomainError, match="row 2: flight condition H is 25000.0 m"):
        flight_ratios(Table(H=np.array([0.0, 25000.0]), Ma=np.zeros(2), dT_ISA=np.zeros(2)))


def test_corrected_model_at_sls_equals_the_physical_model():
    phys = EMEModel.load(PHYSICAL)
    corr = corrected_copy()
    table = _path()
    a = phys.simulate(table)
    b = corr.simulate(table)
    for n in phys.outputs:
        assert np.max(np.abs(a[n] - b[n])) / phys.scaling.span(n) < 1e-12, n
    assert list(b)[:6] == ["time", "W_f", "A_n", "H", "Ma", "dT_ISA"]


def test_corrected_model_at_a_constant_condition_is_the_sls_model_in_corrected_units():
    """At 9 km, Ma 0.7: outputs = SLS model on the corrected inputs over corrected time,
    converted back (n x sqrt(theta), EPR as is)."""
    fc = (9000.0, 0.7, 5.0)
    theta, delta = similarity(*fc)
    corr = corrected_copy()
    table = _path(fc)
    out = corr.simulate(table)
    phys = EMEModel.load(PHYSICAL)
    ref_in = Table(time=table["time"] * delta / math.sqrt(theta),
                   W_f=table["W_f"] / (delta * math.sqrt(theta)), A_n=table["A_n"])
    ref = phys.simulate(ref_in, dt_max_s=corr.default_dt_max())
    for n, f in (("n_HC", math.sqrt(theta)), ("n_LC", math.sqrt(theta)), ("EPR", 1.0)):
        assert np.max(np.abs(out[n] - ref[n] * f)) / (phys.scaling.span(n) * f) < 1e-9, n


def test_physical_states_are_continuous_when_the_condition_jumps():
    """A step from ISA to ISA+20 K at t = 10 s under constant inputs: the spool speeds (states)
    at the step row are those reached before it, not rescaled by sqrt(theta); then they
    settle on the corrected manifold of the hot day."""
    corr = corrected_copy()
    t = np.arange(0.0, 40.0001, 0.1)
    dt_isa = np.where(t < 10.0 - 1e-9, 0.0, 20.0)
    n = len(t)
    table = Table(time=t, W_f=np.full(n, 2.0), A_n=np.full(n, 0.29), H=np.zeros(n),
                  Ma=np.zeros(n), dT_ISA=dt_isa)
    out = corr.simulate(table)
    k = int(np.argmax(dt_isa > 0))
    before = corr.simulate(Table((c, table[c][:k + 1]) for c in table if c != "dT_ISA")
                           | {"dT_ISA": np.zeros(k + 1)})
    assert out["n_HC"][k] == pytest.approx(before["n_HC"][k], rel=1e-12)
    theta, delta = similarity(0.0, 0.0, 20.0)
    u = np.array([corr.to_norm("W_f", 2.0 / (delta * math.sqrt(theta))), corr.to_norm("A_n", 0.29)])
    n_hc_c = float(corr.to_phys("n_HC", corr.steady_state(u)[0]))
    assert out["n_HC"][-1] / math.sqrt(theta) == pytest.approx(n_hc_c, rel=1e-6)
    assert abs(out["n_HC"][-1] - out["n_HC"][k]) > 50.0     # it did move


def test_corrected_input_guard_follows_the_flight_condition():
    """A fuel flow below the SLS limit (0.3 kg/s) is a valid corrected fuel flow at 12 km; a
    physical 2.5 kg/s there is a corrected ~13 kg/s and is refused, naming the corrected
    value."""
    corr = corrected_copy()
    theta, delta = similarity(12000.0, 0.4)
    t = np.array([0.0, 1.0])
    ok = Table(time=t, W_f=np.full(2, 1.55 * delta * math.sqrt(theta)), A_n=np.full(2, 0.3),
               H=np.full(2, 12000.0), Ma=np.full(2, 0.4), dT_ISA=np.zeros(2))
    assert ok["W_f"][0] < 0.3
    corr.simulate(ok)
    bad = Table((c, ok[c].copy()) for c in ok)
    bad["W_f"][1] = 2.5
    with pytest.raises(OutOfDomainError, match=r"row 2 .*H=12000.0 m, Ma=0.4\): corrected "
                                               r"input W_f = 13\.\d+ kg/s is outside"):
        corr.simulate(bad)


def test_corrected_model_needs_the_flight_columns():
    corr = corrected_copy()
    table = _path()
    del table["H"]
    with pytest.raises(InputDataError, match="missing H"):
        corr.simulate(table)


def test_model_file_round_trip_and_validation(tmp_path):
    corr = corrected_copy()
    path = tmp_path / "c.json"
    corr.save(path)
    data = json.loads(path.read_text())
    assert data["format_version"] == 3
    back = EMEModel.load(path)
    assert back.correction.to_dict() == corr.correction.to_dict()
    # a physical model still writes format 2, without the field
    assert model_to_dict(EMEModel.load(PHYSICAL))["format_version"] == 2
    bad = dict(data, format_version=2)
    with pytest.raises(ModelFileError, match="correction is given in a format_version 2 file"):
        model_from_dict(bad)
    bad = {k: v for k, v in data.items() if k != "correction"}
    with pytest.raises(ModelFileError, match="correction is missing"):
        model_from_dict(bad)
    c = json.loads(json.dumps(data["correction"]))
    c["rule"] = "other"
    c["exponents"]["n_HC"] = [0.5, float("inf")]
    del c["exponents"]["EPR"]
    c["exponents"]["T_x"] = [1, 0]
    c["time"] = "fast"
    with pytest.raises(ModelFileError) as info:
        model_from_dict(dict(data, correction=c))
    text = "; ".join(info.value.problems)
    for words in ("correction.rule is 'other'", "correction.exponents lacks EPR",
                  "correction.exponents has 'T_x'", "correction.exponents.n_HC is",
                  "correction.time is 'fast'"):
        assert words in text, words


def test_too_many_rk4_steps_are_refused_before_integrating():
    corr = corrected_copy()
    t = np.array([0.0, 1e9])
    table = Table(time=t, W_f=np.full(2, 2.0), A_n=np.full(2, 0.3), H=np.zeros(2),
                  Ma=np.zeros(2), dT_ISA=np.zeros(2))
    with pytest.raises(InputDataError, match=r"RK4 steps of at most .* needed; expected at "
                                             r"most 10000000"):
        corr.simulate(table)
