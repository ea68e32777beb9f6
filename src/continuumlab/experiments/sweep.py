"""The paper's validation experiment: the baseline transfer function, swept.

For each number of segments N the robot is commanded, through a controller
(by default the paper's decoupled transfer function), to yaw targets from
−90° to 90° in steps of 10° with pitch zero, then to the same pitch targets
with yaw zero. The robot moves through the whole sequence with real dynamics
(:meth:`Simulator.run`); the reached angle of each target is the pose at the
end of its hold. The deviation is reached minus desired along the swept axis;
the angles are the swing angles of the tip axis (where the tip points), and the
twist about the tip axis is reported separately. The tip position error is the
distance of the reached tip from where the disk chain puts it when bent evenly
to the target (:func:`~continuumlab.robot.constant_curvature.discrete_tip_position`,
the constant-curvature pose of the same arm): a tip can point right and sit in
the wrong place (a sagging backbone, an uneven bend).

A hold that did not settle, or that ends with a vertebra past its bend cone (the
dynamics' cones are stiff but compliant: a design whose cables push hard enough
presses through them), is flagged ``converged=False`` in the table, and
:func:`sweep` warns (:class:`RuntimeWarning`, one line per N) how many holds
were flagged and how far past the limit they ended.

The N's are independent robots: :func:`sweep` runs them on ``threads`` Python
threads (default one per core), each stepping in MuJoCo's C rollout with the GIL
released, so they share the cores; the result is the same bytes on 1 thread or many.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from continuumlab.controllers.base import Controller
from continuumlab.controllers.decoupled import baseline_controller
from continuumlab.errors import CommandError
from continuumlab.io import atomic_path
from continuumlab.robot.constant_curvature import discrete_tip_position
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.health import LIMIT_TOLERANCE_DEG, limit_excess_deg
from continuumlab.robot.kinematics import tilt_deg
from continuumlab.robot.simulator import Simulator, Trajectory

#: Largest sweep limit, degrees: a tip swing is at most 180°.
MAX_LIMIT_DEG = 180.0

#: Columns of ``sweep.csv``, in order.
SWEEP_COLUMNS = (
    "segments",
    "axis",
    "target_deg",
    "alpha_deg",
    "beta_deg",
    "deviation_deg",
    "cross_deg",
    "twist_deg",
    "tip_error_mm",
    "converged",
    "at_bend_limit",
)


def sweep_targets(limit_deg: float = 90.0, step_deg: float = 10.0) -> NDArray[np.float64]:
    """Targets of one axis: ``-limit, -limit + step, ..., +limit`` in degrees.

    Examples
    --------
    >>> sweep_targets(90, 10).size
    19
    >>> sweep_targets(30, 15).tolist()
    [-30.0, -15.0, 0.0, 15.0, 30.0]
    """
    for name, value in (("limit_deg", limit_deg), ("step_deg", step_deg)):
        if isinstance(value, bool) or not isinstance(value, int | float | np.number):
            raise CommandError(f"sweep {name} must be a number of degrees, got {value!r}")
        if not math.isfinite(value):
            raise CommandError(f"sweep {name} must be a finite number of degrees, got {value!r}")
    if not 0 < limit_deg <= MAX_LIMIT_DEG:
        raise CommandError(
            f"the sweep limit (limit_deg, --limit) must be > 0° and at most {MAX_LIMIT_DEG:g}° "
            f"(a tip swings at most 180°), got {limit_deg!r}"
        )
    if not (0 < step_deg <= limit_deg):
        raise CommandError(
            f"sweep step must be in (0, limit]; got step_deg={step_deg}, limit_deg={limit_deg}"
        )
    n = round(2 * limit_deg / step_deg)
    if not np.isclose(n * step_deg, 2 * limit_deg):
        raise CommandError(
            f"the sweep limit {limit_deg}° must be a multiple of the step {step_deg}°"
        )
    return np.linspace(-limit_deg, limit_deg, n + 1)


@dataclass
class SegmentSweep:
    """The sweep of one robot (one N): yaw phase then pitch phase in one run.

    Attributes
    ----------
    segments : int
        Number of segments N.
    targets : ndarray of shape (m, 2)
        Desired (alpha, beta) of each hold, degrees: the yaw targets first.
    axis : ndarray of shape (m,)
        ``"yaw"`` or ``"pitch"`` for each hold.
    trajectory : Trajectory
        The time history of the whole run.
    reference_tip_mm : ndarray of shape (m, 3)
        Tip of the evenly bent chain at each target (the position reference), mm.
    """

    segments: int
    targets: NDArray[np.float64]
    axis: NDArray[np.str_]
    trajectory: Trajectory
    reference_tip_mm: NDArray[np.float64]

    def limit_excess_deg(self, limit_deg: float) -> NDArray[np.float64]:
        """How far each hold's end pose passes the vertebrae's bend cone, degrees (m,).

        ``limit_deg`` is one vertebra's cone (``design.joint_limit_deg``); ≤ 0 is inside.
        """
        qpos = self.trajectory.end_poses.qpos
        return np.array([limit_excess_deg(tilt_deg(q), limit_deg) for q in qpos])

    def to_frame(self) -> pd.DataFrame:
        """One row per target, columns :data:`SWEEP_COLUMNS`."""
        end = self.trajectory.end_poses
        reached = np.column_stack([end.alpha, end.beta])
        on_axis = np.where(self.axis == "yaw", 0, 1)
        rows = np.arange(len(self.axis))
        desired = self.targets[rows, on_axis]
        return pd.DataFrame(
            {
                "segments": self.segments,
                "axis": self.axis,
                "target_deg": desired,
                "alpha_deg": reached[:, 0],
                "beta_deg": reached[:, 1],
                "deviation_deg": reached[rows, on_axis] - desired,
                # the angle that should have stayed zero: cross-coupling
                "cross_deg": reached[rows, 1 - on_axis],
                "twist_deg": np.asarray(end.twist_deg, dtype=float),
                "tip_error_mm": np.linalg.norm(end.tip_mm - self.reference_tip_mm, axis=1),
                "converged": np.asarray(end.converged, dtype=bool),
                "at_bend_limit": np.asarray(end.at_bend_limit, dtype=bool),
            },
            columns=list(SWEEP_COLUMNS),
        )


@dataclass
class SweepResult:
    """The validation sweep over several N.

    Attributes
    ----------
    runs : list of SegmentSweep
        One per number of segments, in the order swept.
    design : RobotDesign
        The design swept (its ``segments`` replaced by each N).
    controller_name : str
        Name of the controller that turned targets into tendon lengths.
    """

    runs: list[SegmentSweep]
    design: RobotDesign
    controller_name: str = "baseline"
    frame: pd.DataFrame = field(init=False)

    def __post_init__(self) -> None:
        self.frame = pd.concat([r.to_frame() for r in self.runs], ignore_index=True)

    def rms_deviation(self) -> pd.DataFrame:
        """Per N and axis: RMS and maximum |deviation| (deg), the largest |twist| (deg)
        and the RMS and maximum tip position error (mm)."""
        g = self.frame.groupby(["segments", "axis"])

        def rms(x: pd.Series) -> float:
            return float(np.sqrt(np.mean(np.square(x))))

        out = pd.DataFrame(
            {
                "rms_deg": g["deviation_deg"].apply(rms),
                "max_abs_deg": g["deviation_deg"].apply(lambda d: float(np.max(np.abs(d)))),
                "max_abs_twist_deg": g["twist_deg"].apply(lambda d: float(np.max(np.abs(d)))),
                "rms_tip_error_mm": g["tip_error_mm"].apply(rms),
                "max_tip_error_mm": g["tip_error_mm"].max().astype(float),
            }
        )
        return out.reset_index()

    def save_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write ``sweep.csv`` atomically."""
        with atomic_path(path) as tmp:
            self.frame.to_csv(tmp, index=False, float_format="%.4f")
        return Path(path)


