"""The inverse solve: tendon commands that make the robot reach given tip angles.

For every target (yaw, pitch) at once, Broyden's method in the two unknowns
c, the *commanded* angles of a linear law L = M·c (:class:`CommandMap`): it
starts at c = target with the identity as Jacobian and improves both with
Broyden updates, batched through ``settle_many``, so each iteration costs one
settle per unfinished target. A target whose error stays above ``tol_deg``
(bend limit, buckling, stroke limit) is returned with ``reachable = False``.

The law M. The paper's three-tendon robot (the default routing, or a robot
without a design) uses the paper's baseline exactly (L1 + L2 + L3 = 0). Any
other routing has more tendons than the task's two dimensions (tip yaw and
pitch), and the redundancy is resolved by one rule: **the cables' length
changes are those of a uniform constant-curvature bend of the whole robot by
c** (every segment bent by c/N; a tendon ending on segment e changes by e/N of a
full-length tendon's r·θ), i.e. M is
:func:`~continuumlab.robot.constant_curvature.uniform_influence`. Broyden
corrects only c, so the n − 2 free directions stay on that rule: for one segment
it is the length change of least norm that the constant-curvature law maps to the
bend c (antagonistic tendons move by equal and opposite amounts: 0°/180° pulled
and released alike; no common pull, so the pretension stays as designed); for
several segments, the least-norm change among those bending every segment
alike. Per-section targets are not offered: the task stays the tip. The
design's drive (spool scale, length offset, slack) turns the lengths into
commands in the data's units (:meth:`TendonDrive.commands
<continuumlab.robot.routing.TendonDrive.commands>`), and the stroke limit is
kept on the drive's pull.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.controllers.decoupled import COEFFICIENTS
from continuumlab.errors import ContinuumLabError
from continuumlab.robot.constant_curvature import uniform_influence
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.protocols import PoseBatch, SettlesMany
from continuumlab.robot.routing import TendonDrive
from continuumlab.validation import check_count, check_targets

#: L = BASELINE @ c: the paper's decoupled transfer function as a (3, 2) matrix (mm/deg).
BASELINE = COEFFICIENTS


@dataclass(frozen=True)
class CommandMap:
    """How the inverse solve's two commanded angles become tendon commands.

    Attributes
    ----------
    matrix : ndarray of shape (n_tendons, 2)
        M in L = M·c, mm per degree: the cables' length changes of commanded angles c.
    drive : TendonDrive or None
        The design's command path (None: commands are the lengths, mm).
    lower, upper : ndarray of shape (n_tendons,)
        Range of each cable's length change that keeps the drive's pull within the
        stroke, mm (a pull also takes up the slack).
    """

    matrix: NDArray[np.float64]
    drive: TendonDrive | None
    lower: NDArray[np.float64]
    upper: NDArray[np.float64]

    def lengths(self, c: NDArray[np.float64]) -> NDArray[np.float64]:
        """Cable length changes (n, n_tendons) mm of commanded angles c (n, 2) deg.

        Elementwise, so every process rounds it alike (see :func:`_newton_step`).
        """
        c = np.asarray(c, dtype=float)
        M = self.matrix
        return c[:, 0, None] * M[None, :, 0] + c[:, 1, None] * M[None, :, 1]

    def commands(self, c: NDArray[np.float64]) -> NDArray[np.float64]:
        """Commands (n, n_tendons) in the data's units of commanded angles c (n, 2) deg."""
        L = self.lengths(c)
        return L if self.drive is None else self.drive.commands(L)


def command_map(sim: object) -> CommandMap:
    """The :class:`CommandMap` of a robot: the paper's baseline or its routing's law."""
    design = getattr(sim, "design", None)
    stroke = _stroke_mm(sim)
    if not isinstance(design, RobotDesign) or design.default_routing:
        drive = None if design is None or design.drive.identity else design.drive
        matrix = BASELINE
    else:
        drive = None if design.drive.identity else design.drive
        matrix = uniform_influence(design.tendon_layout, design.segments)
    n_t = len(matrix)
    slack = np.zeros(n_t) if drive is None else drive.slack
    return CommandMap(matrix, drive, -(stroke - slack), np.full(n_t, stroke))


