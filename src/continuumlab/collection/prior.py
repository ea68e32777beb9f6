"""A physics prior: what a model robot (the simulator of a design) needs to reach a target.

:class:`PriorInverse` maps tip angles (deg) to the tendon lengths (mm) that make
the *prior* robot reach them: the inverse solve of
:mod:`~continuumlab.collection.inverse` on a simulator of the prior's design,
each target solved once and kept (a second call with the same angles is a
look-up), the new targets of a call solved in chunks through
:func:`continuumlab.parallel.imap`. A model that learns only what the real
robot does differently (:class:`~continuumlab.models.residual.PriorResidual`)
needs far fewer measurements than one that learns the whole map.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.collection.inverse import solve_targets
from continuumlab.errors import ContinuumLabError
from continuumlab.results import SavedResult
from continuumlab.robot.design import RobotDesign

__all__ = [
    "PRIOR_SCHEMA",
    "PriorInverse",
    "PriorRecord",
    "add_prior",
    "keep_residuals",
    "load_prior",
    "recorded_prior",
    "residual_zoo",
]

#: Version of the ``prior`` record saved with a result (leaderboard, learning curves).
PRIOR_SCHEMA = 1


class PriorRecord(SavedResult):
    """``prior.json`` beside a benchmark's ``models/``: the prior its models are residuals of.

    The saved models of a benchmark run with ``--prior`` are the residual models;
    ``identify`` and ``validate`` read this file and add the prior back
    (:class:`~continuumlab.models.residual.PriorResidual`), so a residual is never
    used as if it were the whole map.
    """

    VERSION: ClassVar[int] = PRIOR_SCHEMA
    FILE: ClassVar[str] = "prior.json"
    WHAT: ClassVar[str] = "prior record"

    name: str
    design: dict[str, Any]
    tol_deg: float
    max_iter: int

    def inverse(self, workers: int = 1) -> PriorInverse:
        """The prior this record describes."""
        return PriorInverse(
            RobotDesign.from_dict(self.design), name=self.name, tol_deg=self.tol_deg,
            max_iter=self.max_iter, workers=workers,
        )  # fmt: skip


#: Targets per parallel task.
_CHUNK = 64


def _solve_chunk(job: tuple[dict[str, Any], NDArray[np.float64], float, int]) -> NDArray:
    from continuumlab.robot.simulator import Simulator

    design, targets, tol_deg, max_iter = job
    sim = Simulator(RobotDesign.from_dict(design))
    return solve_targets(sim, targets, tol_deg=tol_deg, max_iter=max_iter).L


def _replay_chunk(
    job: tuple[dict[str, Any], NDArray[np.float64], NDArray[np.float64], float, int],
) -> NDArray:
    """Solve each target from the state the previous target's lengths settle at (from rest)."""
    from continuumlab.robot.simulator import Simulator

    design, targets, prev_L, tol_deg, max_iter = job
    sim = Simulator(RobotDesign.from_dict(design))
    start = sim.settle_many(prev_L)
    return solve_targets(sim, targets, start=start, tol_deg=tol_deg, max_iter=max_iter).L


