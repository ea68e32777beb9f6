"""The poses the report draws of the robot, solved once by the stage that owns the robot.

The report's picture of the robot (at rest, and bent by the paper's baseline)
shows static equilibria of the simulator, so that gravity's droop is the real
one. They are solved here, by the data stage beside ``robot.json``, and saved
as :class:`~continuumlab.robot.poses.RobotPoses` (``DIR/robot_poses.json``):
the report only draws them, and never builds a simulator.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from continuumlab.controllers.decoupled import baseline_controller
from continuumlab.robot.poses import RobotPoses

if TYPE_CHECKING:
    from continuumlab.robot.design import RobotDesign

__all__ = ["PICTURE_TARGETS", "picture_label", "picture_poses"]

#: Poses drawn: at rest, and bent by the baseline toward a yaw-pitch target (deg).
PICTURE_TARGETS = ((0.0, 0.0), (60.0, 30.0))


def picture_label(target_deg: tuple[float, float]) -> str:
    """What a picture pose is: at rest, or the baseline's command for a target (deg)."""
    a, b = target_deg
    if a == b == 0:
        return "at rest: L1 = L2 = L3 = 0"
    return f"baseline command for α = {a:g}°, β = {b:g}°"


def picture_poses(
    design: RobotDesign, targets_deg: tuple[tuple[float, float], ...] = PICTURE_TARGETS
) -> RobotPoses:
    """Static equilibria of ``design`` under the paper's baseline at each target.

    Parameters
    ----------
    design : RobotDesign
    targets_deg : tuple of (alpha, beta)
        Targets in degrees; the first default one, (0, 0), is the robot at rest.

    Returns
    -------
    RobotPoses
        One pose per target, labelled with :func:`picture_label`.
    """
    from continuumlab.robot.simulator import Simulator

    targets = np.asarray(targets_deg, dtype=float)
    return RobotPoses.settle(
        Simulator(design),
        baseline_controller(design)(targets),
        targets_deg=targets,
        labels=[picture_label((float(a), float(b))) for a, b in targets],
    )
