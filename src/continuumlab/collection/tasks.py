"""The work of one chunk of a collection, as typed task objects.

A collection is cut into chunks of at most ``CHUNK`` targets or rows; each chunk
is one task object that carries everything it needs (the simulator or how to
rebuild it, its targets or rows, its own noise seed) and runs with
:meth:`run`, in this process or in a worker (:func:`run_task` is the
module-level function the worker pool pickles by name).

- :class:`SolveTask`: the inverse solve of some targets from rest.
- :class:`RowsTask`: the measured rows of some targets (re-solved from the
  previous target on the path when the robot has friction).
- :class:`ForwardTask`: the measured rows of commanded tendon lengths.
"""

from __future__ import annotations

import dataclasses
import inspect
import threading
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from continuumlab.collection.inverse import pose_fields, settle_at, solve_targets
from continuumlab.collection.noise import Noise
from continuumlab.robot.protocols import SettlesMany

Arrays = dict[str, NDArray[Any]]
#: The settled pose's fields a row records beyond (α, β) (see ``pose_fields``).
POSE_KEYS = ("twist_deg", "tip_axis", "tip_mm")


@dataclass(frozen=True)
class SimSpec:
    """How a worker rebuilds the simulator: its class, its (picklable) design, its settings."""

    cls: type
    design: Any
    options: tuple[tuple[str, Any], ...] = ()

    @staticmethod
    def of(sim: SettlesMany) -> SimRef:
        """The spec of ``sim``, or ``sim`` itself when it has no design to rebuild from."""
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
            return SimSpec(type(sim), design, tuple(sorted(opts.items())))
        return sim  # pickled as a whole

    @staticmethod
    def resolve(ref: SimRef) -> SettlesMany:
        """The simulator a spec stands for (built once per process), or ``ref`` itself."""
        if not isinstance(ref, SimSpec):
            return ref
        # One simulator per thread: a Dask worker may run several tasks at once.
        key = (
            ref.cls.__module__,
            ref.cls.__qualname__,
            repr(ref.design),
            repr(ref.options),
            str(threading.get_ident()),
        )
        sim = _WORKER_SIMS.get(key)
        if sim is None:
            sim = _WORKER_SIMS[key] = ref.cls(ref.design, **dict(ref.options))
        return sim


_WORKER_SIMS: dict[tuple[str, ...], SettlesMany] = {}

#: What a task carries to its worker: the spec to rebuild the simulator from, or the
#: robot itself (a stand-in without a design, pickled as a whole).
SimRef = SimSpec | SettlesMany


def sim_settings(sim: SettlesMany) -> str:
    """The simulator's settings beyond its design (tolerances...), for checkpoint keys."""
    spec = SimSpec.of(sim)
    if not isinstance(spec, SimSpec):
        return ""
    return repr(tuple((k, v) for k, v in spec.options if k != "threads"))


def describe_sim(sim: object) -> Any:
    """The robot as plain JSON for the dataset's metadata."""
    design = getattr(sim, "design", None)
    if design is not None and hasattr(design, "to_dict"):
        return design.to_dict()
    if hasattr(sim, "to_dict"):
        return sim.to_dict()
    return repr(sim)


class Task(Protocol):
    """What the collector runs: a chunk of ``size`` targets or rows."""

    @property
    def size(self) -> int: ...

    def run(self) -> Arrays: ...


def run_task(task: Task) -> Arrays:
    """Run one task (the function worker processes are handed).

    Its arrays are copied first: an array unpickled from a message can sit at an
    address numpy calls unaligned, and numpy then multiplies small matrices with
    its own loop instead of BLAS, which may round the last bit differently. Fresh
    copies make a task compute the same bytes wherever it runs.
    """
    if dataclasses.is_dataclass(task) and not isinstance(task, type):
        fresh = {f.name: _fresh(getattr(task, f.name)) for f in dataclasses.fields(task)}
        task = dataclasses.replace(task, **fresh)
    return task.run()


def _fresh(value: Any) -> Any:
    """A copy of an array (or a dict of arrays) in newly allocated, aligned memory."""
    if isinstance(value, np.ndarray):
        return np.array(value, copy=True, order="C")
    if isinstance(value, dict):
        return {k: _fresh(v) for k, v in value.items()}
    return value


@dataclass(frozen=True)
class SolveTask:
    """Inverse-solve ``targets`` (m, 2) deg from rest, optionally from seeds of neighbours.

    ``retry`` (m,) marks the targets near a reached one: if the seeded solve
    misses them, they are solved again from the baseline's seed, and the closer
    answer is kept. The others (None: none), every solved neighbour missed, are
    deep outside the workspace: they are settled once at their seed (the nearest
    neighbour's best command) and recorded where the robot went, at one settle
    instead of four or more (their rows are ``reachable = False``, never fitted).
    """

    sim: SimRef
    targets: NDArray[np.float64]
    tol_deg: float
    max_iter: int
    commands0: NDArray[np.float64] | None = None
    jacobian0: NDArray[np.float64] | None = None
    retry: NDArray[np.bool_] | None = None

    @property
    def size(self) -> int:
        return len(self.targets)

    def run(self) -> Arrays:
        sim = SimSpec.resolve(self.sim)
        most = self.max_iter
        if self.retry is None or self.retry.all():
            return self._solve(sim, np.arange(self.size), most, self.commands0 is not None)
        near, far = np.flatnonzero(self.retry), np.flatnonzero(~self.retry)
        assert self.commands0 is not None  # far targets exist only with neighbour seeds
        once = settle_at(sim, self.targets[far], self.commands0[far], tol_deg=self.tol_deg)
        parts = [(near, self._solve(sim, near, most, True)), (far, once.as_arrays())]
        out = {}
        for k, v in parts[0][1].items():
            merged = np.empty((self.size, *v.shape[1:]), dtype=v.dtype)
            for rows, part in parts:
                merged[rows] = part[k]
            out[k] = merged
        return out

    def _solve(self, sim: SettlesMany, rows: NDArray[np.intp], most: int, retry: bool) -> Arrays:
        """Solve the targets ``rows`` from their seeds; missed ones again from the baseline."""
        tol = self.tol_deg
        targets = self.targets[rows]
        out = solve_targets(
            sim,
            targets,
            commands0=None if self.commands0 is None else self.commands0[rows],
            jacobian0=None if self.jacobian0 is None else self.jacobian0[rows],
            tol_deg=tol,
            max_iter=most,
        ).as_arrays()
        # A neighbour's seed can lead astray near the workspace's edge: where the solve
        # missed, try again from the baseline's seed, and keep the closer of the two.
        missed = np.flatnonzero(~out["reachable"])
        if retry and len(missed):
            again = solve_targets(sim, targets[missed], tol_deg=tol, max_iter=most).as_arrays()
            spent = out["settles"][missed] + again["settles"]
            better = again["error_deg"] < out["error_deg"][missed]
            for k, v in again.items():
                out[k][missed[better]] = v[better]
            out["settles"][missed] = spent
        return out


