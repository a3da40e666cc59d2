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


# ------------------------------------------------------------------ untrusted files (issue 15)
GOOD = "time,W_f,A_n\n0,1.5,0.3\n1,1.6,0.3\n"


def _read_bytes(tmp_path, data, **kw):
    path = tmp_path / "f.csv"
    path.write_bytes(data)
    return read_table(path, required=["W_f", "A_n"], nonnegative=["W_f", "A_n"],
                      time_column="time", **kw)


@pytest.mark.parametrize("data,fragment", [
    (GOOD.encode("utf-16"), "not UTF-8 text (byte 0xff at offset 0)"),
    (GOOD.replace("time", "tim\u00e9").encode("latin-1"), "not UTF-8 text (byte 0xe9"),
    (bytes(range(256)) * 4, "not UTF-8 text"),
    (b"PK\x03\x04\x14\x00\x00\x00" + b"\x00" * 40, "contains NUL bytes"),
])
def test_non_utf8_files_are_one_line_input_errors(tmp_path, data, fragment):
    with pytest.raises(InputDataError) as info:
        _read_bytes(tmp_path, data)
    message = str(info.value)
    assert fragment in message and "expected a UTF-8 CSV file" in message
    assert "\n" not in message


def test_an_fmu_given_as_csv_is_refused(tmp_path):
    import zipfile
    fmu = tmp_path / "m.fmu"
    with zipfile.ZipFile(fmu, "w") as archive:
        archive.writestr("modelDescription.xml", "<fmiModelDescription/>")
        archive.writestr("binaries/linux64/m.so", bytes(range(256)))
    with pytest.raises(InputDataError, match="m.fmu: (not UTF-8|contains NUL)"):
        read_table(fmu, required=["time"])


def test_utf8_byte_order_mark_is_accepted(tmp_path):
    table = _read_bytes(tmp_path, GOOD.encode("utf-8-sig"))
    assert list(table) == ["time", "W_f", "A_n"]
    assert table["W_f"].tolist() == [1.5, 1.6]


@pytest.mark.parametrize("text,fragment", [
    ("time,W_f,A_n,W_f\n0,1,0.3,2\n1,1,0.3,2\n", "column name(s) W_f repeated in the header"),
    ("time,W_f,A_n\n0,1,0.3,5\n1,1,0.3\n", "line 2 has 4 cell(s); expected 3"),
    ("time,W_f,A_n\n0,1,0.3\n1,1\n", "line 3 has 2 cell(s); expected 3"),
    ("time,W_f,A_n\n0,1_000,0.3\n", "value '1_000' is not a number"),
    ("time,W_f,A_n\n0,\u0661,0.3\n", "value '\\u0661' is not a number"),
    ("time,W_f,A_n\n0,\uff11,0.3\n", "is not a number"),
    ("time,W_f,A_n\n0,0x10,0.3\n", "value '0x10' is not a number"),
    ("time,W_f,A_n\n0, 1 2,0.3\n", "value '1 2' is not a number"),
    ("time,W_f,A_n\n0,1e400,0.3\n", "value '1e400' is not finite"),
    ("time,W_f,A_n\n0,1,0.3\n1,\"1,0.3\n", "line 3: CSV syntax error"),
    ("time,W_f,A_n\n0,1," + "1" * 131073 + "\n", "line 2: CSV syntax error (field larger"),
    ("time,W_f,A_n\n0,2,0.3\n1e300,2,0.3\n", "column time, row 2: value 1e+300 s; expected "
                                             "|time| <= 1e+07 s"),
    ("time,W_f,A_n\n-2e7,2,0.3\n0,2,0.3\n", "column time, row 1"),
    ("time,W_f,A_n,\n0,1,0.3,\n", "header column 4 is ''"),
    ("time,W_f,A_n,a*/b\n0,1,0.3,1\n", "header column 4 is 'a*/b'; expected a variable name"),
    ("time,W_f,A_n,\u202ex\n0,1,0.3,1\n", "header column 4 is '\\u202ex'"),
    ("time,W_f,A_n,W f\n0,1,0.3,1\n", "header column 4 is 'W f'"),
    ("time,W_f,A_n,x" + "y" * 80 + "\n0,1,0.3,1\n", "header column 4 is 'xyyy"),
])
def test_strict_csv_rules(tmp_path, text, fragment):
    with pytest.raises(InputDataError) as info:
        _read_bytes(tmp_path, text.encode())
    message = str(info.value)
    assert fragment in message
    assert "\n" not in message and len(message) - len(str(tmp_path)) < 260


