"""Collect a dataset: drive the simulated robot to targets and measure it.

For every target (yaw, pitch) the collector finds the tendon lengths that make
the robot reach it: an inverse solve, batched over all targets of a chunk
through ``settle_many``. The two unknowns are the *commanded* angles c of the
paper's baseline (L = baseline(c), which keeps L1 + L2 + L3 = 0); it starts at
c = target (exactly the baseline transfer function) with the baseline's
Jacobian, the identity, and improves both with Broyden updates, so each
iteration costs one settle per unfinished target. A well-spread quarter of the
targets is solved first; every other target then starts from the correction
interpolated between its solved neighbours (and the nearest one's Jacobian),
which cuts the settles per target by about a quarter on the default robot
(3.2 -> 2.4); where that seed misses, the baseline seed is tried too, so no
target is lost to it. A target whose error stays
above ``tol_deg`` (bend limit, buckling, stroke limit) is kept with
``reachable = False`` — its rows record where the robot actually went — and is
listed in the metadata; it is never fitted as if reached.

Then ``repeats`` measurements per target follow the design's paths (one path
per repeat). Measured angles = reached angles + motion-capture noise; recorded
lengths = solved lengths + encoder noise. With tendon friction the approach
matters: each repeat approaches its target from the previous target on its path
and is solved again from there, so repeats of a target differ in their lengths
(hysteresis). Without friction the first solve is reused. The history this
carries is one move deep; :func:`collect` says exactly what the start state is.

Work is cut into fixed chunks, each with its own seed, so the result is the
same bytes serially or on any number of processes; every finished chunk is
written to the checkpoint folder (atomically), and a rerun with the same
arguments continues where an interrupted one stopped.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import json
import logging
import os
import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from continuumlab import __version__
from continuumlab.controllers.decoupled import DecoupledTransferFunction
from continuumlab.data.dataset import Dataset
from continuumlab.data.designs import ForwardDesign, GridDesign, TargetDesign
from continuumlab.data.noise import Noise
from continuumlab.errors import ContinuumLabError, DatasetError
from continuumlab.io import atomic_path
from continuumlab.parallel import check_workers, imap

log = logging.getLogger(__name__)

#: L = BASELINE @ c: the paper's decoupled transfer function as a (3, 2) matrix (mm/deg).
BASELINE = DecoupledTransferFunction()(np.eye(2)).T
_BASELINE_PINV = np.linalg.pinv(BASELINE)
#: Chunk size (targets or rows) of the work and of the checkpoints.
CHUNK = 64
#: Defaults of :func:`collect` and :func:`collect_forward` (frozen, so safe to share).
DEFAULT_GRID = GridDesign(step=10)
DEFAULT_FORWARD = ForwardDesign()
DEFAULT_NOISE = Noise()


# ---------------------------------------------------------------------------
# the inverse solve
# ---------------------------------------------------------------------------


@dataclass
class InverseSolution:
    """Tendon lengths that reach each target, and how well they do.

    Attributes
    ----------
    targets : ndarray of shape (n, 2)
        Target yaw and pitch (deg).
    commands : ndarray of shape (n, 2)
        Commanded angles of the baseline law that reach them (deg).
    L : ndarray of shape (n, 3)
        Tendon length changes (mm), ``BASELINE @ commands``; they sum to zero.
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
    jacobian: NDArray[np.float64]

    def as_arrays(self) -> dict[str, NDArray[Any]]:
        return dict(self.__dict__)


def solve_targets(
    sim: Any,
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

    Broyden's method in the two commanded angles of the baseline law (so the
    lengths stay on the sum-zero plane), batched: each iteration settles all
    unfinished targets in one ``settle_many`` call. Every target's iterates
    depend on that target alone, so the answer does not depend on the batch.

    Parameters
    ----------
    sim : Simulator-like
        Has ``settle_many(L, start=None)`` returning poses with ``angles``
        (n, 2) deg and boolean ``converged``, ``buckled``, ``at_bend_limit``.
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
    _check_solver(tol_deg, max_iter)
    t = _as_targets(targets)
    n = len(t)
    c = t.copy() if commands0 is None else np.array(commands0, dtype=float).reshape(n, 2)
    J = (
        np.repeat(np.eye(2)[None], n, axis=0)
        if jacobian0 is None
        else np.array(jacobian0, dtype=float).reshape(n, 2, 2)
    )
    stroke = _stroke_mm(sim)
    c = _clip_to_stroke(np.zeros_like(c), c, stroke)
    settles = np.zeros(n, dtype=np.int64)

    a, flags = _settle(sim, c, start, np.arange(n))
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
        c_new = _clip_to_stroke(c[idx], c[idx] + step, stroke)
        dc = c_new - c[idx]
        a_new, fl = _settle(sim, c_new, start, idx)
        settles[idx] += 1
        da = a_new - a[idx]
        # Good Broyden update: the secant condition J dc = da, least change in J.
        den = np.einsum("ij,ij->i", dc, dc)
        ok = den > 1e-24
        corr = (da - np.einsum("ijk,ik->ij", J[idx], dc)) / np.where(ok, den, 1.0)[:, None]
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
        L=best["c"] @ BASELINE.T,
        reached=best["a"],
        error_deg=best["err"],
        converged=best["converged"],
        buckled=best["buckled"],
        at_bend_limit=best["at_bend_limit"],
        reachable=reachable,
        settles=settles,
        jacobian=J,
    )