class PriorInverse:
    """Tendon lengths (mm) the prior robot needs for given tip angles (deg).

    Parameters
    ----------
    design : RobotDesign
        The prior robot (typically a calibrated design, or the nominal one).
    name : str
        Its name in tables: the controller of the prior alone is ``"prior:<name>"``.
    tol_deg, max_iter : float, int
        The inverse solve's tolerance (deg) and Broyden iterations.
    workers : int
        Local processes for the solves of a call (1: this process).

    Notes
    -----
    Where the prior robot cannot reach a target the solve's best try is used:
    a residual model learns the rest. The cache is keyed by the angles to 1e-9
    deg, so a model queried at its training inputs pays no solve. Copies (the
    benchmark clones every model) share one cache.

    Examples
    --------
    >>> prior = PriorInverse(RobotDesign.preset("ideal", segments=1), name="ideal")
    >>> L = prior([[10.0, 0.0], [10.0, 0.0]])
    >>> L.shape, bool(np.allclose(L.sum(axis=1), 0)), prior.n_solved
    ((2, 3), True, 1)
    """

    def __init__(
        self,
        design: RobotDesign,
        *,
        name: str = "prior",
        tol_deg: float = 0.01,
        max_iter: int = 20,
        workers: int = 1,
    ) -> None:
        self.design, self.name = design, str(name)
        self.tol_deg, self.max_iter, self.workers = float(tol_deg), int(max_iter), int(workers)
        self._cache: dict[tuple[float, float], NDArray[np.float64]] = {}

    @property
    def n_solved(self) -> int:
        """Targets solved so far (the size of the cache)."""
        return len(self._cache)

    def __call__(self, angles_deg: ArrayLike) -> NDArray[np.float64]:
        """Lengths for ``angles_deg`` (n, 2), deg: ndarray of shape (n, 3), mm."""
        a = np.asarray(angles_deg, dtype=float)
        if a.ndim != 2 or a.shape[1] != 2 or not np.isfinite(a).all():
            raise ContinuumLabError(
                f"prior {self.name}: angles must be finite (n, 2) yaw and pitch in deg, "
                f"got shape {a.shape}"
            )
        keys = [(round(float(x), 9), round(float(y), 9)) for x, y in a]
        new = sorted({k for k in keys if k not in self._cache})
        if new:
            self._solve(np.asarray(new, dtype=float), new)
        return np.array([self._cache[k] for k in keys], dtype=float).reshape(-1, 3)

    def along_paths(self, frame: Any) -> NDArray[np.float64]:
        """Lengths (mm) the prior needs for each row's target, approached as the row was.

        The collection's protocol replayed on the prior robot
        (:func:`~continuumlab.collection.collect.collect`, Notes): on a robot with
        tendon friction the row at step k of repeat r starts where the robot settles
        when the *prior's* from-rest lengths of the previous target on that path are
        applied from rest (step 0: rest), and is solved from there. A residual fitted
        to ``measured - along_paths`` (``PriorResidual.fit(..., prior_outputs=)``)
        then holds what the physics leaves out, not the hysteresis of the path,
        which the prior itself reproduces; without friction in the prior's design
        this is ``self(targets)``, the solve from rest.

        Parameters
        ----------
        frame : pandas.DataFrame
            A collection's rows with ``target_alpha``, ``target_beta`` (deg),
            ``target_id``, ``repeat`` and ``step``: every row of the collection, since
            a row's predecessor is the row one step before it on its repeat.

        Returns
        -------
        ndarray of shape (n_rows, n_tendons)
            In the frame's row order.

        Raises
        ------
        ContinuumLabError
            A column is missing, or a row's previous step is not in the frame.
        """
        from continuumlab.parallel import imap

        need = ["target_alpha", "target_beta", "target_id", "repeat", "step"]
        missing = [c for c in need if c not in frame.columns]
        if missing:
            raise ContinuumLabError(
                f"prior {self.name}: replaying paths needs the columns {', '.join(missing)}"
            )
        targets = frame[["target_alpha", "target_beta"]].to_numpy(float)
        if self.design.tendon_friction_coefficient == 0.0:
            return self(targets)  # no hysteresis: every approach ends at the solve from rest
        repeat, step = frame["repeat"].to_numpy(int), frame["step"].to_numpy(int)
        row_of = {(r, k): i for i, (r, k) in enumerate(zip(repeat, step, strict=True))}
        prev = np.array([row_of.get((r, k - 1), -2) if k > 0 else -1
                         for r, k in zip(repeat, step, strict=True)])  # fmt: skip
        if (prev == -2).any():
            i = int(np.flatnonzero(prev == -2)[0])
            raise ContinuumLabError(
                f"prior {self.name}: row {i} (repeat {repeat[i]}, step {step[i]}) has no "
                "previous step in the frame: pass every row of the collection"
            )
        prev_L = np.zeros((len(frame), self.design.n_tendons))
        has = prev >= 0
        if has.any():
            prev_L[has] = self(targets[prev[has]])
        jobs = [
            (self.design.to_dict(), targets[i : i + _CHUNK], prev_L[i : i + _CHUNK],
             self.tol_deg, self.max_iter)
            for i in range(0, len(targets), _CHUNK)
        ]  # fmt: skip
        out = np.empty_like(prev_L)
        for j, L in imap(_replay_chunk, jobs, workers=self.workers):
            out[j * _CHUNK : j * _CHUNK + len(L)] = L
        return out

    def _solve(self, targets: NDArray[np.float64], keys: list[tuple[float, float]]) -> None:
        from continuumlab.parallel import imap

        jobs = [
            (self.design.to_dict(), targets[i : i + _CHUNK], self.tol_deg, self.max_iter)
            for i in range(0, len(targets), _CHUNK)
        ]
        for j, L in imap(_solve_chunk, jobs, workers=self.workers):
            for k, row in zip(keys[j * _CHUNK : (j + 1) * _CHUNK], L, strict=True):
                self._cache[k] = np.asarray(row, dtype=float)

    def record(self) -> PriorRecord:
        """The record saved with a result (``prior.json``)."""
        return PriorRecord(
            name=self.name, design=self.design.to_dict(), tol_deg=self.tol_deg,
            max_iter=self.max_iter,
        )  # fmt: skip

    def to_dict(self) -> dict[str, Any]:
        """The record as a plain document, with its ``schema_version``."""
        return self.record().to_document()

    def __deepcopy__(self, memo: dict[int, Any]) -> PriorInverse:
        return self  # a memo of solves of one fixed robot: copies share it

    def __repr__(self) -> str:
        return f"PriorInverse({self.name!r})"


