"""Targets of the closed loop: the paper's sweeps and unseen random targets.

The paper's yaw and pitch sweeps lie on the 10° grid the data were collected on:
they are *training* targets (on-grid), kept for the paper's figure and never
scored. The closed loop is scored on :func:`unseen_targets`: several
independent draws of random targets over the reachable workspace, none within
``min_distance_deg`` of a target the models were trained on.

Also :func:`tip_axis`, the direction a pair of tip angles points in.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "ON_GRID_SETS",
    "ClosedLoopTargets",
    "paper_targets",
    "random_targets",
    "tip_axis",
    "unseen_targets",
    "validation_targets",
    "workspace_targets",
]

FloatArray = NDArray[np.float64]

#: Target sets on the collection grid (training targets): shown, never scored.
ON_GRID_SETS = ("yaw sweep", "pitch sweep")

#: Least distance (deg) of an unseen target from every training target; above the
#: scatter of repeated readings of one pose (the grouping tolerance) by far.
MIN_DISTANCE_DEG = 0.5


@dataclass(frozen=True)
class ClosedLoopTargets:
    """Targets (deg) and the set each belongs to ("yaw sweep", "pitch sweep", "random")."""

    targets: FloatArray
    sets: NDArray[np.str_]

    def __len__(self) -> int:
        return len(self.targets)

    def __add__(self, other: ClosedLoopTargets) -> ClosedLoopTargets:
        return ClosedLoopTargets(
            np.vstack([self.targets, other.targets]), np.concatenate([self.sets, other.sets])
        )

    @property
    def scored(self) -> NDArray[np.bool_]:
        """Targets the closed loop is scored on: every set but the on-grid sweeps
        (all targets when there is nothing else)."""
        off = ~np.isin(self.sets, ON_GRID_SETS)
        return off if off.any() else np.ones(len(self), dtype=bool)

    @property
    def draws(self) -> list[str]:
        """Names of the scored sets (independent draws), in order."""
        return [str(s) for s in dict.fromkeys(self.sets[self.scored].tolist())]


def paper_targets(limit_deg: float = 90.0, step_deg: float = 10.0) -> ClosedLoopTargets:
    """The paper's sweeps: yaw from −limit to +limit at pitch 0, then pitch at yaw 0.

    Examples
    --------
    >>> t = paper_targets()
    >>> len(t), t.targets[0].tolist(), t.targets[19].tolist()
    (38, [-90.0, 0.0], [0.0, -90.0])
    """
    a = np.arange(-limit_deg, limit_deg + 1e-9, step_deg)
    z = np.zeros_like(a)
    yaw, pitch = np.column_stack([a, z]), np.column_stack([z, a])
    sets = np.array(["yaw sweep"] * len(a) + ["pitch sweep"] * len(a))
    return ClosedLoopTargets(np.vstack([yaw, pitch]), sets)


def random_targets(
    region_deg: ArrayLike | None = None, n: int = 100, *, seed: int = 0, limit_deg: float = 90.0
) -> ClosedLoopTargets:
    """Random targets, uniform over a region: never on the data's grid (held out).

    Parameters
    ----------
    region_deg : array_like of shape (m, 2), optional
        Points whose convex hull is the region, e.g. the reachable targets of the
        data or the hull stored by :func:`continuumlab.identify.identify`;
        default the square ±``limit_deg``.
    n : int
        Number of targets.
    seed : int
        Seed of the draw.
    """
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(seed)
    if region_deg is None:
        return ClosedLoopTargets(
            rng.uniform(-limit_deg, limit_deg, (n, 2)), np.array(["random"] * n)
        )
    pts = np.asarray(region_deg, dtype=float)
    hull = Delaunay(pts)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    out = np.empty((0, 2))
    while len(out) < n:
        draw = rng.uniform(lo, hi, (4 * n, 2))
        out = np.vstack([out, draw[hull.find_simplex(draw) >= 0]])
    return ClosedLoopTargets(out[:n], np.array(["random"] * n))


def unseen_targets(
    region_deg: ArrayLike | None,
    training_deg: ArrayLike | None,
    *,
    n: int = 100,
    draws: int = 5,
    seed: int = 0,
    min_distance_deg: float = MIN_DISTANCE_DEG,
    limit_deg: float = 90.0,
) -> ClosedLoopTargets:
    """Independent draws of random targets, none near a training target.

    Parameters
    ----------
    region_deg : array_like of shape (m, 2) or None
        Points whose convex hull is the region (the reachable hull stored by
        :func:`continuumlab.identify.identify`); None: the square ±``limit_deg``.
    training_deg : array_like of shape (k, 2) or None
        The targets the models were trained on (``training_targets_deg`` of the
        identification: the benchmark's training part).
    n, draws : int
        Targets per draw, and independent draws (sets ``"unseen 1"``, ...).
    seed : int
        Seed of the first draw; draw ``k`` uses ``seed + k``.
    min_distance_deg : float
        A target closer than this to a training target is redrawn.

    Returns
    -------
    ClosedLoopTargets

    Examples
    --------
    >>> grid = np.array([[a, b] for a in range(-40, 41, 10) for b in range(-40, 41, 10)], float)
    >>> t = unseen_targets(grid, grid, n=50, draws=3, seed=0, min_distance_deg=1.0)
    >>> len(t), t.draws
    (150, ['unseen 1', 'unseen 2', 'unseen 3'])
    >>> d = np.hypot(*(t.targets[:, None, :] - grid[None]).transpose(2, 0, 1))
    >>> bool(d.min() >= 1.0)
    True
    """
    from scipy.spatial import cKDTree

    train = None if training_deg is None else np.asarray(training_deg, dtype=float).reshape(-1, 2)
    tree = cKDTree(train) if train is not None and len(train) else None
    parts = []
    for k in range(draws if n > 0 else 0):
        got = np.empty((0, 2))
        attempt = 0
        while len(got) < n:
            draw = random_targets(
                region_deg, 2 * n, seed=seed + k + 1000 * attempt, limit_deg=limit_deg
            )
            T = draw.targets
            if tree is not None:
                T = T[tree.query(T)[0] >= min_distance_deg]
            got = np.vstack([got, T])
            attempt += 1
            if attempt > 50:
                raise ValueError("no room for unseen targets: the training targets fill the region")
        parts.append(ClosedLoopTargets(got[:n], np.array([f"unseen {k + 1}"] * n)))
    if not parts:
        return ClosedLoopTargets(np.empty((0, 2)), np.array([], dtype=str))
    out = parts[0]
    for p in parts[1:]:
        out = out + p
    return out


def validation_targets(
    region_deg: ArrayLike | None,
    training_deg: ArrayLike | None,
    *,
    n: int = 100,
    draws: int = 5,
    seed: int = 0,
    min_distance_deg: float = MIN_DISTANCE_DEG,
    limit_deg: float = 90.0,
    step_deg: float = 10.0,
) -> ClosedLoopTargets:
    """The paper's sweeps (on-grid, for its figure) followed by :func:`unseen_targets`."""
    return paper_targets(limit_deg, step_deg) + unseen_targets(
        region_deg,
        training_deg,
        n=n,
        draws=draws,
        seed=seed,
        min_distance_deg=min_distance_deg,
        limit_deg=limit_deg,
    )


def workspace_targets(
    region_deg: ArrayLike | None = None,
    *,
    n_random: int = 100,
    seed: int = 0,
    limit_deg: float = 90.0,
    step_deg: float = 10.0,
) -> ClosedLoopTargets:
    """The paper's yaw and pitch sweeps followed by ``n_random`` held-out random targets."""
    return paper_targets(limit_deg, step_deg) + random_targets(
        region_deg, n_random, seed=seed, limit_deg=limit_deg
    )


def tip_axis(angles_deg: ArrayLike) -> FloatArray:
    """Unit tip axes (base frame) of tip angles: the swing rotation of +z by (β, α, 0).

    α (the rotation vector's y component) tilts the axis toward +x, β (its x
    component) toward −y.

    Examples
    --------
    >>> (tip_axis([[90.0, 0.0], [0.0, 90.0]]).round(6) + 0.0).tolist()
    [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
    """
    a = np.radians(np.atleast_2d(np.asarray(angles_deg, dtype=float)))
    theta = np.hypot(a[:, 0], a[:, 1])
    s = np.where(theta > 0, np.sin(theta) / np.where(theta > 0, theta, 1.0), 1.0)
    return np.column_stack([a[:, 0] * s, -a[:, 1] * s, np.cos(theta)])
