"""``demo --out``: never deletes what it did not write (issue 15), fast (stages replaced).

Before: ``demo --fast --quiet --out .`` in a clone deleted every tracked file under models/.
Now the run is built in a temporary sibling folder and renamed to --out on success; an
existing --out is replaced only if it carries the marker of a previous run.
"""

import json

import pytest

from eme_cosim.cli import main
from eme_cosim.data.atomic import OUTPUT_MARKER
from eme_cosim.study import demo


def _fake_stages(run):
    """A stand-in for the study: writes into the run folder like the real stages."""
    (run.out / "models" / "m.json").write_text("{}\n")
    run.results["settings"] = {"fast": run.settings.fast}
    run.write_json("metrics.json", run.results)
    (run.out / "index.html").write_text("<html></html>\n")
    return run.results


def _tree(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def test_a_folder_not_written_by_the_demo_is_refused_untouched(tmp_path, capsys, monkeypatch):
    ran = []
    monkeypatch.setattr(demo, "_run_stages", lambda run: ran.append(run))
    clone = tmp_path / "clone"
    for sub in ("models", "data", "figures", "fmus", "cosim"):
        (clone / sub).mkdir(parents=True)
        (clone / sub / "tracked.txt").write_text(sub)
    (clone / "metrics.json").write_text("mine")
    before = {p: p.read_bytes() for p in clone.rglob("*") if p.is_file()}
    status = main(["demo", "--fast", "--quiet", "--out", str(clone)])
    err = capsys.readouterr().err
    assert status == 2 and err.count("\n") == 1 and OUTPUT_MARKER in err
    assert {p: p.read_bytes() for p in clone.rglob("*") if p.is_file()} == before
    assert ran == [] and sorted(p.name for p in tmp_path.iterdir()) == ["clone"]


def test_out_dot_in_a_clone_is_refused(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(demo, "_run_stages", _fake_stages)
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "turbofan.json").write_text("tracked")
    monkeypatch.chdir(tmp_path)
    assert main(["demo", "--fast", "--quiet", "--out", "."]) == 2
    assert (tmp_path / "models" / "turbofan.json").read_text() == "tracked"
    assert _tree(tmp_path) == ["models", "models/turbofan.json"]


def test_a_run_builds_a_new_folder_with_the_marker(tmp_path, monkeypatch):
    monkeypatch.setattr(demo, "_run_stages", _fake_stages)
    out = tmp_path / "report"
    demo.run_demo(out, fast=True, quiet=True)
    assert json.loads((out / OUTPUT_MARKER).read_text())["kind"] == "demo"
    assert (out / "models" / "m.json").is_file() and (out / "index.html").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_a_previous_run_is_replaced_whole(tmp_path, monkeypatch):
    monkeypatch.setattr(demo, "_run_stages", _fake_stages)
    out = tmp_path / "report"
    demo.run_demo(out, fast=True, quiet=True)
    (out / "figures" / "stale.png").write_bytes(b"old")
    demo.run_demo(out, fast=False, quiet=True)
    assert not (out / "figures" / "stale.png").exists()
    assert json.loads((out / "metrics.json").read_text())["settings"] == {"fast": False}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_an_empty_folder_is_accepted(tmp_path, monkeypatch):
    monkeypatch.setattr(demo, "_run_stages", _fake_stages)
    out = tmp_path / "empty"
    out.mkdir()
    demo.run_demo(out, quiet=True)
    assert (out / OUTPUT_MARKER).is_file()


def test_a_failed_run_leaves_the_previous_report_and_no_temporary_folder(tmp_path,
                                                                         monkeypatch):
    monkeypatch.setattr(demo, "_run_stages", _fake_stages)
    out = tmp_path / "report"
    demo.run_demo(out, quiet=True)
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}

    def fail(run):
        (run.out / "data" / "half.csv").write_text("partial")
        raise RuntimeError("stage 3 failed")

    monkeypatch.setattr(demo, "_run_stages", fail)
    with pytest.raises(RuntimeError, match="stage 3 failed"):
        demo.run_demo(out, quiet=True)
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_a_non_finite_result_is_refused_not_written_as_a_token(tmp_path, monkeypatch):
    def bad(run):
        run.results["timing"] = {"ratio": float("inf")}
        run.write_json("metrics.json", run.results)

    monkeypatch.setattr(demo, "_run_stages", bad)
    out = tmp_path / "report"
    with pytest.raises(ValueError, match="timing.ratio is not finite"):
        demo.run_demo(out, quiet=True)
    assert not out.exists()