@dataclass
class InverseSolution:
    """Tendon lengths that reach each target, and how well they do.

    Attributes
    ----------
    targets : ndarray of shape (n, 2)
        Target yaw and pitch (deg).
    commands : ndarray of shape (n, 2)
        Commanded angles of the law (:class:`CommandMap`) that reach them (deg).
    L : ndarray of shape (n, n_tendons)
        Tendon commands in the data's units (mm unless the design's drive says
        otherwise) of those angles: ``BASELINE @ commands`` for the paper's robot
        (they sum to zero).
    reached : ndarray of shape (n, 2)
        Tip angles the robot settled at (deg).
    error_deg : ndarray of shape (n,)
        Distance from target to reached angles (deg).
    converged, buckled, at_bend_limit : ndarray of bool, shape (n,)
        The simulator's flags at the final pose.
    reachable : ndarray of bool, shape (n,)
        ``error_deg <= tol`` and converged and not buckled.
    settles : ndarray of int, shape (n,)
        Settles spent on each target.
    twist_deg : ndarray of shape (n,)
        Twist of the tip about its own axis at the returned pose (deg), as the
        simulator reports it (0 where the robot model has none).
    tip_axis : ndarray of shape (n, 3)
        The tip's z axis in the base frame at the returned pose (unit vector).
    tip_mm : ndarray of shape (n, 3)
        Tip position in the base frame at the returned pose (mm).
    jacobian : ndarray of shape (n, 2, 2)
        Broyden estimate of d(reached)/d(commands) (dimensionless) after the
        last iteration, i.e. at the last iterate, which is not always
        ``commands`` (the best iterate is returned). Good enough as a first
        guess for a nearby solve, which is what the collector uses it for.
    """

    targets: NDArray[np.float64]
    commands: NDArray[np.float64]
    L: NDArray[np.float64]
    reached: NDArray[np.float64]
    error_deg: NDArray[np.float64]
    converged: NDArray[np.bool_]
    buckled: NDArray[np.bool_]
    at_bend_limit: NDArray[np.bool_]
    reachable: NDArray[np.bool_]
    settles: NDArray[np.int64]
    twist_deg: NDArray[np.float64]
    tip_axis: NDArray[np.float64]
    tip_mm: NDArray[np.float64]
    jacobian: NDArray[np.float64]

    def as_arrays(self) -> dict[str, NDArray[Any]]:
        return dict(self.__dict__)


def solve_targets(
    sim: SettlesMany,
    targets: ArrayLike,
    *,
    start: Any = None,
    commands0: ArrayLike | None = None,
    jacobian0: ArrayLike | None = None,
    tol_deg: float = 0.05,
    max_iter: int = 12,
    max_step_deg: float = 45.0,
) -> InverseSolution:
    """Find, for every target at once, tendon lengths that make the robot reach it.

    Broyden's method in the two commanded angles of the law (the paper's baseline,
    or the routing's uniform bend: see the module), batched: each iteration settles all
    unfinished targets in one ``settle_many`` call. Every target's iterates
    depend on that target alone, so the answer does not depend on the batch.

    Parameters
    ----------
    sim : SettlesMany
        A :class:`~continuumlab.robot.simulator.Simulator` or any robot with
        ``settle_many(L, start=None)`` returning a
        :class:`~continuumlab.robot.protocols.PoseBatch`.
    targets : array_like of shape (n, 2)
        Target yaw and pitch (deg).
    start : poses, optional
        State each target is approached from (friction makes it matter); the
        settled state at rest when omitted.
    commands0 : array_like of shape (n, 2), optional
        First guess of the commanded angles (deg); default the targets
        themselves, i.e. the baseline transfer function.
    jacobian0 : array_like of shape (n, 2, 2), optional
        First Jacobian estimate; default the identity (the baseline's).
    tol_deg : float
        A target is reached when the tip is within this angle of it (deg, > 0).
    max_iter : int
        Most Broyden iterations per target (>= 1; settles = 1 + iterations).
    max_step_deg : float
        Largest change of the commanded angles in one iteration (deg).

    Returns
    -------
    InverseSolution

    Examples
    --------
    >>> robot = AffineRobot(gain=[[0.8, 0.1], [-0.05, 0.9]], offset_deg=[-3.0, 1.0])
    >>> sol = solve_targets(robot, [[20.0, -10.0]], tol_deg=1e-9)
    >>> np.allclose(sol.commands, robot.inverse([[20.0, -10.0]])), bool(sol.reachable[0])
    (True, True)
    """
    check_solver(tol_deg, max_iter)
    return _broyden(sim, targets, start, commands0, jacobian0, tol_deg, max_iter, max_step_deg)


def settle_at(
    sim: SettlesMany,
    targets: ArrayLike,
    commands: ArrayLike,
    *,
    tol_deg: float = 0.05,
) -> InverseSolution:
    """Settle the baseline commands (n, 2) deg once and score them against ``targets``.

    :func:`solve_targets` without a single iteration (one settle per target):
    for targets already known to be out of reach, where only the pose at a
    given command is wanted.
    """
    check_solver(tol_deg, 1)
    return _broyden(sim, targets, None, commands, None, tol_deg, 0, 45.0)


