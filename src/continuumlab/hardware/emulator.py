"""An emulated robot that speaks the real bytes: a Dynamixel bus on a pseudo-terminal
and a UDP tracker (NatNet or JSON lines), both backed by the simulator with real dynamics.

:class:`Emulator` opens a pseudo-terminal (``os.openpty``); its slave side is the
"serial port" the driver opens with ROBOTIS' ``dynamixel-sdk``, unchanged. Behind
it, one emulated X-series servo per tendon (:mod:`.emulated_bus`) answers
Protocol 2.0 packets. A physics thread moves each spool toward its goal position
(at most ``servo_speed_rpm``, only with the torque on), turns the spool angles
into tendon lengths with the hardware file's radius, sign and zero offset, and
steps :class:`~continuumlab.robot.interface.SimulatedRobot` (real dynamics,
friction) in step with the wall clock; it writes back present position, velocity
and current (the tendon tension through a torque constant). A tracker thread
sends the tip pose ``tracker_hz`` times a second, with Gaussian noise on the swing
angles and the base registered at a fixed, non-trivial pose in the tracker's
frame (so the client must undo it): as OptiTrack Motive's NatNet frames of data
(``tracker_kind="natnet"``: :mod:`.natnet`'s bytes, Motive's y-up frame, base and
tip rigid bodies with their markers) or as the UDP JSON-lines stream of
:mod:`.tracker`.

:meth:`Emulator.config` is the hardware file that points at it. Everything the bus
receives is logged as JSON lines (:mod:`.emulated_bus`); ``tracker_paused`` and the
bus's ``mute``/``corrupt`` sets inject the faults tests need.
"""

from __future__ import annotations

import math
import os
import select
import socket
import threading
import time
import tty
from pathlib import Path
from typing import IO

import numpy as np
from scipy.spatial.transform import Rotation

from continuumlab.hardware.config import (
    BusConfig,
    HardwareConfig,
    Limits,
    ServoConfig,
    TrackerConfig,
)
from continuumlab.hardware.control_table import TICKS_PER_REV, VELOCITY_UNIT_RPM
from continuumlab.hardware.emulated_bus import EmulatedBus, EmulatedServo
from continuumlab.hardware.natnet import (
    LabeledMarker,
    MarkerSet,
    NatNetFrame,
    RigidBody,
    pack_frame,
    parse_version,
)
from continuumlab.hardware.optitrack import BODY_TO_ROBOT
from continuumlab.hardware.tracker import pose_message
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.interface import SimulatedRobot

__all__ = ["SERVOS", "Emulator", "emulated_servos", "emulated_tracker", "free_udp_port"]


def emulated_servos(tendons: int) -> tuple[ServoConfig, ...]:
    """The emulated servos, one per tendon: ids 1..n, spools of 10 mm, and signs and
    zero offsets that are not trivial (alternating, 1000 ticks apart), so that a
    driver must apply them."""
    return tuple(
        ServoConfig(
            id=k + 1,
            spool_radius_mm=10.0,
            sign=1 if k % 2 == 0 else -1,
            zero_offset_ticks=2048 + 1000 * k,
        )
        for k in range(tendons)
    )


#: The emulated servos of a three-tendon robot.
SERVOS = emulated_servos(3)

#: Longest simulated time stepped at once, s (the physics catches up in pieces, so the
#: bus thread always gets its turn).
MAX_CHUNK_S = 0.005
#: Torque constant of an XM430 at 12 V, N·m/A, and its no-load current, mA.
TORQUE_CONSTANT_NM_PER_A = 1.78
IDLE_CURRENT_MA = 40.0
CURRENT_UNIT_MA = 2.69
#: Where the emulated tracker sees the robot's base: rotated and shifted, as a rig is.
BASE_ROTATION = Rotation.from_euler("xyz", [180.0, 0.0, 30.0], degrees=True).as_matrix()
BASE_MM = np.array([250.0, -120.0, 900.0])
#: The emulated OptiTrack: Motive's y-up frame, the robot standing on its floor and
#: turned 30 deg about its up axis; the base's rigid body 1, the tip's 2.
NATNET_BASE_ROTATION = Rotation.from_euler("y", 30.0, degrees=True).as_matrix() @ BODY_TO_ROBOT["y"]
NATNET_BASE_MM = np.array([250.0, 120.0, -900.0])
NATNET_BASE_ID, NATNET_TIP_ID = 1, 2
NATNET_VERSION = "4.1"
#: Where a body's three markers sit in its own frame, mm.
MARKER_OFFSETS_MM = np.array([[20.0, 0.0, 0.0], [-10.0, 0.0, 17.3], [-10.0, 0.0, -17.3]])
TRACKER_KINDS = ("udp-json", "natnet")


def emulated_tracker(kind: str, port: int, max_age_s: float = 1.0) -> TrackerConfig:
    """The ``[tracker]`` of an emulator streaming ``kind`` to 127.0.0.1:``port``."""
    if kind == "natnet":
        return TrackerConfig(kind="natnet", host="127.0.0.1", port=port, max_age_s=max_age_s,
                             version=NATNET_VERSION, tip_id=NATNET_TIP_ID,
                             base_id=NATNET_BASE_ID)  # fmt: skip
    return TrackerConfig(host="127.0.0.1", port=port, max_age_s=max_age_s)


