"""Designs of experiment: which targets to visit, and in which order.

Target designs (:class:`GridDesign`, :class:`SobolDesign`,
:class:`LatinHypercubeDesign`, :class:`TrajectoryDesign`, :class:`TargetList`) give target tip
angles (yaw α, pitch β in degrees) for :func:`~continuumlab.collection.collect.collect`;
:class:`ForwardDesign` gives tendon commands (mm) for
:func:`~continuumlab.collection.collect.collect_forward`.

:class:`AdaptiveDesign` is not fixed in advance: it states the budget and the
batches, and :mod:`~continuumlab.collection.adaptive` chooses each batch from
what the robot measured before it.

Every design is a frozen dataclass with a ``seed`` and a ``to_dict()`` for the
dataset's metadata. A target design's :meth:`paths` says in which order each
repeat visits the targets: with tendon friction the robot's state depends on
where it came from, so the order is part of the experiment.
:func:`visiting_order` is the order the simulation's collector uses (on hardware the
design's own order is kept: the jumps between shuffled targets exceed a servo's
current limit): a grid, Sobol', Latin
hypercube or listed design visits its targets in one order on every repeat, except
on a path-dependent robot (tendon friction), where every repeat after the first
visits them in a seeded shuffle, so that the repeats of a target come from
different predecessors and their spread (the noise floor) holds the hysteresis,
as in a lab that makes several passes in shuffled order.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.stats import qmc

from continuumlab.errors import ContinuumLabError
from continuumlab.settings import DEFAULTS, PATH_ORDERS, PathOrder

Range = tuple[float, float]


class TargetDesign(Protocol):
    """What the collector needs from a design of target angles."""

    @property
    def seed(self) -> int:
        """Seed of any random draw of the design (read-only: designs are frozen)."""
        ...

    def targets(self) -> NDArray[np.float64]:
        """Targets, ndarray of shape (n, 2): yaw and pitch in degrees."""
        ...

    def paths(self, repeats: int) -> list[NDArray[np.int64]]:
        """One visiting order (indices into :meth:`targets`) per repeat."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON description."""
        ...


def _check_range(name: str, r: Range, limit: float = 180.0, *, single: bool = False) -> Range:
    """Check (low, high) in degrees; ``single`` allows low == high (one grid line)."""
    try:
        lo, hi = (float(r[0]), float(r[1]))
    except (TypeError, ValueError, IndexError):
        raise ContinuumLabError(f"{name} must be (low, high) in degrees, got {r!r}") from None
    ordered = lo <= hi if single else lo < hi
    if not (np.isfinite(lo) and np.isfinite(hi) and -limit <= lo <= hi <= limit and ordered):
        op = "<=" if single else "<"
        raise ContinuumLabError(
            f"{name} must satisfy -{limit:g} <= low {op} high <= {limit:g} (deg), got {r!r}"
        )
    return (lo, hi)


def _check_count(name: str, n: int, low: int = 1) -> None:
    if not isinstance(n, int | np.integer) or n < low:
        raise ContinuumLabError(f"{name} must be an integer >= {low}, got {n!r}")


def _same_order(n: int, repeats: int) -> list[NDArray[np.int64]]:
    return [np.arange(n, dtype=np.int64) for _ in range(repeats)]


#: Stream of the shuffled repeats (apart from any draw of the design's own seed).
_SHUFFLE_STREAM = 104729


def visiting_order(
    design: TargetDesign, repeats: int, *, path_dependent: bool, seed: int = 0
) -> list[NDArray[np.int64]]:
    """The order in which each repeat visits the design's targets, as collected.

    Parameters
    ----------
    design : TargetDesign
    repeats : int
        Passes over the targets, >= 1.
    path_dependent : bool
        Whether the robot's rest pose depends on where it came from (tendon friction).
    seed : int
        The collection's seed; with the design's seed it seeds the shuffles.

    Returns
    -------
    list of ndarray of int64
        One path (indices into ``design.targets()``) per repeat. Without path
        dependence, or for a :class:`TrajectoryDesign` (its order is the
        experiment), exactly ``design.paths(repeats)``. Otherwise repeat 0 is the
        design's path and every later repeat a seeded permutation of it: each
        repeat of a target is approached from another predecessor, so the repeats
        differ by the hysteresis as well as the tracker noise.

    Examples
    --------
    >>> d = SobolDesign(n=4, seed=1)
    >>> [p.tolist() for p in visiting_order(d, 2, path_dependent=False)]
    [[0, 1, 2, 3], [0, 1, 2, 3]]
    >>> p = visiting_order(d, 3, path_dependent=True)
    >>> p[0].tolist(), all(sorted(q.tolist()) == [0, 1, 2, 3] for q in p)
    ([0, 1, 2, 3], True)
    """
    paths = design.paths(repeats)
    if not path_dependent or isinstance(design, TrajectoryDesign):
        return paths
    ss = np.random.SeedSequence((int(design.seed), int(seed)), spawn_key=(_SHUFFLE_STREAM,))
    rng = np.random.default_rng(ss)
    return [paths[0]] + [rng.permutation(paths[0]).astype(np.int64) for _ in paths[1:]]


