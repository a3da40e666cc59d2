"""One input policy for every EME runtime (issue 15): the Python FMU slave refuses and warns
with the very rule and message of ``EMEModel.simulate`` (both from eme/domain.py)."""

import numpy as np

from eme_cosim.data.table import Table
from eme_cosim.eme.model import EMEModel
from eme_cosim.errors import OutOfDomainError
from tests.fmu.test_bad_inputs import _probe


def _simulate_message(model, name, value):
    inputs = {"W_f": np.full(3, 2.0), "A_n": np.full(3, 0.28)}
    inputs[name] = np.array([2.0 if name == "W_f" else 0.28, value, inputs[name][0]])
    try:
        model.simulate(Table(time=np.arange(3.0), **inputs))
    except OutOfDomainError as exc:
        return str(exc)
    raise AssertionError(f"simulate accepted {name} = {value}")


def test_python_fmu_and_simulate_refuse_with_the_same_message(synthetic_fmu,
                                                              synthetic_model_path, tmp_path):
    model = EMEModel.load(synthetic_model_path)
    by_case = {c["case"]: c for c in _probe(synthetic_fmu.path, "physical", tmp_path)["cases"]}
    for case, name, value in (("far_outside", "W_f", 9.0), ("negative_fuel", "W_f", -0.5),
                              ("negative_area", "A_n", -0.1)):
        expected = _simulate_message(model, name, value)
        prefix = "simulate: row 2 (t=1 s): "
        assert expected.startswith(prefix + f"input {name} = {value!r} "), expected
        fmu_text = " ".join(by_case[case]["messages"])
        assert expected[len(prefix):] in fmu_text, (expected, fmu_text)