def sweep(
    design: RobotDesign | None = None,
    segments: Iterable[int] = (1, 2, 3, 4),
    controller: Controller | None = None,
    limit_deg: float = 90.0,
    step_deg: float = 10.0,
    hold_s: float = 1.5,
    record_hz: float = 50.0,
    threads: int | None = None,
    progress: Callable[[int, int, str], None] | None = None,
) -> SweepResult:
    """Command a controller through the paper's validation sweep for each N.

    Parameters
    ----------
    design : RobotDesign, optional
        The robot; default the ``"tensegrity-spine"`` preset. Its segment count
        is replaced by each entry of ``segments``.
    segments : iterable of int
        Numbers of segments N to sweep.
    controller : Controller, optional
        Targets (n, 2) in degrees -> tendon lengths (n, 3) in mm; default
        :class:`DecoupledTransferFunction`, the paper's baseline.
    limit_deg, step_deg : float
        Targets from ``-limit_deg`` to ``limit_deg`` in steps of ``step_deg``.
    hold_s : float
        Seconds each command is held; the reached angle is the pose at the end
        (a hold at rest before its end is recorded, not stepped, to its end:
        :meth:`~continuumlab.robot.simulator.Simulator.run`).
    record_hz : float
        Sampling rate of the recorded time history.
    threads : int, optional
        Robots (N's) stepped at once, 1 to 64; default one per core. The results
        do not depend on it.
    progress : callable, optional
        Called as ``progress(done, total, "N = n")`` when each N is done.

    Returns
    -------
    SweepResult

    Raises
    ------
    CommandError
        A limit outside (0, 180]° or one whose commands leave the actuators' stroke
        (the message names ``limit_deg``), a step that does not divide it, or no
        segment counts.

    Warns
    -----
    RuntimeWarning
        Per N, when holds end unsettled or past the bend limit (flagged
        ``converged=False``); before a run expected to take minutes.
    """
    design = design or RobotDesign.preset("tensegrity-spine")
    controller = controller or baseline_controller(design)
    seg_list = _segment_list(segments)
    axis_targets = sweep_targets(limit_deg, step_deg)
    zeros = np.zeros_like(axis_targets)
    targets = np.concatenate(
        [np.column_stack([axis_targets, zeros]), np.column_stack([zeros, axis_targets])]
    )
    axis = np.array(["yaw"] * axis_targets.size + ["pitch"] * axis_targets.size)
    name = str(getattr(controller, "name", type(controller).__name__))
    commands = np.asarray(controller(targets), dtype=float)
    _check_stroke(commands, design, limit_deg, name)
    n_threads = _thread_count(threads, len(seg_list))
    sims = [Simulator(design.replace(segments=n)) for n in seg_list]

    def one(k: int) -> SegmentSweep:
        sim = sims[k]
        traj = sim.run(commands, hold_s=hold_s, record_hz=record_hz)
        reference = discrete_tip_position(
            targets, sim.design.n_vertebrae, sim.design.vertebra_spacing_mm
        )
        return SegmentSweep(seg_list[k], targets, axis, traj, reference)

    def report(done: int, k: int) -> None:
        if progress is not None:  # from this thread: a display need not be thread-safe
            progress(done, len(seg_list), f"N = {seg_list[k]}")

    slots: list[SegmentSweep | None] = [None] * len(seg_list)
    if n_threads == 1:
        for k in range(len(seg_list)):
            slots[k] = one(k)
            report(k + 1, k)
    else:
        # the largest robot first: a step costs about N², so it sets the wall time
        order = sorted(range(len(seg_list)), key=lambda k: -seg_list[k])
        with ThreadPoolExecutor(n_threads) as pool:
            futures = {pool.submit(one, k): k for k in order}
            for done, future in enumerate(as_completed(futures), start=1):
                k = futures[future]
                slots[k] = future.result()
                report(done, k)
    runs = [run for run in slots if run is not None]
    for run, sim in zip(runs, sims, strict=True):
        _warn_flagged(run, sim.design, hold_s)
    return SweepResult(runs=runs, design=design, controller_name=name)