@dataclass(frozen=True)
class GridDesign:
    """A full grid of targets, α outer, β inner (raster order).

    Parameters
    ----------
    step_deg : float
        Grid spacing (deg), in yaw and pitch.
    alpha_range_deg, beta_range_deg : (float, float)
        Inclusive limits (deg); the end points are on the grid when the range
        is a multiple of ``step_deg``.
    seed : int
        Unused by the grid itself (kept for a uniform interface).

    Examples
    --------
    >>> GridDesign().targets().shape
    (361, 2)
    >>> GridDesign(step_deg=45).targets()[:3].tolist()
    [[-90.0, -90.0], [-90.0, -45.0], [-90.0, 0.0]]
    """

    step_deg: float = DEFAULTS.collect.step_deg
    alpha_range_deg: Range = (-90.0, 90.0)
    beta_range_deg: Range = (-90.0, 90.0)
    seed: int = 0

    def __post_init__(self) -> None:
        _check_range("alpha_range_deg", self.alpha_range_deg, single=True)
        _check_range("beta_range_deg", self.beta_range_deg, single=True)
        if not (isinstance(self.step_deg, int | float) and 0.1 <= self.step_deg <= 180):
            raise ContinuumLabError(f"step_deg must be in [0.1, 180] deg, got {self.step_deg!r}")

    def axis(self, r: Range) -> NDArray[np.float64]:
        """Grid values along one axis (deg)."""
        lo, hi = r
        n = int(np.floor((hi - lo) / self.step_deg + 1e-9)) + 1
        return np.asarray(lo + self.step_deg * np.arange(n), dtype=np.float64)

    def targets(self) -> NDArray[np.float64]:
        a = self.axis(self.alpha_range_deg)
        b = self.axis(self.beta_range_deg)
        A, B = np.meshgrid(a, b, indexing="ij")
        return np.column_stack([A.ravel(), B.ravel()])

    def paths(self, repeats: int) -> list[NDArray[np.int64]]:
        return _same_order(len(self.targets()), repeats)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "grid", **asdict(self)}


@dataclass(frozen=True)
class SobolDesign:
    """A scrambled Sobol' sequence over the target box (``scipy.stats.qmc.Sobol``).

    Parameters
    ----------
    n : int
        Number of targets; a power of two keeps Sobol's balance (every dyadic
        cell of the box holds its share of points).
    alpha_range_deg, beta_range_deg : (float, float)
        Limits of the box (deg).
    seed : int
        Seed of the scrambling.

    Examples
    --------
    >>> t = SobolDesign(n=64, seed=3).targets()
    >>> t.shape, bool((t >= -90).all() and (t <= 90).all())
    ((64, 2), True)
    """

    n: int = DEFAULTS.collect.samples
    alpha_range_deg: Range = (-90.0, 90.0)
    beta_range_deg: Range = (-90.0, 90.0)
    seed: int = 0

    def __post_init__(self) -> None:
        _check_range("alpha_range_deg", self.alpha_range_deg)
        _check_range("beta_range_deg", self.beta_range_deg)
        _check_count("n", self.n, 2)

    def targets(self) -> NDArray[np.float64]:
        s = qmc.Sobol(d=2, scramble=True, seed=self.seed)
        with warnings.catch_warnings():
            # Balance is documented on the class; a non-power of two is the user's choice.
            warnings.simplefilter("ignore", UserWarning)
            u = s.random(self.n)
        return _scale(u, self.alpha_range_deg, self.beta_range_deg)

    def paths(self, repeats: int) -> list[NDArray[np.int64]]:
        return _same_order(self.n, repeats)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "sobol", **asdict(self)}


