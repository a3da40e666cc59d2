"""Output placement helpers of data/atomic.py added for issue 15: files built by other
programs (:func:`atomic_path`) and report folders (:func:`atomic_dir`)."""

import threading

import pytest

from eme_cosim.data.atomic import (OUTPUT_MARKER, OutputRefused, atomic_dir, atomic_path,
                                   check_output_dir, first_non_finite, json_text)


def test_atomic_path_replaces_only_on_success(tmp_path):
    out = tmp_path / "x.fmu"
    out.write_bytes(b"good")
    with pytest.raises(RuntimeError):
        with atomic_path(out) as partial:
            partial.write_bytes(b"half")
            raise RuntimeError("validator said no")
    assert out.read_bytes() == b"good" and [p.name for p in tmp_path.iterdir()] == ["x.fmu"]
    with atomic_path(out) as partial:
        assert partial.parent == tmp_path and partial.name.endswith(".part")
        partial.write_bytes(b"new")
    assert out.read_bytes() == b"new" and [p.name for p in tmp_path.iterdir()] == ["x.fmu"]


def test_atomic_path_refuses_a_directory(tmp_path):
    with pytest.raises(OutputRefused, match="is an existing directory"):
        with atomic_path(tmp_path):
            pass
    assert list(tmp_path.iterdir()) == []


def test_check_output_dir_accepts_new_empty_and_marked_folders_only(tmp_path):
    check_output_dir(tmp_path / "new")
    check_output_dir(tmp_path)                       # empty
    (tmp_path / "f.txt").write_text("x")
    with pytest.raises(OutputRefused, match="not written by eme-cosim"):
        check_output_dir(tmp_path)
    with pytest.raises(OutputRefused, match="is not a folder"):
        check_output_dir(tmp_path / "f.txt")
    (tmp_path / OUTPUT_MARKER).write_text("{}")
    check_output_dir(tmp_path)
    link = tmp_path.parent / (tmp_path.name + "_link")
    link.symlink_to(tmp_path)
    try:
        with pytest.raises(OutputRefused, match="is not a folder"):
            check_output_dir(link)                   # a symlink is never replaced
    finally:
        link.unlink()


@pytest.mark.parametrize("exchange", [True, False], ids=["renameat2", "two-renames"])
def test_concurrent_report_folders_each_install_whole(tmp_path, monkeypatch, exchange):
    """Also with the fallback for systems without renameat2 (old folder renamed aside)."""
    if not exchange:
        from eme_cosim.data import atomic
        monkeypatch.setattr(atomic, "_exchange", lambda a, b: False)
    out = tmp_path / "report"
    errors = []
    start = threading.Barrier(4)

    def writer(k):
        try:
            start.wait()
            with atomic_dir(out, "test") as work:
                for j in range(20):
                    (work / f"file{j}.txt").write_text(str(k))
        except Exception as exc:  # pragma: no cover - reported below
            errors.append(exc)

    threads = [threading.Thread(target=writer, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    contents = {(out / f"file{j}.txt").read_text() for j in range(20)}
    assert len(contents) == 1                        # one writer's folder, never a mix
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_a_replaced_report_folder_never_disappears(tmp_path):
    """The old folder was renamed aside before the new one took its place, so a reader could
    briefly find no report at all; now the two trade places in one renameat2 exchange."""
    from eme_cosim.data import atomic
    out = tmp_path / "report"
    with atomic_dir(out, "test") as work:
        (work / "index.html").write_text("0")
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "in_a").write_text("")
    if not atomic._exchange(tmp_path / "a", tmp_path / "b"):
        pytest.skip("this system cannot exchange two paths (renameat2)")
    assert (tmp_path / "b" / "in_a").exists() and not (tmp_path / "a" / "in_a").exists()
    (tmp_path / "b" / "in_a").unlink()
    (tmp_path / "a").rmdir()
    (tmp_path / "b").rmdir()
    stop = threading.Event()
    seen = {"missing": 0, "reads": 0}

    def reader():
        while not stop.is_set():
            seen["reads"] += 1
            if not (out / "index.html").exists():
                seen["missing"] += 1

    watcher = threading.Thread(target=reader)
    watcher.start()
    try:
        for k in range(1, 60):
            with atomic_dir(out, "test") as work:
                (work / "index.html").write_text(str(k))
    finally:
        stop.set()
        watcher.join()
    assert (out / "index.html").read_text() == "59"
    assert seen["reads"] > 100 and seen["missing"] == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]   # old folders removed


def test_first_non_finite_names_the_field():
    assert first_non_finite({"a": [1.0, {"b": float("nan")}]}) == "a.1.b"
    assert first_non_finite({"a": [1.0, None, "inf"]}) is None
    with pytest.raises(OutputRefused, match="points.0.A is not finite"):
        json_text({"points": [{"A": float("-inf")}]})
