"""Property tests of CSV and Parquet import (issue 13, row C).

Each property states what any input must give: the numbers read back exactly,
or a DatasetError in one line -- never another exception, never a changed value.
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from continuumlab.data.dataset import Dataset
from continuumlab.data.integrity import PARQUET_KEY
from continuumlab.data.numbers import MAX_ABS
from continuumlab.errors import DatasetError

pytestmark = pytest.mark.filterwarnings("ignore")

COLUMNS = ["alpha", "beta", "L1", "L2", "L3"]
N = 12
#: Counted by the lead for the closing note: examples per property below.
EXAMPLES = {"cell": 200, "text": 150, "round_trip": 30, "flips": 120, "metadata": 80, "frame": 100}
SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])


def _one_line_error(exc: DatasetError) -> None:
    msg = str(exc)
    assert msg and "\n" not in msg and len(msg) < 600, msg


def _base_rows() -> list[list[str]]:
    return [[str(5 * i - 30), str(10 - 2 * i), str(i), str(-i), "0.5"] for i in range(N)]


def _csv(rows: list[list[str]], header=COLUMNS) -> Path:
    d = Path(tempfile.mkdtemp(prefix="prop-csv-"))
    path = d / "d.csv"
    path.write_text("\n".join(",".join(r) for r in [header, *rows]) + "\n", encoding="utf-8")
    return path


def _oracle(cell: str) -> float | None:
    """What an ASCII decimal cell means, by a rule independent of the reader's regex."""
    if not cell.strip(" \t") or any(c not in "0123456789+-.eE \t" for c in cell):
        return None
    try:
        v = float(cell)
    except ValueError:
        return None
    return v if math.isfinite(v) and abs(v) <= MAX_ABS else None


CELL = st.text(
    alphabet=st.sampled_from([*"0123456789+-.eE _\t", "\u0663", "\uff11", "n", "a", "x"]),
    max_size=12,
)


@settings(max_examples=EXAMPLES["cell"], **SETTINGS)
@given(cell=CELL, column=st.sampled_from(COLUMNS), row=st.integers(0, N - 1))
def test_a_cell_is_read_as_its_ascii_number_or_refused_naming_line_and_column(cell, column, row):
    rows = _base_rows()
    rows[row][COLUMNS.index(column)] = cell
    expected = _oracle(cell)
    path = _csv(rows)
    try:
        ds = Dataset.from_csv(path)
    except DatasetError as exc:
        _one_line_error(exc)
        assert expected is None, f"{cell!r} is a number ({expected}) but was refused: {exc}"
        assert f"line {row + 2}" in str(exc) and repr(column) in str(exc)
        return
    assert expected is not None, f"{cell!r} was read as {ds.frame[column].iat[row]}"
    assert ds.frame[column].iat[row] == expected


TEXT = st.text(
    alphabet=st.sampled_from([*'abLl123,.-e "\n\r\t_', "\u0663", "\x00", "\ufeff", "é"]),
    max_size=300,
)


@settings(max_examples=EXAMPLES["text"], **SETTINGS)
@given(body=TEXT, encoding=st.sampled_from(["utf-8", "utf-16", "utf-16-le", "latin-1"]))
def test_any_text_file_is_a_dataset_or_one_dataset_error(body, encoding):
    path = _csv([])
    try:
        path.write_bytes(("alpha,beta,L1,L2,L3\n" + body).encode(encoding))
    except UnicodeEncodeError:
        return
    try:
        ds = Dataset.from_csv(path)
    except DatasetError as exc:
        _one_line_error(exc)
        return
    assert len(ds) >= 10 and np.isfinite(ds.X).all() and np.isfinite(ds.Y).all()


FLOATS = st.floats(min_value=-MAX_ABS, max_value=MAX_ABS, allow_nan=False, width=64)


@settings(max_examples=EXAMPLES["round_trip"], **SETTINGS)
@given(
    values=st.lists(st.tuples(*[FLOATS] * 5), min_size=10, max_size=30),
    ids=st.lists(st.integers(-(2**63), 2**63 - 1), min_size=30, max_size=30),
)
def test_csv_and_parquet_round_trips_are_exact(values, ids):
    X = np.array([v[:2] for v in values])
    Y = np.array([v[2:] for v in values])
    tid = np.array(ids[: len(values)], dtype=np.int64)
    if len(np.unique(tid)) < 2:
        tid[0] = tid[1] ^ 1
    ds = Dataset.from_arrays(X, Y, target_id=tid)
    d = Path(tempfile.mkdtemp(prefix="prop-rt-"))
    back = Dataset.from_csv(ds.to_csv(d / "d.csv"))
    np.testing.assert_array_equal(back.X, X)
    np.testing.assert_array_equal(back.Y, Y)
    np.testing.assert_array_equal(back.groups, tid)  # ids beyond 2**53 stay exact
    loaded = Dataset.load(ds.save(d / "d.parquet"))
    pd.testing.assert_frame_equal(loaded.frame, ds.frame, check_exact=True)


