"""Tendon routing: where each tendon runs, where it ends, and how its drive maps commands.

A :class:`TendonSpec` is one tendon: its angle around the backbone, the radius of
its holes, the segment on whose last disk it ends (it runs through the holes of
every disk before), and its drive: the data's command u (motor units) becomes the
drive's pull

    L_drive = spool_scale_mm_per_unit · u + length_offset_mm        (mm),

and the tendon takes up ``slack_mm`` of pull before it moves (a deadband on the
pull side; letting a tendon out is never delayed):

    L = L_drive                 for L_drive ≥ 0,
    L = 0                       for −slack ≤ L_drive < 0,
    L = L_drive + slack         for L_drive < −slack,

L being the length change from the straight pretensioned state that the
simulator's cable acts on. :class:`TendonDrive` applies this, batched, and inverts
it (the inverse solve commands in the data's units).

Angles follow the project's tendon convention: measured in the base's x-y plane
from +x toward +y, so the default layout's tendon 1 at 180° sits at −x, tendon 2 at
+60°, tendon 3 at −60°. A tendon at angle φ pulled in bends the tip toward φ: α
(toward +x) by cos φ, β (toward −y) by −sin φ.

Examples
--------
>>> drive = TendonDrive((TendonSpec(0.0, 6.0, 1, slack_mm=1.0, spool_scale_mm_per_unit=0.5),))
>>> drive.lengths_mm(np.array([[-4.0], [-1.0], [3.0]]))[:, 0].tolist()
[-1.0, 0.0, 1.5]
>>> drive.commands(np.array([[-1.0], [1.5]]))[:, 0].tolist()
[-4.0, 3.0]
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from continuumlab.errors import CommandError, DesignError
from continuumlab.validation import as_numbers

FloatArray = NDArray[np.float64]

#: Angles of the default layout's tendons 1, 2, 3, degrees (the paper's robot).
DEFAULT_ANGLES_DEG = (180.0, 60.0, -60.0)
#: Most tendons a design may have (a saved pose keeps at most 16 commands).
MAX_TENDONS = 16
#: Two tendons closer in direction than this (mod 180°) count as collinear, degrees.
COLLINEAR_DEG = 1.0

#: (low, high) accepted for each per-tendon number, inclusive.
TENDON_RANGES: dict[str, tuple[float, float]] = {
    "angle_deg": (-360.0, 360.0),
    "radius_mm": (1.0, 200.0),
    "length_offset_mm": (-1000.0, 1000.0),
    "slack_mm": (0.0, 100.0),
    "spool_scale_mm_per_unit": (-1e6, 1e6),
}
#: Smallest |spool scale| accepted, mm per unit (0 would disconnect the motor).
MIN_SPOOL_SCALE = 1e-9
#: Keys of one tendon in a design file.
TENDON_KEYS = ("angle_deg", "radius_mm", "end_segment", *list(TENDON_RANGES)[2:])


@dataclass(frozen=True)
class TendonSpec:
    """One tendon: its route through the disks and its drive.

    Parameters
    ----------
    angle_deg : float
        Angle of its holes around the backbone, degrees, −360 to 360 (from +x
        toward +y in the base frame).
    radius_mm : float
        Distance of its holes from the backbone, mm, 1 to 200.
    end_segment : int or None
        The segment (1-based) on whose last disk it is anchored; it runs through
        the holes of every disk from the base to there. None: the last segment,
        whatever their number (a design stores a tendon ending on its last
        segment so, and it stays on the tip when ``segments`` changes).
    length_offset_mm : float
        Added to the scaled command, mm, −1000 to 1000: the drive's zero in the
        data is not the straight pretensioned state.
    slack_mm : float
        Pull taken up before the tendon moves, mm, 0 to 100 (a deadband).
    spool_scale_mm_per_unit : float
        mm of pull per unit of the data's command (negative: the motor's positive
        direction pulls in), nonzero, |·| ≤ 1e6; 1 for commands in mm.
    """

    angle_deg: float
    radius_mm: float
    end_segment: int | None = None
    length_offset_mm: float = 0.0
    slack_mm: float = 0.0
    spool_scale_mm_per_unit: float = 1.0

    def __post_init__(self) -> None:
        for name, (lo, hi) in TENDON_RANGES.items():
            value = getattr(self, name)
            if isinstance(value, np.floating | np.integer):
                value = value.item()
                object.__setattr__(self, name, value)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise DesignError(f"{name} must be a number from {lo} to {hi}, got {value!r}")
            if not lo <= value <= hi:
                raise DesignError(f"{name} must be from {lo} to {hi}, got {value!r}")
            object.__setattr__(self, name, float(value))
        if abs(self.spool_scale_mm_per_unit) < MIN_SPOOL_SCALE:
            raise DesignError(
                "spool_scale_mm_per_unit must be nonzero (mm of pull per command unit), "
                f"got {self.spool_scale_mm_per_unit!r}"
            )
        seg: object = self.end_segment
        if seg is None:
            return
        if isinstance(seg, float) and seg.is_integer():
            seg = int(seg)
        if isinstance(seg, np.integer):
            seg = int(seg)
        if isinstance(seg, bool) or not isinstance(seg, int) or seg < 1:
            raise DesignError(f"end_segment must be a segment number >= 1, got {seg!r}")
        object.__setattr__(self, "end_segment", seg)

    @property
    def direction(self) -> tuple[float, float]:
        """(cos φ, sin φ) of its angle: where its holes sit in the base's x-y plane."""
        phi = math.radians(self.angle_deg)
        return math.cos(phi), math.sin(phi)

    def to_dict(self) -> dict[str, float | int | None]:
        """Every field by name (the design file's form)."""
        return {k: getattr(self, k) for k in TENDON_KEYS}

    def ending(self, segments: int) -> TendonSpec:
        """This tendon with ``end_segment`` a number (None: ``segments``, the last)."""
        if self.end_segment is not None:
            return self
        return dataclasses.replace(self, end_segment=segments)

    def on_tip_as_none(self, segments: int) -> TendonSpec:
        """This tendon with an end on the last segment stored as None (it follows the tip)."""
        if self.end_segment == segments:
            return dataclasses.replace(self, end_segment=None)
        return self