@dataclass(frozen=True)
class LatinHypercubeDesign:
    """A Latin hypercube over the target box (``scipy.stats.qmc.LatinHypercube``).

    Each of the ``n`` equal strata of yaw, and of pitch, holds exactly one target.

    Examples
    --------
    >>> t = LatinHypercubeDesign(n=10, seed=0).targets()
    >>> sorted(np.floor((t[:, 0] + 90) / 18).astype(int).tolist()) == list(range(10))
    True
    """

    n: int = DEFAULTS.collect.samples
    alpha_range_deg: Range = (-90.0, 90.0)
    beta_range_deg: Range = (-90.0, 90.0)
    seed: int = 0

    def __post_init__(self) -> None:
        _check_range("alpha_range_deg", self.alpha_range_deg)
        _check_range("beta_range_deg", self.beta_range_deg)
        _check_count("n", self.n, 2)

    def targets(self) -> NDArray[np.float64]:
        u = qmc.LatinHypercube(d=2, seed=self.seed).random(self.n)
        return _scale(u, self.alpha_range_deg, self.beta_range_deg)

    def paths(self, repeats: int) -> list[NDArray[np.int64]]:
        return _same_order(self.n, repeats)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "lhs", **asdict(self)}


@dataclass(frozen=True)
class TrajectoryDesign:
    """Ordered paths through a grid of targets, one path per repeat.

    Parameters
    ----------
    step_deg, alpha_range_deg, beta_range_deg :
        The grid of targets, as in :class:`GridDesign`.
    order : {"serpentine", "random"}
        ``"serpentine"``: a boustrophedon through the grid (neighbouring
        targets follow each other), run backwards on every other repeat so
        each target is approached from both sides. ``"random"``: a fresh
        random order per repeat (large jumps, all approach directions).
    seed : int
        Seed of the random orders.

    Examples
    --------
    >>> d = TrajectoryDesign(step_deg=90, order="serpentine")
    >>> d.targets()[d.paths(1)[0]].tolist()[:4]
    [[-90.0, -90.0], [-90.0, 0.0], [-90.0, 90.0], [0.0, 90.0]]
    """

    step_deg: float = DEFAULTS.collect.step_deg
    alpha_range_deg: Range = (-90.0, 90.0)
    beta_range_deg: Range = (-90.0, 90.0)
    order: PathOrder = DEFAULTS.collect.order
    seed: int = 0

    def __post_init__(self) -> None:
        if self.order not in PATH_ORDERS:
            raise ContinuumLabError(f"order must be 'serpentine' or 'random', got {self.order!r}")
        self._grid()  # validates the grid parameters

    def _grid(self) -> GridDesign:
        return GridDesign(self.step_deg, self.alpha_range_deg, self.beta_range_deg, self.seed)

    def targets(self) -> NDArray[np.float64]:
        return self._grid().targets()

    def paths(self, repeats: int) -> list[NDArray[np.int64]]:
        g = self._grid()
        na, nb = len(g.axis(self.alpha_range_deg)), len(g.axis(self.beta_range_deg))
        idx = np.arange(na * nb, dtype=np.int64).reshape(na, nb)
        if self.order == "serpentine":
            idx[1::2] = idx[1::2, ::-1]  # every other row backwards: a boustrophedon
            path = idx.ravel()
            return [path if r % 2 == 0 else path[::-1].copy() for r in range(repeats)]
        rng = np.random.default_rng(self.seed)
        return [rng.permutation(na * nb).astype(np.int64) for _ in range(repeats)]

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "trajectory", **asdict(self)}


@dataclass(frozen=True)
class TargetList:
    """Targets given one by one (deg), visited in the order given by every repeat
    (every repeat after the first shuffled on a path-dependent robot: :func:`visiting_order`).

    What an adaptive collection measures in each round: the batch it chose.

    Examples
    --------
    >>> TargetList(((0.0, 1.0), (2.0, 3.0))).targets().tolist()
    [[0.0, 1.0], [2.0, 3.0]]
    """

    points: tuple[tuple[float, float], ...]
    seed: int = 0

    def __post_init__(self) -> None:
        a = np.asarray(self.points, dtype=float)
        if a.ndim != 2 or a.shape[1] != 2 or len(a) == 0 or not np.isfinite(a).all():
            raise ContinuumLabError(f"points must be (yaw, pitch) pairs in degrees, got {a.shape}")

    @classmethod
    def of(cls, targets: NDArray[np.float64], seed: int = 0) -> TargetList:
        """The list of the rows of ``targets`` (n, 2), deg."""
        return cls(tuple((float(a), float(b)) for a, b in np.asarray(targets, float)), seed)

    def targets(self) -> NDArray[np.float64]:
        return np.asarray(self.points, dtype=np.float64).reshape(-1, 2)

    def paths(self, repeats: int) -> list[NDArray[np.int64]]:
        return _same_order(len(self.points), repeats)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "points", "points": [list(p) for p in self.points], "seed": self.seed}


