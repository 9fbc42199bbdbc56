"""read_json_record: every way a record can be broken is named with its file and what to redo."""

import pytest

from granuflow.errors import DeckError, GranuflowError
from granuflow.io.records import read_json_record


def test_a_record_is_read(tmp_path):
    (tmp_path / "r.json").write_text('{"a": 1}')
    assert read_json_record(tmp_path / "r.json", "gone", "redo") == {"a": 1}


@pytest.mark.parametrize("text, said", [('{"a": ', "not valid JSON"), ("[1, 2]", "not a record"),
                                        (b"\xff\xfe", "cannot read")])
def test_a_broken_record_names_its_file_and_the_fix(tmp_path, text, said):
    path = tmp_path / "r.json"
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    with pytest.raises(DeckError, match=rf"r.json: {said}.*; run it again$"):
        read_json_record(path, "gone", "run it again", DeckError)


def test_a_missing_record_gives_the_callers_message(tmp_path):
    with pytest.raises(GranuflowError, match="^no record here$"):
        read_json_record(tmp_path / "r.json", "no record here", "redo")
