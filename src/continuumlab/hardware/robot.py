"""The physical robot: servos and a tracker behind the safety envelope.

:class:`HardwareRobot` meets the :class:`~continuumlab.robot.interface.Robot`
contract. Opening it pings every servo, sets the operating mode and waits for
the first tracker frame; ``command`` checks the stroke limit, then sends the
move as a ramp within the speed limit, reading the servos' current and the
tracker's age before every goal it sends (either stops the motion);
``wait_still`` watches the servos' velocity and the tracked tip; closing it
(also after Ctrl-C, SIGTERM or any error) holds, returns home along a ramp and
turns the torque off.

Motion on a port that is not a pseudo-terminal (a real U2D2 or USB adapter)
needs ``confirm_hardware=True`` (``--confirm-hardware`` on the command line).
"""

from __future__ import annotations

import time
from collections import deque

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.errors import HardwareError
from continuumlab.hardware.config import HardwareConfig
from continuumlab.hardware.dynamixel import DynamixelBus, SensorReading
from continuumlab.hardware.envelope import RAMP_HZ, SafetyEnvelope
from continuumlab.hardware.tracker import TrackerSample, UdpTracker, open_tracker
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.interface import Measurement

__all__ = ["HardwareRobot", "is_emulated_port"]

#: Tracker frames per stillness window (read at RAMP_HZ: 0.1 s).
STILL_WINDOW = 5
#: A spool slower than this counts as stopped, rev/min.
STOPPED_RPM = 0.5


def is_emulated_port(port: str) -> bool:
    """A pseudo-terminal (the emulator's bus), not a serial adapter to real servos."""
    return port.startswith("/dev/pts/")