def default_layout(radius_mm: float) -> tuple[TendonSpec, ...]:
    """The paper's three tendons (180°, +60°, −60°) at one radius, ending on the tip disk."""
    return tuple(TendonSpec(a, radius_mm) for a in DEFAULT_ANGLES_DEG)


def parse_tendons(raw: Any, radius_mm: float, segments: int) -> tuple[TendonSpec, ...]:
    """Tendons from a design file's list (dicts) or TendonSpecs; omitted fields defaulted.

    ``radius_mm`` defaults to the design's ``tendon_radius_mm``, ``end_segment`` to
    its last segment, the drive to commands in mm (offset 0, slack 0, scale 1).
    A tendon ending on the last segment comes back with ``end_segment`` None (the tip).
    """
    if isinstance(raw, dict) or isinstance(raw, str | bytes) or not hasattr(raw, "__iter__"):
        raise DesignError(
            "tendons must be a list of tendons, each "
            '{"angle_deg": ..., "radius_mm": ..., "end_segment": ...}'
        )
    items = list(raw)
    if not 2 <= len(items) <= MAX_TENDONS:
        raise DesignError(f"tendons must list 2 to {MAX_TENDONS} tendons, got {len(items)}")
    out = []
    for i, item in enumerate(items, start=1):
        if isinstance(item, TendonSpec):
            out.append(item.on_tip_as_none(segments))
            continue
        if not isinstance(item, dict):
            raise DesignError(
                f"tendons.{i} must be an object of {', '.join(TENDON_KEYS)}, "
                f"got {type(item).__name__}"
            )
        unknown = sorted(set(item) - set(TENDON_KEYS))
        if unknown:
            raise DesignError(
                f"tendons.{i}: unknown key {unknown[0]!r}; known: {', '.join(TENDON_KEYS)}"
            )
        if "angle_deg" not in item:
            raise DesignError(f"tendons.{i} needs angle_deg (degrees around the backbone)")
        params = {"radius_mm": radius_mm, **item}
        try:
            out.append(TendonSpec(**params).on_tip_as_none(segments))
        except DesignError as exc:
            raise DesignError(f"tendons.{i}.{exc}") from None
    return tuple(out)


def check_layout(tendons: tuple[TendonSpec, ...], segments: int) -> None:
    """Refuse a layout that cannot be built or cannot bend every segment in both axes.

    A tendon with ``end_segment`` None ends on the last segment.

    Raises
    ------
    DesignError
        A tendon ending beyond the last segment; two tendons through the same hole
        (same angle mod 360° and radius); or a segment through which fewer than two
        non-collinear tendons run (it could bend in one plane at most: refused, not
        warned, since every stage asks for yaw and pitch).
    """
    for i, t in enumerate(tendons, start=1):
        if t.end_segment is not None and t.end_segment > segments:
            raise DesignError(
                f"tendons.{i}.end_segment must be from 1 to segments ({segments}), "
                f"got {t.end_segment}"
            )
    for i, a in enumerate(tendons, start=1):
        for j in range(i + 1, len(tendons) + 1):
            b = tendons[j - 1]
            gap = (a.angle_deg - b.angle_deg) % 360.0
            if min(gap, 360.0 - gap) < 1e-9 and abs(a.radius_mm - b.radius_mm) < 1e-9:
                raise DesignError(
                    f"tendons {i} and {j} run through the same hole (angle {a.angle_deg:g}°, "
                    f"radius {a.radius_mm:g} mm); give each tendon its own angle or radius"
                )
    for seg in range(1, segments + 1):
        through = [t for t in tendons if (t.end_segment or segments) >= seg]
        if not _spans_plane(through):
            angles = ", ".join(f"{t.angle_deg:g}°" for t in through) or "none"
            raise DesignError(
                f"segment {seg} has fewer than 2 non-collinear tendons running through it "
                f"(angles: {angles}), so it cannot bend in both yaw and pitch; route at "
                f"least two tendons at different angles to segment {seg} or beyond"
            )


