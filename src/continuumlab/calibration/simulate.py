"""The simulator's poses for the measured commands, many designs at once, in parallel.

One work item is one design and a batch of rows: a worker builds the design's
simulator once and settles the batch. Rows of a recording with an order (tendon
friction makes a pose depend on the path to it) are replayed in their recorded
order, each from the pose before it, so a recording is never split between
workers; rows without an order are settled independently, each from the straight
rest state, and are cut into batches of about equal size. Work runs through
:func:`continuumlab.parallel.imap` (local processes or the current Dask client),
so the result does not depend on where it ran.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from continuumlab.calibration.measurements import Measurements
from continuumlab.errors import CommandError, SimulationError
from continuumlab.parallel import pmap
from continuumlab.robot.design import RobotDesign

#: Rows per work item when the rows have no order (large enough that building a
#: simulator, about 10 ms, is small beside its settles, about 1-2 ms each).
BATCH_ROWS = 64


@dataclass(frozen=True)
class _Item:
    design: dict[str, Any]
    commands: NDArray[np.float64]
    quantities: tuple[str, ...]
    in_order: bool


def _pose_columns(poses: Any, quantities: Sequence[str]) -> NDArray[np.float64]:
    """The requested quantities of a Poses batch (deg, mm), shape (n, m)."""
    tip = np.atleast_2d(poses.tip_mm)
    columns = {
        "alpha": lambda: np.atleast_1d(poses.alpha),
        "beta": lambda: np.atleast_1d(poses.beta),
        "twist_deg": lambda: np.atleast_1d(poses.twist_deg),
        "tip_x": lambda: tip[:, 0],
        "tip_y": lambda: tip[:, 1],
        "tip_z": lambda: tip[:, 2],
    }
    return np.column_stack([np.asarray(columns[q](), dtype=float) for q in quantities])


def _settle_item(item: _Item) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Poses (deg, mm) and converged flags of one batch (a worker's job)."""
    from continuumlab.robot.simulator import Simulator

    sim = Simulator(RobotDesign.from_dict(item.design))
    if not item.in_order:
        poses = sim.settle_many(item.commands)
        return _pose_columns(poses, item.quantities), np.asarray(poses.converged, dtype=bool)
    out = np.empty((len(item.commands), len(item.quantities)))
    ok = np.empty(len(item.commands), dtype=bool)
    pose = None
    for i, command in enumerate(item.commands):
        # each pose from the one before it: the path the robot took (friction)
        pose = sim.settle(command, start=pose)
        out[i] = _pose_columns(pose, item.quantities)[0]
        ok[i] = pose.converged
    return out, ok


@dataclass
class PoseSimulator:
    """Simulated poses of given rows of the measurements, for many designs per call.

    Parameters
    ----------
    data : Measurements
    rows : ndarray of int
        The rows simulated (the fitted ones, or the held-out ones).
    workers : int
        Local processes (1: this one); a current Dask client takes precedence.

    Attributes
    ----------
    calls : int
        Simulator settles so far (one per row per design; a recording is replayed
        whole, its rows not requested included).
    """

    data: Measurements
    rows: NDArray[np.intp]
    workers: int = 1
    calls: int = 0
    _batches: list[tuple[NDArray[np.intp], bool]] = field(default_factory=list)

    def __post_init__(self) -> None:
        rows = np.asarray(self.rows, dtype=np.intp)
        if self.data.paths is not None:
            keep = set(rows.tolist())
            for path in self.data.paths:
                # the whole recording, held-out rows too: each pose depends on every move
                # before it; only the requested rows are compared
                if keep.intersection(path.tolist()):
                    self._batches.append((np.asarray(path, dtype=np.intp), True))
        else:
            n = max(1, int(np.ceil(len(rows) / BATCH_ROWS)))
            n = max(n, min(self.workers, len(rows)))
            self._batches = [(part, False) for part in np.array_split(rows, n) if len(part)]
        order = np.concatenate([b for b, _ in self._batches]) if self._batches else rows
        where = {int(r): j for j, r in enumerate(order)}
        # position in the batches' concatenation of each of ``rows``
        self._place = np.asarray([where[int(r)] for r in rows], dtype=np.intp)

    def poses(self, designs: Sequence[RobotDesign]) -> list[NDArray[np.float64]]:
        """Simulated poses of ``rows`` in the data's units, one (len(rows), m) array per design.

        Raises
        ------
        SimulationError
            A simulated pose is not a finite number (the simulation blew up), or
            the commands do not fit the design (naming both).
        """
        d = self.data
        items = [
            _Item(design.to_dict(), d.commands[batch], d.quantities, in_order)
            for design in designs
            for batch, in_order in self._batches
        ]
        try:
            results = pmap(_settle_item, items, workers=self.workers)
        except CommandError as exc:
            raise SimulationError(
                f"the measured commands ({d.commands.shape[1]} columns) do not fit the design: "
                f"{exc}"
            ) from None
        self.calls += sum(len(item.commands) for item in items)
        per = len(self._batches)
        out = []
        for k in range(len(designs)):
            sim = np.concatenate([r[0] for r in results[k * per : (k + 1) * per]])[self._place]
            if not np.isfinite(sim).all():
                raise SimulationError(
                    "the simulation blew up (a pose that is not a finite number) for the design "
                    "being tried; narrow the parameters' bounds or start nearer the robot"
                )
            out.append(sim / d.to_sim)
        return out

    def converged(self, design: RobotDesign) -> NDArray[np.bool_]:
        """Which of ``rows`` settle (converged) on ``design``, shape (len(rows),)."""
        d = self.data
        items = [_Item(design.to_dict(), d.commands[b], d.quantities, o) for b, o in self._batches]
        results = pmap(_settle_item, items, workers=self.workers)
        self.calls += sum(len(item.commands) for item in items)
        return np.concatenate([r[1] for r in results])[self._place]
