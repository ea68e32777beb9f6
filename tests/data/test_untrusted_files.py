"""Issue 13, row C: a careless or hostile user's CSV and Parquet files, one case each.

Every case either reads correctly or raises DatasetError in one line that names
the file and what is wrong; nothing is coerced into a silently wrong number.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from continuumlab.data.dataset import Dataset
from continuumlab.data.integrity import HASH_KEY, NOT_VERIFIED, PARQUET_KEY, VERIFIED
from continuumlab.data.numbers import MAX_ABS
from continuumlab.data.reading import read_measurements
from continuumlab.errors import DatasetError

COLUMNS = ["alpha", "beta", "L1", "L2", "L3"]


def _rows(n: int = 12) -> list[list[str]]:
    """n rows of (alpha, beta, L1, L2, L3) text on distinct targets: L = the paper's law."""
    out = []
    for i in range(n):
        a, b = -30.0 + 5 * i, 10.0 - 2 * i
        out.append([f"{a:g}", f"{b:g}", f"{a / 1.5:.6f}", f"{b / 1.732 - a / 3:.6f}",
                    f"{-b / 1.732 - a / 3:.6f}"])  # fmt: skip
    return out


def _write(tmp_path: Path, header: list[str], rows: list[list[str]], name="d.csv") -> Path:
    path = tmp_path / name
    path.write_text("\n".join(",".join(r) for r in [header, *rows]) + "\n", encoding="utf-8")
    return path


def _one_line(exc: pytest.ExceptionInfo) -> str:
    msg = str(exc.value)
    assert "\n" not in msg and len(msg) < 400, msg
    return msg


# ------------------------------------------------------------------ CSV numbers


@pytest.mark.parametrize(
    "column, text, kind",
    [
        ("alpha", "1_000", "not a number"),
        ("beta", "\u0663", "not a number"),  # Arabic-Indic three
        ("L1", "\uff11\uff12", "not a number"),  # full-width digits
        ("L2", "1e400", "beyond the float64 range"),
        ("L3", "1e39", "beyond ±1e+38"),
        ("alpha", "2024-01-01T10:00:00", "not a number"),  # a timestamp as an angle
        ("alpha", "north", "not a number"),
    ],
)
def test_csv_numbers_are_ascii_decimals_in_range(tmp_path, column, text, kind):
    rows = _rows()
    rows[4][COLUMNS.index(column)] = text
    path = _write(tmp_path, COLUMNS, rows)
    with pytest.raises(DatasetError) as exc:
        Dataset.from_csv(path)
    msg = _one_line(exc)
    assert str(path) in msg and "line 6" in msg and repr(column) in msg and kind in msg


@pytest.mark.parametrize(
    "column, text, kind",
    [
        ("target_id", str(2**63), "beyond the int64 range"),
        ("target_id", "1e300", "not exact"),
        ("repeat", "1e30", "not exact"),
        ("step", "1.5", "not a whole number"),
        ("trajectory", "1_0", "not a number"),
    ],
)
def test_csv_whole_numbers_fit_int64_exactly(tmp_path, column, text, kind):
    rows = [[*r, str(i), "0", "0", str(i)] for i, r in enumerate(_rows())]
    header = [*COLUMNS, "target_id", "repeat", "trajectory", "step"]
    rows[2][header.index(column)] = text
    with pytest.raises(DatasetError) as exc:
        Dataset.from_csv(_write(tmp_path, header, rows))
    msg = _one_line(exc)
    assert "line 4" in msg and repr(column) in msg and kind in msg


def test_large_ids_written_as_digits_stay_distinct(tmp_path):
    # ids beyond 2**53 do not merge: read exactly as int64, never through a float
    rows = [[*r, str(2**62 + i)] for i, r in enumerate(_rows())]
    ds = Dataset.from_csv(_write(tmp_path, [*COLUMNS, "target_id"], rows))
    assert ds.groups.tolist() == [2**62 + i for i in range(12)]


def test_a_huge_value_is_never_echoed(tmp_path):
    rows = _rows()
    rows[1][0] = "x" * 1_000_000
    with pytest.raises(DatasetError) as exc:
        Dataset.from_csv(_write(tmp_path, COLUMNS, rows))
    msg = _one_line(exc)
    assert "'xxxxxxxxxx" in msg and "1000000 characters" in msg


