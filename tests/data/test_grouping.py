"""Finding repeats on real measurements: a tolerance from the data, command grids, columns."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from continuumlab.data.dataset import Dataset
from continuumlab.data.grouping import (
    cluster_within,
    estimate_tolerance,
    order_columns,
)
from continuumlab.errors import DatasetError
from realdata import tracker_repeats


def test_tracker_noise_repeats_are_found_within_an_estimated_tolerance():
    # 0.01 deg tracker noise on poses tens of degrees apart, commands noisy too: the
    # rule "identical inputs" finds nothing, the tolerance finds the 70 poses exactly
    frame, pose = tracker_repeats(output_noise=0.01)
    ds = Dataset(frame, inputs=["yaw", "pitch"], outputs=["c1", "c2", "c3"])
    assert ds.meta["grouping"] == "inputs within an estimated tolerance"
    assert pd.crosstab(ds.groups, pose).gt(0).sum(axis=1).eq(1).all()  # no pose split
    assert ds.frame["target_id"].nunique() == 70
    tol = ds.meta["grouping_tolerance"]["yaw"]
    # between the readings' scatter (~0.01 deg) and the spacing of the poses (degrees)
    assert 0.01 < tol < 2.0


def test_identical_commands_on_a_grid_mark_the_repeats():
    frame, pose = tracker_repeats(output_noise=0.0)
    ds = Dataset(frame, inputs=["yaw", "pitch"], outputs=["c1", "c2", "c3"])
    assert ds.meta["grouping"] == "identical outputs (command grid)"
    assert ds.groups.tolist() == pose.tolist()


def test_a_constant_output_is_not_a_command_grid():
    # a slack tendon reads 0 everywhere: poses far apart share it, they are not repeats
    rng = np.random.default_rng(0)
    X = rng.uniform(-60, 60, (50, 2))
    ds = Dataset.from_arrays(X, np.zeros((50, 3)))
    assert ds.meta["grouping"].startswith("none") and ds.meta["no_repeats"]


def test_no_tolerance_without_a_gap_and_clusters_scale():
    rng = np.random.default_rng(1)
    assert estimate_tolerance(rng.uniform(size=(3000, 3))) is None
    # 30,000 rows of 3 inputs: 6,000 poses x 5 readings, in well under a second
    poses = rng.uniform(size=(6000, 3))
    X = np.repeat(poses, 5, axis=0) + rng.normal(0, 1e-5, (30000, 3))
    tol = estimate_tolerance(X)
    ids = cluster_within(X, tol)
    assert len(np.unique(ids)) == 6000
    assert (np.diff(ids.reshape(6000, 5), axis=1) == 0).all()


def test_groups_and_order_columns_from_a_csv(tmp_path):
    frame, pose = tracker_repeats(n_poses=12, readings=3)
    frame["pose"] = [f"p{i}" for i in pose]
    frame["run"] = np.repeat([0, 1], len(frame) // 2)
    frame["time"] = np.arange(len(frame)) * 0.1
    frame.to_csv(tmp_path / "r.csv", index=False)
    ds = Dataset.from_csv(
        tmp_path / "r.csv",
        inputs=["yaw", "pitch"],
        outputs=["c1", "c2", "c3"],
        groups="pose",
        order=["run", "time"],
    )
    assert ds.meta["grouping"] == "column 'pose'" and ds.groups.tolist() == pose.tolist()
    assert ds.has_order and ds.frame["step"].max() == len(frame) // 2 - 1
    assert ds.frame["trajectory"].tolist() == frame["run"].tolist()
    with pytest.raises(DatasetError, match=r"r\.csv: no column\(s\) 'nope' \(named by --groups"):
        Dataset.from_csv(tmp_path / "r.csv", ["yaw", "pitch"], ["c1", "c2", "c3"], groups="nope")


def test_order_refuses_two_rows_at_one_position():
    f = pd.DataFrame({"run": [0, 0, 1], "t": [1.0, 1.0, 1.0]})
    with pytest.raises(DatasetError, match="share the position"):
        order_columns(f, ["run", "t"])
    traj, step = order_columns(pd.DataFrame({"t": ["2024-01-01 00:00:02", "2024-01-01"]}), ["t"])
    assert step.tolist() == [1, 0] and traj.tolist() == [0, 0]


def test_units_come_from_the_user_or_the_names():
    frame, _ = tracker_repeats(n_poses=12, readings=2)
    ds = Dataset(
        frame.rename(columns={"c1": "c1_mm"}),
        inputs=["yaw", "pitch"],
        outputs=["c1_mm", "c2", "c3"],
    )
    assert ds.units == {"yaw": "deg", "pitch": "deg", "c1_mm": "mm", "c2": "", "c3": ""}
    named = ds.with_units("deg", "mm")
    assert set(named.units.values()) == {"deg", "mm"}
    with pytest.raises(DatasetError, match="--output-units gives 2 unit"):
        ds.with_units(None, "mm,mm")
