"""Seeds for the inverse solve: the order in which targets are solved, and where each starts.

Targets are solved in levels, coarse to fine (:func:`seeding_levels`); each target
of a finer level starts from the commands and Jacobians of its solved neighbours
(:func:`neighbour_seeds`), so a fine grid needs far fewer settles per target than
a start from the baseline.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray


def seeding_levels(targets: NDArray[np.float64]) -> list[NDArray[np.int64]]:
    """The targets in levels, coarse to fine: disjoint index arrays that cover them all.

    Level k holds, for every cell of a square grid of side ``span / 2**(k + 3)``
    over the targets (``span`` their larger range), that has no target of an
    earlier level yet, the target nearest the cell's centre; the last level holds
    every target left. On a regular grid each level is about four times the one
    before, so each is seeded from neighbours about twice as close as the last
    (the error of a linear interpolation falls with the square of the spacing).
    Designs of under 32 targets are one level. Deterministic (ties go to the
    lowest index), O(n log n) per level.

    Examples
    --------
    >>> from continuumlab.collection.designs import GridDesign
    >>> t = GridDesign(step_deg=10).targets()
    >>> [len(level) for level in seeding_levels(t)]
    [81, 208, 72]
    """
    n = len(targets)
    if n < 32:
        return [np.arange(n, dtype=np.int64)]
    lo = targets.min(axis=0)
    span = float(np.ptp(targets, axis=0).max()) or 1.0
    taken = np.zeros(n, dtype=bool)
    levels: list[NDArray[np.int64]] = []
    h = span / 8.0
    while True:
        cells = np.floor((targets - lo) / h).astype(np.int64)
        if len(np.unique(cells, axis=0)) >= n:  # one target per cell: the rest is the last level
            break
        key = cells[:, 0] * (int(cells[:, 1].max()) + 1) + cells[:, 1]
        centre = lo + (cells + 0.5) * h
        dist = np.hypot(*(targets - centre).T)
        # cells that already hold an earlier level's target get nothing new
        full = np.unique(key[taken])
        free = ~taken & ~np.isin(key, full)
        cand = np.flatnonzero(free)
        order = cand[np.lexsort((cand, dist[cand], key[cand]))]
        first = order[np.r_[True, key[order][1:] != key[order][:-1]]] if len(order) else order
        if len(first):
            pick = np.sort(first).astype(np.int64)
            levels.append(pick)
            taken[pick] = True
        h /= 2.0
    rest = np.flatnonzero(~taken).astype(np.int64)
    if len(rest):
        levels.append(rest)
    return levels


def near_reached(
    solved_targets: NDArray[np.float64],
    reachable: NDArray[np.bool_],
    targets: NDArray[np.float64],
    k: int = 4,
) -> NDArray[np.bool_]:
    """Whether any of the ``k`` solved targets nearest each target was reached.

    Where none was (deep outside the workspace: every neighbour missed too) the
    target is settled once at the nearest neighbour's best command and recorded
    as missed, instead of a Broyden solve and a retry from the baseline: that
    retry does not rescue a target whose neighbours all missed, and the two cost
    several settles each.
    """
    from scipy.spatial import cKDTree

    if not len(targets):
        return np.zeros(0, dtype=bool)
    if len(solved_targets) <= k:
        return np.ones(len(targets), dtype=bool)
    nearest = cKDTree(solved_targets).query(targets, k=k)[1]
    return np.asarray(reachable[nearest].any(axis=1), dtype=bool)


def neighbour_seeds(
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


# ---------------------------------------------------------------------------
# what collect and collect_forward share
# ---------------------------------------------------------------------------