def test_a_huge_header_name_is_never_echoed(tmp_path):
    header = ["alpha", "beta", "L1", "L2", "y" * 100_000]
    with pytest.raises(DatasetError) as exc:
        Dataset.from_csv(_write(tmp_path, header, _rows()))
    assert "missing column(s) 'L3'" in _one_line(exc)


# ------------------------------------------------------------------ encodings


@pytest.mark.parametrize("codec", ["utf-16", "utf-16-le", "utf-16-be", "utf-8-sig"])
def test_utf16_and_bom_files_read_as_their_text(tmp_path, codec):
    text = "\n".join(",".join(r) for r in [COLUMNS, *_rows()]) + "\n"
    plain = tmp_path / "plain.csv"
    plain.write_text(text, encoding="utf-8")
    other = tmp_path / "other.csv"
    other.write_bytes(text.encode(codec))
    pd.testing.assert_frame_equal(
        Dataset.from_csv(other).frame, Dataset.from_csv(plain).frame, check_exact=True
    )


def test_damaged_utf16_says_save_as_utf8(tmp_path):
    path = tmp_path / "d.csv"
    path.write_bytes("alpha,beta\n".encode("utf-16") + b"\x00\xd8")  # a lone surrogate
    with pytest.raises(DatasetError, match="UTF-16: save as UTF-8"):
        Dataset.from_csv(path)


def test_latin1_says_save_as_utf8(tmp_path):
    path = tmp_path / "d.csv"
    path.write_bytes("alpha,beta,L1,L2,L3\n1,2,3,4,5°\n".encode("latin-1"))
    with pytest.raises(DatasetError, match=r"not UTF-8 text .*save it as UTF-8"):
        Dataset.from_csv(path)


# ------------------------------------------------------------------ paths and API misuse


def test_a_folder_is_called_a_folder(tmp_path):
    for call in (Dataset.load, Dataset.from_csv):
        with pytest.raises(DatasetError, match="is a folder"):
            call(tmp_path)
    with pytest.raises(DatasetError, match=r"--data .* is a folder"):
        read_measurements(tmp_path, ["alpha", "beta"], ["L1"], where=f"--data {tmp_path}")


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs a FIFO")
def test_a_fifo_is_not_a_file_and_never_hangs(tmp_path):
    fifo = tmp_path / "d.csv"
    os.mkfifo(fifo)
    for call in (Dataset.load, Dataset.from_csv):
        with pytest.raises(DatasetError, match="not a regular file"):
            call(fifo)


def test_an_unreadable_file_is_one_line(tmp_path, monkeypatch):
    path = _write(tmp_path, COLUMNS, _rows())
    Dataset.from_csv(path).save(tmp_path / "d.parquet")

    def denied(*_a, **_k):
        raise PermissionError(13, "Permission denied")

    # as root chmod 000 still reads: the OSError is injected where the file is opened
    monkeypatch.setattr(Path, "read_bytes", denied)
    with pytest.raises(DatasetError, match=r"cannot read the file .Permission denied"):
        Dataset.from_csv(path)
    monkeypatch.setattr("builtins.open", denied)
    with pytest.raises(DatasetError, match=r"cannot read the file .Permission denied"):
        Dataset.load(tmp_path / "d.parquet")


@pytest.mark.parametrize(
    "call",
    [
        lambda: Dataset.from_csv(None),
        lambda: Dataset.from_csv(3),
        lambda: Dataset.from_csv(b"d.csv"),
        lambda: Dataset.from_csv(""),
        lambda: Dataset.load(None),
        lambda: Dataset.load(["d.parquet"]),
        lambda: read_measurements(None, ["alpha"], ["L1"]),
    ],
)
def test_a_path_that_is_not_a_path_is_a_dataset_error(call):
    with pytest.raises(DatasetError, match="must be a file path"):
        call()


@pytest.mark.parametrize(
    "inputs, outputs, match",
    [
        (["target_id", "step"], None, "bookkeeping"),
        (None, ["converged"], "bookkeeping"),
        (["reachable", "beta"], None, "bookkeeping"),
        ([], None, "at least one column"),
        ([""], None, "at least one column"),
        (["alpha", "alpha"], None, "twice"),
        ({"alpha": "x", "beta": "x"}, None, "twice"),
        (5, None, "must be column names"),
        (["alpha", 3], None, "must be column names"),
    ],
)
def test_column_choices_that_make_no_model_are_refused(tmp_path, inputs, outputs, match):
    rows = [[*r, str(i), str(i)] for i, r in enumerate(_rows())]
    path = _write(tmp_path, [*COLUMNS, "target_id", "step"], rows)
    with pytest.raises(DatasetError, match=match):
        Dataset.from_csv(path, inputs=inputs, outputs=outputs)