@pytest.fixture(scope="module")
def saved_file():
    rng = np.random.default_rng(0)
    ds = Dataset.from_arrays(rng.uniform(-60, 60, (300, 2)), rng.normal(0, 20, (300, 3)))
    path = ds.save(Path(tempfile.mkdtemp(prefix="prop-pq-")) / "d.parquet")
    return ds, path.read_bytes()


@settings(max_examples=EXAMPLES["flips"], **SETTINGS)
@given(
    data=st.data(),
    n=st.integers(1, 400),
    truncate=st.booleans(),
)
def test_a_damaged_parquet_file_never_loads_changed_values(saved_file, data, n, truncate):
    ds, raw = saved_file
    raw = bytearray(raw)
    if truncate:
        raw = raw[: data.draw(st.integers(0, len(raw) - 1), label="cut")]
    else:
        start = data.draw(st.integers(4, len(raw) - 1 - n), label="start")
        for k in range(start, start + n):
            raw[k] ^= data.draw(st.integers(1, 255), label="mask") if k == start else 0xA5
    path = Path(tempfile.mkdtemp(prefix="prop-flip-")) / "d.parquet"
    path.write_bytes(bytes(raw))
    try:
        back = Dataset.load(path)
    except DatasetError as exc:
        _one_line_error(exc)
        return
    # loaded despite the damage: only where the damage touched nothing that is read
    pd.testing.assert_frame_equal(back.frame, ds.frame, check_exact=True)
    assert {k: v for k, v in back.meta.items() if k not in ("integrity", "source")} == {
        k: v for k, v in ds.meta.items() if k != "source"
    }


JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner),
    max_leaves=20,
)
KEYS = st.sampled_from(
    ["meta", "inputs", "outputs", "dropped_invalid", "units", "order", "grouping", "source"]
)


@settings(max_examples=EXAMPLES["metadata"], **SETTINGS)
@given(
    info=st.dictionaries(KEYS, JSON | st.dictionaries(KEYS, JSON), max_size=4)
    | JSON
    | st.binary(max_size=40)
)
def test_any_metadata_gives_a_dataset_or_one_dataset_error(info):
    table = pa.table({c: np.arange(12.0) * (k + 1) for k, c in enumerate(COLUMNS)})
    raw = info if isinstance(info, bytes) else json.dumps(info).encode()
    path = Path(tempfile.mkdtemp(prefix="prop-md-")) / "d.parquet"
    pq.write_table(table.replace_schema_metadata({PARQUET_KEY: raw}), path)
    try:
        ds = Dataset.load(path)
        ds.summary()
        _ = ds.n_dropped, ds.units, repr(ds)
    except DatasetError as exc:
        _one_line_error(exc)


COLUMN_VALUES = st.one_of(
    st.lists(st.floats(), min_size=N, max_size=N),
    st.lists(st.integers(-(2**70), 2**70), min_size=N, max_size=N),
    st.lists(st.text(max_size=5), min_size=N, max_size=N),
    st.lists(st.booleans(), min_size=N, max_size=N),
    st.lists(st.one_of(st.none(), st.floats(), st.text(max_size=3)), min_size=N, max_size=N),
)


@settings(max_examples=EXAMPLES["frame"], **SETTINGS)
@given(
    column=st.sampled_from([*COLUMNS, "target_id", "repeat", "step", "converged"]),
    values=COLUMN_VALUES,
)
def test_any_column_content_gives_a_dataset_or_one_dataset_error(column, values):
    frame = pd.DataFrame({c: np.arange(float(N)) for c in COLUMNS})
    try:
        frame[column] = pd.Series(values, dtype=object)
        ds = Dataset(frame)
    except DatasetError as exc:
        _one_line_error(exc)
        return
    assert np.isfinite(ds.X).all() and np.isfinite(ds.Y).all()
    assert (np.abs(ds.Y) <= MAX_ABS).all() and ds.groups.dtype == np.int64
    if column in ("target_id", "repeat", "step"):
        assert ds.frame[column].tolist() == [int(v) for v in values]  # nothing wrapped
