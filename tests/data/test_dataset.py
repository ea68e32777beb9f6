"""Dataset: construction, Parquet and CSV round trips, and every kind of bad file."""

from __future__ import annotations

import logging

import numpy as np
import pandas as pd
import pytest

from continuumlab.data.dataset import MIN_ROWS, Dataset
from continuumlab.errors import DatasetError


def _random_dataset(n_targets: int = 8, repeats: int = 3, seed: int = 0) -> Dataset:
    rng = np.random.default_rng(seed)
    t = rng.uniform(-90, 90, (n_targets, 2))
    X = np.repeat(t, repeats, axis=0) + rng.normal(0, 0.1, (n_targets * repeats, 2))
    # awkward floats on purpose: tiny, huge, many digits
    Y = rng.normal(0, 30, (n_targets * repeats, 3)) * rng.choice([1e-12, 1.0, 1e9], (1, 3))
    tid = np.repeat(np.arange(n_targets), repeats)
    rep = np.tile(np.arange(repeats), n_targets)
    ds = Dataset.from_arrays(X, Y, target_id=tid, repeat=rep, trajectory=rep, step=tid)
    ds.frame.loc[3, "reachable"] = False
    ds.meta.update({"seed": 3, "doe": {"kind": "grid", "step": 10.0}})
    return ds


def test_from_arrays_fills_bookkeeping():
    X = np.array([[0.0, 0.0], [5.0, 5.0], [0.0, 0.0], [5.0, 5.0]])
    Y = np.zeros((4, 3))
    ds = Dataset.from_arrays(X, Y)
    # rows with identical inputs are repeats of one target
    assert ds.groups.tolist() == [0, 1, 0, 1]
    assert ds.frame["repeat"].tolist() == [0, 0, 1, 1]
    assert not ds.has_order
    assert ds.X.shape == (4, 2) and ds.Y.shape == (4, 3)
    assert ds.frame["reachable"].all() and ds.frame["converged"].all()


def test_usable_drops_and_says_how_many():
    ds = _random_dataset()
    ds.frame.loc[5, "converged"] = False
    good = ds.usable()
    assert len(good) == len(ds) - 2
    assert good.meta["dropped_unusable"] == 2 and good.n_dropped == 2
    assert good.frame["reachable"].all() and good.frame["converged"].all()


def test_parquet_round_trip_keeps_frame_and_meta(tmp_path):
    ds = _random_dataset()
    ds.save(tmp_path / "d.parquet")
    back = Dataset.load(tmp_path / "d.parquet")
    pd.testing.assert_frame_equal(back.frame, ds.frame, check_exact=True)
    assert back.meta["doe"] == {"kind": "grid", "step": 10.0} and back.meta["seed"] == 3
    assert back.inputs == ds.inputs and back.outputs == ds.outputs and back.has_order


def test_csv_round_trip_is_exact(tmp_path):
    ds = _random_dataset()
    ds.to_csv(tmp_path / "d.csv")
    back = Dataset.from_csv(tmp_path / "d.csv")
    pd.testing.assert_frame_equal(back.frame, ds.frame, check_exact=True)
    assert (back.Y == ds.Y).all()


def test_csv_columns_mapped_by_name(tmp_path):
    rng = np.random.default_rng(1)
    n = 12
    df = pd.DataFrame(
        {
            "note": ["x"] * n,
            "dL3": rng.normal(size=n),
            "pitch": np.repeat(np.arange(4.0), 3),
            "dL1": rng.normal(size=n),
            "yaw": np.repeat(np.arange(4.0) * 2, 3),
            "dL2": rng.normal(size=n),
        }
    )
    df.to_csv(tmp_path / "mine.csv", index=False)
    ds = Dataset.from_csv(
        tmp_path / "mine.csv",
        inputs={"yaw": "alpha", "pitch": "beta"},
        outputs={"dL1": "L1", "dL2": "L2", "dL3": "L3"},
    )
    assert ds.inputs == ("alpha", "beta")
    np.testing.assert_array_equal(ds.X, df[["yaw", "pitch"]].to_numpy())
    np.testing.assert_array_equal(ds.Y, df[["dL1", "dL2", "dL3"]].to_numpy())
    # no target_id column: identical inputs share a target
    assert ds.groups.tolist() == np.repeat(np.arange(4), 3).tolist()
    assert ds.meta["ignored_columns"] == ["note"]
    # plain names are kept as they are
    ds2 = Dataset.from_csv(tmp_path / "mine.csv", inputs=["yaw", "pitch"], outputs=["dL1", "dL2"])
    assert ds2.inputs == ("yaw", "pitch") and ds2.Y.shape == (n, 2)


GOOD_HEADER = "alpha,beta,L1,L2,L3\n"


