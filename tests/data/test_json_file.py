"""Data-file JSON reading: errors name what the file is, the path and the reason."""

import pytest

from eme_cosim.data.json_file import read_json
from eme_cosim.errors import ModelFileError


def test_reads_an_object(tmp_path):
    (tmp_path / "a.json").write_text('{"x": [1, 2]}')
    assert read_json(tmp_path / "a.json", "map file") == {"x": [1, 2]}


def test_missing_file_names_what_and_path(tmp_path):
    with pytest.raises(ModelFileError, match=r"map file .*nope\.json: No such file"):
        read_json(tmp_path / "nope.json", "map file")


def test_malformed_file_names_what_and_position(tmp_path):
    (tmp_path / "bad.json").write_text('{"x": }')
    with pytest.raises(ModelFileError, match=r"engine definition .*bad\.json: not valid JSON "
                                             r"\(.*line 1 column 7"):
        read_json(tmp_path / "bad.json", "engine definition")


@pytest.mark.parametrize("data,fragment", [
    ('{"x": 1}'.encode("utf-16"), "not UTF-8 text (byte 0xff at offset 0)"),
    (b'{"x": "\xe9"}', "not UTF-8 text (byte 0xe9 at offset 7)"),
    (b'{"x": NaN}', "NaN is not a JSON number"),
    (b'{"x": -Infinity}', "-Infinity is not a JSON number"),
    (b"[" * 100000 + b"]" * 100000, "not valid JSON"),
    (b'{"x": ' + b"9" * 5000 + b"}", "not valid JSON"),
])
def test_undecodable_data_files_are_one_line_errors(tmp_path, data, fragment):
    (tmp_path / "d.json").write_bytes(data)
    with pytest.raises(ModelFileError) as info:
        read_json(tmp_path / "d.json", "map file")
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_byte_order_mark_is_accepted(tmp_path):
    (tmp_path / "d.json").write_bytes('{"x": 1}'.encode("utf-8-sig"))
    assert read_json(tmp_path / "d.json", "map file") == {"x": 1}


def test_number_axis_and_table_checks():
    from eme_cosim.data.json_file import axis_problem, number_problem, table_problem
    assert number_problem(0.5, "losses.eff", 0.0, 1.0, low_open=True) is None
    assert number_problem(0.0, "losses.eff", 0.0, 1.0, low_open=True) == \
        "losses.eff is 0.0; expected 0.0 < eff <= 1.0"
    assert number_problem(True, "x") == "x is True; expected a finite number"
    assert axis_problem([1, 2, 2], "Nc") == ("Nc[2] is 2 after 2; expected strictly increasing "
                                             "values")
    assert "finite span" in axis_problem([-1e308, 1e308], "Nc")
    assert table_problem([[1, 2], [3]], "Wc", (2, 2)).startswith("Wc is 2 row(s) of lengths")
    assert table_problem([[1, 2], [3, -4]], "Wc", (2, 2), low=0.0) == \
        "Wc[1][1] is -4; expected 0.0 <= Wc[1][1]"
