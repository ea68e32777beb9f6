"""Collect a dataset: drive the simulated robot to targets and measure it.

For every target (yaw, pitch) the collector finds the tendon lengths that make
the robot reach it: an inverse solve, batched over all targets of a chunk
through ``settle_many``. The two unknowns are the *commanded* angles c of the
paper's baseline (L = baseline(c), which keeps L1 + L2 + L3 = 0); it starts at
c = target (exactly the baseline transfer function) with the baseline's
Jacobian, the identity, and improves both with Broyden updates, so each
iteration costs one settle per unfinished target. The targets are solved in
levels, coarse to fine (:func:`seeding_levels`): the first from the baseline,
every later one starting from the correction interpolated between the targets
already solved (and the nearest one's Jacobian), so the finer the design the
better the seeds: the fine levels need far fewer settles per target than the
coarsest (``benchmarks/scale.py`` reports the settles per target of each grid
step). Where a seed misses, the
baseline seed is tried too, so no target is lost to it; a target whose solved
neighbours all missed (deep outside the workspace) is settled once at the
nearest one's best command instead (:func:`near_reached`). A target whose
error stays above ``tol_deg`` (bend limit, buckling, stroke limit) is kept with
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

This module is the orchestration; beside it: the inverse solve (:mod:`.inverse`),
one chunk's work (:mod:`.tasks`), the checkpoint folder (:mod:`.checkpoint`).
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from continuumlab import __version__
from continuumlab.collection.checkpoint import Checkpoint, remove_checkpoint
from continuumlab.collection.designs import (
    AdaptiveDesign,
    ForwardDesign,
    GridDesign,
    TargetDesign,
    visiting_order,
)
from continuumlab.collection.inverse import BASELINE, InverseSolution, check_solver, solve_targets
from continuumlab.collection.noise import Noise
from continuumlab.collection.on_robot import collect_on_robot
from continuumlab.collection.seeding import near_reached, neighbour_seeds, seeding_levels
from continuumlab.collection.tasks import (
    Arrays,
    ForwardTask,
    RowsTask,
    SimSpec,
    SolveTask,
    Task,
    describe_sim,
    run_task,
    sim_settings,
)
from continuumlab.data.dataset import Dataset
from continuumlab.errors import ContinuumLabError
from continuumlab.parallel import capped_threads, check_workers, current_client, imap
from continuumlab.progress import Progress
from continuumlab.robot.interface import Robot
from continuumlab.robot.protocols import SettlesMany
from continuumlab.validation import check_count, check_targets

__all__ = [
    "BASELINE",
    "CHUNK",
    "InverseSolution",
    "collect",
    "collect_forward",
    "near_reached",
    "neighbour_seeds",
    "path_dependent",
    "remove_checkpoint",
    "seeding_levels",
    "solve_targets",
]

log = logging.getLogger(__name__)

#: Chunk size (targets or rows) of the work and of the checkpoints.
CHUNK = 64
#: Defaults of :func:`collect` and :func:`collect_forward` (frozen, so safe to share).
DEFAULT_GRID = GridDesign(step_deg=10)
DEFAULT_FORWARD = ForwardDesign()
DEFAULT_NOISE = Noise()


def path_dependent(sim: object) -> bool:
    """True when the robot's state depends on its history (tendon friction > 0)."""
    flag = getattr(sim, "path_dependent", None)
    if flag is not None:
        return bool(flag)
    design = getattr(sim, "design", None)
    return bool(getattr(design, "path_dependent", False))