def _newton_step(J: NDArray[np.float64], r: NDArray[np.float64]) -> NDArray[np.float64]:
    """Solve J s = r per target, Levenberg-regularised where J is near singular."""
    JT = np.transpose(J, (0, 2, 1))
    JTJ = JT @ J
    lam = 1e-6 * np.trace(JTJ, axis1=1, axis2=2)[:, None, None] + 1e-12
    rhs = np.einsum("ijk,ik->ij", JT, r)[:, :, None]
    return np.linalg.solve(JTJ + lam * np.eye(2), rhs)[..., 0]


def _clip_to_stroke(c0: NDArray[np.float64], c1: NDArray[np.float64], stroke: float):
    """Shorten the move c0 -> c1 so no tendon command exceeds ±stroke (mm)."""
    L0, L1 = c0 @ BASELINE.T, c1 @ BASELINE.T
    dL = L1 - L0
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(dL > 0, (stroke - L0) / dL, np.where(dL < 0, (-stroke - L0) / dL, np.inf))
    s = np.clip(np.min(room, axis=1), 0.0, 1.0)
    # 0.999: stay strictly inside, where the simulator accepts the command.
    s = np.where(s < 1.0, 0.999 * s, 1.0)
    return c0 + s[:, None] * (c1 - c0)


def _stroke_mm(sim: Any) -> float:
    design = getattr(sim, "design", None)
    return float(getattr(design, "max_stroke_mm", None) or getattr(sim, "max_stroke_mm", 1e9))


def _settle(sim: Any, c: NDArray[np.float64], start: Any, idx: NDArray[np.int64]):
    """Settle commands c (baseline angles, deg); return reached angles and flags."""
    L = c @ BASELINE.T
    if start is None:
        poses = sim.settle_many(L)
    else:
        poses = sim.settle_many(L, start=_subset(start, idx))
    a = np.asarray(poses.angles, dtype=float).reshape(len(c), 2)
    flags = {
        k: np.asarray(getattr(poses, k), dtype=bool).reshape(len(c))
        for k in ("converged", "buckled", "at_bend_limit")
    }
    return a, flags


def _subset(poses: Any, idx: NDArray[np.int64]) -> Any:
    """The poses at positions idx: the same batch type with every field indexed."""
    idx = np.asarray(idx)
    if dataclasses.is_dataclass(poses):
        fields = {f.name: getattr(poses, f.name)[idx] for f in dataclasses.fields(poses)}
        return type(poses)(**fields)
    return poses[idx]


def _as_targets(targets: ArrayLike) -> NDArray[np.float64]:
    t = np.asarray(targets, dtype=float)
    if t.ndim != 2 or t.shape[1] != 2:
        raise ContinuumLabError(f"targets must have shape (n, 2), got {t.shape}")
    if not np.isfinite(t).all():
        raise ContinuumLabError("targets contain NaN or infinite values")
    return t


# ---------------------------------------------------------------------------
# collection
# ---------------------------------------------------------------------------


def path_dependent(sim: Any) -> bool:
    """True when the robot's state depends on its history (tendon friction > 0)."""
    flag = getattr(sim, "path_dependent", None)
    if flag is not None:
        return bool(flag)
    return float(getattr(getattr(sim, "design", None), "tendon_friction_N", 0.0) or 0.0) > 0.0