@dataclass(frozen=True)
class RowsTask:
    """The measured rows of a chunk of the paths through the targets.

    ``sim`` is None when repeats reuse the solve from rest (no friction): the
    rows are then the solved lengths and reached angles plus noise.
    """

    sim: SimRef | None
    repeat: NDArray[np.int64]
    step: NDArray[np.int64]
    target_id: NDArray[np.int64]
    sol: Arrays
    prev_L: NDArray[np.float64]
    noise: Noise
    seed: np.random.SeedSequence
    tol_deg: float
    max_iter: int

    @property
    def size(self) -> int:
        return len(self.target_id)

    def run(self) -> Arrays:
        sol = self.sol
        L, reached = sol["L"].copy(), sol["reached"].copy()
        converged, reachable = sol["converged"].copy(), sol["reachable"].copy()
        pose = {k: sol[k] for k in POSE_KEYS}
        if self.sim is not None:
            # Friction: approach each target from the previous one on the path, as
            # the robot settled there, and solve again from that state.
            sim = SimSpec.resolve(self.sim)
            start = sim.settle_many(self.prev_L)
            re = solve_targets(
                sim,
                sol["targets"],
                start=start,
                commands0=sol["commands"],
                jacobian0=sol["jacobian"],
                tol_deg=self.tol_deg,
                max_iter=self.max_iter,
            )
            # Each row stands for itself: a target missed from rest may be reached from a
            # neighbour.
            L, reached, converged, reachable = re.L, re.reached, re.converged, re.reachable
            pose = {k: getattr(re, k) for k in POSE_KEYS}
        rows = measured_rows(self, reached, L, converged, reachable, pose)
        return {
            **rows,
            "target_alpha": sol["targets"][:, 0],
            "target_beta": sol["targets"][:, 1],
        }


@dataclass(frozen=True)
class ForwardTask:
    """Settle commanded lengths ``L`` (m, 3) mm, from the previous command with friction."""

    sim: SimRef
    repeat: NDArray[np.int64]
    step: NDArray[np.int64]
    target_id: NDArray[np.int64]
    L: NDArray[np.float64]
    prev_L: NDArray[np.float64] | None
    noise: Noise
    seed: np.random.SeedSequence

    @property
    def size(self) -> int:
        return len(self.target_id)

    def run(self) -> Arrays:
        sim = SimSpec.resolve(self.sim)
        L = self.L
        if self.prev_L is None:
            poses = sim.settle_many(L)
        else:
            poses = sim.settle_many(L, start=sim.settle_many(self.prev_L))
        angles = np.asarray(poses.angles, dtype=float).reshape(len(L), 2)
        converged = np.asarray(poses.converged, dtype=bool)
        ok = converged & ~np.asarray(poses.buckled, dtype=bool)
        return measured_rows(self, angles, L, converged, ok, pose_fields(poses, len(L)))


def measured_rows(
    task: RowsTask | ForwardTask,
    angles: NDArray[np.float64],
    L: NDArray[np.float64],
    converged: NDArray[np.bool_],
    reachable: NDArray[np.bool_],
    pose: Arrays,
) -> Arrays:
    """A chunk's rows: angles (m, 2) deg and lengths (m, 3) mm with noise, and bookkeeping.

    ``pose`` (:func:`~continuumlab.collection.inverse.pose_fields`: twist, tip axis, tip
    position of the settled pose) is recorded as the simulator reports it, without
    noise: the truth a tracker would approximate, never a model input.
    """
    # task.seed already holds Noise.seed (or the collector's seed) and the chunk number.
    noisy_a, noisy_L = task.noise.apply(angles, L, task.noise.rng(task.seed))
    return {
        "alpha": noisy_a[:, 0],
        "beta": noisy_a[:, 1],
        **{f"L{j + 1}": noisy_L[:, j] for j in range(noisy_L.shape[1])},
        "target_id": task.target_id,
        "repeat": task.repeat,
        "trajectory": task.repeat,
        "step": task.step,
        "converged": converged,
        "reachable": reachable,
        "twist_deg": pose["twist_deg"],
        **{f"tip_axis_{a}": pose["tip_axis"][:, i] for i, a in enumerate("xyz")},
        **{f"tip_{a}_mm": pose["tip_mm"][:, i] for i, a in enumerate("xyz")},
    }
