"""OptiTrack Motive as the robot's tracker: its NatNet stream, in the project's angles.

**Convention.** Motive's frame is right-handed, in metres, and by default **y-up**
(its Streaming pane can switch to z-up: ``up_axis = "z"`` in the hardware file).
A rigid body's own axes are those of Motive's frame at the moment the body was
created (its pivot is the markers' centroid). So create both rigid bodies, the
tip's and the base's, while the robot stands straight with its x axis (pointing
away from tendon 1) along Motive's +x: with y-up, each body's y axis then runs
along the backbone. Each body's axes are mapped onto the robot's (backbone along
z) by the fixed rotation :data:`BODY_TO_ROBOT` (y-up: robot x = body x, robot
y = −body z, robot z = body y; z-up: identity), and from there on the rules of
:mod:`continuumlab.hardware.tracker` apply: the tip's rotation relative to the
base is split into swing (α, β) and twist, and the tip position is taken in the
base frame, mm. Without a base body (``base_id`` unset) Motive's frame, so
mapped, is the robot's base frame, and the tip position is the pivot's position
in it.

A frame whose tip body has Motive's tracking-valid flag off (markers hidden) or
is missing gives no pose; the last good pose then ages, and the stale-data rule
stops motion with the reason in its message.

Motive streams to the multicast group 239.255.42.99:1511 by default
(``listen = "239.255.42.99:1511"``: the tracker joins the group on ``interface``);
with unicast, ``listen`` is this machine's address and port.
"""

from __future__ import annotations

import ipaddress
import socket
import struct

import numpy as np
from numpy.typing import NDArray

from continuumlab.errors import HardwareError
from continuumlab.hardware.config import TrackerConfig
from continuumlab.hardware.natnet import NatNetFrame, RigidBody, parse_version, unpack_frame
from continuumlab.hardware.tracker import TrackerSample, UdpTracker, relative_pose

__all__ = ["BODY_TO_ROBOT", "NatNetTracker", "frame_pose"]

FloatArray = NDArray[np.float64]

#: The robot's axes (columns) in a rigid body's axes, for each up axis of Motive's frame.
BODY_TO_ROBOT: dict[str, FloatArray] = {
    "y": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]]),  # Rx(-90 deg)
    "z": np.eye(3),
}


def _robot_axes(body: RigidBody, up_axis: str) -> FloatArray:
    """The rotation (3, 3) of the robot-aligned frame of a body in Motive's frame."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(body.quaternion_xyzw).as_matrix() @ BODY_TO_ROBOT[up_axis]


def frame_pose(
    frame: NatNetFrame, tip_id: int, base_id: int | None = None, up_axis: str = "y"
) -> tuple[tuple[float, float, float, FloatArray] | None, str | None]:
    """α, β, twist (deg) and tip position (mm, base frame) from one frame.

    Returns
    -------
    pose : tuple or None
        ``(alpha, beta, twist_deg, tip_mm)``, or None when the tip (or base) was
        not tracked in this frame.
    miss : str or None
        Why there is no pose.
    """
    from scipy.spatial.transform import Rotation

    bodies = {"tip": (tip_id, frame.body(tip_id))}
    if base_id is not None:
        bodies["base"] = (base_id, frame.body(base_id))
    for role, (bid, rb) in bodies.items():
        if rb is None:
            seen = ", ".join(str(b.id) for b in frame.rigid_bodies) or "none"
            return None, f"no rigid body {bid} (the {role}) in the stream; ids seen: {seen}"
        if not rb.tracking_valid:
            return None, f"rigid body {bid} (the {role}) not tracked: its markers are hidden"
    tip = bodies["tip"][1]
    assert tip is not None
    q_tip = Rotation.from_matrix(_robot_axes(tip, up_axis)).as_quat()
    base_q: FloatArray | None = None
    base_mm: FloatArray | None = None
    if base_id is not None:
        base = bodies["base"][1]
        assert base is not None
        base_q = Rotation.from_matrix(_robot_axes(base, up_axis)).as_quat()
        base_mm = 1e3 * base.position_m
    else:  # Motive's frame, mapped onto the robot's axes, is the base frame
        base_q = Rotation.from_matrix(BODY_TO_ROBOT[up_axis]).as_quat()
    return relative_pose(base_q, base_mm, q_tip, 1e3 * tip.position_m), None


class NatNetTracker(UdpTracker):
    """Motive's NatNet frames of data on ``host:port`` (multicast or unicast).

    Parameters
    ----------
    host, port : str, int
        Multicast group (joined on ``interface``) or local address to listen on.
    max_age_s : float
        A pose older than this is stale.
    tip_id, base_id : int, int or None
        Streaming ids of the tip's and the base's rigid bodies.
    version : str
        Motive's bitstream version ("3.0", "3.1" or "4.1").
    up_axis : str
        "y" (Motive's default) or "z".
    interface : str
        Local address that joins a multicast group.
    """

    scheme = "natnet"

    def __init__(
        self,
        host: str,
        port: int,
        max_age_s: float = 0.2,
        *,
        tip_id: int = 1,
        base_id: int | None = None,
        version: str = "4.1",
        up_axis: str = "y",
        interface: str = "0.0.0.0",
    ) -> None:
        if up_axis not in BODY_TO_ROBOT:
            raise HardwareError(f"NatNet up axis must be 'y' or 'z', got {up_axis!r}")
        self.version = parse_version(version)
        self.tip_id, self.base_id, self.up_axis = int(tip_id), base_id, up_axis
        self.interface = interface
        super().__init__(host, port, max_age_s)

    @classmethod
    def from_config(cls, t: TrackerConfig) -> NatNetTracker:
        """The tracker of a hardware file's ``[tracker]`` (kind "natnet")."""
        return cls(t.host, t.port, t.max_age_s, tip_id=t.tip_id, base_id=t.base_id,
                   version=t.version, up_axis=t.up_axis, interface=t.interface)  # fmt: skip

    def _open_socket(self, host: str, port: int) -> socket.socket:
        try:
            multicast = ipaddress.ip_address(host).is_multicast
        except ValueError:
            multicast = False
        if not multicast:
            return super()._open_socket(host, port)
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM, socket.IPPROTO_UDP)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            sock.bind(("", port))
            group = socket.inet_aton(host) + socket.inet_aton(self.interface)
            sock.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP, group)
        except OSError as exc:
            sock.close()
            raise HardwareError(
                f"tracker: cannot join the multicast group {host}:{port} on interface "
                f"{self.interface} ({exc.strerror or exc}); set [tracker] interface to this "
                "machine's address on Motive's network"
            ) from None
        return sock

    def parse(self, datagram: bytes, received_s: float) -> list[TrackerSample]:
        try:
            frame = unpack_frame(datagram, self.version)
        except (HardwareError, struct.error) as exc:
            self.last_miss = str(exc)
            return []
        if frame is None:
            return []  # a model definition or another message: not a frame
        pose, miss = frame_pose(frame, self.tip_id, self.base_id, self.up_axis)
        self.last_miss = miss
        if pose is None:
            return []
        alpha, beta, twist, tip_mm = pose
        if not np.isfinite([alpha, beta, twist, *tip_mm]).all():
            self.last_miss = "the tip's pose is not finite"
            return []
        return [TrackerSample(alpha, beta, twist, tip_mm, frame.timestamp_s, received_s)]
