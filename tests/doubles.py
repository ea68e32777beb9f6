"""Test doubles: stand-ins with the interfaces of the real parts and answers known exactly.

:class:`AffineRobot` has ``settle_many``'s interface and a known inverse; it is
the oracle of the collector's tests and of its documentation examples (the root
``conftest.py`` hands it to the doctests). It is not a robot model.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.collection.inverse import BASELINE

_PINV = np.linalg.pinv(BASELINE)  # (2, 3): baseline angles of a command


@dataclass(frozen=True)
class AffinePoses:
    """Poses of :class:`AffineRobot`; indexes like an array."""

    angles: NDArray[np.float64]
    commands: NDArray[np.float64]
    converged: NDArray[np.bool_]
    at_bend_limit: NDArray[np.bool_]
    buckled: NDArray[np.bool_]
    twist_deg: NDArray[np.float64]
    tip_axis: NDArray[np.float64]
    tip_mm: NDArray[np.float64]

    @property
    def alpha(self) -> NDArray[np.float64]:
        return self.angles[:, 0]

    @property
    def beta(self) -> NDArray[np.float64]:
        return self.angles[:, 1]

    def __len__(self) -> int:
        return len(self.angles)

    def __getitem__(self, idx: Any) -> AffinePoses:
        idx = np.atleast_1d(np.asarray(idx))
        return AffinePoses(*(getattr(self, f)[idx] for f in self.__dataclass_fields__))


class AffineRobot:
    """A stand-in with ``settle_many``'s interface and a known inverse: not a robot model.

    Reached angles = ``gain @ c + offset_deg`` for the baseline angles c of
    the command (c = pinv(BASELINE) @ L), saturated radially at ``limit_deg``
    (flagged ``at_bend_limit``), plus a hysteresis of ``friction_deg`` in the
    direction of the move from the start state. It is the oracle of the
    collector's tests: with friction 0 the inverse solve must recover
    :meth:`inverse` exactly.

    Parameters
    ----------
    gain : array_like of shape (2, 2)
        d(reached)/d(commanded), dimensionless.
    offset_deg : array_like of shape (2,)
        Reached angles at zero command (a droop, deg).
    limit_deg : float
        Largest bend magnitude (deg).
    friction_deg : float
        Hysteresis (deg): the tip lags behind a move by up to this much.

    Its pose beyond (α, β) is that of a constant-curvature arc of length
    :attr:`LENGTH_MM` bent to the reached swing angles, with a twist of
    ``twist_per_deg`` times α (deg/deg), so the dataset's pose columns have an
    exact answer: tip axis ``(sin θ α/θ, −sin θ β/θ, cos θ)``, θ = hypot(α, β).
    """

    LENGTH_MM = 100.0

    def __init__(
        self,
        gain: ArrayLike = ((1.0, 0.0), (0.0, 1.0)),
        offset_deg: ArrayLike = (0.0, 0.0),
        limit_deg: float = 1e9,
        friction_deg: float = 0.0,
        on_settle: Callable[[int], None] | None = None,
        twist_per_deg: float = 0.0,
    ) -> None:
        self.twist_per_deg = float(twist_per_deg)
        self.gain = np.asarray(gain, dtype=float)
        self.offset_deg = np.asarray(offset_deg, dtype=float)
        self.limit_deg = float(limit_deg)
        self.friction_deg = float(friction_deg)
        self.path_dependent = self.friction_deg > 0
        self.on_settle = on_settle
        self.settled = 0

    def to_dict(self) -> dict[str, Any]:
        return {
            "gain": self.gain.tolist(),
            "offset_deg": self.offset_deg.tolist(),
            "limit_deg": self.limit_deg,
            "friction_deg": self.friction_deg,
        }

    def inverse(self, targets: ArrayLike) -> NDArray[np.float64]:
        """Commanded baseline angles (n, 2) that reach ``targets`` (deg), without friction."""
        t = np.asarray(targets, dtype=float)
        return np.linalg.solve(self.gain, (t - self.offset_deg).T).T

    def forward_angles(self, L: ArrayLike) -> NDArray[np.float64]:
        """Reached angles (n, 2) for commands L (n, 3) from rest, deg."""
        return self.settle_many(np.asarray(L, dtype=float)).angles

    def settle_many(self, L: ArrayLike, start: AffinePoses | None = None) -> AffinePoses:
        L = np.asarray(L, dtype=float)
        # elementwise products (no BLAS): the same last bits in every process
        c = (L[:, :, None] * _PINV.T[None]).sum(axis=1)
        a = (c[:, None, :] * self.gain[None]).sum(axis=2) + self.offset_deg
        if start is not None and self.friction_deg:
            a = a - self.friction_deg * np.tanh((c - start.commands) / 2.0)
        mag = np.hypot(a[:, 0], a[:, 1])
        sat = mag > self.limit_deg
        scale = np.ones_like(mag)
        scale[sat] = self.limit_deg / mag[sat]  # only where saturated: no 1/0 at the origin
        a = a * scale[:, None]
        self.settled += len(L)
        if self.on_settle is not None:
            self.on_settle(self.settled)
        n = len(L)
        axis, tip = arc_pose(a, self.LENGTH_MM)
        twist = self.twist_per_deg * a[:, 0]
        return AffinePoses(a, c, np.ones(n, bool), sat, np.zeros(n, bool), twist, axis, tip)


def arc_pose(
    angles: ArrayLike, length_mm: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Tip axis (n, 3) and tip position (n, 3) mm of a constant-curvature arc at swing angles.

    The swing's rotation vector is (β, α, 0) in rad (α its y component, β its x
    component), so the tip axis is R e_z = (sin θ α/θ, −sin θ β/θ, cos θ) and an
    arc of length ℓ ends at ℓ/θ ((1 − cos θ) u, sin θ), u the bend direction.
    """
    a = np.radians(np.asarray(angles, dtype=float).reshape(-1, 2))
    theta = np.hypot(a[:, 0], a[:, 1])
    safe = np.where(theta > 1e-12, theta, 1.0)
    ux, uy = a[:, 0] / safe, -a[:, 1] / safe  # bend direction in the base's xy plane
    axis = np.column_stack([np.sin(theta) * ux, np.sin(theta) * uy, np.cos(theta)])
    radial = np.where(theta > 1e-12, (1 - np.cos(theta)) / safe, 0.0) * length_mm
    along = np.where(theta > 1e-12, np.sin(theta) / safe, 1.0) * length_mm
    return axis, np.column_stack([radial * ux, radial * uy, along])


def slow_settle(delay_s: float, settled: int) -> None:
    """``on_settle`` hook that makes every settle call take ``delay_s`` longer (s).

    A collection of the fast stand-in then lasts long enough to kill a worker in
    the middle of it.
    """
    import time

    time.sleep(delay_s)
