"""``eme-cosim batch --example FILE``: a documented study that runs as written."""

import pyarrow.parquet as pq
import pytest

from eme_cosim.batch.study import load_study
from eme_cosim.cli import main


def test_example_is_valid_and_has_at_least_20_cases(tmp_path, capsys):
    path = tmp_path / "study.toml"
    assert main(["batch", "--example", str(path)]) == 0
    assert "wrote" in capsys.readouterr().out
    study = load_study(path)
    assert study.n_cases >= 20
    assert study.reference == "ncl" and set(study.fmus) == {"ncl", "eme"}
    text = path.read_text()
    assert text.count("\n#") > 15          # documented
    # refuses to overwrite a directory, and --example goes alone
    assert main(["batch", "--example", str(tmp_path)]) == 2
    assert main(["batch", "--example", str(path), "--out", str(tmp_path / "o")]) == 2


@pytest.mark.slow
def test_example_runs_as_written(tmp_path, capsys):
    path = tmp_path / "study.toml"
    assert main(["batch", "--example", str(path)]) == 0
    out = tmp_path / "results"
    assert main(["batch", str(path), "--out", str(out), "--workers", "2", "--quiet"]) == 0
    table = pq.read_table(out / "cases.parquet")
    assert table.num_rows == load_study(path).n_cases >= 20
    assert set(table.column("status").to_pylist()) == {"ok"}
    rmse = table.column("eme.n_HC.rmse").to_pylist()
    assert all(0 < v < 0.05 for v in rmse)
    assert (out / "index.html").is_file() and (out / "fmus" / "ncl.fmu").is_file()
    assert len(list((out / "series").glob("*.parquet"))) == table.num_rows
