"""The dataset summary as a saved result (``data/summary.json``): schema, round trip, damage."""

from __future__ import annotations

import json

import numpy as np
import pytest

from continuumlab.data.dataset import Dataset
from continuumlab.data.summary import DatasetSummary
from continuumlab.errors import ResultFileError


@pytest.fixture(scope="module")
def ds() -> Dataset:
    """Three targets measured twice; the third out of reach; L1 scatters by ±0.1 mm."""
    X = np.repeat([[0.0, 0.0], [10.0, 0.0], [0.0, 20.0]], 2, axis=0)
    Y = np.repeat([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [4.0, 5.0, 6.0]], 2, axis=0)
    Y[:, 0] += [0.1, -0.1, 0.1, -0.1, 0.1, -0.1]
    d = Dataset.from_arrays(X, Y, target_id=np.repeat([0, 1, 2], 2))
    d.frame.loc[d.frame["target_id"] == 2, "reachable"] = False
    return d


def test_summary_of_known_data(ds):
    s = DatasetSummary.of(ds)
    assert (s.rows, s.targets, s.reachable_targets) == (6, 3, 2)
    assert s.reachable_share == pytest.approx(2 / 3)
    assert s.unreachable_targets == [[0.0, 20.0]]
    # usable rows are the reachable ones: L3 runs from 0 to 3 mm over them
    assert s.ranges["L3"] == [0.0, 3.0] and s.ranges["alpha"] == [0.0, 10.0]
    # each repeat pair differs by 0.2 mm in L1 only: sample variance 0.02 mm²
    assert s.noise_floor is not None
    assert s.noise_floor.per_output_mse["L1"] == pytest.approx(0.02)
    assert s.noise_floor.per_output_mse["L2"] == pytest.approx(0.0)
    assert s.noise_floor.targets_with_repeats == 2
    # the dict the CLI prints is the same content
    assert ds.summary() == s.to_dict()


def test_round_trip(ds, tmp_path):
    s = DatasetSummary.of(ds)
    path = s.save(tmp_path / "data" / "summary.json")
    assert json.loads(path.read_text())["schema_version"] == 1
    assert DatasetSummary.load(path) == s
    assert DatasetSummary.load(tmp_path / "data") == s


def test_to_frame_is_tidy(ds):
    frame = DatasetSummary.of(ds).to_frame()
    assert frame.index.tolist() == ["alpha", "beta", "L1", "L2", "L3"]
    assert frame.columns.tolist() == ["min", "max", "noise_floor_mse"]
    assert frame.loc["L1", "noise_floor_mse"] == pytest.approx(0.02)
    assert np.isnan(frame.loc["alpha", "noise_floor_mse"])
    assert all(frame[c].map(np.isscalar).all() for c in frame.columns)  # no dicts in cells


def test_a_summary_written_before_versions_still_reads(ds, tmp_path):
    """Version 1 is the unversioned layout: old run folders keep their report."""
    doc = json.loads(DatasetSummary.of(ds).to_json())
    del doc["schema_version"]
    (tmp_path / "summary.json").write_text(json.dumps(doc))
    assert DatasetSummary.load(tmp_path) == DatasetSummary.of(ds)


@pytest.mark.parametrize(
    "edit, needle",
    [
        (lambda d: d.update(rows="six"), "rows: Input should be a valid integer"),
        (lambda d: d.pop("targets"), "targets: missing key"),
        (lambda d: d.update(schema_version=2), "schema version 2; this continuumlab reads 1"),
        (lambda d: d.update(notes="edited"), "notes: unknown key"),
        (lambda d: d.update(reachable_share=1.5), "reachable_share: Input should be less than"),
        (lambda d: d["ranges"].update(L1=[0.0]), "ranges.L1: List should have at least 2"),
        (lambda d: d["noise_floor"].pop("mean_mse"), "noise_floor.mean_mse: missing key"),
    ],
)
def test_a_damaged_summary_is_one_line(ds, tmp_path, edit, needle):
    doc = json.loads(DatasetSummary.of(ds).to_json())
    edit(doc)
    path = tmp_path / "summary.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ResultFileError) as err:
        DatasetSummary.load(path)
    assert str(err.value).startswith(f"{path}: ")
    assert needle.replace("reads 1", "reads version 1") in str(err.value)
