"""The FMUs run where eme-cosim is not installed, several at once in one process.

A subprocess started with ``python -I -S`` sees only the standard library and the
site-packages folders we hand it (numpy, scipy, fmpy); it checks that ``import eme_cosim``
fails, then runs the NCL FMU and both preset EME FMUs together (pythonfmu issue 228: their
slave modules must not collide) and returns their outputs, which must equal the in-process
runs: ``EMEModel.simulate`` for the EME FMUs, the same NCL FMU run here with eme-cosim
importable for the NCL (engine.simulate itself is compared in test_ncl_fmu.py).
"""

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from drive import run_fmpy
from fmu_fixtures import PRESETS
from eme_cosim.data.paths import normalised_path, standard_path
from eme_cosim.data.table import Table
from eme_cosim.eme.model import EMEModel
from eme_cosim.engine import load_turbofan

CHILD = pathlib.Path(__file__).with_name("isolated_child.py")
EQUAL_TOL = 1e-9
DURATION_S = 12.0


def _site_packages():
    import fmpy
    import numpy
    import scipy
    folders = {str(pathlib.Path(m.__file__).resolve().parents[1]) for m in (numpy, scipy, fmpy)}
    for folder in folders:
        assert not (pathlib.Path(folder) / "eme_cosim").exists()
    return sorted(folders)


@pytest.mark.slow
def test_fmus_run_without_eme_cosim_and_together(ncl_fmu, preset_fmus, tmp_path):
    keep = standard_path("path12", 0.01)["time"] <= DURATION_S + 1e-9
    phys = standard_path("path12", 0.01)
    t, wf_n, an_n = (a[keep] for a in normalised_path("path12", 0.01))
    wf, an = phys["W_f"][keep], phys["A_n"][keep]
    engine = load_turbofan()
    fmus = [{"name": "ncl", "path": str(ncl_fmu.path), "inputs": {"W_f": wf.tolist(),
                                                                   "A_n": an.tolist()},
             "outputs": list(engine.OUTPUTS)}]
    expected = {"ncl": run_fmpy(ncl_fmu.path, {"W_f": wf, "A_n": an}, list(engine.OUTPUTS),
                                0.01, time_s=t)}
    for name, result in preset_fmus.items():
        model = EMEModel.load(PRESETS / f"{name}.json")
        sim = model.simulate(Table(time=t, W_f=wf_n, A_n=an_n), dt_max_s=0.01)
        fmus.append({"name": name, "path": str(result.path),
                     "inputs": {"W_f_norm": wf_n.tolist(), "A_n_norm": an_n.tolist()},
                     "outputs": [f"{o}_norm" for o in model.outputs]})
        expected[name] = np.column_stack([sim[o] for o in model.outputs])
    job = {"site_packages": _site_packages(), "fmus": fmus, "time": t.tolist(),
           "out": str(tmp_path / "out.json")}
    (tmp_path / "job.json").write_text(json.dumps(job))
    proc = subprocess.run([sys.executable, "-I", "-S", str(CHILD), str(tmp_path / "job.json")],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads((tmp_path / "out.json").read_text())
    assert result["eme_cosim_importable"] is False
    # every FMU brought its own uniquely named slave module and package
    assert len([m for m in result["modules"] if "." not in m]) == 6, result["modules"]
    scaling = engine.scaling
    for name, rows in result["outputs"].items():
        got = np.array(rows)
        if name == "ncl":
            spans = np.array([scaling.span(o) for o in engine.OUTPUTS])
            err = np.max(np.abs(got - expected[name]) / spans, axis=0)
        else:
            err = np.max(np.abs(got - expected[name]), axis=0)
        assert np.all(err <= EQUAL_TOL), (name, err)
