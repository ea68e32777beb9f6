"""continuumlab.robot: the robot's design, its MuJoCo model and the simulator."""

from continuumlab.errors import CommandError, DesignError, SimulationError
from continuumlab.robot import constant_curvature
from continuumlab.robot.design import MOUNTINGS, RobotDesign
from continuumlab.robot.mjcf import build_mjcf
from continuumlab.robot.poses import swing_twist
from continuumlab.robot.routing import TendonSpec
from continuumlab.robot.simulator import Pose, Poses, Simulator, Trajectory

__all__ = [
    "MOUNTINGS",
    "CommandError",
    "DesignError",
    "Pose",
    "Poses",
    "RobotDesign",
    "SimulationError",
    "Simulator",
    "TendonSpec",
    "Trajectory",
    "build_mjcf",
    "constant_curvature",
    "swing_twist",
]