def collect(
    sim: Any,
    design: TargetDesign = DEFAULT_GRID,
    repeats: int = 5,
    noise: Noise = DEFAULT_NOISE,
    seed: int = 0,
    workers: int = 1,
    checkpoint: str | os.PathLike[str] | None = None,
    progress: bool = True,
    *,
    tol_deg: float = 0.05,
    max_iter: int = 12,
    approach: str = "auto",
    client: Any = None,
) -> Dataset:
    """Drive the robot to every target of ``design`` and measure it ``repeats`` times.

    Parameters
    ----------
    sim : Simulator
        The robot (``settle_many(L, start=None)``; its ``design`` goes into the metadata).
    design : GridDesign, SobolDesign, LatinHypercubeDesign or TrajectoryDesign
        The targets (deg) and the path of each repeat through them.
    repeats : int
        Measurements per target (>= 1). Two or more give the noise floor.
    noise : Noise
        Measurement noise on angles (deg) and lengths (mm).
    seed : int
        Seed of every random draw (noise); the same seed gives the same bytes,
        for any ``workers``.
    workers : int
        Local processes to use (1: this process).
    checkpoint : path-like, optional
        Folder for finished chunks. Rerun with the same arguments and the same
        folder to continue an interrupted collection. Left in place; delete it
        (or use :func:`remove_checkpoint`) once the dataset is saved.
    progress : bool
        Show a Rich progress bar with rate and time remaining.
    tol_deg : float
        Angle within which a target counts as reached (deg, > 0).
    max_iter : int
        Most Broyden iterations per target (>= 1).
    approach : {"auto", "path", "rest"}
        How repeats approach their target: "path" re-solves each repeat from
        the previous target on its path (friction makes this differ), "rest"
        reuses the first solve, "auto" is "path" when the robot has tendon friction.
        See Notes for the exact start state.
    client : distributed.Client, optional
        Run the chunks on a Dask cluster.

    Returns
    -------
    Dataset
        ``repeats`` rows per target, in path order; unreachable targets kept
        with ``reachable = False`` and listed in ``meta["unreachable_targets"]``.

    Notes
    -----
    Start state of each measurement. Phase 1 solves every target once from
    rest (the robot settled at L = 0), giving lengths L_rest(t). With
    ``approach="rest"`` every repeat of target t reuses that solve: its rows
    differ only by the measurement noise. With ``approach="path"`` the row at
    step k of repeat r, for target t = path_r[k], starts from the pose the
    robot settles at when the lengths L_rest(path_r[k-1]) of the *previous*
    target are applied *from rest* (step 0: the rest pose itself); every
    Broyden iteration of its re-solve settles from that same start pose.

    So the data carry a history one move deep: rest -> previous target's
    from-rest lengths -> this target. They do not carry the robot's real state
    along the path: not the lengths re-solved for the previous row, not the
    state it was left in after being measured, nor any move before it. Friction
    effects that need a longer history (hysteresis loops, drift along a
    trajectory) are not in the data.

    Examples
    --------
    >>> robot = AffineRobot(gain=[[0.9, 0.0], [0.0, 0.9]], limit_deg=50.0)
    >>> ds = collect(robot, GridDesign(step=30), repeats=2, progress=False)
    >>> len(ds), ds.summary()["reachable_share"] < 1.0   # the corners are out of reach
    (98, True)
    """
    use_path = _check_run(sim, workers, repeats, approach)
    _check_solver(tol_deg, max_iter)
    targets = _as_targets(design.targets())
    paths = design.paths(repeats)
    n_t = len(targets)
    parallel = workers > 1 or client is not None
    sim_ref = _SimSpec.of(sim) if parallel else sim
    settings = {"tol_deg": tol_deg, "max_iter": max_iter}
    key = _run_key("collect", sim, design, repeats, noise, seed, use_path, **settings)
    store = _Checkpoint(checkpoint, key)

    # Phase 1: the inverse solve of every target, from rest. First a well-spread quarter of
    # them from the baseline; then the rest, each seeded with the commands interpolated from
    # its solved neighbours and the Jacobian of the nearest: fewer settles per target.
    first, rest = _seeding_split(targets)
    n_rows = sum(len(p) for p in paths)
    with _Progress(progress) as bar:
        task_id = bar.add("solving targets", n_t, 0)
        sol1 = _solve_phase(
            store, "solve", sim_ref, targets[first], None, settings, workers, client, bar, task_id
        )
        seeds = _neighbour_seeds(targets[first], sol1, targets[rest])
        sol2 = _solve_phase(
            store, "refine", sim_ref, targets[rest], seeds, settings, workers, client, bar, task_id
        )
        sol = {}
        for k in sol1:
            v = np.empty((n_t, *sol1[k].shape[1:]), dtype=sol1[k].dtype)
            v[first], v[rest] = sol1[k], sol2[k]
            sol[k] = v
        row_tasks = []
        for rk, tid, prev, chunk_seed in _path_chunks(paths, noise, seed):
            row_tasks.append(
                {
                    "kind": "rows",
                    "sim": sim_ref if use_path else None,
                    "repeat": rk[:, 0],
                    "step": rk[:, 1],
                    "target_id": tid,
                    "prev_id": prev,
                    "sol": {k: v[tid] for k, v in sol.items()},
                    "prev_L": np.where(prev[:, None] >= 0, sol["L"][np.maximum(prev, 0)], 0.0),
                    "noise": noise.to_dict(),
                    "seed": chunk_seed,
                    **settings,
                }
            )
        rows = _run_phase(
            store, "rows", row_tasks, workers, client, bar, bar.add("measuring", n_rows, 0)
        )
    frame = _frame(rows)
    # A target counts as reached when every one of its measurements reached it.
    reached_all = frame.groupby("target_id")["reachable"].all()
    unreachable = reached_all.index[~reached_all.to_numpy()].to_numpy()
    meta = {
        **_run_meta(sim, design, repeats, noise, seed, use_path, "simulation"),
        "solver": {**settings, "settles_per_target": float(sol["settles"].mean())},
        "unreachable_targets": targets[unreachable].tolist(),
    }
    if len(unreachable):
        log.info("%d of %d targets unreachable (kept, reachable=False)", len(unreachable), n_t)
    return Dataset(frame, meta)


