"""What the experiments need from a simulated robot, as ``typing.Protocol`` classes.

:class:`~continuumlab.robot.simulator.Simulator` satisfies all of them; a stand-in
(the tests' affine robot, a surrogate model, a cached solver) needs only what its
consumer uses. The collection's inverse solve needs :class:`SettlesMany`; the
closed loop and the reference solve need :class:`SimulatedRobot` (batches, one
pose, and the design's stroke limit). One-pose-at-a-time hardware has its own
protocol (``continuumlab.robot.interface``).

Examples
--------
>>> from continuumlab.robot import RobotDesign, Simulator
>>> isinstance(Simulator(RobotDesign.preset("ideal", segments=1)), SimulatedRobot)
True
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from continuumlab.robot.design import RobotDesign
    from continuumlab.robot.poses import Pose, Poses


@runtime_checkable
class PoseBatch(Protocol):
    """A batch of n settled poses: what ``settle_many`` returns.

    Attributes
    ----------
    angles : ndarray of shape (n, 2)
        Tip yaw α and pitch β (deg); ``alpha`` and ``beta`` each of shape (n,).
    converged, buckled, at_bend_limit : ndarray of bool, shape (n,)
        Flags of each pose.
    twist_deg : ndarray of shape (n,)
        Twist about the tip axis (deg).
    tip_axis, tip_mm : ndarray of shape (n, 3)
        Tip axis (unit vector) and tip position (mm), base frame.
    """

    @property
    def angles(self) -> NDArray[np.float64]: ...

    @property
    def alpha(self) -> NDArray[np.float64]: ...

    @property
    def beta(self) -> NDArray[np.float64]: ...

    @property
    def converged(self) -> NDArray[np.bool_]: ...

    @property
    def buckled(self) -> NDArray[np.bool_]: ...

    @property
    def at_bend_limit(self) -> NDArray[np.bool_]: ...

    @property
    def twist_deg(self) -> NDArray[np.float64]: ...

    @property
    def tip_axis(self) -> NDArray[np.float64]: ...

    @property
    def tip_mm(self) -> NDArray[np.float64]: ...

    def __len__(self) -> int: ...

    def __getitem__(self, index: Any) -> Any: ...


@runtime_checkable
class SettlesMany(Protocol):
    """Settles a batch of tendon commands: what the inverse solve and the collection need."""

    def settle_many(self, L: ArrayLike, start: Any = None) -> PoseBatch:
        """Poses for tendon commands ``L`` (n, n_tendons), mm (from ``start``, if given)."""
        ...


@runtime_checkable
class SimulatedRobot(SettlesMany, Protocol):
    """A simulated robot: batches, one pose, and its design (the stroke limit, N).

    Attributes
    ----------
    design : RobotDesign
        The robot's parameters (``max_stroke_mm``, ``segments``, ...).
    """

    @property
    def design(self) -> RobotDesign: ...

    def settle_many(self, L: ArrayLike, start: Any = None) -> Poses:
        """Poses (every field, backbones too) for tendon commands ``L`` (n, n_tendons)."""
        ...

    def settle(self, L: ArrayLike, start: Any = None) -> Pose:
        """The pose for one tendon command ``L`` of shape (n_tendons,)."""
        ...


if TYPE_CHECKING:
    from continuumlab.robot.simulator import Simulator

    def _simulator_is_a_simulated_robot(sim: Simulator, poses: Poses) -> SimulatedRobot:
        """Checked by mypy only: the Simulator and its Poses keep these contracts."""
        batch: PoseBatch = poses
        del batch
        return sim
