"""A degree-3 EME model (issue 9) runs identically in every runtime: EMEModel.simulate's
Python and compiled backends, the pythonfmu FMU and the native C FMU (1e-12 normalised).

The model is the synthetic FMU-test model (tests/fmu/synthetic.py) in model-file format 2 with
``dynamic_degree`` 3 and non-zero terms of degree 1, 2 and 3 in the identified entries; both
scheduling kinds: alpha = (n_HC, A_n) (a scheduling state: the general float kernel) and
alpha = (W_f, A_n) (inputs only: the held-input shortcut of the Python FMU slave and the
vectorised linear path of EMEModel.simulate).
"""

import json

import numpy as np
import pytest

from eme_cosim.data.paths import standard_path
from eme_cosim.data.table import Table
from eme_cosim.eme.model import EMEModel
from eme_cosim.eme.structure import Structure
from eme_cosim.fmu import native_sim
from synthetic import synthetic_model_dict

#: Every runtime against EMEModel.simulate (Python backend), normalised outputs.
TOL = 1e-12
#: Rows of path3 driven through the FMUs (0.01-s rows: a ramp and two holds).
ROWS = 2500

#: Terms of degree >= 1 added to the synthetic model's constant entries, by (letter, q).
HIGHER = {("a", 4): {"x30": -0.6, "x11": 0.2, 2: -0.3},
          ("a", 1): {"x02": -0.4, "x21": 0.1},
          ("b", 1): {"x11": 0.3, "x20": 0.2, 1: 0.1},
          ("b", 3): {"x03": 0.2, "x12": -0.1},
          ("c", 2): {"x21": 0.1, "x02": -0.05, 1: 0.05},
          ("d", 1): {"x30": 0.05, "x11": 0.02}}


def degree3_dict(alpha, name):
    """The synthetic model with cubic dynamic entries, as a format-2 model file."""
    doc = synthetic_model_dict(alpha=alpha, name=name)
    s = Structure(doc["states"], doc["inputs"], doc["outputs"], list(alpha), 3)
    g_names, h_names = s.dynamic_names_grid()
    dyn = {}
    for block in (g_names, h_names):
        for row in block:
            for entry in row:
                letter, q = entry[0][2], int(entry[0][3:-1])
                extra = HIGHER.get((letter, q), {})
                for t, coeff in enumerate(entry):
                    if t < s.m:
                        dyn[coeff] = extra.get(t + 1, 0.0)
                    elif t == s.m:
                        dyn[coeff] = doc["dynamic_coefficients"][entry[0][:-1] + str(s.m + 1)]
                    else:
                        dyn[coeff] = extra.get(coeff.rsplit("_", 1)[1], 0.0)
    doc.update(format_version=2, dynamic_degree=3, dynamic_coefficients=dyn)
    return doc


@pytest.fixture(scope="module", params=[("n_HC", "A_n"), ("W_f", "A_n")],
                ids=["nhc_an", "wf_an"])
def degree3(request, tmp_path_factory):
    folder = tmp_path_factory.mktemp("degree3")
    path = folder / "model.json"
    path.write_text(json.dumps(degree3_dict(request.param, "deg3_" + request.param[0])))
    return EMEModel.load(path), path, folder


def _inputs():
    table = standard_path("path3")
    return Table((k, np.asarray(v)[:ROWS]) for k, v in table.items())


def _fmu_rows(fmu_path, model, table):
    from eme_cosim.cosim.runner import FmuRunner
    names = [o + "_norm" for o in model.outputs]
    rows = np.empty((len(table["time"]), len(names)))
    with FmuRunner(fmu_path) as runner:
        runner.initialize({n: table[n][0] for n in model.inputs})
        for k in range(len(table["time"])):
            runner.set({n: table[n][k] for n in model.inputs})
            rows[k] = runner.get(names)
            if k + 1 < len(table["time"]):
                runner.step(table["time"][k], table["time"][k + 1] - table["time"][k])
        errors = [m for m in runner.messages if m[0] >= 2]
    assert not errors, errors
    return rows


def _norm(model, sim):
    return np.column_stack([model.to_norm(o, sim[o]) for o in model.outputs])


def test_the_model_file_keeps_degree_and_higher_terms(degree3):
    model, path, folder = degree3
    assert model.dynamic_degree == 3 and model._Kg.shape[-1] == 10
    model.save(folder / "again.json")
    again = EMEModel.load(folder / "again.json")
    assert json.loads((folder / "again.json").read_text())["format_version"] == 2
    assert again.dynamic_coefficients == model.dynamic_coefficients
    lin = model.linearize([1.0, 0.5])
    assert np.all(lin.eigenvalues.real < 0)
    if model.alpha[0] == "W_f":
        # a22 = -3 - 0.3 alpha_2 - 0.6 alpha_1^3 + 0.2 alpha_1 alpha_2 (identified column)
        assert lin.A[1, 1] == pytest.approx(-3.0 - 0.3 * 0.5 - 0.6 + 0.2 * 0.5, abs=1e-12)


def test_every_runtime_gives_the_same_response(degree3):
    from eme_cosim.fmu.native_build import build_native_fmu
    from eme_cosim.fmu.pythonfmu_build import build_eme_fmu
    model, path, folder = degree3
    table = _inputs()
    reference = _norm(model, model.simulate(table))
    compiled = _norm(model, native_sim.simulate(model, table, backend="native"))
    assert np.max(np.abs(compiled - reference)) <= TOL
    native = build_native_fmu(path, folder / "native.fmu")
    assert np.max(np.abs(_fmu_rows(native.path, model, table) - reference)) <= TOL
    python = build_eme_fmu(path, folder / "python.fmu")
    assert np.max(np.abs(_fmu_rows(python.path, model, table) - reference)) <= TOL
    # and the response differs from the affine model's: the higher terms are live
    affine = synthetic_model_dict(alpha=model.alpha)
    from eme_cosim.eme.model_file import model_from_dict
    base = model_from_dict(affine)
    assert np.max(np.abs(_norm(base, base.simulate(table)) - reference)) > 1e-3