def _thread_count(threads: int | None, jobs: int) -> int:
    """Threads for ``jobs`` independent robots: ``threads`` (1 to 64) or one per core."""
    if threads is None:
        return max(1, min(jobs, os.cpu_count() or 1))
    whole = isinstance(threads, int | np.integer) and not isinstance(threads, bool)
    if not whole or not 1 <= threads <= 64:
        raise CommandError(f"sweep threads must be a whole number from 1 to 64, got {threads!r}")
    return max(1, min(jobs, int(threads)))


def _segment_list(segments: Iterable[int]) -> list[int]:
    """The numbers of segments to sweep: whole numbers (the design checks the range)."""
    try:
        seg_list = list(segments)
    except TypeError:
        raise CommandError(f"segments must be a list of whole numbers, got {segments!r}") from None
    for n in seg_list:
        if isinstance(n, bool) or not isinstance(n, int | np.integer):
            raise CommandError(f"segments must be whole numbers (1 to 8), got {n!r}")
    if not seg_list:
        raise CommandError("sweep needs at least one number of segments")
    return [int(n) for n in seg_list]


def _check_angle(name: str, value: object) -> None:
    """An angle step or amplitude: a number of degrees > 0 and at most 180."""
    if (
        isinstance(value, bool)
        or not isinstance(value, int | float | np.integer | np.floating)
        or not 0 < float(value) <= MAX_LIMIT_DEG  # NaN fails too
    ):
        raise CommandError(
            f"{name} must be a number of degrees > 0 and at most {MAX_LIMIT_DEG:g}, got {value!r}"
        )