def collect_forward(
    sim: Any,
    design: ForwardDesign = DEFAULT_FORWARD,
    repeats: int = 1,
    noise: Noise = DEFAULT_NOISE,
    seed: int = 0,
    workers: int = 1,
    checkpoint: str | os.PathLike[str] | None = None,
    progress: bool = True,
    *,
    approach: str = "auto",
    client: Any = None,
) -> Dataset:
    """Command random tendon lengths and measure where the tip goes.

    For users who sweep actuators: the commands come from ``design``; each row
    records the measured tip angles (plus angle noise) as inputs and the
    commanded lengths (plus encoder noise) as outputs. ``reachable`` is True
    for a converged, unbuckled pose. Repeat r runs through the commands
    forwards (even r) or backwards (odd r); with friction each command is
    settled from the pose of the one before it.

    Parameters are those of :func:`collect`.

    Examples
    --------
    >>> robot = AffineRobot(gain=[[1.0, 0.0], [0.0, 1.0]])
    >>> design = ForwardDesign(n=12, max_mm=20)
    >>> ds = collect_forward(robot, design, noise=Noise(0, 0), progress=False)
    >>> bool(np.allclose(ds.X, robot.forward_angles(ds.Y)))
    True
    """
    use_path = _check_run(sim, workers, repeats, approach)
    L = design.commands()
    n = len(L)
    sim_ref = _SimSpec.of(sim) if (workers > 1 or client is not None) else sim
    key = _run_key("collect_forward", sim, design, repeats, noise, seed, use_path)
    store = _Checkpoint(checkpoint, key)
    paths = [np.arange(n) if r % 2 == 0 else np.arange(n)[::-1] for r in range(repeats)]
    tasks = []
    for rk, cid, prev, chunk_seed in _path_chunks(paths, noise, seed):
        tasks.append(
            {
                "kind": "forward",
                "sim": sim_ref,
                "repeat": rk[:, 0],
                "step": rk[:, 1],
                "target_id": cid,
                "L": L[cid],
                "prev_L": (
                    np.where(prev[:, None] >= 0, L[np.maximum(prev, 0)], 0.0) if use_path else None
                ),
                "noise": noise.to_dict(),
                "seed": chunk_seed,
            }
        )
    with _Progress(progress) as bar:
        rows = _run_phase(
            store, "forward", tasks, workers, client, bar, bar.add("settling", n * repeats, 0)
        )
    meta = _run_meta(sim, design, repeats, noise, seed, use_path, "simulation (forward)")
    return Dataset(_frame(rows), meta)


def remove_checkpoint(path: str | os.PathLike[str]) -> None:
    """Delete a checkpoint folder written by :func:`collect` (after a successful save)."""
    p = Path(path)
    if (p / _Checkpoint.MANIFEST).is_file():
        shutil.rmtree(p)


# ---------------------------------------------------------------------------
# what collect and collect_forward share
# ---------------------------------------------------------------------------