@dataclass(frozen=True)
class AdaptiveDesign:
    """A budget of targets chosen in batches where the robot is least known.

    :func:`~continuumlab.collection.adaptive.collect_adaptive` measures
    ``initial`` scrambled Sobol' targets, then fits a Gaussian process to the
    tendon lengths measured so far and picks each batch of ``batch`` targets,
    among ``candidates`` Sobol' points of the box, where its predictive
    variance is largest (updated after every pick, so a batch spreads out),
    until ``budget`` targets are measured.

    Parameters
    ----------
    budget : int
        Targets measured in all (the initial ones included), >= 2.
    batch : int
        Targets chosen per round after the first, >= 1.
    initial : int
        Space-filling targets of round 0, 2 to ``budget``.
    alpha_range_deg, beta_range_deg : (float, float)
        The box the targets are drawn from (deg).
    candidates : int
        Points of the box the sampler chooses among (a scrambled Sobol' set), >= budget.
    seed : int
        Seed of the initial targets and the candidates.

    Examples
    --------
    >>> d = AdaptiveDesign(budget=40, batch=8, initial=16)
    >>> d.rounds()
    [16, 8, 8, 8]
    >>> d.initial_targets().shape
    (16, 2)
    """

    budget: int = 100
    batch: int = 8
    initial: int = 16
    alpha_range_deg: Range = (-90.0, 90.0)
    beta_range_deg: Range = (-90.0, 90.0)
    candidates: int = 2048
    seed: int = 0

    def __post_init__(self) -> None:
        _check_range("alpha_range_deg", self.alpha_range_deg)
        _check_range("beta_range_deg", self.beta_range_deg)
        _check_count("budget", self.budget, 2)
        _check_count("batch", self.batch, 1)
        _check_count("initial", self.initial, 2)
        if self.initial > self.budget:
            raise ContinuumLabError(
                f"initial ({self.initial}) must not exceed the budget ({self.budget})"
            )
        _check_count("candidates", self.candidates, self.budget)

    def rounds(self) -> list[int]:
        """Targets measured in each round: ``initial``, then ``batch`` until the budget."""
        left = self.budget - self.initial
        return [self.initial] + [min(self.batch, left - k) for k in range(0, left, self.batch)]

    def initial_targets(self) -> NDArray[np.float64]:
        """Round 0: the first ``initial`` points of a scrambled Sobol' sequence (n, 2), deg."""
        return self._sobol(self.initial, stream=0)

    def candidate_targets(self) -> NDArray[np.float64]:
        """The points later rounds choose among (candidates, 2), deg; none is an initial one."""
        return self._sobol(self.candidates, stream=1)

    def _sobol(self, n: int, stream: int) -> NDArray[np.float64]:
        seq = np.random.SeedSequence(self.seed, spawn_key=(stream,))
        s = qmc.Sobol(d=2, scramble=True, seed=np.random.default_rng(seq))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # balance: a power of two is optional
            u = s.random(n)
        return _scale(u, self.alpha_range_deg, self.beta_range_deg)

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "adaptive", **asdict(self)}


@dataclass(frozen=True)
class ForwardDesign:
    """Random tendon commands, for users who sweep actuators rather than targets.

    Parameters
    ----------
    n : int
        Number of commands.
    max_mm : float
        Each tendon length change is first drawn uniformly in [-max_mm, max_mm]
        (mm). With ``sum_zero`` the projection then subtracts the row's mean, so
        a projected length lies in [-4/3 max_mm, 4/3 max_mm] (reached when one
        tendon is at +max_mm and the other two at -max_mm) and is no longer
        uniform; keep 4/3 max_mm within the robot's stroke.
    sum_zero : bool
        Project every command onto the plane L1 + L2 + L3 = 0 (pull one tendon
        in as much as the others pay out), as the baseline transfer function
        does: L_i - mean(L).
    seed : int
        Seed of the draw.

    Examples
    --------
    >>> L = ForwardDesign(n=5, max_mm=30, seed=0).commands()
    >>> L.shape, bool(np.allclose(L.sum(axis=1), 0)), bool(np.abs(L).max() <= 40)
    ((5, 3), True, True)
    """

    n: int = 500
    max_mm: float = 60.0
    sum_zero: bool = True
    seed: int = 0

    def __post_init__(self) -> None:
        _check_count("n", self.n, 1)
        if not (isinstance(self.max_mm, int | float) and 0 < self.max_mm <= 500):
            raise ContinuumLabError(f"max_mm must be in (0, 500] mm, got {self.max_mm!r}")

    def commands(self) -> NDArray[np.float64]:
        """Tendon commands, ndarray of shape (n, 3) in mm."""
        L = np.random.default_rng(self.seed).uniform(-self.max_mm, self.max_mm, (self.n, 3))
        if self.sum_zero:
            L -= L.mean(axis=1, keepdims=True)
        return L

    def to_dict(self) -> dict[str, Any]:
        return {"kind": "forward", **asdict(self)}


