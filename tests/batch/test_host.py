"""``[study] hard_timeout``: a case whose FMU call never returns is killed with its case host
process and recorded as failed; the next cases run in a new host, with the results of the
in-process run."""

import pathlib
import shutil
import textwrap

import pyarrow.parquet as pq
import pytest

from eme_cosim.batch import host
from eme_cosim.batch.runner import run_study
from eme_cosim.batch.study import load_study
from eme_cosim.errors import ValidationError

HERE = pathlib.Path(__file__).resolve().parent

STUDY = """
[study]
timeout = 3.0
{hard}
[fmus.hang]
fmu = "{fmu}"
[scenarios.p3]
kind = "path"
path = "path3"
stop = 1.0
[axes.scale]
target = "input.scale.W_f"
values = {scales}
[metrics]
final = ["y"]
"""


@pytest.fixture(scope="module")
def hang_fmu(tmp_path_factory):
    from pythonfmu.builder import FmuBuilder

    folder = tmp_path_factory.mktemp("hang")
    shutil.copy(HERE / "hang_fmu.py", folder / "hang_fmu.py")
    return FmuBuilder.build_FMU(folder / "hang_fmu.py", dest=folder)


def _run(tmp_path, fmu, name, hard, scales):
    path = tmp_path / f"{name}.toml"
    path.write_text(textwrap.dedent(STUDY.format(fmu=fmu, hard=hard, scales=scales)))
    run_study(load_study(path), tmp_path / name, scheduler="serial", quiet=True)
    return pq.read_table(tmp_path / name / "cases.parquet").drop(["wall_s"]).to_pylist()


def test_a_hung_fmu_call_is_killed_and_the_next_cases_run(hang_fmu, tmp_path, monkeypatch):
    monkeypatch.setattr(host, "GRACE_S", 0.5)
    rows = _run(tmp_path, hang_fmu, "hard", "hard_timeout = true", "[1.0, 2.0, 1.01]")
    assert [r["status"] for r in rows][0::2] == ["ok", "ok"]
    assert rows[1]["status"] == ("CaseTimeout: case ran longer than the hard timeout of 3.5 s "
                                 "(the study's timeout 3 s + 0.5 s): an FMU call did not "
                                 "return; its case host process was killed")
    assert rows[1]["hang.y.final"] is None
    assert not host._HOSTS or all(h.proc.poll() is None for h in host._HOSTS)
    # the cases that finish give the rows of the run in this process (no host)
    plain = _run(tmp_path, hang_fmu, "plain", "", "[1.0, 1.01]")
    assert [{k: v for k, v in r.items() if k != "case"} for r in rows[0::2]] == \
        [{k: v for k, v in r.items() if k != "case"} for r in plain]
    assert 1.5 < rows[0]["hang.y.final"] < 3      # y = W_f + A_n


def test_hard_timeout_must_be_a_boolean(hang_fmu, tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(textwrap.dedent(STUDY.format(fmu=hang_fmu, hard="hard_timeout = 1",
                                                 scales="[1.0]")))
    with pytest.raises(ValidationError, match=r"\[study\].hard_timeout is 1; expected true "
                                              r"or false"):
        load_study(path)