def collect(
    sim: SettlesMany | Robot,
    design: TargetDesign | AdaptiveDesign = DEFAULT_GRID,
    *,
    repeats: int = 5,
    noise: Noise = DEFAULT_NOISE,
    seed: int = 0,
    workers: int = 1,
    checkpoint: str | os.PathLike[str] | None = None,
    progress: bool = True,
    tol_deg: float = 0.05,
    max_iter: int = 12,
    approach: str = "auto",
    client: Any = None,
) -> Dataset:
    """Drive the robot to every target of ``design`` and measure it ``repeats`` times.

    Parameters
    ----------
    sim : Simulator or Robot
        The robot (``settle_many(L, start=None)``; its ``design`` goes into the metadata).
        A :class:`~continuumlab.robot.interface.Robot` (hardware, one pose at a time) is
        collected by :func:`~continuumlab.collection.on_robot.collect_on_robot`: the same
        design, repeats and checkpoint; ``noise``, ``workers`` and ``approach`` do not
        apply (its sensors bring their own noise; it is one robot, moving along paths).
    design : GridDesign, SobolDesign, LatinHypercubeDesign, TrajectoryDesign or AdaptiveDesign
        The targets (deg) and the path of each repeat through them. An
        :class:`~continuumlab.collection.designs.AdaptiveDesign` is measured round by
        round by :func:`~continuumlab.collection.adaptive.collect_adaptive`.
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
        Run the chunks on a Dask cluster; default the current one of
        :func:`continuumlab.parallel.backend` (``--scheduler``), if any. The
        bytes are the same as serially. A task whose worker dies is run again
        on another; every finished chunk is in ``checkpoint`` as it arrives.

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
    >>> robot = AffineRobot(  # the tests' stand-in robot with a known inverse
    ...     gain=[[0.9, 0.0], [0.0, 0.9]], limit_deg=50.0)
    >>> ds = collect(robot, GridDesign(step_deg=30), repeats=2, progress=False)
    >>> len(ds), ds.summary()["reachable_share"] < 1.0   # the corners are out of reach
    (98, True)
    """
    if isinstance(design, AdaptiveDesign):  # chosen round by round from what was measured
        from continuumlab.collection.adaptive import collect_adaptive

        return collect_adaptive(
            sim, design, repeats=repeats, noise=noise, seed=seed, checkpoint=checkpoint,
            progress=progress, workers=workers, tol_deg=tol_deg, max_iter=max_iter,
            approach=approach, client=client,
        )  # fmt: skip
    if isinstance(sim, Robot):
        # a robot driven one pose at a time (hardware): its own collector
        return collect_on_robot(
            sim, design, repeats=repeats, seed=seed, checkpoint=checkpoint,
            progress=progress, tol_deg=tol_deg, max_iter=max_iter,
        )  # fmt: skip
    use_path = _check_run(sim, workers, repeats, approach)
    check_solver(tol_deg, max_iter)
    targets, _ = check_targets(design.targets(), allow_single=False)
    shuffled = path_dependent(sim)  # then the repeats after the first visit in a shuffle
    paths = visiting_order(design, repeats, path_dependent=shuffled, seed=seed)
    runner = _Runner(sim, workers, client)
    settings: dict[str, Any] = {"tol_deg": tol_deg, "max_iter": max_iter}
    if shuffled:  # only then: a frictionless run's key (and checkpoint) is as before
        settings["repeat_order"] = "shuffled"
    key = _run_key("collect", sim, design, repeats, noise, seed, use_path, **settings)
    store = Checkpoint(checkpoint, key)
    with Progress(progress, rate=True) as bar:
        runner.bar = bar
        sol = _solve_all(runner, store, targets, tol_deg=tol_deg, max_iter=max_iter)
        tasks = _row_tasks(runner, sol, paths, noise, seed, use_path, tol_deg, max_iter)
        n_rows = sum(len(p) for p in paths)
        # Without friction a row is the solve plus noise: cheaper here than shipped out.
        measuring = bar.add("measuring", n_rows)
        rows = runner.run_phase(store, "rows", tasks, measuring, here=not use_path)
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
        n_t = len(targets)
        log.info("%d of %d targets unreachable (kept, reachable=False)", len(unreachable), n_t)
    return Dataset(frame, meta, outputs=tendon_outputs(runner.n_tendons))