def _check_run(sim: Any, workers: int, repeats: int, approach: str) -> bool:
    """Check the arguments of both collectors; True when repeats approach along their path."""
    check_workers(workers)
    if isinstance(repeats, bool) or not isinstance(repeats, int | np.integer) or repeats < 1:
        raise ContinuumLabError(f"repeats must be an integer >= 1, got {repeats!r}")
    if approach not in ("auto", "path", "rest"):
        raise ContinuumLabError(f"approach must be 'auto', 'path' or 'rest', got {approach!r}")
    return path_dependent(sim) if approach == "auto" else approach == "path"


def _check_solver(tol_deg: float, max_iter: int) -> None:
    """The inverse solve's settings: a tolerance <= 0 would make every target unreachable."""
    number = isinstance(tol_deg, int | float | np.integer | np.floating)
    if isinstance(tol_deg, bool) or not number or not (np.isfinite(tol_deg) and tol_deg > 0):
        raise ContinuumLabError(f"tol_deg must be a finite angle > 0 (deg), got {tol_deg!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, int | np.integer) or max_iter < 1:
        raise ContinuumLabError(f"max_iter must be an integer >= 1, got {max_iter!r}")


def _run_key(
    what: str,
    sim: Any,
    design: Any,
    repeats: int,
    noise: Noise,
    seed: int,
    use_path: bool,
    **settings: Any,
) -> dict[str, Any]:
    """Everything the result depends on: the checkpoint is valid only for the same key."""
    return {
        "what": what,
        "robot": _describe_sim(sim),
        "robot_settings": _sim_settings(sim),
        "doe": design.to_dict(),
        "repeats": int(repeats),
        "noise": noise.to_dict(),
        "seed": int(seed),
        "approach": "path" if use_path else "rest",
        "chunk": CHUNK,
        **settings,
        "version": __version__,
    }


def _run_meta(
    sim: Any, design: Any, repeats: int, noise: Noise, seed: int, use_path: bool, source: str
) -> dict[str, Any]:
    """The metadata both collectors record."""
    return {
        "design": _describe_sim(sim),
        "doe": design.to_dict(),
        "noise": noise.to_dict(),
        "seed": int(seed),
        "repeats": int(repeats),
        "version": __version__,
        "source": source,
        "approach": "path" if use_path else "rest",
    }


def _path_chunks(paths: Sequence[NDArray[np.int64]], noise: Noise, seed: int):
    """The rows of every path in CHUNK-sized pieces, with each piece's own noise seed.

    Yields ``(rk, ids, prev, chunk_seed)``: (m, 2) repeat and step of each row,
    the id (target or command) of each row, the id of the one before it on its
    path (-1 at the start of a path), and the SeedSequence of the chunk. The
    seed is built from ``noise.seed`` when set (else ``seed``) and the chunk's
    number, so chunks draw different noise and the bytes do not depend on how
    many processes run them.
    """
    entropy = noise.seed if noise.seed is not None else seed
    plan = [(r, k) for r, p in enumerate(paths) for k in range(len(p))]
    for j, lo in enumerate(range(0, len(plan), CHUNK)):
        rk = np.array(plan[lo : lo + CHUNK], dtype=np.int64).reshape(-1, 2)
        ids = np.array([paths[r][k] for r, k in rk], dtype=np.int64)
        prev = np.array([paths[r][k - 1] if k > 0 else -1 for r, k in rk], dtype=np.int64)
        yield rk, ids, prev, np.random.SeedSequence(entropy, spawn_key=(j,))


def _frame(chunks: Sequence[dict[str, NDArray[Any]]]) -> pd.DataFrame:
    """One table from the chunks' column arrays, in chunk order."""
    return pd.DataFrame({k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]})


# ---------------------------------------------------------------------------
# the work of one chunk (runs in a worker process or in this one)
# ---------------------------------------------------------------------------


def _run_task(task: dict[str, Any]) -> dict[str, NDArray[Any]]:
    kind = task["kind"]
    if kind == "solve":
        sim = _SimSpec.resolve(task["sim"])
        kw = {"tol_deg": task["tol_deg"], "max_iter": task["max_iter"]}
        out = solve_targets(
            sim,
            task["targets"],
            commands0=task.get("commands0"),
            jacobian0=task.get("jacobian0"),
            **kw,
        ).as_arrays()
        # A neighbour's seed can lead astray near the workspace's edge: where the solve
        # missed, try again from the baseline's seed, and keep the closer of the two.
        missed = np.flatnonzero(~out["reachable"])
        if "commands0" in task and len(missed):
            again = solve_targets(sim, task["targets"][missed], **kw).as_arrays()
            spent = out["settles"][missed] + again["settles"]
            better = again["error_deg"] < out["error_deg"][missed]
            for k, v in again.items():
                out[k][missed[better]] = v[better]
            out["settles"][missed] = spent
        return out
    if kind == "rows":
        return _measure_rows(task)
    if kind == "forward":
        return _forward_rows(task)
    raise ValueError(kind)  # pragma: no cover - internal


