"""--fail-on limits: parsing, checking, the failure table."""

import pytest

from eme_cosim.cosim.limits import check_limits, failure_table, failures, parse_limits
from eme_cosim.errors import InputDataError


def test_parse_limits():
    assert parse_limits("rmse=0.01, max_abs=0.05,band") == {"rmse": 0.01, "max_abs": 0.05,
                                                             "band": True}
    assert parse_limits("r2=0.99") == {"r2": 0.99}


@pytest.mark.parametrize("text, message", [
    ("rmse", "'rmse' is not METRIC=VALUE"),
    ("rmse=abc", "'abc' for 'rmse' is not a number"),
    ("rmse=0.1,rmse=0.2", "'rmse' given twice"),
    ("rsme=0.1", "unknown metric 'rsme'"),
    ("rmse=-1", "rmse = -1.0 (expected 0..1000)"),
    ("max_abs=inf", "max_abs = inf"),
    ("r2=2", "r2 = 2.0 (expected -1e+06..1)"),
    ("", "'' is not METRIC=VALUE"),
])
def test_bad_limits_are_one_message(text, message):
    with pytest.raises(InputDataError) as info:
        parse_limits(text)
    assert message in str(info.value) and "\n" not in str(info.value)


def _metrics(rmse, r2, outside):
    m = {"sse": 0.0, "rmse": rmse, "r2": r2, "max_abs": 0.1, "fit_percent": 90.0,
         "band": {"samples_outside": outside}}
    return {"candidates": {"cand": {"outputs": {"n_HC": m}}}}


def test_failures_and_table():
    limits = check_limits({"rmse": 0.01, "r2": 0.99, "band": True})
    assert failures(_metrics(0.005, 0.995, 0), limits) == []
    rows = failures(_metrics(0.02, None, 3), limits)
    assert [(r["metric"], r["value"]) for r in rows] == [("rmse", 0.02), ("r2", None),
                                                         ("band", 3)]
    table = failure_table(rows).splitlines()
    assert table[0].split() == ["candidate", "output", "metric", "value", "limit"]
    assert table[1].split() == ["cand", "n_HC", "rmse", "0.02", "<=", "0.01"]
    assert table[2].split() == ["cand", "n_HC", "r2", "undefined", ">=", "0.99"]
    assert "3 samples outside" in table[3]