def collect_forward(
    sim: SettlesMany,
    design: ForwardDesign = DEFAULT_FORWARD,
    *,
    repeats: int = 1,
    noise: Noise = DEFAULT_NOISE,
    seed: int = 0,
    workers: int = 1,
    checkpoint: str | os.PathLike[str] | None = None,
    progress: bool = True,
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
    >>> robot = AffineRobot(  # the tests' stand-in robot with a known inverse
    ...     gain=[[1.0, 0.0], [0.0, 1.0]])
    >>> design = ForwardDesign(n=12, max_mm=20)
    >>> ds = collect_forward(robot, design, noise=Noise(0, 0), progress=False)
    >>> bool(np.allclose(ds.X, robot.forward_angles(ds.Y)))
    True
    """
    use_path = _check_run(sim, workers, repeats, approach)
    L = design.commands()
    n = len(L)
    runner = _Runner(sim, workers, client)
    key = _run_key("collect_forward", sim, design, repeats, noise, seed, use_path)
    store = Checkpoint(checkpoint, key)
    paths = [np.arange(n) if r % 2 == 0 else np.arange(n)[::-1] for r in range(repeats)]
    tasks: list[Task] = [
        ForwardTask(
            sim=runner.sim_ref,
            repeat=rk[:, 0],
            step=rk[:, 1],
            target_id=cid,
            L=L[cid],
            prev_L=_previous(L, prev) if use_path else None,
            noise=noise,
            seed=chunk_seed,
        )
        for rk, cid, prev, chunk_seed in _path_chunks(paths, noise, seed)
    ]
    with Progress(progress, rate=True) as bar:
        runner.bar = bar
        rows = runner.run_phase(store, "forward", tasks, bar.add("settling", n * repeats))
    meta = _run_meta(sim, design, repeats, noise, seed, use_path, "simulation (forward)")
    return Dataset(_frame(rows), meta, outputs=tendon_outputs(_n_tendons(sim)))


# ---------------------------------------------------------------------------
# the steps of a collection
# ---------------------------------------------------------------------------


class _Runner:
    """Runs a phase's tasks here or in workers, skipping the chunks already checkpointed."""

    def __init__(self, sim: SettlesMany, workers: int, client: Any) -> None:
        if client is None:
            client = current_client()
        parallel = workers > 1 or client is not None
        self.sim_ref = SimSpec.of(sim) if parallel else sim
        self.n_tendons = _n_tendons(sim)
        self.workers, self.client = workers, client
        self.bar = Progress(False)

    def run_phase(
        self,
        store: Checkpoint,
        phase: str,
        tasks: Sequence[Task],
        task_id: int,
        *,
        here: bool = False,
    ) -> list[Arrays]:
        """Run the tasks not yet in the checkpoint; return every chunk's result in order.

        ``here`` runs them in this process whatever the backend: for work cheaper
        than shipping it (the noise of frictionless repeats).
        """
        results: list[Arrays | None] = [store.get(phase, i) for i in range(len(tasks))]
        todo = [i for i, r in enumerate(results) if r is None]
        done = sum(t.size for t, r in zip(tasks, results, strict=True) if r is not None)
        self.bar.skip(task_id, done)
        todo_tasks = [tasks[i] for i in todo]
        mapped: Iterator[tuple[int, Arrays]]
        if here:
            mapped = ((j, run_task(t)) for j, t in enumerate(todo_tasks))
        else:
            mapped = imap(run_task, todo_tasks, workers=self.workers, client=self.client)
        # One BLAS thread here too, as in every worker: a matrix product's last bit can
        # depend on how many threads split it, and the bytes must not depend on the backend.
        with capped_threads(1):
            for j, res in mapped:
                i = todo[j]
                store.put(phase, i, res)
                results[i] = res
                self.bar.advance(task_id, tasks[i].size)
        done_chunks = [r for r in results if r is not None]
        # every chunk of a phase holds the same arrays: a kept chunk that does not (its
        # manifest entry rewritten with it) is damage, not a result to concatenate
        layouts = {tuple(sorted(r)) for r in done_chunks}
        if len(layouts) > 1:
            raise store.damaged(f"{phase} chunks hold different arrays: {sorted(layouts)}")
        return done_chunks


def _solve_all(
    runner: _Runner,
    store: Checkpoint,
    targets: NDArray[np.float64],
    *,
    tol_deg: float,
    max_iter: int,
) -> Arrays:
    """Phase 1: the inverse solve of every target, from rest, as arrays in target order.

    Coarse to fine (:func:`seeding_levels`): the first level from the baseline,
    every later one seeded with the commands interpolated from all the targets
    solved before it and the Jacobian of the nearest: fewer settles per target,
    the finer the design.
    """
    levels = seeding_levels(targets)
    task_id = runner.bar.add("solving targets", len(targets))
    sol: Arrays = {
        k: np.empty((len(targets), *shape), dtype=_SOLUTION_DTYPES.get(k, np.float64))
        for k, shape in _solution_shapes(runner.n_tendons).items()
    }
    solved = np.zeros(0, dtype=np.int64)
    for level, idx in enumerate(levels):
        seeds, retry = None, None
        if level:
            done = {k: v[solved] for k, v in sol.items()}
            seeds = neighbour_seeds(targets[solved], done, targets[idx])
            retry = near_reached(targets[solved], done["reachable"], targets[idx])
            if seeds is not None and not retry.all():
                # deep outside the workspace: settle at the nearest neighbour's best try
                from scipy.spatial import cKDTree

                far = np.flatnonzero(~retry)
                nearest = cKDTree(targets[solved]).query(targets[idx][far])[1]
                seeds[0][far], seeds[1][far] = done["commands"][nearest], done["jacobian"][nearest]
            elif seeds is None:
                retry = None
        phase = f"solve{level}"
        part = _solve_phase(
            runner, store, phase, targets[idx], seeds, retry, tol_deg, max_iter, task_id
        )
        for k, v in part.items():
            sol[k][idx] = v
        solved = np.concatenate([solved, idx])
    return sol


def _solve_phase(
    runner: _Runner,
    store: Checkpoint,
    phase: str,
    targets: NDArray[np.float64],
    seeds: tuple[NDArray[np.float64], NDArray[np.float64]] | None,
    retry: NDArray[np.bool_] | None,
    tol_deg: float,
    max_iter: int,
    task_id: int,
) -> Arrays:
    """Inverse-solve ``targets`` in chunks; the solution arrays in target order."""
    tasks: list[Task] = []
    for lo in range(0, len(targets), CHUNK):
        part = slice(lo, lo + CHUNK)
        tasks.append(
            SolveTask(
                sim=runner.sim_ref,
                targets=targets[part],
                tol_deg=tol_deg,
                max_iter=max_iter,
                commands0=None if seeds is None else seeds[0][part],
                jacobian0=None if seeds is None else seeds[1][part],
                retry=None if retry is None else retry[part],
            )
        )
    if not tasks:
        shapes = _solution_shapes(runner.n_tendons)
        return {k: np.empty((0, *shape)) for k, shape in shapes.items()}
    done = runner.run_phase(store, phase, tasks, task_id)
    return {k: np.concatenate([d[k] for d in done]) for k in done[0]}


def _row_tasks(
    runner: _Runner,
    sol: Arrays,
    paths: Sequence[NDArray[np.int64]],
    noise: Noise,
    seed: int,
    use_path: bool,
    tol_deg: float,
    max_iter: int,
) -> list[Task]:
    """Phase 2: one task per chunk of the repeats' paths through the solved targets."""
    return [
        RowsTask(
            sim=runner.sim_ref if use_path else None,
            repeat=rk[:, 0],
            step=rk[:, 1],
            target_id=tid,
            sol={k: v[tid] for k, v in sol.items()},
            prev_L=_previous(sol["L"], prev),
            noise=noise,
            seed=chunk_seed,
            tol_deg=tol_deg,
            max_iter=max_iter,
        )
        for rk, tid, prev, chunk_seed in _path_chunks(paths, noise, seed)
    ]


def _previous(L: NDArray[np.float64], prev: NDArray[np.int64]) -> NDArray[np.float64]:
    """Lengths of the previous id on each row's path (zero, i.e. rest, at a path's start)."""
    return np.where(prev[:, None] >= 0, L[np.maximum(prev, 0)], 0.0)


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
    "twist_deg": (),
    "tip_axis": (3,),
    "tip_mm": (3,),
    "jacobian": (2, 2),
}
_SOLUTION_DTYPES = {
    **{k: np.bool_ for k in ("converged", "buckled", "at_bend_limit", "reachable")},
    "settles": np.int64,
}


