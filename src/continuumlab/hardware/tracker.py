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
frame with the time it arrived; :meth:`UdpJsonTracker.latest` refuses a frame
older than ``max_age_s`` (stale data stops motion).
"""

from __future__ import annotations

import json
import math
import socket
import threading
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from continuumlab.errors import HardwareError
from continuumlab.robot.poses import swing_twist

__all__ = ["TrackerSample", "UdpJsonTracker", "pose_message", "relative_pose"]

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


class UdpJsonTracker:
    """Receives the UDP JSON-lines stream on ``host:port`` (see the module's docstring).

    Parameters
    ----------
    host, port : str, int
        Address to listen on (127.0.0.1 for a tracker on this machine).
    max_age_s : float
        A frame older than this is stale: :meth:`latest` refuses it.
    """

    def __init__(self, host: str, port: int, max_age_s: float = 0.2) -> None:
        self.address = (host, port)
        self.max_age_s = float(max_age_s)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind(self.address)
        except OSError as exc:
            self.sock.close()
            raise HardwareError(
                f"tracker: cannot listen on {host}:{port} ({exc.strerror or exc})"
            ) from None
        self.sock.settimeout(0.05)
        self._latest: TrackerSample | None = None
        self.frames = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._receive, name="tracker", daemon=True)
        self._thread.start()

    def _receive(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                return
            now = time.monotonic()
            for line in data.splitlines():
                sample = parse_message(line, now)
                if sample is not None:
                    self._latest = sample
                    self.frames += 1

    def latest(self) -> TrackerSample:
        """The newest frame; HardwareError when there is none younger than ``max_age_s``."""
        sample = self._latest
        host, port = self.address
        if sample is None:
            raise HardwareError(
                f"tracker on {host}:{port}: no tip pose received; is the tracker streaming "
                "to this port and the tip marker in view?"
            )
        age = time.monotonic() - sample.received_s
        if age > self.max_age_s:
            raise HardwareError(
                f"tracker on {host}:{port}: the last tip pose is {age:.2f} s old (max_age_s = "
                f"{self.max_age_s:g}); motion stopped: is the marker hidden or the tracker off?"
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
