"""Solved poses as a saved result (``robot_poses.json``): what the report's picture draws."""

from __future__ import annotations

import json

import numpy as np
import pytest

from continuumlab.errors import ResultFileError
from continuumlab.robot.poses import RobotPoses

COMMANDS = np.array([[0.0, 0.0, 0.0], [-4.0, 2.0, 2.0]])


@pytest.fixture(scope="module")
def poses(request) -> RobotPoses:
    sim = request.getfixturevalue("spine1")
    return RobotPoses.settle(
        sim, COMMANDS, targets_deg=[[0, 0], [30, 0]], labels=["at rest", "bent"]
    )


def test_the_saved_poses_are_the_simulators_equilibria(poses, spine1):
    for command, saved in zip(COMMANDS, poses.poses, strict=True):
        pose = spine1.settle(command)
        np.testing.assert_array_equal(saved.backbone, pose.backbone_mm)
        np.testing.assert_array_equal(saved.tip, pose.tip_mm)
        assert (saved.alpha, saved.beta) == (pose.alpha, pose.beta)
        assert saved.command_mm == command.tolist()
    assert poses.n_vertebrae == spine1.design.n_vertebrae
    assert [p.label for p in poses.poses] == ["at rest", "bent"]
    assert poses.poses[1].target_deg == [30.0, 0.0]
    # the tip is the backbone's last point; the base sits at the origin
    np.testing.assert_array_equal(poses.poses[1].backbone[-1], poses.poses[1].tip)
    np.testing.assert_allclose(poses.poses[1].backbone[0], 0.0, atol=1e-12)


def test_round_trip_is_exact(poses, tmp_path):
    path = poses.save(tmp_path)
    assert path.name == "robot_poses.json"
    back = RobotPoses.load(path)
    assert back == poses  # floats written with repr: every bit back
    np.testing.assert_array_equal(back.poses[1].backbone, poses.poses[1].backbone)


def test_to_frame_is_one_row_per_backbone_point(poses):
    frame = poses.to_frame()
    m = poses.n_vertebrae + 1
    assert len(frame) == 2 * m
    assert frame.columns.tolist() == [
        *("pose", "label", "alpha", "beta", "point"),
        *("x_mm", "y_mm", "z_mm"),
    ]
    bent = frame[frame["pose"] == 1].sort_values("point")
    xyz = bent[["x_mm", "y_mm", "z_mm"]].to_numpy()
    np.testing.assert_array_equal(xyz, poses.poses[1].backbone)


def test_poses_of_another_robot_are_refused(poses):
    assert poses.check_robot(poses.n_vertebrae, "x") is poses
    with pytest.raises(ResultFileError, match=r"solved for a robot of .* vertebrae, but the"):
        poses.check_robot(poses.n_vertebrae + 4, "robot_poses.json")


@pytest.mark.parametrize(
    "edit, needle",
    [
        (lambda d: d["poses"][0].update(alpha="12"), "poses.0.alpha: Input should be a valid"),
        (lambda d: d["poses"][1].pop("backbone_mm"), "poses.1.backbone_mm: missing key"),
        (lambda d: d["poses"][0]["tip_mm"].append(1.0), "poses.0.tip_mm: List should have at most"),
        (lambda d: d.update(schema_version=0), "schema version 0; this continuumlab reads"),
        (lambda d: d.pop("schema_version"), "no 'schema_version'"),
        (lambda d: d["poses"][0].update(colour="red"), "poses.0.colour: unknown key"),
        (lambda d: d["poses"][1]["backbone_mm"].pop(), "pose 1 has"),
        (lambda d: d.update(poses=[]), "poses: List should have at least 1 item"),
    ],
)
def test_a_damaged_file_is_one_line(poses, tmp_path, edit, needle):
    doc = json.loads(poses.to_json())
    edit(doc)
    path = tmp_path / "robot_poses.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ResultFileError) as err:
        RobotPoses.load(path)
    line = str(err.value)
    assert line.startswith(f"{path}: ") and "\n" not in line
    assert needle in line