def _measure_rows(task: dict[str, Any]) -> dict[str, NDArray[Any]]:
    sol = task["sol"]
    L, reached = sol["L"].copy(), sol["reached"].copy()
    converged, reachable = sol["converged"].copy(), sol["reachable"].copy()
    if task["sim"] is not None:
        # Friction: approach each target from the previous one on the path, as
        # the robot settled there, and solve again from that state.
        sim = _SimSpec.resolve(task["sim"])
        start = sim.settle_many(task["prev_L"])
        re = solve_targets(
            sim,
            sol["targets"],
            start=start,
            commands0=sol["commands"],
            jacobian0=sol["jacobian"],
            tol_deg=task["tol_deg"],
            max_iter=task["max_iter"],
        )
        # Each row stands for itself: a target missed from rest may be reached from a neighbour.
        L, reached, converged, reachable = re.L, re.reached, re.converged, re.reachable
    return {
        **_measured(task, reached, L, converged, reachable),
        "target_alpha": sol["targets"][:, 0],
        "target_beta": sol["targets"][:, 1],
    }


def _forward_rows(task: dict[str, Any]) -> dict[str, NDArray[Any]]:
    sim = _SimSpec.resolve(task["sim"])
    L = task["L"]
    if task["prev_L"] is None:
        poses = sim.settle_many(L)
    else:
        poses = sim.settle_many(L, start=sim.settle_many(task["prev_L"]))
    angles = np.asarray(poses.angles, dtype=float).reshape(len(L), 2)
    converged = np.asarray(poses.converged, dtype=bool)
    ok = converged & ~np.asarray(poses.buckled, dtype=bool)
    return _measured(task, angles, L, converged, ok)


def _measured(
    task: dict[str, Any],
    angles: NDArray[np.float64],
    L: NDArray[np.float64],
    converged: NDArray[np.bool_],
    reachable: NDArray[np.bool_],
) -> dict[str, NDArray[Any]]:
    """A chunk's rows: angles (m, 2) deg and lengths (m, 3) mm with noise, and bookkeeping."""
    # task["seed"] already holds Noise.seed (or the collector's seed) and the chunk number.
    noise = Noise.from_dict(task["noise"])
    noisy_a, noisy_L = noise.apply(angles, L, noise.rng(task["seed"]))
    return {
        "alpha": noisy_a[:, 0],
        "beta": noisy_a[:, 1],
        "L1": noisy_L[:, 0],
        "L2": noisy_L[:, 1],
        "L3": noisy_L[:, 2],
        "target_id": task["target_id"],
        "repeat": task["repeat"],
        "trajectory": task["repeat"],
        "step": task["step"],
        "converged": converged,
        "reachable": reachable,
    }


# ---------------------------------------------------------------------------
# plumbing: simulators in workers, checkpoints, progress
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class _SimSpec:
    """How a worker rebuilds the simulator: its class and its (picklable) design."""

    cls: type
    design: Any
    options: tuple[tuple[str, Any], ...] = ()

    @staticmethod
    def of(sim: Any) -> Any:
        design = getattr(sim, "design", None)
        if design is not None and hasattr(design, "to_dict"):
            # One thread per worker process: the processes are the parallelism.
            # Rebuild with the same settings: every keyword of the constructor that the
            # simulator keeps as an attribute of the same name (tolerances, step budgets).
            opts = {}
            for name, par in inspect.signature(type(sim)).parameters.items():
                if par.kind is par.KEYWORD_ONLY and hasattr(sim, name):
                    opts[name] = getattr(sim, name)
            if "threads" in opts:
                opts["threads"] = 1
            return _SimSpec(type(sim), design, tuple(sorted(opts.items())))
        return sim  # pickled as a whole

    @staticmethod
    def resolve(ref: Any) -> Any:
        if not isinstance(ref, _SimSpec):
            return ref
        key = (ref.cls.__module__, ref.cls.__qualname__, repr(ref.design), repr(ref.options))
        sim = _WORKER_SIMS.get(key)
        if sim is None:
            sim = _WORKER_SIMS[key] = ref.cls(ref.design, **dict(ref.options))
        return sim