def test_bookkeeping_columns_are_refused_on_parquet_too(tmp_path):
    path = _write(tmp_path, COLUMNS, _rows())
    saved = Dataset.from_csv(path).save(tmp_path / "d.parquet")
    with pytest.raises(DatasetError, match=r"d.parquet: column\(s\) 'target_id', 'step' cannot"):
        read_measurements(saved, ["target_id", "step"], ["L1"])


def test_text_flags_and_timestamps_are_not_angles():
    base = {"alpha": np.arange(12.0), "beta": np.ones(12), "L1": 0.0, "L2": 0.0, "L3": 0.0}
    for value, kind in [
        (pd.date_range("2026-01-01", periods=12, freq="s"), "timestamps"),
        ([f"{i}" for i in range(12)], "text"),
        (np.arange(12) % 2 == 0, "true/false flags"),
    ]:
        with pytest.raises(DatasetError, match=f"column 'alpha' holds {kind}"):
            Dataset(pd.DataFrame({**base, "alpha": value}))
    # Python numbers in an object column are numbers
    ds = Dataset(pd.DataFrame({**base, "alpha": pd.Series(list(range(12)), dtype=object)}))
    assert ds.X[:, 0].tolist() == list(range(12))


@pytest.mark.parametrize(
    "column, value, match",
    [
        ("repeat", 1e30, "repeat' must hold whole numbers"),
        ("target_id", 2.0**60, "target_id' must hold whole numbers"),
        ("target_id", np.uint64(2**63 + 5), "within int64"),
        ("target_id", 2**70, "within int64"),  # a Python int in an object column
        ("step", True, "true/false flags"),
    ],
)
def test_bookkeeping_never_wraps_around(column, value, match):
    frame = pd.DataFrame({c: np.arange(12.0) for c in COLUMNS})
    frame[column] = pd.Series([value] * 12, dtype=object if isinstance(value, int) else None)
    with pytest.raises(DatasetError, match=match):
        Dataset(frame)


# ------------------------------------------------------------------ huge values


def test_values_whose_squares_overflow_are_refused_naming_the_column(tmp_path):
    rows = [[*r[:2], "1e308", "1e308", "1e308"] for r in _rows()]
    with pytest.raises(DatasetError) as exc:
        Dataset.from_csv(_write(tmp_path, COLUMNS, rows))
    assert "column 'L1': '1e308' is beyond ±1e+38" in _one_line(exc)
    frame = pd.DataFrame({c: np.full(12, 1e308) for c in COLUMNS})
    frame["alpha"] = np.arange(12.0)
    with pytest.raises(DatasetError, match="column 'beta' has values beyond ±1e\\+38 in rows 0"):
        Dataset(frame)
    # the edge itself is fine, and so is everything a real robot measures
    frame[["beta", "L1", "L2", "L3"]] = MAX_ABS
    assert Dataset(frame).Y.max() == MAX_ABS


# ------------------------------------------------------------------ Parquet integrity


def _saved(tmp_path: Path, n: int = 2000) -> tuple[Dataset, Path]:
    rng = np.random.default_rng(3)
    ds = Dataset.from_arrays(rng.uniform(-60, 60, (n, 2)), rng.normal(0, 20, (n, 3)))
    return ds, ds.save(tmp_path / "d.parquet")


def _flip(path: Path, column: str, count: int = 400) -> None:
    """Flip ``count`` bytes in the middle of ``column``'s first data page."""
    meta = pq.ParquetFile(path).metadata.row_group(0)
    names = [meta.column(j).path_in_schema for j in range(meta.num_columns)]
    chunk = meta.column(names.index(column))
    end = (chunk.dictionary_page_offset or chunk.data_page_offset) + chunk.total_compressed_size
    assert end - chunk.data_page_offset > count + 64  # the page holds the flipped bytes
    start = (chunk.data_page_offset + end) // 2 - count // 2
    raw = bytearray(path.read_bytes())
    for k in range(start, start + count):
        raw[k] ^= 0x5A
    path.write_bytes(bytes(raw))


