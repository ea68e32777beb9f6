"""Tip trackers and their pose convention, converted to the project's swing angles.

The plain UDP JSON-lines stream (for custom rigs, and what the emulator sends):
one datagram per frame, one JSON object per line::

    {"t": 12.345, "frame": 17,
     "base": {"position_mm": [x, y, z], "quaternion_xyzw": [qx, qy, qz, qw]},
     "tip":  {"position_mm": [x, y, z], "quaternion_xyzw": [qx, qy, qz, qw]}}

**Convention.** Each rigid body's pose is given in the tracker's frame: position in
mm, orientation as a unit quaternion, scalar last (x, y, z, w: Hamilton, as
OptiTrack NatNet and ``scipy.spatial.transform.Rotation`` write it), rotating the
body's frame into the tracker's. ``base`` is optional (identity: the tracker's
frame is the robot's base frame); ``"tip": null`` means the tip is not seen. The
tip body's frame must be registered so that its z axis runs along the backbone
out of the tip and, when straight, its x axis is the base's (pointing away from
tendon 1, which sits at −x). The tip
rotation relative to the base, R = R_baseᵀ · R_tip, is split into swing and twist
(:func:`~continuumlab.robot.poses.swing_twist`): α, β are the y and x components
of the swing (α > 0 toward the base's +x, β > 0 toward −y); the tip position is
R_baseᵀ · (p_tip − p_base).

:class:`UdpJsonTracker` listens on a UDP port in a thread and keeps the latest
frame with the time it arrived; :meth:`UdpTracker.latest` refuses a frame
older than ``max_age_s`` (stale data stops motion). OptiTrack's NatNet stream is
:class:`~continuumlab.hardware.optitrack.NatNetTracker`, on the same base;
:func:`open_tracker` opens whichever the hardware file names.
"""

from __future__ import annotations

import json
import math
import socket
import threading
import time
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from continuumlab.errors import HardwareError
from continuumlab.hardware.config import TrackerConfig
from continuumlab.robot.poses import swing_twist

