"""CLI: identify --corrected, simulate and linearize of corrected models and families."""

import json
import math
import pathlib

import numpy as np
import pytest

from eme_cosim.cli import main
from eme_cosim.data.flight import similarity
from eme_cosim.data.paths import standard_path
from eme_cosim.data.table import Table, read_table, write_table
from eme_cosim.eme.corrected import Correction, default_exponents
from eme_cosim.eme.model import EMEModel

ROOT = pathlib.Path(__file__).resolve().parents[2]
PHYSICAL = ROOT / "models" / "identified" / "ncl_wf_an.json"
FAMILY = ROOT / "models" / "envelope" / "ncl_nhc_an_family.json"
FC = (7000.0, 0.6, 10.0)


def _run(capsys, *argv):
    status = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def _plant():
    model = EMEModel.load(PHYSICAL)
    names = list(dict.fromkeys(model.states + model.inputs + model.outputs))
    model.correction = Correction(default_exponents(names, model.units))
    return model


@pytest.fixture(scope="module")
def altitude_files(tmp_path_factory):
    """Physical steady and dynamic data of the corrected plant at 7 km, Ma 0.6, ISA+10."""
    tmp = tmp_path_factory.mktemp("alt")
    plant = _plant()
    theta, delta = similarity(*FC)
    corr = plant.correction
    alphas = [[i / 9, j / 9] for i in range(10) for j in range(10)]
    steady = Table()
    for v in plant.variables:
        values = np.array([plant.equilibrium(a)[v] for a in alphas])
        steady[v] = plant.to_phys(v, values) * corr.factor(v, theta, delta)
    for c, v in zip(("H", "Ma", "dT_ISA"), FC):
        steady[c] = np.full(len(alphas), v)
    write_table(tmp / "steady.csv", steady)
    p = standard_path("path12", dt_s=0.02)
    n = len(p["time"])
    table = Table(time=p["time"], W_f=p["W_f"] * delta * math.sqrt(theta), A_n=p["A_n"],
                  H=np.full(n, FC[0]), Ma=np.full(n, FC[1]), dT_ISA=np.full(n, FC[2]))
    write_table(tmp / "dyn.in.csv", table)
    write_table(tmp / "dyn.csv", plant.simulate(table, dt_max_s=0.005))
    return plant, tmp


def test_identify_corrected_at_altitude_recovers_the_sls_model(tmp_path, capsys, altitude_files):
    plant, tmp = altitude_files
    out = tmp_path / "c.json"
    status, text, err = _run(capsys, "identify", "--steady", tmp / "steady.csv", "--dynamic",
                             tmp / "dyn.csv", "--alpha", "W_f,A_n", "--corrected", "--out", out)
    assert status == 0, err
    data = json.loads(out.read_text())
    assert data["format_version"] == 3 and data["correction"]["rule"] == "similarity"
    assert data["provenance"]["settings"]["corrected"]["time"] == [0.5, -1.0]
    model = EMEModel.load(out)
    # the corrected data are the SLS plant's, so its manifold comes back (in its own
    # normalisation: compare physical corrected values at the same corrected inputs)
    for w in np.linspace(1.6, 2.38, 5):
        for a in np.linspace(0.26, 0.31, 4):
            e0 = plant.equilibrium([plant.to_norm("W_f", w), plant.to_norm("A_n", a)])
            e1 = model.equilibrium([model.to_norm("W_f", w), model.to_norm("A_n", a)])
            for v in ("n_HC", "n_LC", "EPR"):
                assert abs(float(model.to_phys(v, e1[v])) - float(plant.to_phys(v, e0[v]))) \
                    < 1e-3 * plant.scaling.span(v), v
    # simulate needs the flight columns and converts back to physical units
    res = tmp_path / "r.csv"
    status, _, err = _run(capsys, "simulate", "--model", out, "--input", tmp / "dyn.in.csv",
                          "--out", res)
    assert status == 0, err
    got, ref = read_table(res), read_table(tmp / "dyn.csv")
    assert np.max(np.abs(got["n_HC"] - ref["n_HC"])) / plant.scaling.span("n_HC") < 2e-3


def test_identify_corrected_without_flight_columns_is_one_line(tmp_path, capsys, altitude_files):
    _, tmp = altitude_files
    steady = read_table(tmp / "steady.csv")
    del steady["Ma"]
    write_table(tmp_path / "s.csv", steady)
    status, _, err = _run(capsys, "identify", "--steady", tmp_path / "s.csv", "--dynamic",
                          tmp / "dyn.csv", "--alpha", "W_f,A_n", "--corrected", "--out",
                          tmp_path / "c.json")
    assert status == 2 and err.count("\n") == 1
    assert "steady data: a corrected model needs the flight-condition columns" in err
    assert not (tmp_path / "c.json").exists()


def test_simulate_family_and_linearize_at_a_condition(tmp_path, capsys, altitude_files):
    _, tmp = altitude_files
    res = tmp_path / "f.csv"
    status, _, err = _run(capsys, "simulate", "--model", FAMILY, "--input", tmp / "dyn.in.csv",
                          "--out", res)
    assert status == 0, err
    out = read_table(res)
    assert list(out)[:6] == ["time", "W_f", "A_n", "H", "Ma", "dT_ISA"]
    status, _, err = _run(capsys, "simulate", "--model", FAMILY, "--input", tmp / "dyn.in.csv",
                          "--out", res, "--backend", "native")
    assert status == 2 and "--backend native" in err
    lin = tmp_path / "lin.json"
    status, _, err = _run(capsys, "linearize", "--model", FAMILY, "--altitude", 7000,
                          "--mach", 0.6, "--dt-isa", 10, "--out", lin)
    assert status == 0, err
    doc = json.loads(lin.read_text())
    assert doc["units"] == "normalised corrected"
    assert doc["flight_condition"] == {"H": 7000.0, "Ma": 0.6, "dT_ISA": 10.0}
    # per physical second: the corrected-time rates times delta / sqrt(theta)
    sls = tmp_path / "sls.json"
    assert _run(capsys, "linearize", "--model", ROOT / "models" / "envelope" /
                "ncl_nhc_an_corrected.json", "--out", sls)[0] == 0
    lin_c = tmp_path / "c.json"
    assert _run(capsys, "linearize", "--model", ROOT / "models" / "envelope" /
                "ncl_nhc_an_corrected.json", "--altitude", 7000, "--mach", 0.6, "--dt-isa", 10,
                "--out", lin_c)[0] == 0
    theta, delta = similarity(*FC)
    a0 = np.array(json.loads(sls.read_text())["points"][0]["A"])
    a1 = np.array(json.loads(lin_c.read_text())["points"][0]["A"])
    assert np.allclose(a1, a0 * delta / math.sqrt(theta), rtol=1e-13, atol=0)
    status, _, err = _run(capsys, "linearize", "--model", PHYSICAL, "--altitude", 7000,
                          "--mach", 0.6, "--out", tmp_path / "p.json")
    assert status == 2 and "physical model identified at one condition" in err