_WORKER_SIMS: dict[tuple[str, ...], Any] = {}


def _sim_settings(sim: Any) -> str:
    """The simulator's settings beyond its design (tolerances...), for checkpoint keys."""
    spec = _SimSpec.of(sim)
    if not isinstance(spec, _SimSpec):
        return ""
    return repr(tuple((k, v) for k, v in spec.options if k != "threads"))


def _describe_sim(sim: Any) -> Any:
    design = getattr(sim, "design", None)
    if design is not None and hasattr(design, "to_dict"):
        return design.to_dict()
    if hasattr(sim, "to_dict"):
        return sim.to_dict()
    return repr(sim)


class _Checkpoint:
    """A folder of finished chunks, tied to the exact arguments of the collection."""

    MANIFEST = "manifest.json"

    def __init__(self, path: str | os.PathLike[str] | None, key: dict[str, Any]) -> None:
        self.path = None if path is None else Path(path)
        text = json.dumps(key, sort_keys=True, default=str)
        self.digest = hashlib.sha256(text.encode()).hexdigest()[:16]
        if self.path is None:
            return
        if self.path.exists() and not self.path.is_dir():
            raise DatasetError(
                f"{self.path}: checkpoint must be a folder (or a path that does not exist yet), "
                "but it is a file"
            )
        manifest = self.path / self.MANIFEST
        if manifest.is_file():
            try:
                old = json.loads(manifest.read_text())
            except (OSError, ValueError):
                raise DatasetError(f"{manifest}: unreadable checkpoint manifest") from None
            if old.get("digest") != self.digest:
                raise DatasetError(
                    f"{self.path}: checkpoint of a different collection (other robot, design, "
                    "repeats, noise or seed); delete the folder or choose another checkpoint"
                )
        else:
            if self.path.exists() and any(self.path.iterdir()):
                raise DatasetError(f"{self.path}: exists and is not a collection checkpoint")
            with atomic_path(manifest) as tmp:
                tmp.write_text(json.dumps({"digest": self.digest, "key": key}, default=str))

    def _file(self, phase: str, i: int) -> Path:
        assert self.path is not None
        return self.path / f"{phase}-{i:05d}.npz"

    def get(self, phase: str, i: int) -> dict[str, NDArray[Any]] | None:
        if self.path is None or not self._file(phase, i).is_file():
            return None
        with np.load(self._file(phase, i), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}

    def put(self, phase: str, i: int, arrays: dict[str, NDArray[Any]]) -> None:
        if self.path is None:
            return
        with atomic_path(self._file(phase, i)) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, **arrays)


def _run_phase(
    store: _Checkpoint,
    phase: str,
    tasks: Sequence[dict[str, Any]],
    workers: int,
    client: Any,
    bar: _Progress,
    task_id: int,
) -> list[dict[str, NDArray[Any]]]:
    """Run the tasks not yet in the checkpoint; return every chunk's result in order."""
    results: list[Any] = [store.get(phase, i) for i in range(len(tasks))]
    todo = [i for i, r in enumerate(results) if r is None]

    def size(i: int) -> int:
        t = tasks[i]
        return len(t["targets"]) if "targets" in t else len(t["target_id"])

    bar.skip(task_id, sum(size(i) for i in range(len(tasks)) if results[i] is not None))
    for j, res in imap(_run_task, [tasks[i] for i in todo], workers=workers, client=client):
        i = todo[j]
        store.put(phase, i, res)
        results[i] = res
        bar.advance(task_id, size(i))
    return results


def _solve_phase(
    store: _Checkpoint,
    phase: str,
    sim_ref: Any,
    targets: NDArray[np.float64],
    seeds: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
    settings: dict[str, Any],
    workers: int,
    client: Any,
    bar: _Progress,
    task_id: int,
) -> dict[str, NDArray[Any]]:
    """Inverse-solve ``targets`` in chunks; the solution arrays in target order."""
    tasks = []
    for lo in range(0, len(targets), CHUNK):
        task = {"kind": "solve", "sim": sim_ref, "targets": targets[lo : lo + CHUNK], **settings}
        if seeds is not None:
            task["commands0"] = seeds[0][lo : lo + CHUNK]
            task["jacobian0"] = seeds[1][lo : lo + CHUNK]
        tasks.append(task)
    if not tasks:
        return {k: np.empty((0, *shape)) for k, shape in _SOLUTION_SHAPES.items()}
    done = _run_phase(store, phase, tasks, workers, client, bar, task_id)
    return {k: np.concatenate([d[k] for d in done]) for k in done[0]}


