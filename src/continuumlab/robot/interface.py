"""The robot as hardware sees it: one pose at a time.

:class:`Robot` is the contract every robot meets, the physical one
(:class:`continuumlab.hardware.robot.HardwareRobot`: servos, a tracker and the
safety envelope) and the simulated one (:class:`SimulatedRobot`):

``command(L_mm)``
    Set the tendon commands L1 .. Lk, one per tendon of the design (mm from the
    straight pretensioned state, negative = pulled in; or the data's units when the
    design's tendons have a spool scale, offset or slack). Returns at once; the
    robot moves.
``wait_still(timeout_s)``
    Wait until the tip has stopped moving (or the timeout passes); True when still.
``measure()``
    One :class:`Measurement`: α, β (deg), the tip position (mm) when the tracker
    gives one, the tendon lengths the encoders read (mm), a timestamp (s) and ``ok``.
``home()``
    Back to L = 0 and wait until still.
``stop()``
    Hold where it is now (no further motion); a hardware robot also turns its
    torque off when closed.

:class:`SimulatedRobot` steps the real dynamics (the model of
:meth:`Simulator.run <continuumlab.robot.simulator.Simulator.run>`: realistic
damping, the bend cones, capstan friction every step) in one persistent state,
so, unlike ``settle``, the pose depends on everything commanded before: history
and friction show, as on a real robot.

Examples
--------
>>> from continuumlab.robot.design import RobotDesign
>>> robot = SimulatedRobot(RobotDesign.preset("ideal", segments=1))
>>> robot.command([-10.0, 5.0, 5.0])
>>> robot.wait_still(timeout_s=2.0)
True
>>> m = robot.measure()
>>> m.ok, round(m.alpha) < -10, m.tip_mm is not None
(True, True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.errors import CommandError
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.dynamics import CapstanFriction
from continuumlab.robot.health import check_health
from continuumlab.robot.poses import Pose
from continuumlab.robot.routing import TendonDrive, tendon_columns
from continuumlab.robot.simulator import Simulator
from continuumlab.validation import as_numbers

__all__ = ["Measurement", "Robot", "SimulatedRobot", "check_lengths", "check_robot"]

FloatArray = NDArray[np.float64]

#: Simulated time stepped between two stillness checks, s.
CHECK_INTERVAL_S = 0.01
#: The tip counts as still when no joint turns faster than this, deg/s.
STILL_DEG_PER_S = 0.05


@dataclass(frozen=True)
class Measurement:
    """One measured pose of the robot.

    Attributes
    ----------
    alpha, beta : float
        Where the tip points, deg (the project's swing angles: α > 0 toward +x,
        β > 0 toward −y). NaN when the tracker gave nothing.
    tip_mm : ndarray of shape (3,) or None
        Tip position in the base frame, mm, when the tracker gives one.
    L_mm : ndarray of shape (n_tendons,)
        Tendon commands the encoders read, mm (the data's units).
    load : ndarray of shape (n_tendons,)
        Tendon tension or its proxy (a simulator: N; servos: present current, mA).
    timestamp_s : float
        When the pose was taken, s (the tracker's clock on hardware, simulated time
        in a simulation).
    ok : bool
        The pose is trustworthy: the tracker saw the tip and the robot was still.
    twist_deg : float
        Twist of the tip about its own axis, deg (NaN when the tracker gives none).
    """

    alpha: float
    beta: float
    tip_mm: FloatArray | None
    L_mm: FloatArray
    load: FloatArray
    timestamp_s: float
    ok: bool
    twist_deg: float = math.nan

    @property
    def angles(self) -> FloatArray:
        """(alpha, beta) in degrees, shape (2,)."""
        return np.array([self.alpha, self.beta])


@runtime_checkable
class Robot(Protocol):
    """A robot driven one pose at a time (see the module's docstring)."""

    @property
    def design(self) -> RobotDesign: ...

    @property
    def path_dependent(self) -> bool: ...

    def command(self, L_mm: ArrayLike) -> None: ...

    def wait_still(self, timeout_s: float = 2.0) -> bool: ...

    def measure(self) -> Measurement: ...

    def home(self) -> None: ...

    def stop(self) -> None: ...


def check_lengths(
    L_mm: ArrayLike, stroke_mm: float, n_tendons: int = 3, drive: TendonDrive | None = None
) -> FloatArray:
    """One command L1 .. Lk as a float array of shape (k,), or CommandError.

    Parameters
    ----------
    L_mm : array_like of shape (n_tendons,)
    stroke_mm : float
        Largest |L| accepted at the drive, mm.
    n_tendons : int
        Number of tendons k.
    drive : TendonDrive, optional
        The tendons' command path (the stroke is checked on the drive's pull, mm);
        default: commands in mm.
    """
    names = tendon_columns(n_tendons)
    L = as_numbers(L_mm, "L", f"({names} in mm)")
    if L.shape != (n_tendons,):
        raise CommandError(f"L must have shape ({n_tendons},) ({names} in mm), got {L.shape}")
    pull = L if drive is None else drive.drive_mm(L)
    for i, v in enumerate(L):
        if not math.isfinite(v):
            raise CommandError(f"L{i + 1} is not a finite number")
        if abs(pull[i]) > stroke_mm:
            raise CommandError(
                f"L{i + 1} = {pull[i]:.6g} mm is outside the actuator range ±{stroke_mm:g} mm"
            )
    return L


class SimulatedRobot:
    """The simulator behind the :class:`Robot` contract, with real dynamics.

    Parameters
    ----------
    design : RobotDesign
    angle_noise_deg : float
        Standard deviation of the tracker noise added to α and β, deg (0: exact).
    length_noise_mm : float
        Standard deviation of the encoder noise added to the measured lengths, mm.
    seed : int
        Seed of the noise.
    still_deg_per_s : float
        The tip counts as still when no joint turns faster than this, deg/s.

    Attributes
    ----------
    time_s : float
        Simulated time since the start, s.
    """

    def __init__(
        self,
        design: RobotDesign,
        *,
        angle_noise_deg: float = 0.0,
        length_noise_mm: float = 0.0,
        seed: int = 0,
        still_deg_per_s: float = STILL_DEG_PER_S,
    ) -> None:
        for name, v in (("angle_noise_deg", angle_noise_deg), ("length_noise_mm", length_noise_mm)):
            if not (isinstance(v, int | float) and math.isfinite(v) and 0 <= v <= 100):
                raise CommandError(f"{name} must be a number in [0, 100], got {v!r}")
        self.sim = Simulator(design)
        self._design = self.sim.design
        self.angle_noise_deg = float(angle_noise_deg)
        self.length_noise_mm = float(length_noise_mm)
        self.still_rad_per_s = math.radians(still_deg_per_s)
        self.rng = np.random.default_rng(seed)
        self.model = self.sim.model
        self.data = mujoco.MjData(self.model)
        self.friction = (
            CapstanFriction(self.model, self._design)
            if self._design.tendon_friction_coefficient
            else None
        )
        self.steps = 0
        self.n_tendons = self._design.n_tendons
        self.drive = self._design.drive
        self.L_mm = np.zeros(self.n_tendons)
        mujoco.mj_forward(self.model, self.data)

    @property
    def design(self) -> RobotDesign:
        """The simulated robot's design."""
        return self._design

    @property
    def path_dependent(self) -> bool:
        """Whether the pose depends on the path (tendon friction)."""
        return self._design.path_dependent

    @property
    def time_s(self) -> float:
        """Simulated time, s."""
        return float(self.data.time)

    def command(self, L_mm: ArrayLike) -> None:
        """Set the tendon commands, mm or the data's units (held until the next command)."""
        self.L_mm = check_lengths(L_mm, self._design.max_stroke_mm, self.n_tendons, self.drive)
        self.data.ctrl[: self.n_tendons] = self.drive.lengths_mm(self.L_mm) * 1e-3

    def advance(self, seconds: float) -> None:
        """Step the dynamics ``seconds`` of simulated time (at least one step)."""
        m, d = self.model, self.data
        n = max(1, round(seconds / m.opt.timestep))
        if self.friction is not None:
            self.friction.step(m, d, n)
        else:
            mujoco.mj_step(m, d, nstep=n)
        self.steps += n
        check_health(d, 0, self.steps)

    def is_still(self) -> bool:
        """No joint turns faster than ``still_deg_per_s``."""
        return bool(np.abs(self.data.qvel).max() < self.still_rad_per_s)

    def wait_still(self, timeout_s: float = 2.0) -> bool:
        """Step until every joint is still or ``timeout_s`` of simulated time passed."""
        end = self.time_s + float(timeout_s)
        while True:
            self.advance(CHECK_INTERVAL_S)
            if self.is_still():
                return True
            if self.time_s >= end:
                return False

    def pose(self) -> Pose:
        """The exact pose now (no noise): what a perfect tracker would see."""
        m, d = self.model, self.data
        mujoco.mj_forward(m, d)
        q = self.sim.jmap.bends(d.qpos.copy())
        n_t = self.n_tendons
        cables = self.drive.lengths_mm(self.L_mm)
        return self.sim.reader.pose(
            d, q, -d.actuator_force[:n_t], cables, self.is_still(), self.steps
        )

    def tensions_N(self) -> FloatArray:
        """Tendon tensions at the actuators now, N (>= 0)."""
        n_t = self.n_tendons
        return np.maximum(-np.asarray(self.data.actuator_force[:n_t], dtype=float), 0.0)

    def measure(self) -> Measurement:
        """The pose now, with the tracker's and the encoders' noise."""
        pose = self.pose()
        da = self.rng.standard_normal(2) * self.angle_noise_deg
        dL = self.rng.standard_normal(self.n_tendons) * self.length_noise_mm
        return Measurement(
            alpha=pose.alpha + float(da[0]),
            beta=pose.beta + float(da[1]),
            tip_mm=pose.tip_mm.copy(),
            L_mm=self.L_mm + dL,
            load=self.tensions_N(),
            timestamp_s=self.time_s,
            ok=bool(pose.converged and not pose.buckled),
            twist_deg=pose.twist_deg,
        )

    def home(self) -> None:
        """Command L = 0 and wait until still."""
        self.command(np.zeros(self.n_tendons))
        self.wait_still()

    def stop(self) -> None:
        """Hold the present command (a simulation has nothing to switch off)."""


def check_robot(robot: Robot, pull_mm: float = 3.0) -> None:
    """Check that ``robot`` keeps the :class:`Robot` contract (as Gymnasium's ``check_env``).

    Homes it, pulls tendon 1 by ``pull_mm`` (letting the tendon opposite it out by
    as much: the others by the constant-curvature share), waits, measures, stops and
    homes again. The tip must bend toward tendon 1. Any implementation, simulated
    or physical, must pass it; the commands go through the design's drive
    (spool scale, offset, slack), so they are in the robot's own units.

    Raises
    ------
    CommandError
        The first broken promise, in one line.
    """

    def require(ok: bool, what: str) -> None:
        if not ok:
            raise CommandError(f"{type(robot).__name__} breaks the Robot contract: {what}")

    require(isinstance(robot, Robot), "it lacks a method or property of Robot")
    require(isinstance(robot.design, RobotDesign), "design is not a RobotDesign")
    design = robot.design
    n_t = design.n_tendons
    drive = design.drive
    robot.home()
    rest = robot.measure()
    if design.default_routing:
        cables = np.array([-pull_mm, pull_mm / 2, pull_mm / 2])
    else:
        # a bend toward tendon 1: each tendon shortens by pull·cos(angle to tendon 1)
        c1, s1 = design.tendon_layout[0].direction
        cables = np.array(
            [-pull_mm * (c1 * t.direction[0] + s1 * t.direction[1]) for t in design.tendon_layout]
        )
    L = drive.commands(cables)
    robot.command(L)
    require(robot.wait_still() in (True, False), "wait_still must return True or False")
    m = robot.measure()
    require(isinstance(m, Measurement), "measure must return a Measurement")
    require(
        m.L_mm.shape == (n_t,) and m.load.shape == (n_t,),
        f"L_mm and load must have shape ({n_t},)",
    )
    tol = (0.1 + 0.01 * pull_mm) / np.abs(drive.scale)
    require(bool(np.all(np.abs(m.L_mm - L) < tol)), "L_mm is not the command")
    require(m.tip_mm is None or m.tip_mm.shape == (3,), "tip_mm must be None or shape (3,)")
    require(math.isfinite(m.timestamp_s) and m.timestamp_s >= rest.timestamp_s, "timestamp")
    # pulling tendon 1 bends the tip toward its angle φ: (α, β) along (cos φ, −sin φ);
    # the default's tendon 1 sits at −x, so alpha decreases
    c1, s1 = design.tendon_layout[0].direction
    moved = (m.alpha - rest.alpha) * c1 - (m.beta - rest.beta) * s1
    if design.tracker_matrix is None:
        require(moved > 0, f"pulling tendon 1 did not bend the tip toward it ({moved:.3g}°)")
    robot.stop()
    robot.home()
    back = robot.measure()
    require(bool(np.all(np.abs(back.L_mm) < tol)), "home did not return to L = 0")