def free_udp_port(host: str = "127.0.0.1") -> int:
    """A UDP port on ``host`` that nothing listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


class Emulator:
    """Emulated servos and tracker for one robot design (see the module's docstring).

    Parameters
    ----------
    design : RobotDesign
    log : text file, optional
        JSON-lines log of every instruction the bus receives.
    angle_noise_deg : float
        Tracker noise on α and β, deg.
    tracker_port : int, optional
        UDP port the tracker stream goes to (default: a free one).
    tracker_hz : float
        Frames per second.
    servo_speed_rpm : float
        Top spool speed of the servos, rev/min.
    seed : int
        Seed of the tracker noise.
    limits : Limits, optional
        The limits written into :meth:`config`.
    tracker_kind : str
        "udp-json" (the plain stream) or "natnet" (OptiTrack Motive's frames of data,
        bitstream NATNET_VERSION, y-up).
    """

    def __init__(
        self,
        design: RobotDesign,
        *,
        log: IO[str] | None = None,
        angle_noise_deg: float = 0.1,
        tracker_port: int | None = None,
        tracker_hz: float = 100.0,
        servo_speed_rpm: float = 50.0,
        seed: int = 0,
        limits: Limits | None = None,
        tracker_kind: str = "udp-json",
    ) -> None:
        if tracker_kind not in TRACKER_KINDS:
            raise ValueError(f"tracker_kind must be one of {TRACKER_KINDS}, got {tracker_kind!r}")
        self.tracker_kind = tracker_kind
        self.robot = SimulatedRobot(design)
        self.design = self.robot.design
        # one servo per tendon of the simulated robot
        self.servo_configs = emulated_servos(len(self.robot.L_mm))
        self.servos = [EmulatedServo(s.id, s.zero_offset_ticks) for s in self.servo_configs]
        self.bus = EmulatedBus(self.servos, log)
        self.position = np.array([float(s.zero_offset_ticks) for s in self.servo_configs])
        self.angle_noise_deg = float(angle_noise_deg)
        self.rng = np.random.default_rng(seed)
        self.tracker_port = free_udp_port() if tracker_port is None else int(tracker_port)
        self.tracker_hz = float(tracker_hz)
        self.max_ticks_per_s = servo_speed_rpm / 60.0 * TICKS_PER_REV
        self.limits = limits or Limits(stroke_mm=min(30.0, self.design.max_stroke_mm))
        #: Set to stop the tracker stream (a tracker switched off, a cable pulled).
        self.tracker_paused = threading.Event()
        #: Set to hide the tip's markers: NatNet frames go on, the tip's tracking-valid
        #: flag off (the plain stream sends "tip": null).
        self.tip_hidden = threading.Event()
        self._t0 = time.monotonic()
        self._stop = threading.Event()
        self.sim_lock = threading.Lock()
        self._threads: list[threading.Thread] = []
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        self.port_name = os.ttyname(self.slave)
        self._udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._frame = 0

    # ------------------------------------------------------------------ life
    def start(self) -> Emulator:
        """Start the bus, physics and tracker threads."""
        for name, target in (("bus", self._serve), ("physics", self._physics),
                             ("tracker", self._track)):  # fmt: skip
            t = threading.Thread(target=target, name=f"emulator-{name}", daemon=True)
            t.start()
            self._threads.append(t)
        return self

    def close(self) -> None:
        """Stop every thread and close the pseudo-terminal and the socket."""
        self._stop.set()
        for t in self._threads:
            t.join(timeout=5.0)
        self._threads.clear()
        for fd in (self.master, self.slave):
            try:
                os.close(fd)
            except OSError:
                pass
        self._udp.close()

    def __enter__(self) -> Emulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def config(self, path: str | os.PathLike[str] = "hw.toml") -> HardwareConfig:
        """The hardware file that points at this emulator."""
        return HardwareConfig(
            path=Path(path),
            design=self.design,
            # a latency of 100 ms: the emulator shares its host's CPU with the driver
            bus=BusConfig(
                port=self.port_name,
                baud_rate=57600,
                current_unit_mA=CURRENT_UNIT_MA,
                latency_timer_ms=100.0,
            ),
            servos=self.servo_configs,
            # a second: the emulator shares its host's CPU with the driver, which may fall
            # behind; a real tracker's file keeps the default of 0.2 s
            tracker=self.tracker_config(max_age_s=1.0),
            limits=self.limits,
        )

    def tracker_config(self, max_age_s: float = 1.0) -> TrackerConfig:
        """The hardware file's ``[tracker]`` for this emulator's stream."""
        return emulated_tracker(self.tracker_kind, self.tracker_port, max_age_s)

    # ------------------------------------------------------------------ threads
    def _serve(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.master], [], [], 0.05)
            if not ready:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                return
            answer = self.bus.receive(data)
            if answer:
                os.write(self.master, answer)

    def _physics(self) -> None:
        last = time.monotonic()
        while not self._stop.is_set():
            now = time.monotonic()
            # behind the wall clock, the robot moves in slow motion rather than jumping
            dt = min(now - last, MAX_CHUNK_S)
            last = now
            if dt <= 0:
                time.sleep(0.001)
                continue
            self._move_servos(dt)
            time.sleep(0.0005)

    def _move_servos(self, dt: float) -> None:
        with self.bus.lock:
            L = np.empty(len(self.servos))
            for k, (servo, cfg) in enumerate(zip(self.servos, self.servo_configs, strict=True)):
                vmax = self.max_ticks_per_s
                profile = servo.get("profile_velocity")
                if profile > 0:
                    vmax = min(vmax, profile * VELOCITY_UNIT_RPM / 60.0 * TICKS_PER_REV)
                if servo.torque:
                    step = float(np.clip(servo.get("goal_position") - self.position[k],
                                         -vmax * dt, vmax * dt))  # fmt: skip
                else:
                    step = 0.0
                self.position[k] += step
                L[k] = cfg.length_mm(round(self.position[k]))
                servo.set("present_position", round(self.position[k]))
                rpm = step / dt / TICKS_PER_REV * 60.0
                servo.set("present_velocity", round(rpm / VELOCITY_UNIT_RPM))
                servo.set("moving", int(abs(step) > 0.5))
        stroke = self.design.max_stroke_mm
        with self.sim_lock:
            self.robot.command(np.clip(L, -stroke, stroke))
            self.robot.advance(dt)
            tension = self.robot.tensions_N()
        with self.bus.lock:
            for k, servo in enumerate(self.servos):
                r_m = self.servo_configs[k].spool_radius_mm * 1e-3
                mA = IDLE_CURRENT_MA + 1e3 * tension[k] * r_m / TORQUE_CONSTANT_NM_PER_A
                servo.set("present_current", round(mA / CURRENT_UNIT_MA) if servo.torque else 0)

    def _track(self) -> None:
        period = 1.0 / self.tracker_hz
        while not self._stop.wait(period):
            if self.tracker_paused.is_set():
                continue
            with self.sim_lock:
                pose = self.robot.pose()
            # noise on where the tip points, as a camera's marker fit gives
            da, db = self.rng.standard_normal(2) * self.angle_noise_deg
            a, b = math.radians(pose.alpha + da), math.radians(pose.beta + db)
            swing = Rotation.from_rotvec([b, a, 0.0]).as_matrix()
            R_tip = swing @ Rotation.from_euler("z", pose.twist_deg, degrees=True).as_matrix()
            self._frame += 1
            if self.tracker_kind == "natnet":
                msg = self._natnet_frame(R_tip, pose.tip_mm)
            else:
                hidden = self.tip_hidden.is_set()
                msg = pose_message(
                    time.time(),
                    self._frame,
                    None if hidden else BASE_ROTATION @ R_tip,
                    BASE_MM + BASE_ROTATION @ pose.tip_mm,
                    BASE_ROTATION,
                    BASE_MM,
                )
            try:
                self._udp.sendto(msg, ("127.0.0.1", self.tracker_port))
            except OSError:
                pass  # nobody listening yet: a tracker streams regardless

    def _natnet_frame(self, R_tip: np.ndarray, tip_mm: np.ndarray) -> bytes:
        """One NatNet frame of data: the tip's pose (robot's base frame) as Motive sees it."""
        B, p_base = NATNET_BASE_ROTATION, NATNET_BASE_MM
        M = BODY_TO_ROBOT["y"]
        # a body's axes in Motive's frame are the robot-aligned axes rotated back by M
        poses = {
            NATNET_BASE_ID: (B @ M.T, p_base),
            NATNET_TIP_ID: (B @ R_tip @ M.T, p_base + B @ tip_mm),
        }
        hidden = self.tip_hidden.is_set()
        bodies, sets, labeled = [], [], []
        for bid, (R, p_mm) in poses.items():
            seen = not (hidden and bid == NATNET_TIP_ID)
            markers_m = 1e-3 * (p_mm + MARKER_OFFSETS_MM @ R.T)
            bodies.append(RigidBody(
                id=bid,
                position_m=1e-3 * p_mm if seen else np.zeros(3),
                quaternion_xyzw=Rotation.from_matrix(R).as_quat() if seen
                else np.array([0.0, 0.0, 0.0, 1.0]),
                mean_error_m=2e-4 if seen else 0.0,
                tracking_valid=seen,
            ))  # fmt: skip
            if seen:
                sets.append(MarkerSet("base" if bid == NATNET_BASE_ID else "tip", markers_m))
                labeled += [
                    LabeledMarker((bid << 16) | (k + 1), m) for k, m in enumerate(markers_m)
                ]
        sets.append(MarkerSet("all", np.vstack([m.positions_m for m in sets])))
        t = time.monotonic() - self._t0
        frame = NatNetFrame(
            self._frame,
            tuple(bodies),
            t,
            tuple(sets),
            tuple(labeled),
            stamps=(int(t * 1e7), int(t * 1e7) + 40000, int(t * 1e7) + 60000),
        )
        return pack_frame(frame, parse_version(NATNET_VERSION))
