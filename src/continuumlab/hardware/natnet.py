"""OptiTrack NatNet frames of data: their bytes, decoded and encoded.

Motive streams one UDP datagram per camera frame (by default to the multicast
group 239.255.42.99, data port 1511). Its layout is the NatNet bitstream
(little-endian; NatNet SDK's ``PacketClient`` documents it), and it changed with
the version Motive is told to stream (Motive's Streaming pane, "Bitstream
Version"). This module reads and writes versions 3.0, 3.1 and 4.1:

- header: ``uint16`` message id (7: frame of data), ``uint16`` bytes that follow;
- ``int32`` frame number;
- marker sets: ``int32`` count [4.1: ``int32`` bytes], each a NUL-terminated name,
  ``int32`` markers and ``3 float32`` per marker (m);
- legacy unlabeled markers: ``int32`` count [4.1: bytes], ``3 float32`` each;
- **rigid bodies**: ``int32`` count [4.1: bytes], each ``int32`` id,
  ``3 float32`` position (m), ``4 float32`` quaternion (qx, qy, qz, qw),
  ``float32`` mean marker error (m), ``int16`` flags (bit 0: tracking valid);
- skeletons: ``int32`` count [4.1: bytes], each ``int32`` id and its rigid bodies;
- [4.1: assets: ``int32`` count, ``int32`` bytes, skipped by their size];
- labeled markers: ``int32`` count [4.1: bytes], each ``int32`` id, ``3 float32``,
  ``float32`` size, ``int16`` flags, ``float32`` residual;
- force plates, then devices: ``int32`` count [4.1: bytes], each ``int32`` id,
  ``int32`` channels, per channel ``int32`` frames and a ``float32`` per frame;
- suffix: ``uint32`` timecode, ``uint32`` sub-frame, ``float64`` timestamp (s since
  Motive started), ``3 uint64`` camera clocks (mid-exposure, data received,
  transmitted) [4.1: ``uint32`` precision seconds, ``uint32`` fraction], ``int16``
  flags (recording, models changed), and an ``int32`` end-of-data tag.

Other messages on the data port (model definitions, ...) are not frames and are
ignored; a frame that is cut short or whose counts run past its end is a
:class:`~continuumlab.errors.HardwareError`. :func:`pack_frame` writes the same
bytes, so the emulator streams what Motive streams.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from continuumlab.errors import HardwareError

__all__ = [
    "DATA_PORT",
    "MULTICAST_GROUP",
    "NAT_FRAMEOFDATA",
    "VERSIONS",
    "LabeledMarker",
    "MarkerSet",
    "NatNetFrame",
    "RigidBody",
    "pack_frame",
    "parse_version",
    "unpack_frame",
]

FloatArray = NDArray[np.float64]

#: Message id of a frame of data.
NAT_FRAMEOFDATA = 7
#: Motive's default multicast group and data port.
MULTICAST_GROUP = "239.255.42.99"
DATA_PORT = 1511
#: Bitstream versions read and written here.
VERSIONS = ((3, 0), (3, 1), (4, 1))

_HEADER = struct.Struct("<HH")
_I32 = struct.Struct("<i")
_I16 = struct.Struct("<h")
_RIGID_BODY = struct.Struct("<i3f4ffh")
_LABELED_MARKER = struct.Struct("<i3ffhf")
_SUFFIX_3 = struct.Struct("<IId3Q")
_PRECISION = struct.Struct("<II")


@dataclass(frozen=True)
class RigidBody:
    """One rigid body of a frame, as Motive sends it.

    Attributes
    ----------
    id : int
        Its streaming id (Motive's rigid body properties).
    position_m : ndarray of shape (3,)
        Pivot position in the tracker's frame, m.
    quaternion_xyzw : ndarray of shape (4,)
        Orientation (body frame to tracker frame), scalar last.
    mean_error_m : float
        Mean marker error of the fit, m.
    tracking_valid : bool
        Motive's flag: False when the body was not tracked in this frame (markers
        hidden); its pose is then meaningless.
    """

    id: int
    position_m: FloatArray
    quaternion_xyzw: FloatArray
    mean_error_m: float = 0.0
    tracking_valid: bool = True


@dataclass(frozen=True)
class MarkerSet:
    """A named set of marker positions (n, 3), m."""

    name: str
    positions_m: FloatArray


@dataclass(frozen=True)
class LabeledMarker:
    """A labeled marker: id (model id << 16 | marker id), position (m), size (m)."""

    id: int
    position_m: FloatArray
    size_m: float = 0.01
    flags: int = 0
    residual_m: float = 0.0


@dataclass(frozen=True)
class NatNetFrame:
    """One frame of data (the parts a tendon robot's tracker uses, and the markers)."""

    frame_number: int
    rigid_bodies: tuple[RigidBody, ...]
    timestamp_s: float
    marker_sets: tuple[MarkerSet, ...] = ()
    labeled_markers: tuple[LabeledMarker, ...] = ()
    timecode: int = 0
    stamps: tuple[int, int, int] = (0, 0, 0)
    flags: int = 0

    def body(self, body_id: int) -> RigidBody | None:
        """The rigid body with this streaming id, or None when the frame has none."""
        for rb in self.rigid_bodies:
            if rb.id == body_id:
                return rb
        return None


def parse_version(text: str) -> tuple[int, int]:
    """A bitstream version "3.1" as (3, 1); HardwareError unless it is one of VERSIONS."""
    major, _, minor = str(text).partition(".")
    if major.isdigit() and minor.isdigit() and (int(major), int(minor)) in VERSIONS:
        return int(major), int(minor)
    known = ", ".join(f"{a}.{b}" for a, b in VERSIONS)
    raise HardwareError(f"NatNet version {text!r} is not supported; supported: {known}")


# ---------------------------------------------------------------------- decoding
class _Reader:
    """Reads little-endian fields from one frame, naming what ran past its end."""

    def __init__(self, data: bytes, start: int) -> None:
        self.data, self.at = memoryview(data), start

    def take(self, fmt: struct.Struct, what: str) -> tuple[float | int, ...]:
        end = self.at + fmt.size
        if end > len(self.data):
            raise HardwareError(
                f"NatNet frame cut short in {what} (needs byte {end}, has {len(self.data)}); "
                "is Motive streaming the bitstream version of the hardware file?"
            )
        values = fmt.unpack_from(self.data, self.at)
        self.at = end
        return values

    def int32(self, what: str) -> int:
        return int(self.take(_I32, what)[0])

    def count(self, what: str, limit: int = 100_000) -> int:
        n = self.int32(what)
        if not 0 <= n <= limit:
            raise HardwareError(
                f"NatNet frame: {what} count {n} is impossible; is Motive streaming the "
                "bitstream version of the hardware file?"
            )
        return n

    def name(self, what: str) -> str:
        end = bytes(self.data[self.at :]).find(b"\0")
        if end < 0:
            raise HardwareError(f"NatNet frame: {what} name has no end")
        text = bytes(self.data[self.at : self.at + end]).decode("utf-8", "replace")
        self.at += end + 1
        return text

    def floats(self, n: int, what: str) -> FloatArray:
        return np.array(self.take(struct.Struct(f"<{n}f"), what), dtype=float)

    def skip(self, n: int, what: str) -> None:
        if self.at + n > len(self.data):
            raise HardwareError(f"NatNet frame cut short in {what}")
        self.at += n


def unpack_frame(data: bytes, version: tuple[int, int] = (4, 1)) -> NatNetFrame | None:
    """The frame in one datagram, or None when the datagram is another message.

    Raises
    ------
    HardwareError
        When the frame is cut short or its counts cannot be (a version mismatch).
    """
    if len(data) < _HEADER.size:
        raise HardwareError(f"NatNet datagram of {len(data)} bytes is too short for a header")
    message_id, size = _HEADER.unpack_from(data, 0)
    if message_id != NAT_FRAMEOFDATA:
        return None
    if size > len(data) - _HEADER.size:
        raise HardwareError(
            f"NatNet frame cut short: its header says {size} bytes follow, the datagram "
            f"has {len(data) - _HEADER.size}"
        )
    sized = version >= (4, 1)
    r = _Reader(data[: _HEADER.size + size], _HEADER.size)
    frame_number = r.int32("frame number")

    def section(what: str) -> int:
        n = r.count(what)
        if sized:
            r.int32(f"{what} byte count")
        return n

    marker_sets = []
    for _ in range(section("marker sets")):
        name = r.name("marker set")
        k = r.count("markers")
        marker_sets.append(MarkerSet(name, r.floats(3 * k, name).reshape(k, 3)))
    r.skip(12 * section("unlabeled markers"), "unlabeled markers")
    bodies = tuple(_rigid_body(r) for _ in range(section("rigid bodies")))
    for _ in range(section("skeletons")):
        r.int32("skeleton id")
        for _ in range(r.count("skeleton rigid bodies")):
            _rigid_body(r)
    if sized:  # assets (Motive 3.1): only their size matters here
        r.count("assets")
        r.skip(r.count("asset bytes", 1 << 24), "assets")
    labeled = []
    for _ in range(section("labeled markers")):
        mid, x, y, z, size_m, flags, residual = r.take(_LABELED_MARKER, "labeled marker")
        labeled.append(
            LabeledMarker(int(mid), np.array([x, y, z]), float(size_m), int(flags), float(residual))
        )
    for what in ("force plates", "devices"):
        for _ in range(section(what)):
            r.int32(f"{what} id")
            for _ in range(r.count(f"{what} channels")):
                r.skip(4 * r.count(f"{what} channel frames"), what)
    timecode, _sub, timestamp, *stamps = r.take(_SUFFIX_3, "frame suffix")
    if sized:
        r.take(_PRECISION, "precision timestamp")
    (flags,) = r.take(_I16, "frame flags")
    return NatNetFrame(
        frame_number=frame_number,
        rigid_bodies=bodies,
        timestamp_s=float(timestamp),
        marker_sets=tuple(marker_sets),
        labeled_markers=tuple(labeled),
        timecode=int(timecode),
        stamps=(int(stamps[0]), int(stamps[1]), int(stamps[2])),
        flags=int(flags),
    )


def _rigid_body(r: _Reader) -> RigidBody:
    rid, x, y, z, qx, qy, qz, qw, err, flags = r.take(_RIGID_BODY, "rigid body")
    return RigidBody(
        id=int(rid),
        position_m=np.array([x, y, z], dtype=float),
        quaternion_xyzw=np.array([qx, qy, qz, qw], dtype=float),
        mean_error_m=float(err),
        tracking_valid=bool(int(flags) & 0x01),
    )


# ---------------------------------------------------------------------- encoding
def pack_frame(frame: NatNetFrame, version: tuple[int, int] = (4, 1)) -> bytes:
    """The datagram Motive would send for this frame (the inverse of :func:`unpack_frame`)."""
    sized = version >= (4, 1)

    def section(count: int, body: bytes) -> bytes:
        return _I32.pack(count) + (_I32.pack(len(body)) if sized else b"") + body

    sets = b"".join(
        m.name.encode() + b"\0" + _I32.pack(len(m.positions_m))
        + np.asarray(m.positions_m, dtype="<f4").tobytes()
        for m in frame.marker_sets
    )  # fmt: skip
    bodies = b"".join(
        _RIGID_BODY.pack(
            rb.id,
            *map(float, rb.position_m),
            *map(float, rb.quaternion_xyzw),
            rb.mean_error_m,
            1 if rb.tracking_valid else 0,
        )
        for rb in frame.rigid_bodies
    )
    labeled = b"".join(
        _LABELED_MARKER.pack(m.id, *map(float, m.position_m), m.size_m, m.flags, m.residual_m)
        for m in frame.labeled_markers
    )
    payload = (
        _I32.pack(frame.frame_number)
        + section(len(frame.marker_sets), sets)
        + section(0, b"")  # legacy unlabeled markers
        + section(len(frame.rigid_bodies), bodies)
        + section(0, b"")  # skeletons
        + (section(0, b"") if sized else b"")  # assets
        + section(len(frame.labeled_markers), labeled)
        + section(0, b"")  # force plates
        + section(0, b"")  # devices
        + _SUFFIX_3.pack(frame.timecode, 0, frame.timestamp_s, *frame.stamps)
        + (_PRECISION.pack(int(frame.timestamp_s), 0) if sized else b"")
        + _I16.pack(frame.flags)
        + _I32.pack(0)  # end of data
    )
    return _HEADER.pack(NAT_FRAMEOFDATA, len(payload)) + payload
