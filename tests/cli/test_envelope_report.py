"""``eme-cosim envelope --out DIR``: the report folder (slow: NCL steady maps and a climb)."""

import json

import pytest

from eme_cosim.cli import main


@pytest.mark.slow
def test_envelope_report_writes_its_files(tmp_path, capsys):
    out = tmp_path / "rep"
    status = main(["envelope", "--out", str(out), "--h-levels", "2", "--ma-levels", "2",
                   "--levels", "3", "--climb", "20", "--quiet"])
    assert status == 0, capsys.readouterr().err
    names = {p.name for p in out.iterdir()}
    assert {"envelope.png", "error_maps.png", "climb.png", "climb.csv",
            "envelope_eme.json"} <= names
    doc = json.loads((out / "envelope_eme.json").read_text())
    assert len(doc["conditions"]) == 4
    # the family beats correction alone at every condition away from SLS
    for row in doc["conditions"]:
        if row["flight_condition"]["H"] > 0:
            assert row["family"]["max"] < row["corrected_sls"]["max"]
    assert doc["climb"]["rmse"]["family"]["max"] < doc["climb"]["rmse"]["corrected_sls"]["max"]


def test_envelope_report_refuses_a_physical_model_as_corrected(tmp_path, capsys):
    status = main(["envelope", "--out", str(tmp_path / "r"), "--corrected",
                   "models/identified/ncl_wf_an.json"])
    err = capsys.readouterr().err
    assert status == 2 and "expected a model in corrected variables" in err
    assert err.count("\n") == 1 and not (tmp_path / "r").exists()
