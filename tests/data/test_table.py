"""CSV tables: validation errors name column, row and value; round trip is exact."""

import numpy as np
import pytest

from eme_cosim.data.table import Table, read_table, write_table
from eme_cosim.errors import InputDataError


def _write(tmp_path, text):
    path = tmp_path / "f.csv"
    path.write_text(text)
    return path


def test_round_trip_is_exact(tmp_path):
    table = Table(time=np.array([0.0, 0.1]), W_f=np.array([1.0 / 3.0, np.pi]))
    write_table(tmp_path / "r.csv", table)
    back = read_table(tmp_path / "r.csv", required=["W_f"], time_column="time")
    assert np.array_equal(back["W_f"], table["W_f"])


@pytest.mark.parametrize("text,fragment", [
    ("time,W_f\n0,1\n", "missing column(s) A_n"),
    ("time,W_f,A_n\n0,1,nan\n", "column A_n, row 1"),
    ("time,W_f,A_n\n0,1,0.3\n1,abc,0.3\n", "column W_f, row 2: value 'abc' is not a number"),
    ("time,W_f,A_n\n0,1,0.3\n0,1,0.3\n", "column time, row 2"),
    ("time,W_f,A_n\n0,-1,0.3\n", "column W_f, row 1: value -1.0 is negative"),
    ("time,W_f,A_n\n0,inf,0.3\n", "not finite"),
    ("", "file is empty"),
    ("time,W_f,A_n\n", "no data rows"),
])
def test_errors_name_the_problem(tmp_path, text, fragment):
    with pytest.raises(InputDataError) as info:
        read_table(_write(tmp_path, text), required=["W_f", "A_n"], nonnegative=["W_f", "A_n"],
                   time_column="time")
    assert fragment in str(info.value)


def test_extra_columns_are_kept_unchecked(tmp_path):
    table = read_table(_write(tmp_path, "time,W_f,note\n0,1,x\n"), required=["W_f"])
    assert np.isnan(table["note"][0])
