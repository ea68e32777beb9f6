"""The robot protocols: the Simulator keeps them; a stand-in keeps only what it has."""

from __future__ import annotations

import numpy as np

from continuumlab.collection.inverse import solve_targets
from continuumlab.robot import RobotDesign, Simulator
from continuumlab.robot.protocols import PoseBatch, SettlesMany, SimulatedRobot
from doubles import AffineRobot


def test_the_simulator_and_its_poses_keep_the_protocols():
    sim = Simulator(RobotDesign.preset("ideal", segments=1))
    assert isinstance(sim, SimulatedRobot) and isinstance(sim, SettlesMany)
    poses = sim.settle_many(np.zeros((2, 3)))
    assert isinstance(poses, PoseBatch)
    assert np.allclose(poses.angles, 0.0, atol=1e-6)  # no command: the robot stays straight


def test_a_stand_in_needs_only_settle_many_for_the_inverse_solve():
    robot = AffineRobot(gain=[[0.8, 0.1], [-0.05, 0.9]], offset_deg=[-3.0, 1.0])
    assert isinstance(robot, SettlesMany) and not isinstance(robot, SimulatedRobot)
    sol = solve_targets(robot, [[20.0, -10.0]], tol_deg=1e-9)
    assert np.allclose(sol.commands, robot.inverse([[20.0, -10.0]]))