def _check_run(sim: object, workers: int, repeats: int, approach: str) -> bool:
    """Check the arguments of both collectors; True when repeats approach along their path."""
    check_workers(workers)
    check_count("repeats", repeats)
    if approach not in ("auto", "path", "rest"):
        raise ContinuumLabError(f"approach must be 'auto', 'path' or 'rest', got {approach!r}")
    return path_dependent(sim) if approach == "auto" else approach == "path"


def _run_key(
    what: str,
    sim: SettlesMany,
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
        "robot": describe_sim(sim),
        "robot_settings": sim_settings(sim),
        "doe": design.to_dict(),
        "repeats": int(repeats),
        "noise": noise.to_dict(),
        "seed": int(seed),
        "approach": "path" if use_path else "rest",
        "chunk": CHUNK,
        "seeding": "levels",
        **settings,
        "version": __version__,
    }


def _run_meta(
    sim: object, design: Any, repeats: int, noise: Noise, seed: int, use_path: bool, source: str
) -> dict[str, Any]:
    """The metadata both collectors record."""
    return {
        "design": describe_sim(sim),
        "doe": design.to_dict(),
        "noise": noise.to_dict(),
        "seed": int(seed),
        "repeats": int(repeats),
        "version": __version__,
        "source": source,
        "approach": "path" if use_path else "rest",
    }


def _path_chunks(
    paths: Sequence[NDArray[np.int64]], noise: Noise, seed: int
) -> Iterator[
    tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.int64], np.random.SeedSequence]
]:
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


def tendon_outputs(n_tendons: int) -> tuple[str, ...]:
    """The command columns of a robot of ``n_tendons``: ``("L1", ..., "Ln")``."""
    return tuple(f"L{j + 1}" for j in range(n_tendons))


def _n_tendons(sim: object) -> int:
    """Tendons (command columns) of the robot: its design's, 3 for one without a design."""
    return int(getattr(getattr(sim, "design", None), "n_tendons", 3))


def _solution_shapes(n_tendons: int) -> dict[str, tuple[int, ...]]:
    """Shape of one target's entry in each solution array (L: one per tendon)."""
    return {**_SOLUTION_SHAPES, "L": (n_tendons,)}


def _frame(chunks: Sequence[Arrays]) -> pd.DataFrame:
    """One table from the chunks' column arrays, in chunk order."""
    return pd.DataFrame({k: np.concatenate([c[k] for c in chunks]) for k in chunks[0]})
