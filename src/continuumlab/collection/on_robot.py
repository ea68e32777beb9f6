"""Collect a dataset on a :class:`~continuumlab.robot.interface.Robot`, one pose at a time.

The same designs, repeats and checkpoints as the simulated collection
(:func:`~continuumlab.collection.collect.collect`), done the way hardware works:
the rows are measured in path order (repeat after repeat, each along its path
through the targets), and each row is its own inverse solve, started from where
the robot is: the Broyden solve of :mod:`~continuumlab.collection.inverse` in the
commanded angles of the baseline law, every iteration one move, a wait until the
tip is still, and one measurement. A target's first row starts from the
baseline (c = target, identity Jacobian); its later repeats from the commands
and Jacobian its last row ended with.

A row records what was *measured*: the tracker's angles and tip position, the
encoders' tendon lengths, at the best iterate; nothing is added (a robot's
sensors bring their own noise). Every finished row is written to the checkpoint
folder before the next one starts, so when the robot stops (a tracker drop-out,
a current limit, Ctrl-C) every row measured so far is kept and a rerun with the
same arguments continues with the next row.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab import __version__
from continuumlab.collection.checkpoint import Checkpoint
from continuumlab.collection.designs import TargetDesign
from continuumlab.collection.inverse import check_solver, solve_targets
from continuumlab.data.dataset import Dataset
from continuumlab.progress import Progress
from continuumlab.robot.interface import Measurement, Robot
from continuumlab.validation import check_count, check_targets

__all__ = ["RobotSettler", "collect_on_robot"]

Arrays = dict[str, NDArray[Any]]
#: Rows per checkpoint chunk on a robot: every row is kept as soon as it is measured.
ROBOT_CHUNK = 1


def _tip_axis(alpha: float, beta: float) -> NDArray[np.float64]:
    """The tip's z axis of the swing (α, β) deg: the rotation vector (β, α, 0) applied to z."""
    rx, ry = math.radians(beta), math.radians(alpha)
    angle = math.hypot(rx, ry)
    if angle == 0.0:
        return np.array([0.0, 0.0, 1.0])
    ux, uy = rx / angle, ry / angle
    s, c = math.sin(angle), math.cos(angle)
    return np.array([uy * s, -ux * s, c])


class RobotSettler:
    """A robot behind ``settle_many``, the interface the inverse solve drives.

    Each row of ``L`` is one move: command, wait until still, measure. The
    measurements are kept by command so the collector can record the one its
    best iterate came from.
    """

    def __init__(self, robot: Robot, settle_timeout_s: float | None = None) -> None:
        self.robot = robot
        # the inverse solve keeps its commands inside this stroke: the robot's own limit
        # (a hardware file's [limits] stroke_mm) where it is tighter than the design's
        stroke = float(getattr(robot, "stroke_mm", robot.design.max_stroke_mm))
        self.design = robot.design.replace(
            max_stroke_mm=min(0.999 * stroke, robot.design.max_stroke_mm)
        )
        self.timeout = settle_timeout_s
        self.measured: dict[bytes, tuple[Measurement, bool]] = {}

    def settle_many(self, L: ArrayLike, start: Any = None) -> _Measured:
        out = []
        for row in np.asarray(L, dtype=float):
            self.robot.command(row)
            still = (
                self.robot.wait_still()
                if self.timeout is None
                else self.robot.wait_still(timeout_s=self.timeout)
            )
            m = self.robot.measure()
            self.measured[row.tobytes()] = (m, still)
            out.append((m, still))
        return _Measured(out)


class _Measured:
    """Measurements as the poses-like batch the inverse solve reads."""

    def __init__(self, rows: list[tuple[Measurement, bool]]) -> None:
        ms = [m for m, _ in rows]
        self._measurements = ms
        self.angles = np.array([[m.alpha, m.beta] for m in ms]).reshape(len(ms), 2)
        ok = np.array([m.ok and still and math.isfinite(m.alpha) for m, still in rows])
        self.converged = ok
        self.buckled = np.zeros(len(ms), dtype=bool)
        self.at_bend_limit = np.zeros(len(ms), dtype=bool)
        self.twist_deg = np.array([m.twist_deg for m in ms])
        self.tip_axis = np.array([_tip_axis(m.alpha, m.beta) for m in ms]).reshape(len(ms), 3)
        self.tip_mm = np.array(
            [np.full(3, np.nan) if m.tip_mm is None else m.tip_mm for m in ms]
        ).reshape(len(ms), 3)

    def __len__(self) -> int:
        return len(self._measurements)

    def __getitem__(self, index: Any) -> Any:
        """The measurement of row ``index`` (a :class:`Measurement`, as a Pose of Poses)."""
        return self._measurements[index]

    @property
    def alpha(self) -> NDArray[np.float64]:
        """Measured yaw α of each row (deg)."""
        return self.angles[:, 0]

    @property
    def beta(self) -> NDArray[np.float64]:
        """Measured pitch β of each row (deg)."""
        return self.angles[:, 1]