def _broyden(
    sim: SettlesMany,
    targets: ArrayLike,
    start: Any,
    commands0: ArrayLike | None,
    jacobian0: ArrayLike | None,
    tol_deg: float,
    max_iter: int,
    max_step_deg: float,
) -> InverseSolution:
    """The solve of :func:`solve_targets` (arguments checked), ``max_iter`` >= 0."""
    t, _ = check_targets(targets, allow_single=False)
    n = len(t)
    c = t.copy() if commands0 is None else np.array(commands0, dtype=float).reshape(n, 2)
    J = (
        np.repeat(np.eye(2)[None], n, axis=0)
        if jacobian0 is None
        else np.array(jacobian0, dtype=float).reshape(n, 2, 2)
    )
    cmap = command_map(sim)
    c = _clip_to_stroke(np.zeros_like(c), c, cmap)
    settles = np.zeros(n, dtype=np.int64)

    a, flags = _settle(sim, cmap, c, start, np.arange(n))
    settles += 1
    r = t - a
    err = np.hypot(r[:, 0], r[:, 1])
    best = {
        "c": c.copy(),
        "a": a.copy(),
        "err": err.copy(),
        **{k: v.copy() for k, v in flags.items()},
    }
    damping = np.ones(n)
    stall = np.zeros(n, dtype=np.int64)
    active = err > tol_deg
    for _ in range(max_iter):
        idx = np.flatnonzero(active)
        if not len(idx):
            break
        step = _newton_step(J[idx], r[idx])
        norm = np.hypot(step[:, 0], step[:, 1])
        step *= (damping[idx] * np.minimum(1.0, max_step_deg / np.maximum(norm, 1e-300)))[:, None]
        c_new = _clip_to_stroke(c[idx], c[idx] + step, cmap)
        dc = c_new - c[idx]
        a_new, fl = _settle(sim, cmap, c_new, start, idx)
        settles[idx] += 1
        da = a_new - a[idx]
        # Good Broyden update: the secant condition J dc = da, least change in J.
        den = dc[:, 0] * dc[:, 0] + dc[:, 1] * dc[:, 1]
        ok = den > 1e-24
        corr = (da - rowwise(J[idx], dc)) / np.where(ok, den, 1.0)[:, None]
        J[idx] += np.where(ok[:, None, None], corr[:, :, None] * dc[:, None, :], 0.0)
        r_new = t[idx] - a_new
        e_new = np.hypot(r_new[:, 0], r_new[:, 1])
        # Damping: halve the step after an increase of the error, relax it after a decrease.
        up = e_new > err[idx]
        damping[idx] = np.where(up, damping[idx] * 0.5, np.minimum(1.0, damping[idx] * 2.0))
        better = e_new < best["err"][idx]
        gain = e_new < 0.8 * best["err"][idx]
        stall[idx] = np.where(gain, 0, stall[idx] + 1)
        bi = idx[better]
        best["c"][bi], best["a"][bi], best["err"][bi] = c_new[better], a_new[better], e_new[better]
        for k, v in fl.items():
            best[k][bi] = v[better]
        c[idx], a[idx], r[idx], err[idx] = c_new, a_new, r_new, e_new
        # A target stops when reached, or after three iterations without real progress
        # (saturated at a bend or stroke limit, or the Jacobian lost rank there).
        active[idx] = (best["err"][idx] > tol_deg) & (stall[idx] < 3) & (dc.any(axis=1) | better)

    reachable = (best["err"] <= tol_deg) & best["converged"] & ~best["buckled"]
    return InverseSolution(
        targets=t,
        commands=best["c"],
        L=cmap.commands(best["c"]),
        reached=best["a"],
        error_deg=best["err"],
        converged=best["converged"],
        buckled=best["buckled"],
        at_bend_limit=best["at_bend_limit"],
        reachable=reachable,
        settles=settles,
        twist_deg=best["twist_deg"],
        tip_axis=best["tip_axis"],
        tip_mm=best["tip_mm"],
        jacobian=J,
    )


def _newton_step(J: NDArray[np.float64], r: NDArray[np.float64]) -> NDArray[np.float64]:
    """Solve J s = r per target, Levenberg-regularised where J is near singular.

    Written out for 2 x 2 (normal equations, then Cramer's rule): elementwise
    arithmetic rounds the same in every process, whereas BLAS and LAPACK may
    not (thread count, memory alignment), and the collection's bytes must not
    depend on where a chunk ran.
    """
    a, b, c, d = J[:, 0, 0], J[:, 0, 1], J[:, 1, 0], J[:, 1, 1]
    # JᵀJ = [[p, q], [q, t]], Jᵀr = [u, v]
    p, q, t = a * a + c * c, a * b + c * d, b * b + d * d
    u, v = a * r[:, 0] + c * r[:, 1], b * r[:, 0] + d * r[:, 1]
    lam = 1e-6 * (p + t) + 1e-12
    p, t = p + lam, t + lam
    det = p * t - q * q
    return np.column_stack([(t * u - q * v) / det, (p * v - q * u) / det])