def test_saved_file_has_page_checksums_and_a_verified_content_hash(tmp_path):
    ds, path = _saved(tmp_path)
    md = pq.read_schema(path).metadata
    assert len(md[HASH_KEY]) == 64
    back = Dataset.load(path)
    assert back.meta["integrity"] == VERIFIED and back.summary()["integrity"] == VERIFIED
    pd.testing.assert_frame_equal(back.frame, ds.frame, check_exact=True)
    back.save(tmp_path / "again.parquet")  # the status is not stored as data
    assert "integrity" not in json.loads(pq.read_schema(tmp_path / "again.parquet").metadata[
        PARQUET_KEY])["meta"]  # fmt: skip


@pytest.mark.parametrize("column", ["alpha", "L2", "target_id"])
def test_400_flipped_bytes_in_a_data_page_are_refused(tmp_path, column):
    _, path = _saved(tmp_path)
    _flip(path, column)
    with pytest.raises(DatasetError) as exc:
        Dataset.load(path)
    msg = _one_line(exc)
    assert str(path) in msg and "damaged" in msg


def test_flipped_bytes_in_the_footer_are_refused(tmp_path):
    _, path = _saved(tmp_path)
    raw = bytearray(path.read_bytes())
    at = raw.rfind(b'"pandas_version"')  # inside pyarrow's pandas metadata in the footer
    raw[at + 3 : at + 6] = b"XYZ"
    path.write_bytes(bytes(raw))
    with pytest.raises(DatasetError, match="damaged"):
        Dataset.load(path)


def test_changed_values_with_valid_pages_are_refused_by_the_hash(tmp_path):
    # rewritten by another tool with a changed value and fresh page checksums: the
    # content hash still tells
    _, path = _saved(tmp_path)
    table = pq.read_table(path)
    alpha = table.column("alpha").to_numpy().copy()
    alpha[7] += 1e-9
    table = table.set_column(table.schema.get_field_index("alpha"), "alpha", pa.array(alpha))
    pq.write_table(table, path, write_page_checksum=True)
    with pytest.raises(DatasetError, match="damaged file: its content does not match"):
        Dataset.load(path)


def test_a_file_without_the_hash_loads_and_says_it_was_not_verified(tmp_path):
    ds, path = _saved(tmp_path, n=30)
    table = pq.read_table(path)
    md = {k: v for k, v in table.schema.metadata.items() if k != HASH_KEY}
    pq.write_table(table.replace_schema_metadata(md), path)  # as older versions wrote it
    back = Dataset.load(path)
    assert back.meta["integrity"] == NOT_VERIFIED and back.summary()["integrity"] == NOT_VERIFIED
    np.testing.assert_array_equal(back.X, ds.X)


def test_a_duplicated_parquet_column_is_one_line(tmp_path):
    table = pa.table([pa.array(np.arange(12.0))] * 5 + [pa.array(np.ones(12))],
                     names=[*COLUMNS, "alpha"])  # fmt: skip
    pq.write_table(table, tmp_path / "dup.parquet")
    with pytest.raises(DatasetError) as exc:
        Dataset.load(tmp_path / "dup.parquet")
    assert "duplicated column(s) 'alpha'" in _one_line(exc)


def _with_info(tmp_path: Path, info: bytes) -> Path:
    table = pa.table({c: np.arange(12.0) for c in COLUMNS})
    path = tmp_path / "crafted.parquet"
    pq.write_table(table.replace_schema_metadata({PARQUET_KEY: info}), path)
    return path


@pytest.mark.parametrize(
    "info, match",
    [
        ({"meta": {"dropped_invalid": "abc"}}, "'meta.dropped_invalid' must be a row count"),
        ({"meta": {"dropped_unusable": -1}}, "'meta.dropped_unusable' must be a row count"),
        ({"meta": {"dropped_invalid": 10**30}}, "must be a row count"),
        ({"meta": {"units": ["mm"]}}, "'meta.units' must map"),
        ({"meta": {"order": "step"}}, "'meta.order' must be a list"),
        ({"meta": {"grouping_tolerance": {"alpha": "x"}}}, "grouping_tolerance"),
        ({"meta": {"source": 3}}, "'meta.source' must be text"),
        ({"inputs": ["alpha", "reachable"]}, "'reachable' cannot be model inputs"),
        ({"inputs": []}, "'inputs' must be a list of column names"),
        ({"outputs": "L1"}, "'outputs' must be a list of column names"),
        ({"meta": []}, "'meta' must be a JSON object"),
        ([1, 2], "must be a JSON object"),
    ],
)
def test_crafted_metadata_is_refused_in_one_line(tmp_path, info, match):
    path = _with_info(tmp_path, json.dumps(info).encode())
    with pytest.raises(DatasetError, match=match) as exc:
        Dataset.load(path)
    assert str(path) in _one_line(exc)