def test_plain_float_grammar_is_accepted(tmp_path):
    cells = ["1", "+1", "-0", "1.", ".5", "1.5e3", "1E-3", "2.5e+2", " 7 "]
    text = "time,W_f,A_n\n" + "".join(f"{i},{c},0.3\n" for i, c in enumerate(cells))
    table = read_table(_write(tmp_path, text), required=["W_f"], time_column="time")
    assert table["W_f"].tolist() == [1.0, 1.0, -0.0, 1.0, 0.5, 1500.0, 0.001, 250.0, 7.0]


def test_harness_timeseries_columns_and_quoted_cells_read(tmp_path):
    text = 'time,W_f,ncl.n_HC,"eme_1.EPR"\n0,"1.5",2,3\n1,1.5,2,3\n'
    table = read_table(_write(tmp_path, text), required=["W_f"], time_column="time")
    assert list(table) == ["time", "W_f", "ncl.n_HC", "eme_1.EPR"]


def test_min_rows(tmp_path):
    path = _write(tmp_path, "time,W_f\n0,1\n1,1\n")
    assert read_table(path, min_rows=2).n_rows == 2
    with pytest.raises(InputDataError, match="2 data row.*expected at least 3"):
        read_table(path, min_rows=3)


def test_nonnegative_column_is_checked_even_if_not_required(tmp_path):
    with pytest.raises(InputDataError, match="column A_n, row 1: value 'x' is not a number"):
        read_table(_write(tmp_path, "W_f,A_n\n1,x\n"), nonnegative=["A_n"])


def test_epoch_scale_time_is_refused_but_long_records_are_fine(tmp_path):
    path = _write(tmp_path, "time,W_f\n0,1\n9.9e6,1\n")
    assert read_table(path, time_column="time")["time"][-1] == 9.9e6


@pytest.mark.parametrize("cell", ["inf", "-Infinity", "nan", "+NaN", "1.e5", ".5E-3", "1e", ".",
                                  "e5", "in", "infinit", "1e5e", "--1", "1+", "+-1", "1.2.3",
                                  "NaNa", "5.", "-.5", "0e0", "1E+07"])
def test_fast_column_path_agrees_with_the_number_grammar(tmp_path, cell):
    """Columns are parsed with float() after an alphabet check; on that alphabet float()
    accepts exactly NUMBER_PATTERN."""
    from eme_cosim.data.table import NUMBER_PATTERN
    path = _write(tmp_path, f"x,y\n{cell},1\n1,1\n")
    if NUMBER_PATTERN.match(cell) and np.isfinite(float(cell)):
        assert read_table(path, required=["x"])["x"][0] == float(cell)
    elif NUMBER_PATTERN.match(cell):
        with pytest.raises(InputDataError, match="is not finite"):
            read_table(path, required=["x"])
    else:
        with pytest.raises(InputDataError, match="is not a number"):
            read_table(path, required=["x"])


def test_a_file_over_the_size_limit_is_refused_before_parsing(tmp_path, monkeypatch):
    """No limit existed: a multi-gigabyte (or endless) file was read whole into memory."""
    from eme_cosim.data import table
    path = tmp_path / "big.csv"
    path.write_text("time,W_f\n" + "".join(f"{i},2.0\n" for i in range(100)))
    size = path.stat().st_size
    monkeypatch.setattr(table, "MAX_CSV_BYTES", size)
    assert read_table(path).n_rows == 100                    # exactly at the limit: read
    monkeypatch.setattr(table, "MAX_CSV_BYTES", size - 1)
    with pytest.raises(InputDataError, match=f"larger than {size - 1} bytes"):
        read_table(path)


def test_an_endless_stream_is_refused_not_read_forever(tmp_path, monkeypatch):
    """A FIFO has no size: reading stops one byte past the limit."""
    import os
    import threading
    from eme_cosim.data import table
    monkeypatch.setattr(table, "MAX_CSV_BYTES", 1000)
    fifo = tmp_path / "stream.csv"
    os.mkfifo(fifo)
    stop = threading.Event()

    def feed():
        try:
            with open(fifo, "w") as handle:
                handle.write("time,W_f\n")
                while not stop.is_set():
                    handle.write("1,2\n" * 64)
        except BrokenPipeError:
            pass

    writer = threading.Thread(target=feed, daemon=True)
    writer.start()
    try:
        with pytest.raises(InputDataError, match="larger than 1000 bytes"):
            read_table(fifo)
    finally:
        stop.set()
    writer.join(5)
