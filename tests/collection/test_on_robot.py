"""Collecting on a Robot, one pose at a time, against the batched simulated collection."""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.collection.collect import collect
from continuumlab.collection.designs import GridDesign, TrajectoryDesign
from continuumlab.collection.noise import Noise
from continuumlab.collection.on_robot import ROBOT_CHUNK, collect_on_robot
from continuumlab.errors import SimulationError
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.interface import SimulatedRobot
from continuumlab.robot.simulator import Simulator

DESIGN = RobotDesign.preset("ideal", segments=1)
DOE = GridDesign(20, (-20, 20), (-20, 20))


def test_one_pose_at_a_time_reaches_what_the_batched_solve_reaches():
    robot = SimulatedRobot(DESIGN)
    on_robot = collect(robot, DOE, repeats=2, tol_deg=0.02, progress=False)
    batched = collect(Simulator(DESIGN), DOE, repeats=1, noise=Noise(0, 0), tol_deg=0.02,
                      progress=False)  # fmt: skip
    assert list(on_robot.frame.columns) == list(batched.frame.columns)
    assert on_robot.meta["source"] == "robot (simulated)"
    f = on_robot.frame
    assert len(f) == 2 * len(DOE.targets()) and f["reachable"].all()
    ref = batched.frame.set_index("target_id")
    # real dynamics come to rest where the static solve says: the same lengths for a
    # target (to what "still", joints below 0.05 deg/s, leaves of the last creep)
    dL = f[["L1", "L2", "L3"]].to_numpy() - ref.loc[f["target_id"], ["L1", "L2", "L3"]].to_numpy()
    assert np.abs(dL).max() < 0.1
    assert np.median(np.abs(dL)) < 0.005
    err = np.hypot(f["alpha"] - f["target_alpha"], f["beta"] - f["target_beta"])
    assert err.max() <= 0.02


def _counting(robot, moves, fail_at=None):
    """The robot with its moves counted (and a failure at move ``fail_at``)."""
    real = robot.command

    def command(L):
        moves.append(L)
        if len(moves) == fail_at:
            raise SimulationError("the robot stopped")
        real(L)

    robot.command = command
    return robot


def test_every_row_is_kept_and_a_rerun_continues(tmp_path):
    doe = TrajectoryDesign(20, (-20, 20), (-20, 20))
    full_moves: list = []
    full = collect_on_robot(_counting(SimulatedRobot(DESIGN), full_moves), doe, repeats=1,
                            checkpoint=tmp_path / "full", progress=False)  # fmt: skip
    n = len(full.frame)
    assert len(list((tmp_path / "full").glob("robot-*.npz"))) == n // ROBOT_CHUNK
    # a robot that fails halfway: the rows measured before it are kept
    folder = tmp_path / "partial"
    with pytest.raises(SimulationError):
        collect_on_robot(_counting(SimulatedRobot(DESIGN), [], len(full_moves) // 2), doe,
                         repeats=1, checkpoint=folder, progress=False)  # fmt: skip
    kept = len(list(folder.glob("robot-*.npz")))
    assert 1 <= kept < n
    # the rerun measures only the rows not kept, and keeps the kept ones as they were
    rerun_moves: list = []
    resumed = collect_on_robot(_counting(SimulatedRobot(DESIGN), rerun_moves), doe, repeats=1,
                               checkpoint=folder, progress=False)  # fmt: skip
    assert len(resumed.frame) == n
    assert len(rerun_moves) < len(full_moves)
    cols = ["alpha", "beta", "L1", "L2", "L3"]
    np.testing.assert_array_equal(resumed.frame[cols].to_numpy()[:kept],
                                  full.frame[cols].to_numpy()[:kept])  # fmt: skip
