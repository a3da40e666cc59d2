"""``eme-cosim export`` and ``eme-cosim export-ncl``."""

import json
import pathlib
import sys

import pytest

from eme_cosim.cli import main
from eme_cosim.fmu.pythonfmu_build import validate

# the session FMU fixtures live with the FMU tests
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "fmu"))
from fmu_fixtures import (fmu_dir, ncl_fmu, preset_fmus, synthetic_fmu,  # noqa: E402,F401
                          synthetic_model_path)


def test_export_writes_a_valid_fmu(tmp_path, synthetic_model_path, capsys):
    out = tmp_path / "sub" / "model.fmu"
    assert main(["export", "--model", str(synthetic_model_path), "--out", str(out)]) == 0
    assert out.is_file() and validate(out) == []
    text = capsys.readouterr().out
    assert "fmpy validate: no problems" in text and str(out) in text


def test_export_options_reach_the_fmu(tmp_path, synthetic_model_path):
    out = tmp_path / "nolinear.fmu"
    assert main(["export", "--model", str(synthetic_model_path), "--out", str(out),
                 "--dt", "0.005", "--no-linear"]) == 0
    from fmpy import read_model_description
    md = read_model_description(str(out))
    names = {v.name: v for v in md.modelVariables}
    assert "A_1_1" not in names and float(names["dt_max"].start) == 0.005


def test_export_bad_model_is_one_line_exit_2(tmp_path, synthetic_model_path, capsys):
    data = json.loads(synthetic_model_path.read_text())
    del data["dynamic_coefficients"]["k_a21"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(data))
    assert main(["export", "--model", str(bad), "--out", str(tmp_path / "x.fmu")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "k_a21" in err and err.startswith("eme-cosim: error:")
    assert not (tmp_path / "x.fmu").exists()


def test_export_missing_model_is_exit_2(tmp_path, capsys):
    assert main(["export", "--model", str(tmp_path / "none.json"),
                 "--out", str(tmp_path / "x.fmu")]) == 2
    assert "none.json" in capsys.readouterr().err


@pytest.mark.slow
def test_export_ncl_writes_a_valid_fmu(tmp_path, capsys):
    out = tmp_path / "NCL.fmu"
    assert main(["export-ncl", "--out", str(out), "--dt", "0.02"]) == 0
    assert validate(out) == []
    from fmpy import read_model_description
    md = read_model_description(str(out))
    assert float({v.name: v for v in md.modelVariables}["dt_max"].start) == 0.02
    assert "NCL_turbofan_" in capsys.readouterr().out


# --- output placement (issue 15): build, validate, then rename -----------------------------
def test_an_invalid_build_leaves_the_existing_fmu_untouched(tmp_path, synthetic_model_path,
                                                            capsys, monkeypatch):
    from eme_cosim.fmu import pythonfmu_build

    out = tmp_path / "X.fmu"
    assert main(["export", "--model", str(synthetic_model_path), "--out", str(out)]) == 0
    good = out.read_bytes()
    capsys.readouterr()
    # the validator runs before the FMU reaches --out: a failing one writes nothing
    monkeypatch.setattr(pythonfmu_build, "validate", lambda path: ["injected problem"])
    assert main(["export", "--model", str(synthetic_model_path), "--out", str(out),
                 "--no-linear"]) == 2
    err = capsys.readouterr().err
    assert "injected problem" in err and "nothing written" in err
    assert out.read_bytes() == good
    assert sorted(p.name for p in tmp_path.iterdir()) == ["X.fmu"]


def test_out_naming_a_directory_is_refused(tmp_path, synthetic_model_path, capsys):
    folder = tmp_path / "adir"
    folder.mkdir()
    (folder / "keep.txt").write_text("mine")
    for argv in (["export", "--model", str(synthetic_model_path), "--out", str(folder)],
                 ["export", "--model", str(synthetic_model_path), "--out", str(folder),
                  "--native"],
                 ["export-ncl", "--out", str(folder)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "is an existing directory" in err
        assert [p.name for p in folder.iterdir()] == ["keep.txt"]
        assert sorted(p.name for p in tmp_path.iterdir()) == ["adir"]


def test_out_equal_to_the_model_is_refused(tmp_path, synthetic_model_path, capsys):
    model = tmp_path / "m.json"
    model.write_bytes(synthetic_model_path.read_bytes())
    assert main(["export", "--model", str(model), "--out", str(model)]) == 2
    assert "is the input --model" in capsys.readouterr().err
    assert model.read_bytes() == synthetic_model_path.read_bytes()


def test_a_failed_native_build_leaves_no_part_file(tmp_path, synthetic_model_path, capsys,
                                                   monkeypatch):
    from eme_cosim.errors import FMUBuildError
    from eme_cosim.fmu import native_build

    def fail(*args, **kwargs):
        raise FMUBuildError("injected compiler failure")

    monkeypatch.setattr(native_build, "compile_binary", fail)
    out = tmp_path / "N.fmu"
    out.write_bytes(b"previous")
    assert main(["export", "--model", str(synthetic_model_path), "--out", str(out),
                 "--native"]) == 2
    assert "injected compiler failure" in capsys.readouterr().err
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["N.fmu"]
