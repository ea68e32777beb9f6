"""The one mechanism for saved results: versions, strict types, unknown keys, one-line errors."""

from __future__ import annotations

import json
import math
from typing import Annotated

import pytest
from pydantic import Field

from continuumlab.errors import ContinuumLabError, ResultFileError
from continuumlab.results import SavedResult


class Reach(SavedResult):
    """A small result of the shapes real ones have: numbers, a list, an optional value."""

    VERSION = 2
    FILE = "reach.json"
    WHAT = "reach file"

    reach_deg: float
    targets: Annotated[int, Field(ge=0)]
    corners: list[list[float]]
    floor_mm2: float | None = None


class Legacy(SavedResult):
    """A result that existed before versions were written: no version means version 1."""

    UNVERSIONED_IS = 1
    FILE = "legacy.json"
    rows: int


class OwnError(ContinuumLabError, ValueError):
    pass


class Owned(SavedResult):
    ERROR = OwnError
    FILE = "owned.json"
    rows: int


def sample() -> Reach:
    return Reach(reach_deg=75.5, targets=3, corners=[[90.0, -90.0]], floor_mm2=None)


def test_round_trip_through_the_folder_and_the_file(tmp_path):
    path = sample().save(tmp_path)
    assert path == tmp_path / "reach.json"
    doc = json.loads(path.read_text())
    assert doc["schema_version"] == 2 and next(iter(doc)) == "schema_version"
    assert Reach.load(tmp_path) == Reach.load(path) == sample()
    assert Reach.from_json(sample().to_json()) == sample()
    # a named file is written where named
    assert sample().save(tmp_path / "elsewhere.json").is_file()


def test_nan_is_written_as_null_and_read_back_as_none(tmp_path):
    r = Reach(reach_deg=1.0, targets=0, corners=[], floor_mm2=None)
    text = r.model_copy(update={"floor_mm2": math.nan}).to_json()
    assert '"floor_mm2": null' in text and "NaN" not in text
    assert Reach.from_json(text).floor_mm2 is None


def write(tmp_path, doc_or_text) -> object:
    path = tmp_path / "reach.json"
    text = doc_or_text if isinstance(doc_or_text, str) else json.dumps(doc_or_text)
    path.write_text(text, encoding="utf-8")
    return path


GOOD = {"schema_version": 2, "reach_deg": 75.5, "targets": 3, "corners": [[90, -90]]}


@pytest.mark.parametrize(
    "change, needle",
    [
        ({"reach_deg": "far"}, "reach_deg: Input should be a valid number"),
        ({"reach_deg": True}, "reach_deg: Input should be a valid number"),  # no bool as number
        ({"targets": 2.5}, "targets: Input should be a valid integer"),
        ({"targets": -1}, "targets: Input should be greater than or equal to 0"),
        ({"corners": [[1.0, "x"]]}, "corners.0.1: Input should be a valid number"),
        ({"corners": {"a": 1}}, "corners: Input should be a valid list"),
        ({"reach_deg": None}, "reach_deg: Input should be a valid number"),
        ({"colour": "red"}, "colour: unknown key"),  # extra keys are refused
        ({"schema_version": 1}, "reach file of schema version 1; this continuumlab reads 2"),
        ({"schema_version": 3}, "schema version 3"),
        ({"schema_version": "2"}, "schema version '2'; this continuumlab reads"),
        ({"schema_version": True}, "schema version True"),
    ],
)
def test_a_damaged_file_is_one_line_naming_file_and_problem(tmp_path, change, needle):
    path = write(tmp_path, GOOD | change)
    with pytest.raises(ResultFileError) as err:
        Reach.load(path)
    line = str(err.value).replace("reads version", "reads")
    assert "\n" not in line and line.startswith(f"{path}: ")
    assert needle in line


@pytest.mark.parametrize(
    "doc, needle",
    [
        ({k: v for k, v in GOOD.items() if k != "targets"}, "targets: missing key"),
        ({k: v for k, v in GOOD.items() if k != "schema_version"}, "no 'schema_version'"),
        ([1, 2], "expected a JSON object, got an array"),
        ('{"schema_version": 2, "reach_deg": NaN, "targets": 1, "corners": []}', "reach_deg"),
        ('{"schema_version": 2,', "not valid JSON"),
        ("[" * 50 + "]" * 50, "nested deeper than 32 levels"),
    ],
)
def test_missing_keys_and_broken_json(tmp_path, doc, needle):
    path = write(tmp_path, doc)
    with pytest.raises(ResultFileError, match=None) as err:
        Reach.load(path)
    assert needle in str(err.value) and str(path) in str(err.value)


def test_several_problems_say_how_many_more(tmp_path):
    path = write(tmp_path, {"schema_version": 2, "reach_deg": "x", "targets": "y", "corners": 1})
    with pytest.raises(ResultFileError, match=r"reach_deg: .* \(and 2 more problems\)"):
        Reach.load(path)


def test_missing_unreadable_and_non_utf8_files(tmp_path):
    with pytest.raises(ResultFileError, match="no such file"):
        Reach.load(tmp_path / "none.json")
    (tmp_path / "bad.json").write_bytes(b'{"a": "\xff"}')
    with pytest.raises(ResultFileError, match="not UTF-8 text"):
        Reach.load(tmp_path / "bad.json")
    (tmp_path / "bom.json").write_bytes(b"\xef\xbb\xbf" + sample().to_json().encode())
    assert Reach.load(tmp_path / "bom.json") == sample()  # a byte-order mark is no error


def test_a_result_older_than_versions_reads_a_file_without_one_as_version_1(tmp_path):
    (tmp_path / "legacy.json").write_text('{"rows": 4}')
    assert Legacy.load(tmp_path).rows == 4
    (tmp_path / "legacy.json").write_text('{"schema_version": 2, "rows": 4}')
    with pytest.raises(ResultFileError, match="schema version 2; this continuumlab reads version"):
        Legacy.load(tmp_path)


def test_a_result_raises_its_own_error_type(tmp_path):
    (tmp_path / "owned.json").write_text('{"schema_version": 1, "rows": "many"}')
    with pytest.raises(OwnError, match="rows: Input should be a valid integer"):
        Owned.load(tmp_path)


def test_saving_is_atomic(tmp_path, monkeypatch):
    sample().save(tmp_path)
    before = (tmp_path / "reach.json").read_bytes()

    def broken(*args, **kwargs):
        raise RuntimeError("disk pulled out")

    monkeypatch.setattr(Reach, "to_json", broken)
    with pytest.raises(RuntimeError):
        sample().save(tmp_path)
    assert (tmp_path / "reach.json").read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["reach.json"]