_SOLUTION_SHAPES = {
    "targets": (2,),
    "commands": (2,),
    "L": (3,),
    "reached": (2,),
    "error_deg": (),
    "converged": (),
    "buckled": (),
    "at_bend_limit": (),
    "reachable": (),
    "settles": (),
    "jacobian": (2, 2),
}


def _seeding_split(targets: NDArray[np.float64]) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """A well-spread quarter of the targets (farthest-point order), and the others.

    Small designs (under 32 targets) are solved in one go.
    """
    n = len(targets)
    if n < 32:
        return np.arange(n), np.arange(0)
    m = n // 4
    chosen = [int(np.argmin(np.hypot(targets[:, 0], targets[:, 1])))]
    dist = np.hypot(*(targets - targets[chosen[0]]).T)
    for _ in range(m - 1):
        k = int(np.argmax(dist))  # ties go to the lowest index: deterministic
        chosen.append(k)
        dist = np.minimum(dist, np.hypot(*(targets - targets[k]).T))
    first = np.sort(np.array(chosen, dtype=np.int64))
    return first, np.setdiff1d(np.arange(n, dtype=np.int64), first)


def _neighbour_seeds(
    solved_targets: NDArray[np.float64],
    sol: dict[str, NDArray[Any]],
    targets: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Commands (n, 2) and Jacobians (n, 2, 2) to start from, from solved neighbours.

    The correction the robot needs beyond the baseline (commands - target)
    varies smoothly over the workspace: interpolate it linearly between the
    reached neighbours (nearest neighbour outside their hull). None when fewer
    than three were reached (then the baseline seeds everything).
    """
    from scipy.interpolate import LinearNDInterpolator
    from scipy.spatial import QhullError, cKDTree

    ok = sol["reachable"]
    if ok.sum() < 3 or not len(targets):
        return None
    pts = solved_targets[ok]
    offset = sol["commands"][ok] - pts
    nearest = cKDTree(pts).query(targets)[1]
    guess = offset[nearest]
    try:
        lin = LinearNDInterpolator(pts, offset)(targets)
        inside = np.isfinite(lin).all(axis=1)
        guess[inside] = lin[inside]
    except QhullError:  # collinear neighbours (a one-line design): nearest only
        pass
    return targets + guess, sol["jacobian"][ok][nearest]


class _Progress:
    """A Rich progress bar with rate and time remaining (or nothing)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self._p = None

    def __enter__(self) -> _Progress:
        if self.enabled:
            from continuumlab.progress import progress_bar

            self._p = progress_bar(rate=True)
            self._p.__enter__()
        return self

    def __exit__(self, *exc: object) -> None:
        if self._p is not None:
            self._p.__exit__(*exc)

    def add(self, label: str, total: int, done: int) -> int:
        if self._p is None:
            return 0
        return self._p.add_task(label, total=total, completed=done, rate="")

    def skip(self, task_id: int, n: int) -> None:
        """Count work found in the checkpoint as done, without letting it inflate the rate."""
        if self._p is None or n == 0:
            return
        done = self._p.tasks[task_id].completed + n
        self._p.reset(task_id, completed=done, rate="")

    def advance(self, task_id: int, n: int) -> None:
        if self._p is None:
            return
        self._p.advance(task_id, n)
        speed = self._p.tasks[task_id].speed
        self._p.update(task_id, rate=f"{speed:.0f}/s" if speed else "")


# ---------------------------------------------------------------------------
# a stand-in robot with a known inverse (test oracle, documentation examples)
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class AffinePoses:
    """Poses of :class:`AffineRobot`; indexes like an array."""

    angles: NDArray[np.float64]
    commands: NDArray[np.float64]
    converged: NDArray[np.bool_]
    at_bend_limit: NDArray[np.bool_]
    buckled: NDArray[np.bool_]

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
    """

    def __init__(
        self,
        gain: ArrayLike = ((1.0, 0.0), (0.0, 1.0)),
        offset_deg: ArrayLike = (0.0, 0.0),
        limit_deg: float = 1e9,
        friction_deg: float = 0.0,
        on_settle: Callable[[int], None] | None = None,
    ) -> None:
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
        c = L @ _BASELINE_PINV.T
        a = c @ self.gain.T + self.offset_deg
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
        return AffinePoses(a, c, np.ones(n, bool), sat, np.zeros(n, bool))
