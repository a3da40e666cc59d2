"""EME-vs-NCL Jacobian comparison (issue 9): eigenvalue pairing, entry errors, the command."""

import json

import numpy as np
import pytest

from eme_cosim.cli import main
from eme_cosim.study.jacobian_check import (default_points, entry_errors, pair_eigenvalues,
                                            summarise)


def test_pairing_follows_values_not_sort_order():
    # the EME fast eigenvalue crosses the slow one: a sort would pair -4 with -3.9
    eme, ncl = pair_eigenvalues([-3.9, -4.2], [-10.0, -3.5])
    assert ncl.tolist() == [-10.0, -3.5]
    assert eme.tolist() == [-4.2, -3.9]


def test_pairing_matches_complex_pairs():
    eme, ncl = pair_eigenvalues([-1 - 2j, -5, -1 + 2j], [-1.1 + 2j, -1.1 - 2j, -4.8])
    assert np.allclose(ncl, [-4.8, -1.1 - 2j, -1.1 + 2j])
    assert np.allclose(eme, [-5, -1 - 2j, -1 + 2j])


def test_entry_errors_exclude_small_entries():
    ncl = np.array([[1.0, 0.05], [-2.0, 0.5]])
    eme = np.array([[1.1, 1.0], [-2.0, 0.4]])
    out = entry_errors(eme, ncl)
    assert out["excluded"] == 1 and out["compared"] == 3
    assert out["relative"][0][1] is None
    assert out["max"] == pytest.approx(0.2)
    assert out["median"] == pytest.approx(0.1)


def test_default_points_are_grid_and_midpoints():
    pts = default_points()
    assert len(pts) == 181
    assert sum(p[2] == "midpoint" for p in pts) == 81


def test_summary_counts_points_within():
    rec = {"eigenvalue_relative_error": [0.01, 0.2],
           "entries": {k: {"relative": [[0.1, None]]} for k in "ABCD"}}
    rec2 = {"eigenvalue_relative_error": [0.02, 0.03],
            "entries": {k: {"relative": [[0.3, 0.5]]} for k in "ABCD"}}
    s = summarise([rec, rec2])
    assert s["all_eigenvalues_within_5pct"] == 0.5
    assert s["eigenvalues"][1]["max"] == 0.2
    assert s["entries"]["A"]["median"] == pytest.approx(0.3)


def test_command_against_engine_linearize(tmp_path, repo_root):
    from eme_cosim.engine import load_turbofan

    at = tmp_path / "at.csv"
    at.write_text("W_f,A_n\n2.0,0.28\n")
    out = tmp_path / "j.json"
    model = repo_root / "models" / "identified" / "ncl_wf_an.json"
    assert main(["jacobian-check", "--model", str(model), "--at", str(at), "--out", str(out),
                 "--quiet"]) == 0
    doc = json.loads(out.read_text())
    point = doc["points"][0]
    lin = load_turbofan().linearize(2.0, 0.28)
    assert np.allclose(sorted(np.real(lin["eigenvalues"])),
                       [e[0] for e in point["eigenvalues_ncl"]], rtol=1e-9)
    eme = np.array([complex(*e) for e in point["eigenvalues_eme"]])
    ncl = np.array([complex(*e) for e in point["eigenvalues_ncl"]])
    assert np.allclose(point["eigenvalue_relative_error"], np.abs(eme - ncl) / np.abs(ncl))
    assert np.allclose(np.sort(np.linalg.eigvals(point["eme"]["A"]).real), np.sort(eme.real))
    assert doc["entry_floor"] == 0.1 and doc["summary"]["points"] == 1


def test_command_refuses_missing_columns(tmp_path, repo_root, capsys):
    at = tmp_path / "at.csv"
    at.write_text("W_f\n2.0\n")
    out = tmp_path / "j.json"
    model = repo_root / "models" / "identified" / "ncl_wf_an.json"
    assert main(["jacobian-check", "--model", str(model), "--at", str(at), "--out",
                 str(out)]) == 2
    assert "A_n" in capsys.readouterr().err
    assert not out.exists()
