"""Where the tip went: pose sources (the simulator, or a tracker) and the exact reference.

A :class:`PoseSource` applies tendon commands and reports a :class:`Measurement`;
:class:`SimulatorPoseSource` is the simulator, reading ``pose.alpha``, ``pose.beta``.
:func:`reference_poses` solves every target exactly with the data collection's
inverse solver: the reference of the tip-position error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Protocol, cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.robot.protocols import SimulatedRobot

__all__ = [
    "Measurement",
    "PoseSource",
    "Reference",
    "SimulatorPoseSource",
    "reference_poses",
    "tip_errors",
]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class Measurement:
    """What a pose source reports for a batch of commands.

    Attributes
    ----------
    angles_deg : ndarray of shape (n, 2)
        Where the tip points: (α, β) in degrees.
    tip_mm : ndarray of shape (n, 3)
        Tip position in the base frame (mm).
    ok : ndarray of bool, shape (n,)
        The measurement is trustworthy (settled, not buckled).
    backbone_mm : ndarray of shape (n, n_vertebrae + 1, 3), optional
        Backbone shape when the source knows it (the simulator does).
    """

    angles_deg: FloatArray
    tip_mm: FloatArray
    ok: NDArray[np.bool_]
    backbone_mm: FloatArray | None = None


class PoseSource(Protocol):
    """Anything that applies tendon commands (n, 3) in mm and measures the tip."""

    def __call__(self, L: FloatArray) -> Measurement: ...


class SimulatorPoseSource:
    """The simulator as the pose source: ``settle_many`` and read ``pose.alpha, pose.beta``."""

    def __init__(self, sim: SimulatedRobot) -> None:
        self.sim = sim

    def __call__(self, L: FloatArray) -> Measurement:
        poses = self.sim.settle_many(np.asarray(L, dtype=float))
        return Measurement(
            angles_deg=np.column_stack([poses.alpha, poses.beta]),
            tip_mm=np.asarray(poses.tip_mm, dtype=float),
            ok=np.asarray(poses.converged, bool) & ~np.asarray(poses.buckled, bool),
            backbone_mm=np.asarray(poses.backbone_mm, dtype=float),
        )


@dataclass(frozen=True)
class Reference:
    """The exact answer for each target: the collection's inverse solve.

    Attributes
    ----------
    L : ndarray of shape (n, 3)
        Tendon lengths that reach the target (mm).
    reached_deg : ndarray of shape (n, 2)
    tip_mm : ndarray of shape (n, 3)
        Tip position they give (mm): the position reference.
    reachable : ndarray of bool, shape (n,)
        Reached within the tolerance, settled, not buckled.
    error_deg : ndarray of shape (n,)
    """

    L: FloatArray
    reached_deg: FloatArray
    tip_mm: FloatArray
    reachable: NDArray[np.bool_]
    error_deg: FloatArray


def reference_poses(sim: SimulatedRobot, targets: ArrayLike, *, tol_deg: float = 0.01) -> Reference:
    """Solve every target exactly (:func:`continuumlab.data.solve_targets`) and settle there."""
    from continuumlab.collection.collect import solve_targets

    T = np.asarray(targets, dtype=float)
    sol = solve_targets(sim, T, tol_deg=tol_deg, max_iter=20)
    poses = sim.settle_many(sol.L)
    return Reference(
        L=np.asarray(sol.L, dtype=float),
        reached_deg=np.column_stack([poses.alpha, poses.beta]),
        tip_mm=np.asarray(poses.tip_mm, dtype=float),
        reachable=np.asarray(sol.reachable, dtype=bool),
        error_deg=np.asarray(sol.error_deg, dtype=float),
    )


def tip_errors(
    T: FloatArray, m: Measurement, ref: Reference
) -> tuple[FloatArray, FloatArray, float, float, float]:
    """Per-target angle error (deg) and tip-position error (mm), then their RMS, max
    and position RMS over the reference's reachable targets (NaN when none is)."""
    d = m.angles_deg - T
    err = np.hypot(d[:, 0], d[:, 1])
    pos = np.linalg.norm(m.tip_mm - ref.tip_mm, axis=1)
    r = ref.reachable
    if not r.any():
        return err, pos, math.nan, math.nan, math.nan
    return (
        err,
        pos,
        float(np.sqrt(np.mean(err[r] ** 2))),
        float(np.max(err[r])),
        float(np.sqrt(np.mean(pos[r] ** 2))),
    )


# ---------------------------------------------------------------- in a worker
# The closed loop's maps over workers call these by name: they live here, in a
# module that imports only the robot layer, so that a worker starting up does not
# import the closed loop's models and controllers (torch, scikit-learn: seconds).


def resolve_spec(spec: Any) -> SimulatedRobot:
    """The simulator a :class:`~continuumlab.collection.tasks.SimSpec` describes (cached)."""
    from continuumlab.collection.tasks import SimSpec

    return cast(SimulatedRobot, SimSpec.resolve(spec))


def measure_chunk(part: tuple[Any, FloatArray]) -> Measurement:
    """One chunk of commands settled in a worker: :class:`SimulatorPoseSource` there."""
    spec, L = part
    # a fresh copy: an unpickled array may be unaligned, and numpy's small matrix
    # products then round differently (see continuumlab.collection.tasks.run_task)
    return SimulatorPoseSource(resolve_spec(spec))(np.array(L, copy=True))


def reference_chunk(part: tuple[Any, FloatArray]) -> Reference:
    """One chunk of targets solved exactly in a worker (:func:`reference_poses`)."""
    spec, T = part
    return reference_poses(resolve_spec(spec), np.array(T, copy=True))