def _scale(u: NDArray[np.float64], ar: Range, br: Range) -> NDArray[np.float64]:
    return qmc.scale(u, [ar[0], br[0]], [ar[1], br[1]])


#: Names of the parameters before they carried their unit (datasets saved then).
_OLD_NAMES = {"step": "step_deg", "alpha_range": "alpha_range_deg", "beta_range": "beta_range_deg"}

AnyDesign = (
    GridDesign
    | SobolDesign
    | LatinHypercubeDesign
    | TrajectoryDesign
    | TargetList
    | AdaptiveDesign
    | ForwardDesign
)


_KINDS: dict[str, type[AnyDesign]] = {
    "grid": GridDesign,
    "sobol": SobolDesign,
    "lhs": LatinHypercubeDesign,
    "trajectory": TrajectoryDesign,
    "points": TargetList,
    "adaptive": AdaptiveDesign,
    "forward": ForwardDesign,
}


def target_design(
    name: str,
    *,
    step_deg: float,
    limit_deg: float,
    samples: int,
    order: PathOrder,
    seed: int,
    budget: int = DEFAULTS.collect.budget,
    batch: int = DEFAULTS.collect.batch,
    initial: int = DEFAULTS.collect.initial,
) -> TargetDesign | AdaptiveDesign:
    """The target design the ``collect`` options (or the ``[collect]`` section) name.

    Parameters
    ----------
    name : {"grid", "sobol", "lhs", "trajectory", "adaptive"}
        The design.
    step_deg : float
        Grid step (grid, trajectory), deg.
    limit_deg : float
        Targets from -limit to +limit in yaw and pitch, deg.
    samples : int
        Number of targets (sobol, lhs).
    order : {"serpentine", "random"}
        Path through the targets (trajectory).
    seed : int
        Seed of the design.
    budget, batch, initial : int
        Targets in all, per round, and in round 0 (adaptive).

    Examples
    --------
    >>> target_design("grid", step_deg=45, limit_deg=90, samples=0, order="serpentine",
    ...               seed=0).targets().shape
    (25, 2)
    """
    box = (-limit_deg, limit_deg)
    makers: dict[str, Callable[[], TargetDesign | AdaptiveDesign]] = {
        "grid": lambda: GridDesign(step_deg, box, box, seed),
        "sobol": lambda: SobolDesign(samples, box, box, seed),
        "lhs": lambda: LatinHypercubeDesign(samples, box, box, seed),
        "trajectory": lambda: TrajectoryDesign(step_deg, box, box, order, seed),
        "adaptive": lambda: AdaptiveDesign(
            budget, batch, initial, box, box, max(DEFAULTS.collect.candidates, budget), seed
        ),
    }
    if name not in makers:
        raise ContinuumLabError(f"design must be one of {', '.join(makers)}, got {name!r}")
    return makers[name]()


def design_from_dict(d: dict[str, Any]) -> AnyDesign:
    """Rebuild a design from its :meth:`to_dict` output (also the older names, ``step``).

    Examples
    --------
    >>> design_from_dict({"kind": "grid", "step": 30.0}).step_deg
    30.0
    """
    d = {_OLD_NAMES.get(k, k): v for k, v in d.items()}
    kind = d.pop("kind", None)
    if kind not in _KINDS:
        raise ContinuumLabError(f"unknown design kind {kind!r}; known: {sorted(_KINDS)}")
    for k in ("alpha_range_deg", "beta_range_deg"):
        if k in d:
            d[k] = tuple(d[k])
    if "points" in d:
        d["points"] = tuple(tuple(p) for p in d["points"])
    return _KINDS[kind](**d)