def _check_stroke(
    commands: NDArray[np.float64], design: RobotDesign, limit: float, name: str
) -> None:
    """Refuse a limit whose commands leave the actuators' stroke, naming the limit."""
    stroke = design.max_stroke_mm
    finite = np.isfinite(commands)
    largest = float(np.max(np.abs(commands[finite]))) if finite.any() else 0.0
    if largest > stroke:
        # the baseline is linear in the target: scale the limit down to the stroke
        allowed = limit * stroke / largest
        raise CommandError(
            f"the sweep limit ±{limit:g}° (limit_deg, --limit) needs tendon commands up to "
            f"{largest:.1f} mm from the {name} controller, beyond the actuator range "
            f"±{stroke:g} mm (max_stroke_mm); use a limit of at most about {allowed:.0f}°"
        )


def _warn_flagged(run: SegmentSweep, design: RobotDesign, hold_s: float) -> None:
    """One warning line for the holds of one N flagged not converged, and why."""
    end = run.trajectory.end_poses
    flagged = ~np.asarray(end.converged, dtype=bool)
    if not flagged.any():
        return
    why = "still moving at the end of the hold"
    limit = design.joint_limit_deg
    if limit is not None:
        excess = run.limit_excess_deg(limit)
        past = excess > LIMIT_TOLERANCE_DEG
        if past.any():
            moving = int((flagged & ~past).sum())
            why = (
                f"{int(past.sum())} end past the bend limit ({design.bend_limit_deg:g}° per "
                f"segment; a vertebra up to {float(excess.max()):.2f}° past its cone, where the "
                "real disks would stop)" + (f", {moving} still moving at the end" if moving else "")
            )
    warnings.warn(
        f"sweep N={run.segments}: {int(flagged.sum())} of {len(end)} holds of {hold_s:g} s "
        f"flagged converged=False: {why}",
        RuntimeWarning,
        stacklevel=3,
    )


