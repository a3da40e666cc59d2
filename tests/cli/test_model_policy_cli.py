"""Issue 15 at the command line: sparse input paths, the input rule, unusable models and
``--allow-unstable`` (simulate, linearize, export)."""

import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

from eme_cosim.cli import main
from eme_cosim.data.table import read_table

IDENTIFIED = pathlib.Path(__file__).resolve().parents[2] / "models" / "identified"
WF = IDENTIFIED / "ncl_wf_an.json"
NHC = IDENTIFIED / "ncl_nhc_an.json"


def _cli(*argv):
    """Run ``python -m eme_cosim`` (its own logging set-up: warnings reach stderr)."""
    done = subprocess.run([sys.executable, "-m", "eme_cosim", *map(str, argv)],
                          capture_output=True, text=True, timeout=300)
    return done.returncode, done.stdout, done.stderr


def _one_error_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("eme-cosim: error: "), err
    assert "Traceback" not in err
    return lines[0]


@pytest.fixture(scope="module")
def flipped(tmp_path_factory):
    """The committed W_f, A_n model with the sign of a11's constant term flipped."""
    data = json.loads(WF.read_text())
    data["dynamic_coefficients"]["k_a13"] = -data["dynamic_coefficients"]["k_a13"]
    path = tmp_path_factory.mktemp("flipped") / "flipped.json"
    path.write_text(json.dumps(data))
    return path


@pytest.mark.parametrize("model", [WF, NHC], ids=["wf_an", "nhc_an"])
def test_sparse_path_from_the_paths_command(tmp_path, capsys, model):
    """``paths path12 --dt 10`` then ``simulate``: n_HC stayed in 12.7-13.5 krpm (it was
    -1.6e7 rpm at 20 s and -2.5e96 at 180 s)."""
    path, out = tmp_path / "p.csv", tmp_path / "s.csv"
    assert main(["paths", "path12", "--dt", "10", "--out", str(path)]) == 0
    assert main(["simulate", "--model", str(model), "--input", str(path), "--out", str(out),
                 "--backend", "python"]) == 0
    result = read_table(out)
    assert result.n_rows == 19
    assert 12700 < np.min(result["n_HC"]) and np.max(result["n_HC"]) < 13500
    assert 2.8 < np.min(result["EPR"]) and np.max(result["EPR"]) < 4.2


def test_an_input_outside_its_range_exits_2_without_output(tmp_path, capsys):
    path, out = tmp_path / "w.csv", tmp_path / "s.csv"
    path.write_text("time,W_f,A_n\n0,2.0,0.3\n1,12,0.3\n2,2.0,0.3\n")
    assert main(["simulate", "--model", str(WF), "--input", str(path), "--out", str(out)]) == 2
    line = _one_error_line(capsys.readouterr().err)
    assert "row 2 (t=1 s): input W_f = 12.0 kg/s is outside the allowed range" in line
    assert not out.exists()


def test_an_unstable_model_is_refused_by_every_command(tmp_path, flipped):
    path = tmp_path / "p.csv"
    assert main(["paths", "path1", "--out", str(path)]) == 0
    commands = {"simulate": ["--input", path, "--out", tmp_path / "s.csv"],
                "linearize": ["--out", tmp_path / "l.json"],
                "export": ["--out", tmp_path / "m.fmu"]}
    for command, rest in commands.items():
        status, _, err = _cli(command, "--model", flipped, *rest)
        line = _one_error_line(err)
        assert status == 2, command
        assert (f"{command}: model ncl_wf_an is unstable on its domain: A(alpha) has the "
                f"eigenvalue 23.78+0j 1/s at alpha = (W_f=1, A_n=1)") in line, line
        assert "--allow-unstable" in line
        assert not pathlib.Path(rest[-1]).exists(), command


def test_allow_unstable_warns_loudly_and_never_writes_garbage(tmp_path, flipped):
    path, out, lin = tmp_path / "p.csv", tmp_path / "s.csv", tmp_path / "l.json"
    assert main(["paths", "path12", "--out", str(path)]) == 0
    status, _, err = _cli("simulate", "--model", flipped, "--input", path, "--out", out,
                          "--allow-unstable", "--backend", "python")
    assert status == 2 and "UNSAFE EME MODEL" in err and "unstable on its domain" in err
    assert "the model diverged at row" in err.strip().splitlines()[-1]
    assert not out.exists()
    status, _, err = _cli("linearize", "--model", flipped, "--out", lin, "--allow-unstable")
    assert status == 0 and "UNSAFE EME MODEL" in err
    data = json.loads(lin.read_text(), parse_constant=lambda c: pytest.fail(c))
    assert max(e[0] for p in data["points"] for e in p["eigenvalues"]) > 0


def test_an_overflowing_model_is_refused_even_when_allowed(tmp_path):
    data = json.loads(WF.read_text())
    data["em_coefficients"]["EPR"]["k_p22"] = 1e308
    model = tmp_path / "p22.json"
    model.write_text(json.dumps(data))
    out = tmp_path / "l.json"
    for extra in ([], ["--allow-unstable"]):
        status, _, err = _cli("linearize", "--model", model, "--out", out, *extra)
        assert status == 2
        assert "is not finite at alpha" in _one_error_line(err)
        assert not out.exists()
