"""``eme-cosim ncl steady --scheduler``: the steady grid on the batch machinery."""

import numpy as np

from eme_cosim.cli import main
from eme_cosim.data.table import read_table


def test_steady_grid_on_every_scheduler_is_the_same(tmp_path):
    tables = {}
    for scheduler in ("serial", "threads", None):
        out = tmp_path / f"{scheduler}.csv"
        args = ["ncl", "steady", "--out", str(out), "--wf-levels", "3", "--an-levels", "4",
                "--quiet"]
        if scheduler:
            args += ["--scheduler", scheduler, "--workers", "2"]
        assert main(args) == 0
        tables[scheduler] = read_table(out)
    for scheduler in ("threads",):
        for column, values in tables["serial"].items():
            assert np.array_equal(tables[scheduler][column], values), (scheduler, column)
    # the plain run warm-starts across the whole grid: equal within the solver tolerance
    for column, values in tables[None].items():
        np.testing.assert_allclose(tables["serial"][column], values, rtol=1e-7, atol=1e-9)
    assert tables["serial"].n_rows == 12


def test_steady_refuses_a_bad_scheduler(tmp_path, capsys):
    assert main(["ncl", "steady", "--out", str(tmp_path / "s.csv"), "--scheduler",
                 "carrier-pigeon"]) == 2
    assert "is not a scheduler" in capsys.readouterr().err
    assert not (tmp_path / "s.csv").exists()


def test_envelope_on_a_scheduler_equals_serial_and_the_plain_run(tmp_path):
    """``ncl envelope --scheduler``: one task per flight condition; threads equal serial bit
    for bit, and the plain run (one warm start across the conditions) within the solver's
    tolerance."""
    import json

    tables, docs = {}, {}
    for scheduler in ("serial", "threads", None):
        out = tmp_path / f"env_{scheduler}"
        args = ["ncl", "envelope", "--out", str(out), "--h-levels", "2", "--ma-levels", "2",
                "--wf-levels", "2", "--an-levels", "3", "--quiet"]
        if scheduler:
            args += ["--scheduler", scheduler, "--workers", "2"]
        assert main(args) == 0
        tables[scheduler] = read_table(out / "envelope.csv")
        docs[scheduler] = json.loads((out / "envelope.json").read_text())
    assert tables["serial"].n_rows == docs["serial"]["converged"] > 6
    for column, values in tables["serial"].items():
        assert np.array_equal(tables["threads"][column], values), column
        np.testing.assert_allclose(tables[None][column], values, rtol=1e-7, atol=1e-9)
    assert docs["threads"]["conditions"] == docs["serial"]["conditions"]
    assert [c["flight_condition"] for c in docs[None]["conditions"]] == \
        [c["flight_condition"] for c in docs["serial"]["conditions"]]