class HardwareRobot:
    """Servos and tracker of a hardware file as one :class:`Robot`.

    Parameters
    ----------
    config : HardwareConfig
    confirm_hardware : bool
        Required for motion on a real serial port.
    tracker_timeout_s : float
        How long to wait for the first tracker frame when opening.
    """

    def __init__(
        self,
        config: HardwareConfig,
        *,
        confirm_hardware: bool = False,
        tracker_timeout_s: float = 2.0,
    ) -> None:
        self.config = config
        self.tendons = len(config.servos)
        self.envelope = SafetyEnvelope(config.limits, self.tendons)
        if not is_emulated_port(config.bus.port) and not confirm_hardware:
            raise HardwareError(
                f"{config.path}: {config.bus.port} is a real serial port; motion on real "
                "servos needs --confirm-hardware (check docs/real-robot.md's wiring list first)"
            )
        self.bus = DynamixelBus(config.bus, config.servos)
        self.tracker: UdpTracker | None = None
        self.torque_on = False
        self.last_L = np.zeros(self.tendons)
        self.tracker_timeout_s = float(tracker_timeout_s)

    # ------------------------------------------------------------------ life
    def open(self) -> HardwareRobot:
        """Open the bus and the tracker, ping, set up the servos and turn the torque on."""
        t = self.config.tracker
        try:
            self.bus.open()
            self.bus.ping()
            self.bus.setup()
            self.tracker = open_tracker(t)
            self.tracker.wait(self.tracker_timeout_s)
            self.last_L = self.lengths_mm(self.bus.read_sensors())
            self._check_start(self.last_L)
            self.bus.torque(True)
            self.torque_on = True
            # hold where the spools are now: the first move ramps from there
            self.bus.write_goals(self.bus.read_sensors().position_ticks)
        except BaseException:
            self._release(quiet=True)  # the error that stopped the opening is the one to see
            raise
        return self

    def _check_start(self, L: NDArray[np.float64]) -> None:
        """A spool far beyond the stroke at start means a wrong zero offset or sign."""
        stroke = self.config.limits.stroke_mm
        for k, v in enumerate(L):
            if abs(v) > stroke:
                raise HardwareError(
                    f"{self.config.path}: tendon {k + 1} reads L = {v:.1f} mm at start, beyond "
                    f"the stroke limit ±{stroke:g} mm: check [[servo]] {k + 1}'s "
                    "zero_offset_ticks and sign (nothing moved)"
                )

    def __enter__(self) -> HardwareRobot:
        return self.open()

    def __exit__(self, exc_type: object, *exc: object) -> None:
        # leaving on an error: that error is the one to see, not a failed torque-off after it
        self.close(quiet=exc_type is not None)

    def close(self, quiet: bool = False) -> None:
        """Hold, return home along a ramp, turn the torque off, close bus and tracker.

        ``quiet``: a servo that fails while homing or turning off raises nothing (the
        caller is already leaving on another error); every torque is still turned off
        that can be.
        """
        try:
            if self.torque_on:
                self.stop()
                self._move(np.zeros(self.tendons), watch_tracker=False)
                self._wait_spools(self.config.limits.settle_timeout_s)
        except HardwareError:
            pass  # homing failed (a servo gone): still turn every torque off we can
        finally:
            self._release(quiet)

    def _release(self, quiet: bool = False) -> None:
        try:
            if self.bus.is_open:
                try:
                    self.bus.torque(False)
                except HardwareError:
                    if not quiet:
                        raise
                finally:
                    self.torque_on = False
        finally:
            self.bus.close()
            if self.tracker is not None:
                self.tracker.close()
                self.tracker = None

    # ------------------------------------------------------------------ Robot
    @property
    def design(self) -> RobotDesign:
        """The robot's design, as the hardware file states it."""
        return self.config.design

    @property
    def stroke_mm(self) -> float:
        """Largest |L| the envelope lets through, mm."""
        return self.config.limits.stroke_mm

    @property
    def path_dependent(self) -> bool:
        """A physical robot's pose always depends on its history (friction, hysteresis)."""
        return True

    def lengths_mm(self, reading: SensorReading) -> NDArray[np.float64]:
        """Tendon length changes (mm) at the servos' present positions."""
        return np.array(
            [
                s.length_mm(int(t))
                for s, t in zip(self.config.servos, reading.position_ticks, strict=True)
            ]
        )

    def _ticks(self, L_mm: NDArray[np.float64]) -> NDArray[np.int64]:
        return np.array([s.ticks(float(v)) for s, v in zip(self.config.servos, L_mm, strict=True)])

    def _tracked(self) -> TrackerSample:
        if self.tracker is None:
            raise HardwareError("the robot is not open (use it in a 'with' block)")
        return self.tracker.latest()

    def _guard(self, watch_tracker: bool = True) -> SensorReading:
        """One sensor read and the checks that stop motion: current, tracker age."""
        reading = self.bus.read_sensors()
        try:
            self.envelope.check_current(reading.current_mA)
            if watch_tracker:
                self._tracked()
        except HardwareError:
            self.stop()
            raise
        return reading

    def _move(self, L: NDArray[np.float64], *, watch_tracker: bool = True) -> None:
        period = 1.0 / RAMP_HZ
        next_t = time.monotonic()
        for goal in self.envelope.ramp(self.last_L, L):
            self._guard(watch_tracker)
            self.bus.write_goals(self._ticks(goal))
            self.last_L = goal
            next_t += period
            time.sleep(max(0.0, next_t - time.monotonic()))

    def command(self, L_mm: ArrayLike) -> None:
        """Move to L (mm) through the envelope (refused whole beyond the stroke limit)."""
        L = self.envelope.check_command(L_mm)
        if not self.torque_on:
            raise HardwareError("the robot is not open (use it in a 'with' block)")
        self._move(L)

    def _wait_spools(self, timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            r = self.bus.read_sensors()
            if np.abs(r.velocity_rpm).max() < STOPPED_RPM:
                return True
            time.sleep(1.0 / RAMP_HZ)
        return False

    def wait_still(self, timeout_s: float | None = None) -> bool:
        """Wait until the spools stopped and the tracked tip moved less than ``still_deg``
        between two windows of STILL_WINDOW frames; False at the timeout."""
        timeout = self.config.limits.settle_timeout_s if timeout_s is None else timeout_s
        end = time.monotonic() + timeout
        frames: deque[tuple[float, float]] = deque(maxlen=2 * STILL_WINDOW)
        last_t = None
        while time.monotonic() < end:
            reading = self._guard()
            sample = self._tracked()
            if sample.t != last_t:
                frames.append((sample.alpha, sample.beta))
                last_t = sample.t
            if len(frames) == frames.maxlen and np.abs(reading.velocity_rpm).max() < STOPPED_RPM:
                a = np.array(frames)
                shift = np.abs(a[:STILL_WINDOW].mean(0) - a[STILL_WINDOW:].mean(0)).max()
                if shift < self.config.limits.still_deg:
                    return True
            time.sleep(1.0 / RAMP_HZ)
        return False

    def measure(self) -> Measurement:
        """The latest tracked pose and the servos' lengths and currents now."""
        reading = self._guard()
        sample = self._tracked()
        return Measurement(
            alpha=sample.alpha,
            beta=sample.beta,
            tip_mm=sample.tip_mm.copy(),
            L_mm=self.lengths_mm(reading),
            load=reading.current_mA,
            timestamp_s=sample.t,
            ok=True,
            twist_deg=sample.twist_deg,
        )

    def home(self) -> None:
        """Back to L = 0 along a ramp, then wait until still."""
        self.command(np.zeros(self.tendons))
        self.wait_still()

    def stop(self) -> None:
        """Hold: every goal set to the present position."""
        if not self.torque_on:
            return
        reading = self.bus.read_sensors()
        self.bus.write_goals(reading.position_ticks)
        self.last_L = self.lengths_mm(reading)