def collect_on_robot(
    robot: Robot,
    design: TargetDesign,
    *,
    repeats: int = 5,
    seed: int = 0,
    checkpoint: str | os.PathLike[str] | None = None,
    progress: bool = True,
    tol_deg: float = 0.3,
    max_iter: int = 6,
    settle_timeout_s: float | None = None,
) -> Dataset:
    """Drive a robot to every target of ``design``, ``repeats`` times, measuring each.

    Parameters
    ----------
    robot : Robot
        A :class:`~continuumlab.hardware.robot.HardwareRobot`, a
        :class:`~continuumlab.robot.interface.SimulatedRobot`, or any robot of the contract.
    design : TargetDesign
        The targets (deg) and each repeat's path through them.
    repeats : int
        Measurements per target.
    seed : int
        Recorded in the metadata and the checkpoint key (the design's own draws use it).
    checkpoint : path-like, optional
        Folder of finished rows; a rerun with the same arguments continues after them.
    progress : bool
        Show a progress bar.
    tol_deg : float
        A row counts as reached when the measured tip is within this angle of the target
        (deg); keep it above the tracker's noise.
    max_iter : int
        Most Broyden moves after the first, per row.
    settle_timeout_s : float, optional
        Longest wait for the tip to come to rest after a move (default: the robot's).

    Returns
    -------
    Dataset
        One row per measurement, in the simulated collection's columns.
    """
    check_solver(tol_deg, max_iter)
    check_count("repeats", repeats)
    targets, _ = check_targets(design.targets(), allow_single=False)
    # The design's own order on a robot, not visiting_order's shuffle: a shuffled repeat
    # jumps across the workspace between targets, which drove the emulated robot's
    # tendons past their current limit. A jump-bounded shuffle is still to come; until
    # then the floor measured here holds no hysteresis.
    paths = design.paths(repeats)
    plan = [(r, k, int(tid)) for r, p in enumerate(paths) for k, tid in enumerate(p)]
    key = {
        "what": "collect_on_robot",
        "robot": robot.design.to_dict(),
        "robot_kind": type(robot).__name__,
        "doe": design.to_dict(),
        "repeats": int(repeats),
        "seed": int(seed),
        "tol_deg": tol_deg,
        "max_iter": max_iter,
        "chunk": ROBOT_CHUNK,
        "version": __version__,
    }
    store = Checkpoint(checkpoint, key)
    settler = RobotSettler(robot, settle_timeout_s)
    seeds: dict[int, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}
    rows: list[Arrays] = []
    with Progress(progress, rate=True) as bar:
        task = bar.add("measuring on the robot", len(plan))
        for i, (r, k, tid) in enumerate(plan):
            done = store.get("robot", i)
            if done is None:
                c0, J0 = seeds.get(tid, (None, None))
                done = _row(settler, targets[tid], c0, J0, tol_deg, max_iter)
                done.update(target_id=np.array([tid]), repeat=np.array([r]), step=np.array([k]))
                store.put("robot", i, done)
            seeds[tid] = (done["commands"], done["jacobian"])
            rows.append(done)
            bar.advance(task)
    frame_cols = [c for c in rows[0] if c not in ("commands", "jacobian")]
    import pandas as pd

    frame = pd.DataFrame({c: np.concatenate([row[c] for row in rows]) for c in frame_cols})
    frame["trajectory"] = frame["repeat"]
    n_t = robot.design.n_tendons
    frame = frame[_COLUMNS[:2] + [f"L{j + 1}" for j in range(n_t)] + _COLUMNS[5:]]
    reached_all = frame.groupby("target_id")["reachable"].all()
    unreachable = reached_all.index[~reached_all.to_numpy()].to_numpy()
    meta = {
        "design": robot.design.to_dict(),
        "doe": design.to_dict(),
        "noise": {"kind": "measured", "note": "the robot's own sensors; nothing added"},
        "seed": int(seed),
        "repeats": int(repeats),
        "version": __version__,
        "source": "hardware" if type(robot).__name__ == "HardwareRobot" else "robot (simulated)",
        "approach": "path",
        "solver": {"tol_deg": tol_deg, "max_iter": max_iter},
        "unreachable_targets": targets[unreachable].tolist(),
    }
    return Dataset(frame, meta, outputs=tuple(f"L{j + 1}" for j in range(n_t)))


_COLUMNS = [
    "alpha", "beta", "L1", "L2", "L3", "target_id", "repeat", "trajectory", "step",
    "converged", "reachable", "twist_deg", "tip_axis_x", "tip_axis_y", "tip_axis_z",
    "tip_x_mm", "tip_y_mm", "tip_z_mm", "target_alpha", "target_beta",
]  # fmt: skip


def _row(
    settler: RobotSettler,
    target: NDArray[np.float64],
    c0: NDArray[np.float64] | None,
    J0: NDArray[np.float64] | None,
    tol_deg: float,
    max_iter: int,
) -> Arrays:
    """One measured row: the inverse solve at the robot, recorded at its best iterate."""
    settler.measured.clear()
    sol = solve_targets(
        settler, target[None, :], commands0=c0, jacobian0=J0, tol_deg=tol_deg, max_iter=max_iter
    )
    # sol.L: the commands settled at the best iterate (the routing's law, the drive's units)
    m, still = settler.measured[np.ascontiguousarray(sol.L[0]).tobytes()]
    tip = np.full(3, np.nan) if m.tip_mm is None else m.tip_mm
    axis = _tip_axis(m.alpha, m.beta)
    out: Arrays = {
        "alpha": np.array([m.alpha]),
        "beta": np.array([m.beta]),
        **{f"L{j + 1}": np.array([m.L_mm[j]]) for j in range(len(m.L_mm))},
        "converged": np.array([bool(m.ok and still)]),
        "reachable": sol.reachable.copy(),
        "twist_deg": np.array([m.twist_deg]),
        **{f"tip_axis_{a}": np.array([axis[j]]) for j, a in enumerate("xyz")},
        **{f"tip_{a}_mm": np.array([tip[j]]) for j, a in enumerate("xyz")},
        "target_alpha": np.array([target[0]]),
        "target_beta": np.array([target[1]]),
        "commands": sol.commands.copy(),
        "jacobian": sol.jacobian.copy(),
    }
    return out