@pytest.mark.parametrize(
    "raw, match",
    [
        (b"[" * 100_000 + b"]" * 100_000, "damaged continuumlab metadata"),  # RecursionError
        (b'{"meta": ' + b'{"a": ' * 40 + b"1" + b"}" * 40 + b"}", "nested deeper"),
        (b'{"meta": {"seed": ' + b"9" * 5000 + b"}}", "damaged continuumlab metadata"),
        (b"\xff\xfe", "damaged continuumlab metadata"),
    ],
)
def test_deep_or_huge_metadata_json_is_refused(tmp_path, raw, match):
    with pytest.raises(DatasetError, match=match) as exc:
        Dataset.load(_with_info(tmp_path, raw))
    _one_line(exc)


def test_an_empty_parquet_dataset_says_it_is_empty(tmp_path):
    ds, _ = _saved(tmp_path, n=30)
    empty = Dataset(ds.frame.iloc[:0], ds.meta)
    path = empty.save(tmp_path / "empty.parquet")
    with pytest.raises(DatasetError, match=r"the dataset is empty .0 rows"):
        read_measurements(path, ["alpha", "beta"], ["L1", "L2", "L3"])


def test_a_header_only_csv_says_so_not_unreachable(tmp_path):
    path = _write(tmp_path, COLUMNS, [])
    with pytest.raises(DatasetError, match="only a header line, no data rows"):
        read_measurements(path, ["alpha", "beta"], ["L1", "L2", "L3"])
    rows = [[*r[:4], "x"] for r in _rows()]
    with pytest.raises(DatasetError, match=r"only 0 valid row.* after dropping 12 invalid"):
        read_measurements(
            _write(tmp_path, COLUMNS, rows), ["alpha", "beta"], ["L1", "L2", "L3"],
            drop_invalid=True,
        )  # fmt: skip


_X = np.random.default_rng(0).uniform(-40, 40, (20, 2))
_Y = np.zeros((20, 3))


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda ds: Dataset.from_arrays("abc", _Y), "X and Y must be arrays of numbers"),
        (lambda ds: Dataset.from_arrays([["a", "b"]] * 20, _Y), "arrays of numbers"),
        (lambda ds: Dataset.from_arrays([[1, 2], [3]], _Y), "arrays of numbers"),
        (lambda ds: Dataset.from_arrays(None, None), "X must have shape"),
        (lambda ds: Dataset.from_arrays(_X, _Y, inputs="ab"), "list of column names"),
        (lambda ds: Dataset(ds.frame, meta="x"), "meta must be a dict"),
        (lambda ds: Dataset(ds.frame, inputs=None), "list of column names"),
        (lambda ds: Dataset(ds.frame, inputs=5), "list of column names"),
        (lambda ds: Dataset(ds.frame, outputs=["L1", None]), "list of column names"),
        (lambda ds: Dataset(None), "frame must be a pandas DataFrame"),
        (lambda ds: ds.with_groups(None), "groups must be a column name"),
        (lambda ds: ds.with_order(None), "order must be a list of column names"),
        (lambda ds: ds.with_order([]), "--order needs at least one column"),
        (lambda ds: ds.with_units(5), "takes units as text"),
        (lambda ds: ds.with_units([1, 2]), "takes units as text"),
        (lambda ds: ds.save(None), "must be a file path"),
        (lambda ds: ds.to_csv(3), "must be a file path"),
        (lambda ds: Dataset.from_csv("d.csv", groups=3), "groups must be a column name"),
    ],
)
def test_python_api_misuse_is_a_dataset_error(call, match):
    with pytest.raises(DatasetError, match=match):
        call(Dataset.from_arrays(_X, _Y))