@dataclass
class HysteresisLoop:
    """A slow out-and-back sweep of one axis with the static solve and its history.

    Attributes
    ----------
    segments : int
        Number of segments N.
    axis : str
        ``"yaw"`` or ``"pitch"``.
    command_deg : ndarray of shape (m,)
        Commanded angle along the axis at each step (out from 0 to the amplitude,
        then back to 0), degrees.
    reached_deg : ndarray of shape (m,)
        Reached angle along the axis at each step, degrees.
    frictionless_deg : ndarray of shape (m,)
        The same commands on the robot without friction, degrees.
    """

    segments: int
    axis: str
    command_deg: NDArray[np.float64]
    reached_deg: NDArray[np.float64]
    frictionless_deg: NDArray[np.float64]

    def band_deg(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Commands visited both ways and the band there (way back − way out), degrees."""
        k = int(np.argmax(self.command_deg))
        out_c, out_r = self.command_deg[: k + 1], self.reached_deg[: k + 1]
        back_c, back_r = self.command_deg[k:][::-1], self.reached_deg[k:][::-1]
        common = np.intersect1d(np.round(out_c, 9), np.round(back_c, 9))
        out_at = np.interp(common, out_c, out_r)
        back_at = np.interp(common, back_c, back_r)
        return common, back_at - out_at

    def band_width_deg(self) -> float:
        """Widest gap between the way back and the way out, degrees."""
        return float(np.max(np.abs(self.band_deg()[1])))


def hysteresis(
    design: RobotDesign | None = None,
    segments: Iterable[int] = (1, 2, 3, 4),
    axis: str = "yaw",
    controller: Controller | None = None,
    amplitude_deg: float | None = None,
    step_deg: float = 2.5,
) -> list[HysteresisLoop]:
    """Slow out-and-back sweeps of the commanded angle, each pose settled from the last.

    Quasi-static: every command is held until at rest (the static solve with the
    previous pose as the start state), so the loop shows the friction band alone,
    without dynamic lag.

    Parameters
    ----------
    design : RobotDesign, optional
        Default the ``"tensegrity-spine-friction"`` preset.
    segments : iterable of int
        Numbers of segments N.
    axis : {"yaw", "pitch"}
        The commanded angle; the other stays zero.
    controller : Controller, optional
        Default the paper's baseline.
    amplitude_deg : float, optional
        Turning point of the sweep; default 20° per segment (inside the bend limit).
    step_deg : float
        Command step, degrees.

    Returns
    -------
    list of HysteresisLoop
    """
    if axis not in ("yaw", "pitch"):
        raise CommandError(f"axis must be 'yaw' or 'pitch', got {axis!r}")
    _check_angle("step_deg", step_deg)
    if amplitude_deg is not None:
        _check_angle("amplitude_deg", amplitude_deg)
    segments = _segment_list(segments)
    design = design or RobotDesign.preset("tensegrity-spine-friction")
    controller = controller or baseline_controller(design)
    col = 0 if axis == "yaw" else 1
    loops = []
    for n in segments:
        amp = float(amplitude_deg) if amplitude_deg is not None else 20.0 * n
        up = np.arange(0.0, amp + 1e-9, step_deg)
        command = np.concatenate([up, up[::-1][1:]])
        targets = np.zeros((len(command), 2))
        targets[:, col] = command
        L = np.asarray(controller(targets), dtype=float)
        d = design.replace(segments=int(n))
        sim = Simulator(d)
        pose = sim.settle(L[0])
        reached = [pose.angles[col]]
        for row in L[1:]:
            pose = sim.settle(row, start=pose)
            reached.append(pose.angles[col])
        free = Simulator(d.replace(tendon_friction_coefficient=0.0)).settle_many(L)
        loops.append(
            HysteresisLoop(
                segments=int(n),
                axis=axis,
                command_deg=command,
                reached_deg=np.array(reached),
                frictionless_deg=free.angles[:, col],
            )
        )
    return loops
