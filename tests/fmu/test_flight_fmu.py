"""The FMU of an envelope family / a corrected EME model: flight condition as inputs."""

import numpy as np
import pytest

from eme_cosim.data.flight import similarity
from eme_cosim.data.locations import models_dir
from eme_cosim.data.table import Table
from eme_cosim.eme.family import EMEFamily
from eme_cosim.eme.model import EMEModel
from eme_cosim.errors import FMUBuildError
from eme_cosim.fmu.pythonfmu_build import build_flight_fmu, validate

from drive import run_fmpy

FAMILY = models_dir() / "envelope" / "ncl_nhc_an_family.json"
CORRECTED = models_dir() / "envelope" / "ncl_nhc_an_corrected.json"


def _climb(n=41, step_s=0.05):
    """A short climb: H and Ma ramps through several grid cells, a W_f step at 0.5 s."""
    t = np.arange(n) * step_s
    h, ma = np.linspace(1000.0, 7000.0, n), np.linspace(0.3, 0.7, n)
    scale = np.array([d * np.sqrt(th) for th, d in (similarity(a, b, 10.0) for a, b in zip(h, ma))])
    # the corrected fuel flow steps from 1.8 to 2.2 kg/s (inside the identified 1.59..2.41)
    return Table(time=t, W_f=np.where(t < 0.5, 1.8, 2.2) * scale, A_n=np.full(n, 0.29),
                 H=h, Ma=ma, dT_ISA=np.full(n, 10.0))


@pytest.fixture(scope="module")
def family_fmu(tmp_path_factory):
    return build_flight_fmu(FAMILY, tmp_path_factory.mktemp("flight") / "family.fmu",
                            dt_max_s=0.01)


def test_family_fmu_interface(family_fmu):
    itf = family_fmu.interface
    assert validate(family_fmu.path) == []
    assert [v.name for v in itf.variables if v.causality == "input"] == [
        "W_f", "A_n", "H", "Ma", "dT_ISA"]
    h, ma, dt = (itf.by_name(n) for n in ("H", "Ma", "dT_ISA"))
    assert (h.min, h.max, h.unit) == (0.0, 12000.0, "m")
    assert (ma.min, ma.max, dt.min, dt.max) == (0.0, 0.8, -30.0, 30.0)
    assert h.causality == "input" and h.variability == "continuous"
    # W_f, A_n declare the widest values accepted over the envelope: the corrected range
    # times delta sqrt(theta) at the envelope's extremes for the fuel flow, as it is for the
    # nozzle (an area is not corrected)
    from eme_cosim.engine.ambient import envelope_boundary
    from eme_cosim.fmu.interface import eme_input_limits
    corrected = eme_input_limits(EMEFamily.load(FAMILY).template)
    factors = [d * np.sqrt(t) for t, d in (similarity(*c) for c in envelope_boundary())]
    w_f, a_n = itf.by_name("W_f"), itf.by_name("A_n")
    assert (a_n.min, a_n.max) == corrected["A_n"]
    assert w_f.min == pytest.approx(corrected["W_f"][0] * min(factors), rel=1e-14)
    assert w_f.max == pytest.approx(corrected["W_f"][1] * max(factors), rel=1e-14)
    assert w_f.min < 0.3 * corrected["W_f"][0] and w_f.max > 1.3 * corrected["W_f"][1]


def test_family_fmu_equals_family_simulate_on_a_climb(family_fmu):
    """At the same communication points the FMU's outputs are the family's simulate
    (each row's flight condition and inputs held to the next) to 1e-12 relative."""
    family = EMEFamily.load(FAMILY)
    table = _climb()
    expected = family.simulate(table, dt_max_s=0.01)
    outputs = list(family.outputs)
    names = ["W_f", "A_n", "H", "Ma", "dT_ISA"]
    got = run_fmpy(family_fmu.path, {n: table[n] for n in names}, outputs, None,
                   time_s=table["time"])
    want = np.column_stack([expected[o] for o in outputs])
    assert np.max(np.abs(got - want) / np.abs(want)) < 1e-12
    # the run is not trivial: the outputs move with the climb and the fuel step
    # the run is not trivial: the spool speeds move by 1 % and 5 % with the climb and the step
    assert np.all(np.ptp(want[:, :2], axis=0) > 0.01 * np.abs(want[0, :2]))


@pytest.mark.parametrize("name, value, match", [
    ("H", float("nan"), "H = nan m is not finite"),
    ("Ma", 0.95, "Ma"),
    ("dT_ISA", 80.0, "static temperature"),
    ("W_f", float("nan"), "W_f \\(corrected\\) = nan"),
])
def test_family_fmu_refuses_bad_flight_inputs(family_fmu, name, value, match):
    """A bad input at a step: fmi2Error with the reason logged, state kept (the step after
    restoring the input goes on as if nothing happened)."""
    from eme_cosim.cosim.runner import FmuRunner, StepRejected
    start = {"W_f": 1.6, "A_n": 0.29, "H": 3000.0, "Ma": 0.5, "dT_ISA": 0.0}
    with FmuRunner(family_fmu.path, logging_on=True) as runner:
        runner.initialize(start)
        runner.step(0.0, 0.05)
        saved = runner.get_state()
        runner.step(0.05, 0.05)
        after = runner.get(["n_HC", "n_LC", "EPR"])
        runner.set_state(saved)
        runner.set({name: value})
        with pytest.raises(StepRejected, match=match):
            runner.step(0.05, 0.05)
        # fmi2Error: the instance needs fmi2SetFMUstate, and then continues exactly
        runner.set_state(saved)
        runner.free_state(saved)
        runner.step(0.05, 0.05)
        assert runner.get(["n_HC", "n_LC", "EPR"]) == after


def test_corrected_model_fmu_equals_simulate(tmp_path):
    """A single corrected model (identify --corrected) takes the same path."""
    model = EMEModel.load(CORRECTED)
    result = build_flight_fmu(CORRECTED, tmp_path / "corrected.fmu", dt_max_s=0.01)
    table = _climb(n=21)
    expected = model.simulate(table, dt_max_s=0.01)
    outputs = list(model.outputs)
    names = ["W_f", "A_n", "H", "Ma", "dT_ISA"]
    got = run_fmpy(result.path, {n: table[n] for n in names}, outputs, None,
                   time_s=table["time"])
    want = np.column_stack([expected[o] for o in outputs])
    assert np.max(np.abs(got - want) / np.abs(want)) < 1e-12


def test_plain_model_is_refused(tmp_path):
    with pytest.raises(FMUBuildError, match="not in corrected variables"):
        build_flight_fmu(models_dir() / "identified" / "ncl_wf_an.json", tmp_path / "x.fmu")


def test_family_fmu_carries_physical_states_over_a_condition_change(family_fmu):
    """A flight condition set after initialisation, before the first step: the spools keep
    their physical speeds (the states are re-corrected, not re-settled), as simulate does
    at every row boundary."""
    from eme_cosim.cosim.runner import FmuRunner
    with FmuRunner(family_fmu.path, logging_on=True) as runner:
        runner.initialize({"W_f": 1.6, "A_n": 0.29, "H": 3000.0, "Ma": 0.5, "dT_ISA": 0.0})
        before = runner.get(["n_HC", "n_LC", "n_HC_norm"])
        runner.set({"H": 4000.0})
        after = runner.get(["n_HC", "n_LC", "n_HC_norm"])
        assert after[:2] == pytest.approx(before[:2], rel=1e-14, abs=0.0)
        assert abs(after[2] - before[2]) > 1e-3     # corrected speed moved with theta
        runner.step(0.0, 0.05)
