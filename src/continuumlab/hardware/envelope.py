"""The safety envelope: every command passes it before anything is sent.

Rules, all on by default (limits from the hardware file's ``[limits]``):

- **stroke**: a command with |L| > ``stroke_mm`` on any tendon is refused whole,
  before a byte is sent (:meth:`SafetyEnvelope.check_command`);
- **speed**: a move is sent as a ramp of goal positions, ``RAMP_HZ`` a second,
  no tendon faster than ``speed_mm_per_s`` (:meth:`SafetyEnvelope.ramp`);
- **current**: a present current above ``current_limit_mA`` on any servo stops
  the motion (:meth:`SafetyEnvelope.check_current`);
- **valid region**: a target outside the controller's reachable domain
  (:class:`ValidRegion`, the convex hull of the targets it was fitted on) is
  refused, or clamped onto the region's edge, and said;
- **stale tracker**: a tip pose older than ``max_age_s`` stops motion (the tracker
  refuses it, :meth:`UdpTracker.latest <continuumlab.hardware.tracker.UdpTracker.latest>`);
- **Ctrl-C / SIGTERM**: :func:`signals_interrupt` turns SIGTERM into the same
  KeyboardInterrupt as Ctrl-C, and closing a :class:`~continuumlab.hardware.robot.HardwareRobot`
  holds, returns home and turns the torque off.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
from collections.abc import Iterator
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.errors import HardwareError
from continuumlab.hardware.config import Limits
from continuumlab.validation import as_numbers

__all__ = ["RAMP_HZ", "SafetyEnvelope", "ValidRegion", "signals_interrupt"]

FloatArray = NDArray[np.float64]

#: Goal positions sent per second while ramping, Hz.
RAMP_HZ = 50.0


class SafetyEnvelope:
    """The limits of one robot, checked before anything is sent.

    Parameters
    ----------
    limits : Limits
    tendons : int
        Number of tendons (the hardware file's [[servo]] tables).
    """

    def __init__(self, limits: Limits, tendons: int) -> None:
        self.limits = limits
        self.tendons = int(tendons)

    def check_command(self, L_mm: ArrayLike) -> FloatArray:
        """The command as an array (tendons,), or HardwareError naming the tendon and limit."""
        n = self.tendons
        L = as_numbers(L_mm, "L", f"(L1..L{n} in mm)")
        if L.shape != (n,):
            raise HardwareError(
                f"a command is {n} lengths L1..L{n} in mm (one per [[servo]]), got shape {L.shape}"
            )
        stroke = self.limits.stroke_mm
        for k, v in enumerate(L):
            if not math.isfinite(v) or abs(v) > stroke:
                raise HardwareError(
                    f"L{k + 1} = {v:g} mm is beyond the stroke limit ±{stroke:g} mm ([limits] "
                    "stroke_mm of the hardware file); refused, nothing sent"
                )
        return L

    def ramp(self, start_mm: ArrayLike, end_mm: ArrayLike) -> FloatArray:
        """Goal lengths (m, 3) from start to end, one per 1/RAMP_HZ s, within the speed limit.

        The last row is ``end_mm``; every tendon moves at most
        ``speed_mm_per_s / RAMP_HZ`` per row, all tendons arriving together.
        """
        a = np.asarray(start_mm, dtype=float)
        b = np.asarray(end_mm, dtype=float)
        step = self.limits.speed_mm_per_s / RAMP_HZ
        n = max(1, math.ceil(float(np.abs(b - a).max()) / step - 1e-9))
        f = np.arange(1, n + 1)[:, None] / n
        return a + f * (b - a)

    def check_current(self, current_mA: ArrayLike) -> None:
        """HardwareError when any tendon's current exceeds the limit (motion stops)."""
        cur = np.abs(np.asarray(current_mA, dtype=float))
        k = int(np.argmax(cur))
        if cur[k] > self.limits.current_limit_mA:
            raise HardwareError(
                f"tendon {k + 1}: current {cur[k]:.0f} mA is above the limit "
                f"{self.limits.current_limit_mA:g} mA ([limits] current_limit_mA); motion stopped"
            )


class ValidRegion:
    """The reachable domain of a controller: a convex polygon of targets (α, β) in deg.

    Parameters
    ----------
    vertices : array_like of shape (m, 2)
        Corners in counter-clockwise order (as ``scipy.spatial.ConvexHull`` gives them).

    Examples
    --------
    >>> r = ValidRegion.from_targets([[-30, -30], [30, -30], [30, 30], [-30, 30], [0, 0]])
    >>> r.contains([10, 10]), r.contains([40, 0])
    (True, False)
    >>> r.clamp([40, 0])
    array([30.,  0.])
    """

    def __init__(self, vertices: ArrayLike) -> None:
        v = as_numbers(vertices, "valid region", "(m, 2) deg")
        if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
            raise HardwareError(f"a valid region needs at least 3 corners (m, 2), got {v.shape}")
        self.vertices = v

    @classmethod
    def from_targets(cls, targets: ArrayLike) -> ValidRegion:
        """The convex hull of reachable targets (n, 2), deg."""
        from scipy.spatial import ConvexHull, QhullError

        pts = as_numbers(targets, "targets", "(n, 2) deg")
        try:
            hull = ConvexHull(pts)
        except (QhullError, ValueError):
            raise HardwareError(
                "the valid region needs reachable targets that span an area"
            ) from None
        return cls(pts[hull.vertices])

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "convex_hull", "units": "deg", "vertices": self.vertices.tolist()}

    def _edges(self) -> Iterator[tuple[FloatArray, FloatArray]]:
        v = self.vertices
        for i in range(len(v)):
            yield v[i], v[(i + 1) % len(v)]

    def contains(self, target: ArrayLike, tol_deg: float = 1e-9) -> bool:
        """Whether the target (α, β) deg lies inside (or on) the region."""
        p = np.asarray(target, dtype=float)
        for a, b in self._edges():
            e, w = b - a, p - a
            if e[0] * w[1] - e[1] * w[0] < -tol_deg * math.hypot(*e):
                return False
        return True

    def clamp(self, target: ArrayLike) -> FloatArray:
        """The nearest point of the region to the target (the target itself when inside)."""
        p = np.asarray(target, dtype=float)
        if self.contains(p):
            return p.copy()
        best, dist = p, math.inf
        for a, b in self._edges():
            e = b - a
            s = float(np.clip(np.dot(p - a, e) / max(np.dot(e, e), 1e-300), 0.0, 1.0))
            q = a + s * e
            d = float(np.hypot(*(p - q)))
            if d < dist:
                best, dist = q, d
        return best

    def apply(self, target: ArrayLike, mode: str = "refuse") -> tuple[FloatArray, str]:
        """The target to use, and what was done: "" (inside), or a sentence.

        ``mode`` "refuse" raises HardwareError for a target outside; "clamp" moves it
        onto the edge and says so.
        """
        p = np.asarray(target, dtype=float)
        if self.contains(p):
            return p.copy(), ""
        if mode == "refuse":
            raise HardwareError(
                f"target ({p[0]:g}, {p[1]:g}) deg is outside the controller's valid region "
                "(the reachable domain it was fitted on); refused, nothing sent (use clamping "
                "to move it onto the region's edge)"
            )
        if mode != "clamp":
            raise HardwareError(f"region mode must be 'refuse' or 'clamp', got {mode!r}")
        q = self.clamp(p)
        return q, (
            f"target ({p[0]:g}, {p[1]:g}) deg is outside the valid region: clamped to "
            f"({q[0]:.3g}, {q[1]:.3g}) deg"
        )


@contextlib.contextmanager
def signals_interrupt() -> Iterator[None]:
    """Inside: SIGTERM raises KeyboardInterrupt in the main thread, as Ctrl-C does.

    So a robot closed on the way out (hold, home, torque off) is closed the same way
    whichever signal stopped the program. Outside the main thread nothing changes.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt(f"signal {signum}")

    old = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)
