"""The Robot contract and the simulator behind it with real dynamics."""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.errors import CommandError
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.interface import Robot, SimulatedRobot
from continuumlab.robot.simulator import Simulator


def test_simulated_robot_meets_the_contract_and_rests_where_settle_does():
    design = RobotDesign.preset("ideal", segments=1)
    robot = SimulatedRobot(design)
    assert isinstance(robot, Robot)
    L = [-10.0, 5.0, 5.0]
    robot.command(L)
    assert robot.wait_still(timeout_s=3.0)
    m = robot.measure()
    rest = Simulator(design).settle(L)
    # the dynamics come to rest at the static equilibrium (an independent solver)
    assert m.alpha == pytest.approx(rest.alpha, abs=0.05)
    assert m.beta == pytest.approx(rest.beta, abs=0.05)
    np.testing.assert_allclose(m.tip_mm, rest.tip_mm, atol=0.1)
    np.testing.assert_allclose(m.L_mm, L)
    assert m.ok and m.timestamp_s > 0


def test_motion_takes_time_it_is_not_a_jump():
    robot = SimulatedRobot(RobotDesign.preset("tensegrity-spine", segments=1))
    robot.command([-10.0, 5.0, 5.0])
    robot.advance(robot.model.opt.timestep)  # one step after the command
    early = robot.measure().alpha
    robot.wait_still()
    assert abs(early) < 0.5 * abs(robot.measure().alpha)


def test_history_shows_with_friction():
    """With tendon friction the rest pose depends on where the robot came from."""
    design = RobotDesign.preset("tensegrity-spine", segments=1, tendon_friction_coefficient=0.3)
    L = np.array([-6.0, 3.0, 3.0])
    from_below, from_above = SimulatedRobot(design), SimulatedRobot(design)
    from_above.command(2 * L)
    from_above.wait_still()
    for robot in (from_below, from_above):
        robot.command(L)
        robot.wait_still()
    a, b = from_below.measure().alpha, from_above.measure().alpha
    # the quasi-static capstan solve (another solver) from the same two start states
    sim = Simulator(design)
    a_static, b_static = sim.settle(L).alpha, sim.settle(L, start=sim.settle(2 * L)).alpha
    assert abs(a - b) > 0.02  # approached from more bend, it stays bent more: hysteresis
    assert a == pytest.approx(a_static, abs=0.005)
    assert b == pytest.approx(b_static, abs=0.005)


def test_noise_is_drawn_and_commands_are_checked():
    robot = SimulatedRobot(RobotDesign.preset("ideal", segments=1), angle_noise_deg=0.5, seed=3)
    robot.wait_still()
    spread = np.std([robot.measure().alpha for _ in range(200)])
    assert 0.4 < spread < 0.6
    with pytest.raises(CommandError, match="L2"):
        robot.command([0.0, 1e4, 0.0])
    with pytest.raises(CommandError, match="shape"):
        robot.command([0.0, 1.0])


def test_the_simulated_robot_passes_the_contract_check():
    from continuumlab.robot.interface import check_robot

    check_robot(SimulatedRobot(RobotDesign.preset("ideal", segments=1), angle_noise_deg=0.1))


def test_the_contract_check_fails_a_robot_that_ignores_its_commands():
    from continuumlab.robot.interface import check_robot

    class Deaf(SimulatedRobot):
        def command(self, L_mm):
            pass  # never moves

    with pytest.raises(CommandError, match="L_mm is not the command"):
        check_robot(Deaf(RobotDesign.preset("ideal", segments=1)))