def _spans_plane(tendons: list[TendonSpec]) -> bool:
    limit = math.sin(math.radians(COLLINEAR_DEG))
    dirs = [t.direction for t in tendons]
    return any(
        abs(a[0] * b[1] - a[1] * b[0]) > limit for k, a in enumerate(dirs) for b in dirs[k + 1 :]
    )


def tracker_rotation(angles_deg: tuple[float, float, float]) -> FloatArray:
    """The tracker frame's axes in the base frame (3, 3): intrinsic z-y-x angles, degrees.

    R = Rz(ψ) · Ry(θ) · Rx(φ) for ``(ψ, θ, φ)``: turn the base frame by ψ about its
    z axis, then by θ about the new y, then by φ about the newest x. Its columns
    are the tracker's x, y, z axes in base coordinates, so a vector v in the base
    frame is Rᵀ·v in the tracker's, and the tip's rotation is Rᵀ·R_tip.
    """
    z, y, x = (math.radians(float(a)) for a in angles_deg)
    cz, sz, cy, sy, cx, sx = (
        math.cos(z),
        math.sin(z),
        math.cos(y),
        math.sin(y),
        math.cos(x),
        math.sin(x),
    )
    rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    return rz @ ry @ rx


class TendonDrive:
    """The command path of every tendon: the data's units -> the cable's length change.

    Parameters
    ----------
    tendons : tuple of TendonSpec

    Attributes
    ----------
    identity : bool
        Every tendon takes commands in mm with no offset or slack: the map is the
        identity and is skipped (the default design's numbers stay bit for bit).
    """

    def __init__(self, tendons: tuple[TendonSpec, ...]) -> None:
        self.scale = np.array([t.spool_scale_mm_per_unit for t in tendons])
        self.offset = np.array([t.length_offset_mm for t in tendons])
        self.slack = np.array([t.slack_mm for t in tendons])
        self.identity = bool(
            np.all(self.scale == 1.0) and not self.offset.any() and not self.slack.any()
        )

    def drive_mm(self, u: FloatArray) -> FloatArray:
        """The drive's pull, mm: scale · u + offset (u of shape (..., n_tendons))."""
        if self.identity:
            return u
        return u * self.scale + self.offset

    def take_up(self, drive: FloatArray) -> FloatArray:
        """The cable's length change, mm, after the slack deadband (see the module)."""
        if not self.slack.any():
            return drive
        return np.where(drive >= 0.0, drive, np.minimum(drive + self.slack, 0.0))

    def lengths_mm(self, u: FloatArray) -> FloatArray:
        """Commands in the data's units (..., n_tendons) -> the cables' length changes, mm."""
        return self.take_up(self.drive_mm(u))

    def commands(self, L_mm: FloatArray) -> FloatArray:
        """Inverse of :meth:`lengths_mm`: commands that give the length changes ``L_mm``.

        A pull (L < 0) is commanded beyond the deadband (L − slack); L ≥ 0 as is.
        """
        if self.identity:
            return L_mm
        drive = np.where(L_mm < 0.0, L_mm - self.slack, L_mm)
        return (drive - self.offset) / self.scale


def tendon_columns(n_tendons: int) -> str:
    """The command columns in words: ``"L1, L2, L3"``, ``"L1, ..., L9"``."""
    if n_tendons <= 3:
        return ", ".join(f"L{i + 1}" for i in range(n_tendons))
    return f"L1, ..., L{n_tendons}"


def check_commands(L: Any, drive: TendonDrive, stroke_mm: float, *, single: bool) -> FloatArray:
    """Commands (n, n_tendons) in the data's units, or a CommandError naming row and column.

    Parameters
    ----------
    L : array_like of shape (n_tendons,) (``single``) or (n, n_tendons)
    drive : TendonDrive
        The tendons' command path: the stroke is checked on the drive's pull, mm.
    stroke_mm : float
        Largest |pull| accepted, mm (``max_stroke_mm``).
    single : bool
        One command (returned as one row) or a batch.
    """
    n_t = len(drive.scale)
    names = tendon_columns(n_t)
    arr = as_numbers(L, "L", f"({names} in mm)")
    if single:
        if arr.shape != (n_t,):
            raise CommandError(f"L must have shape ({n_t},) ({names} in mm), got {arr.shape}")
        arr = arr[None, :]
    elif arr.ndim != 2 or arr.shape[1] != n_t:
        raise CommandError(f"L must have shape (n, {n_t}) ({names} in mm), got {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise CommandError(f"L row {row}, column L{col + 1} is not a finite number")
    pull = drive.drive_mm(arr)
    over = np.abs(pull) > stroke_mm
    if over.any():
        row, col = np.argwhere(over)[0]
        via = (
            ""
            if drive.identity
            else f" (command {arr[row, col]:.6g} × spool scale + length offset)"
        )
        raise CommandError(
            f"L row {row}, column L{col + 1} = {pull[row, col]:.6g} mm{via} is outside the "
            f"actuator range ±{stroke_mm:g} mm (max_stroke_mm)"
        )
    return np.ascontiguousarray(arr)