__all__ = [
    "TrackerSample",
    "UdpJsonTracker",
    "UdpTracker",
    "open_tracker",
    "pose_message",
    "relative_pose",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class TrackerSample:
    """One tracked frame in the project's terms.

    Attributes
    ----------
    alpha, beta : float
        Swing angles of the tip relative to the base, deg.
    twist_deg : float
        Twist of the tip about its own axis, deg.
    tip_mm : ndarray of shape (3,)
        Tip position in the base frame, mm.
    t : float
        The tracker's own timestamp of the frame, s.
    received_s : float
        When it arrived (``time.monotonic()``), s.
    """

    alpha: float
    beta: float
    twist_deg: float
    tip_mm: FloatArray
    t: float
    received_s: float


def relative_pose(
    base_quat_xyzw: ArrayLike | None,
    base_mm: ArrayLike | None,
    tip_quat_xyzw: ArrayLike,
    tip_mm: ArrayLike,
) -> tuple[float, float, float, FloatArray]:
    """Swing angles (deg), twist (deg) and tip position (mm) of the tip in the base frame.

    Examples
    --------
    >>> q = Rotation.from_euler("y", 30, degrees=True).as_quat()   # bend toward +x
    >>> a, b, tw, p = relative_pose(None, None, q, [0, 0, 100])
    >>> round(a, 6), round(b, 6), round(tw, 6)
    (30.0, 0.0, 0.0)
    """
    R_tip = Rotation.from_quat(np.asarray(tip_quat_xyzw, dtype=float)).as_matrix()
    p_tip = np.asarray(tip_mm, dtype=float)
    if base_quat_xyzw is None:
        R_base, p_base = np.eye(3), np.zeros(3)
    else:
        R_base = Rotation.from_quat(np.asarray(base_quat_xyzw, dtype=float)).as_matrix()
        p_base = np.zeros(3) if base_mm is None else np.asarray(base_mm, dtype=float)
    alpha, beta, _, twist = swing_twist(R_base.T @ R_tip)
    return alpha, beta, twist, R_base.T @ (p_tip - p_base)


def pose_message(
    t: float,
    frame: int,
    tip_rotation: ArrayLike | None,
    tip_mm: ArrayLike | None,
    base_rotation: ArrayLike | None = None,
    base_mm: ArrayLike | None = None,
) -> bytes:
    """One JSON line of the stream (rotations as 3×3 matrices in, quaternions out)."""

    def body(R: ArrayLike, p: ArrayLike) -> dict[str, list[float]]:
        q = Rotation.from_matrix(np.asarray(R, dtype=float)).as_quat()
        return {"position_mm": [float(v) for v in np.asarray(p)], "quaternion_xyzw": q.tolist()}

    msg: dict[str, object] = {"t": float(t), "frame": int(frame)}
    if base_rotation is not None:
        msg["base"] = body(base_rotation, np.zeros(3) if base_mm is None else base_mm)
    msg["tip"] = None if tip_rotation is None or tip_mm is None else body(tip_rotation, tip_mm)
    return (json.dumps(msg) + "\n").encode()


def parse_message(line: bytes, received_s: float) -> TrackerSample | None:
    """A frame of the stream, or None when the tip was not seen (or the line is bad)."""
    try:
        msg = json.loads(line)
        tip = msg["tip"]
        if tip is None:
            return None
        base = msg.get("base")
        a, b, tw, p = relative_pose(
            None if base is None else base["quaternion_xyzw"],
            None if base is None else base["position_mm"],
            tip["quaternion_xyzw"],
            tip["position_mm"],
        )
        t = float(msg.get("t", received_s))
    except (ValueError, KeyError, TypeError, IndexError):
        return None
    if not all(math.isfinite(v) for v in (a, b, tw, t)):
        return None
    return TrackerSample(a, b, tw, p, t, received_s)


class UdpTracker(ABC):
    """A tracker's UDP stream on ``host:port``, received in a thread; the latest tip pose
    is kept with the time it arrived. Subclasses say how a datagram is read
    (:meth:`parse`).

    Parameters
    ----------
    host, port : str, int
        Address to listen on (127.0.0.1 for a tracker on this machine).
    max_age_s : float
        A frame older than this is stale: :meth:`latest` refuses it.
    """

    #: How the stream is named in messages.
    scheme = "udp"

    def __init__(self, host: str, port: int, max_age_s: float = 0.2) -> None:
        self.address = (host, port)
        self.max_age_s = float(max_age_s)
        self.sock = self._open_socket(host, port)
        self.sock.settimeout(0.05)
        self._latest: TrackerSample | None = None
        self.frames = 0
        #: Why the last datagram that arrived gave no tip pose (None: it gave one).
        self.last_miss: str | None = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._receive, name="tracker", daemon=True)
        self._thread.start()

    def _open_socket(self, host: str, port: int) -> socket.socket:
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            sock.bind((host, port))
        except OSError as exc:
            sock.close()
            raise HardwareError(
                f"tracker: cannot listen on {host}:{port} ({exc.strerror or exc})"
            ) from None
        return sock

    @property
    def url(self) -> str:
        """The stream, as messages name it."""
        host, port = self.address
        return f"{self.scheme}://{host}:{port}"

    @abstractmethod
    def parse(self, datagram: bytes, received_s: float) -> list[TrackerSample]:
        """The tip poses in one datagram (none when the tip was not seen): each protocol's."""

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            for sample in self.parse(data, time.monotonic()):
                self._latest = sample
                self.frames += 1

    def latest(self) -> TrackerSample:
        """The newest frame; HardwareError when there is none younger than ``max_age_s``."""
        sample = self._latest
        miss = f" ({self.last_miss})" if self.last_miss else ""
        if sample is None:
            raise HardwareError(
                f"tracker {self.url}: no tip pose received{miss}; is the tracker streaming "
                "to this address and the tip marker in view?"
            )
        age = time.monotonic() - sample.received_s
        if age > self.max_age_s:
            raise HardwareError(
                f"tracker {self.url}: the last tip pose is {age:.2f} s old (max_age_s = "
                f"{self.max_age_s:g}){miss}; motion stopped: is the marker hidden or the "
                "tracker off?"
            )
        return sample

    def wait(self, timeout_s: float = 2.0) -> TrackerSample:
        """The first fresh frame within ``timeout_s`` (else HardwareError, as :meth:`latest`)."""
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            try:
                return self.latest()
            except HardwareError:
                time.sleep(0.01)
        return self.latest()

    def close(self) -> None:
        """Stop listening."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self.sock.close()


class UdpJsonTracker(UdpTracker):
    """Receives the UDP JSON-lines stream on ``host:port`` (see the module's docstring)."""

    def parse(self, datagram: bytes, received_s: float) -> list[TrackerSample]:
        samples = []
        for line in datagram.splitlines():
            sample = parse_message(line, received_s)
            if sample is None:
                self.last_miss = "the last line had no tip pose"
            else:
                self.last_miss = None
                samples.append(sample)
        return samples


def open_tracker(config: TrackerConfig) -> UdpTracker:
    """The tracker a hardware file's ``[tracker]`` names, listening."""
    if config.kind == "natnet":
        from continuumlab.hardware.optitrack import NatNetTracker

        return NatNetTracker.from_config(config)
    return UdpJsonTracker(config.host, config.port, config.max_age_s)
