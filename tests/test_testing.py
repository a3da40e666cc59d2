"""``eme_cosim.testing.assert_fmus_close``: silent when within the limits, a readable
AssertionError (outputs, metrics, report path) otherwise."""

import pathlib
import sys

import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent / "cosim"))
from toy_fmus import INPUTS, toy_fmus  # noqa: E402,F401

from eme_cosim.testing import assert_fmus_close  # noqa: E402



def _maps(candidate):
    return {"toy_a": INPUTS, candidate: INPUTS}


def _inputs():
    t = np.arange(0.0, 3.0 + 1e-9, 0.5)
    return {"time": t, "W_f": np.where(t < 1.0, 1.8, 2.1), "A_n": np.full(t.size, 0.28)}


def test_passes_silently_within_the_limits(toy_fmus, tmp_path, capsys):
    assert assert_fmus_close(toy_fmus["toy_a"], toy_fmus["toy_rpm"], _inputs(), rmse=1e-12,
                             max_abs=1e-12, band=True, maps=_maps("toy_rpm"), step_s=0.05) is None
    assert capsys.readouterr() == ("", "")
    # with report_dir the report is written also when passing
    assert_fmus_close(toy_fmus["toy_a"], toy_fmus["toy_rpm"], _inputs(), rmse=1e-12,
                      maps=_maps("toy_rpm"), step_s=0.05, report_dir=tmp_path / "r")
    assert (tmp_path / "r" / "index.html").is_file()


def test_fails_naming_output_metric_and_report(toy_fmus, tmp_path):
    report = tmp_path / "report"
    with pytest.raises(AssertionError) as info:
        assert_fmus_close(toy_fmus["toy_a"], toy_fmus["toy_krpm"], _inputs(), rmse=0.01,
                          max_abs=1.0, band={"abs": 0.01, "shift_s": 0.0}, maps=_maps("toy_krpm"),
                          step_s=0.05, report_dir=report)
    text = str(info.value)
    lines = text.splitlines()
    assert lines[1].split() == ["candidate", "output", "metric", "value", "limit"]
    failing = {tuple(line.split()[1:3]) for line in lines[2:-1]}
    assert ("N1", "rmse") in failing and ("N2", "band") in failing
    assert not any(metric == "max_abs" for _, metric in failing)      # within 1.0
    assert lines[-1] == f"report: {report / 'index.html'}"
    assert (report / "index.html").is_file()


def test_a_failure_without_report_dir_writes_a_temporary_report(toy_fmus):
    with pytest.raises(AssertionError) as info:
        assert_fmus_close(toy_fmus["toy_a"], toy_fmus["toy_krpm"], _inputs(), rmse=1e-9,
                          maps=_maps("toy_krpm"), step_s=0.05)
    path = pathlib.Path(str(info.value).splitlines()[-1].split("report: ", 1)[1])
    assert path.is_file() and path.name == "index.html"


def test_no_limit_is_a_usage_error(toy_fmus):
    with pytest.raises(ValueError, match="no limit given"):
        assert_fmus_close(toy_fmus["toy_a"], toy_fmus["toy_rpm"], _inputs())