def load_prior(spec: str, *, workers: int = 1) -> PriorInverse:
    """The prior a ``--prior`` option names: a design preset or a design JSON file.

    Raises
    ------
    ContinuumLabError
        Neither a preset nor a readable design file.
    """
    from pathlib import Path

    if spec in RobotDesign.preset_names():
        return PriorInverse(RobotDesign.preset(spec), name=spec, workers=workers)
    path = Path(spec)
    if not path.is_file():
        raise ContinuumLabError(
            f"--prior {spec}: neither a preset ({', '.join(RobotDesign.preset_names())}) "
            "nor a design file"
        )
    return PriorInverse(RobotDesign.load(path), name=path.stem, workers=workers)


def residual_zoo(zoo: dict[str, Any], prior: PriorInverse) -> tuple[dict[str, Any], list[str]]:
    """The zoo with every model learning the residual from ``prior``, and the prior alone.

    Returns the wrapped zoo (the prior alone as ``prior:<name>``) and the names left
    out: a model reading a history of inputs (a ``window``) has no prior at those.
    """
    from continuumlab.models.residual import PriorResidual

    wrapped: dict[str, Any] = {}
    skipped = []
    for name, model in zoo.items():
        if "window" in model.get_params():
            skipped.append(name)
            continue
        wrapped[name] = PriorResidual(model, prior)
    wrapped[f"prior:{prior.name}"] = PriorResidual(None, prior)
    return wrapped, skipped


def keep_residuals(board: Any, prior: PriorInverse) -> None:
    """Keep a benchmark's residual models as its fitted ones (the prior goes to prior.json).

    ``board`` is the :class:`~continuumlab.evaluate.leaderboard.Leaderboard` of a zoo
    from :func:`residual_zoo`; its notes and ``info`` name the prior.
    """
    from continuumlab.models.residual import PriorResidual

    kept = {}
    for name, model in board.fitted.items():
        if isinstance(model, PriorResidual):
            if model.estimator_ is not None:
                kept[name] = model.estimator_
        else:
            kept[name] = model
    board.fitted = kept
    board.info["prior"] = prior.to_dict()
    board.notes.append(
        f"physics prior {prior.name}: every model learned the residual from its inverse solve "
        f"({prior.n_solved} targets solved); models/ holds the residuals, prior.json the prior"
    )


def add_prior(fitted: dict[str, Any], prior: PriorInverse) -> dict[str, Any]:
    """Loaded residual models with ``prior`` added back, and the prior alone (``prior:<name>``)."""
    from continuumlab.models.residual import PriorResidual

    out: dict[str, Any] = {n: PriorResidual.prefit(m, prior) for n, m in fitted.items()}
    out[f"prior:{prior.name}"] = PriorResidual.prefit(None, prior)
    return out


def recorded_prior(folder: Any) -> PriorInverse | None:
    """The prior a benchmark folder's ``prior.json`` records, or None without one."""
    from pathlib import Path

    record = Path(folder) / PriorRecord.FILE
    return PriorRecord.load(record).inverse() if record.is_file() else None