def _good_rows(n: int = 12) -> str:
    return "".join(f"{i},{-i},{i / 1.5},{-i / 3},{-i / 3}\n" for i in range(n))


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (b"", ["empty"]),
        (b"   \n\n", ["empty"]),
        (GOOD_HEADER.encode(), ["only a header"]),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", ["binary"]),
        (b"alpha,beta,L1,L2,L3\n\xff\xfe1,2,3,4,5\n", ["not UTF-8", "line 2"]),
        (("alpha,beta,L1,L2\n" + "1,2,3,4\n" * 12).encode(), ["missing column", "'L3'"]),
        (("alpha,beta,L1,L1,L2,L3\n" + "1,2,3,4,5,6\n" * 12).encode(), ["duplicated", "'L1'"]),
        ((GOOD_HEADER + _good_rows(5) + "1,2,3\n" + _good_rows(5)).encode(), ["line 7", "3 field"]),
        (
            (GOOD_HEADER + _good_rows(3) + "1,2,abc,4,5\n" + _good_rows(8)).encode(),
            ["line 5", "'L1'", "'abc'", "not a number"],
        ),
        (
            (
                GOOD_HEADER
                + _good_rows(3)
                + "1,nan,3,4,5\n"
                + _good_rows(3)
                + "1,2,3,inf,5\n"
                + _good_rows(5)
            ).encode(),
            ["line 5", "'beta'", "NaN or infinite", "lines 5, 9"],
        ),
        (
            (GOOD_HEADER + _good_rows(2) + "1,,3,4,5\n" + _good_rows(9)).encode(),
            ["line 4", "empty"],
        ),
        (
            (GOOD_HEADER + _good_rows(MIN_ROWS - 1)).encode(),
            ["too few", "needed to train and test"],
        ),
        ((GOOD_HEADER + "1,1,1,1,1\n" * 20).encode(), ["1 distinct target"]),
    ],
    ids=[
        "empty",
        "blank",
        "header-only",
        "binary",
        "not-utf8",
        "missing-column",
        "duplicated-column",
        "ragged",
        "non-numeric",
        "nan-inf",
        "empty-cell",
        "too-few-rows",
        "one-target",
    ],
)
def test_malformed_csv_gives_one_clear_error(tmp_path, content, expected):
    path = tmp_path / "bad.csv"
    path.write_bytes(content)
    with pytest.raises(DatasetError) as info:
        Dataset.from_csv(path)
    msg = str(info.value)
    assert "bad.csv" in msg and "\n" not in msg
    for part in expected:
        if part == "too few":
            assert f"only {MIN_ROWS - 1} valid row" in msg
        else:
            assert part in msg, msg


def test_drop_invalid_drops_and_counts(tmp_path, caplog):
    path = tmp_path / "some_bad.csv"
    path.write_text(GOOD_HEADER + _good_rows(6) + "1,x,3,4,5\n" + "1,2,3,nan,5\n" + _good_rows(6))
    with caplog.at_level(logging.INFO):
        ds = Dataset.from_csv(path, drop_invalid=True)
    assert len(ds) == 12 and ds.meta["dropped_invalid"] == 2
    assert ds.meta["dropped_invalid_lines"] == [8, 9]
    assert "dropped 2 invalid row" in caplog.text
    assert np.isfinite(ds.X).all()


def test_load_rejects_non_parquet(tmp_path):
    path = tmp_path / "junk.parquet"
    path.write_bytes(b"this is not parquet")
    with pytest.raises(DatasetError, match="not a Parquet file"):
        Dataset.load(path)
    with pytest.raises(DatasetError, match="no such file"):
        Dataset.load(tmp_path / "missing.parquet")


def test_summary_counts_targets_and_uses_the_noise_floor():
    rng = np.random.default_rng(5)
    n_t, reps, sigma = 40, 6, 0.3
    t = rng.uniform(-60, 60, (n_t, 2))
    X = np.repeat(t, reps, axis=0)  # exact inputs: all the scatter is in the outputs
    Y = np.repeat(t @ rng.normal(size=(2, 3)), reps, axis=0) + rng.normal(0, sigma, (n_t * reps, 3))
    ds = Dataset.from_arrays(X, Y, target_id=np.repeat(np.arange(n_t), reps))
    ds.frame.loc[ds.frame["target_id"] == 7, "reachable"] = False
    s = ds.summary()
    assert s["rows"] == n_t * reps and s["targets"] == n_t
    assert s["reachable_targets"] == n_t - 1 and s["reachable_share"] == pytest.approx(39 / 40)
    np.testing.assert_allclose(s["unreachable_targets"], [t[7]], atol=1e-6)
    # the floor of the outputs' own scatter is sigma² (known noise), within sampling error
    assert s["noise_floor"]["mean_mse"] == pytest.approx(sigma**2, rel=0.15)
