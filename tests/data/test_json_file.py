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