def baseline_lengths(c: NDArray[np.float64]) -> NDArray[np.float64]:
    """``c @ BASELINE.T``: tendon lengths (n, 3) mm of commanded angles c (n, 2) deg.

    Elementwise, so every process rounds it alike (see :func:`_newton_step`).
    """
    c = np.asarray(c, dtype=float)
    return c[:, 0, None] * BASELINE[None, :, 0] + c[:, 1, None] * BASELINE[None, :, 1]


def rowwise(J: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``J[i] @ x[i]`` for (n, 2, 2) and (n, 2), elementwise."""
    return J[:, :, 0] * x[:, 0, None] + J[:, :, 1] * x[:, 1, None]


def _clip_to_stroke(c0: NDArray[np.float64], c1: NDArray[np.float64], cmap: CommandMap):
    """Shorten the move c0 -> c1 so no tendon's pull leaves the stroke (mm)."""
    L0, L1 = cmap.lengths(c0), cmap.lengths(c1)
    dL = L1 - L0
    hi, lo = cmap.upper, cmap.lower
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(dL > 0, (hi - L0) / dL, np.where(dL < 0, (lo - L0) / dL, np.inf))
    s = np.clip(np.min(room, axis=1), 0.0, 1.0)
    # 0.999: stay strictly inside, where the simulator accepts the command.
    s = np.where(s < 1.0, 0.999 * s, 1.0)
    return c0 + s[:, None] * (c1 - c0)


def _stroke_mm(sim: object) -> float:
    """Largest tendon command the simulator accepts (mm); no limit when it names none."""
    design = getattr(sim, "design", None)
    stroke = getattr(design, "max_stroke_mm", None) or getattr(sim, "max_stroke_mm", None)
    return 1e9 if stroke is None else float(stroke)


def _settle(
    sim: SettlesMany,
    cmap: CommandMap,
    c: NDArray[np.float64],
    start: Any,
    idx: NDArray[np.int64],
) -> tuple[NDArray[np.float64], dict[str, NDArray[Any]]]:
    """Settle commanded angles c (deg); return reached angles, flags and pose.

    The second dict holds the flags and the pose fields the dataset records
    (:func:`pose_fields`), each indexed like ``c``.
    """
    L = cmap.commands(c)
    if start is None:
        poses = sim.settle_many(L)
    else:
        poses = sim.settle_many(L, start=_subset(start, idx))
    a = np.asarray(poses.angles, dtype=float).reshape(len(c), 2)
    flags: dict[str, NDArray[Any]] = {
        k: np.asarray(getattr(poses, k), dtype=bool).reshape(len(c))
        for k in ("converged", "buckled", "at_bend_limit")
    }
    flags.update(pose_fields(poses, len(c)))
    return a, flags


def pose_fields(poses: PoseBatch, n: int) -> dict[str, NDArray[np.float64]]:
    """The settled pose beyond (α, β) that a dataset records: twist, tip axis, tip position.

    Parameters
    ----------
    poses : Poses-like
        ``settle_many``'s result for ``n`` commands: ``twist_deg`` (n,) deg,
        ``tip_axis`` (n, 3) unit vectors, ``tip_mm`` (n, 3) mm.
    n : int
        Batch size.

    Returns
    -------
    dict
        ``twist_deg`` (n,), ``tip_axis`` (n, 3) and ``tip_mm`` (n, 3), float64.
    """
    return {
        "twist_deg": np.asarray(poses.twist_deg, dtype=float).reshape(n),
        "tip_axis": np.asarray(poses.tip_axis, dtype=float).reshape(n, 3),
        "tip_mm": np.asarray(poses.tip_mm, dtype=float).reshape(n, 3),
    }


def _subset(poses: Any, idx: NDArray[np.int64]) -> Any:
    """The poses at positions idx: the same batch type with every field indexed."""
    idx = np.asarray(idx)
    if dataclasses.is_dataclass(poses):
        fields = {f.name: getattr(poses, f.name)[idx] for f in dataclasses.fields(poses)}
        batch_type: Any = type(poses)
        return batch_type(**fields)
    return poses[idx]


def check_solver(tol_deg: float, max_iter: int) -> None:
    """The inverse solve's settings: a tolerance <= 0 would make every target unreachable."""
    number = isinstance(tol_deg, int | float | np.integer | np.floating)
    if isinstance(tol_deg, bool) or not number or not (np.isfinite(tol_deg) and tol_deg > 0):
        raise ContinuumLabError(f"tol_deg must be a finite angle > 0 (deg), got {tol_deg!r}")
    check_count("max_iter", max_iter)
