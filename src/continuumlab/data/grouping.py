"""Which rows are repeats of one target, on real measurements, and whether a split leaks.

A real tracker never reads one pose twice the same: five readings of one
commanded pose differ by a few hundredths of a degree, so "identical inputs"
never matches and a split by row puts near-copies of every test row into
training. This module finds repeats the way the data allow, in this order
(:func:`find_repeats`):

1. a column that says so (``target_id``, or the user's ``--groups COLUMN``);
2. the commanded target columns of simulated data (``target_alpha``, ``target_beta``);
3. identical inputs, when most rows share theirs (the inputs are commands), or
   identical outputs, when the data were recorded on a command grid and the
   outputs are the commands (learning commands from measured poses);
4. inputs within a tolerance estimated from the data (:func:`estimate_tolerance`):
   the distances from each row to its nearest rows, on standardised inputs,
   fall into two clusters -- readings of one pose and distinct poses -- with an
   empty gap between them; the tolerance is the middle of that gap (in decades).
   Exact duplicates are the special case of a zero tolerance;
5. otherwise every row is its own target.

Rows within the tolerance of each other are joined by the connected
components of the neighbour graph (:func:`scipy.sparse.csgraph.connected_components`
on the pairs from :meth:`scipy.spatial.cKDTree.query_pairs`), so the cost is
that of a k-d tree query: 30,000 rows take well under a second.

:func:`leakage` measures, for a split, how many test rows have a training row
within the tolerance (a near-duplicate), and :func:`merge_near_duplicates`
regroups them; the benchmark refuses or regroups before it trusts a split.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from continuumlab.data.numbers import shorten
from continuumlab.errors import DatasetError

#: Neighbours per row whose distances are pooled to find the gap between repeats and poses.
NEIGHBOURS = 16
#: Shortest empty gap (decades of distance) that separates readings of one pose from others.
MIN_GAP_DECADES = 0.5
#: Share of rows that must share their output vector for the "command grid" rule.
GRID_SHARE = 0.5
#: Largest within-group share of the input variance for identical outputs to be repeats.
GRID_SCATTER = 0.01
#: Columns recognised as the recording order (the last one is the position along it).
ORDER_COLUMNS: tuple[str, ...] = ("trajectory", "step", "timestamp")

_BIN_DECADES = 0.05


@dataclass(frozen=True)
class Grouping:
    """How rows were grouped into targets.

    Attributes
    ----------
    ids : ndarray of int64, shape (n,)
        Target id of each row, numbered in order of first appearance.
    rule : str
        In words: ``"target_id column"``, ``"column 'pose'"``, ``"commanded target
        columns"``, ``"identical outputs (command grid)"``, ``"inputs within an
        estimated tolerance"``, ``"identical inputs"`` or ``"none (every row its
        own target)"``.
    tolerance : dict of str to float
        The input tolerance in each input's own units (empty unless rule 4 applied).
    scaled_tolerance : float or None
        The same tolerance on standardised inputs (what the k-d tree used).
    """

    ids: NDArray[np.int64]
    rule: str
    tolerance: dict[str, float] = field(default_factory=dict)
    scaled_tolerance: float | None = None

    @property
    def n_groups(self) -> int:
        """Number of distinct targets."""
        return len(np.unique(self.ids)) if len(self.ids) else 0

    def describe(self) -> str:
        """One line for ``inspect`` and the benchmark notes."""
        n, g = len(self.ids), self.n_groups
        text = f"{g} targets of {n} rows ({n / max(g, 1):.3g} per target) by {self.rule}"
        if self.tolerance:
            tol = ", ".join(f"{c} {v:.3g}" for c, v in self.tolerance.items())
            text += f" (tolerance {tol})"
        return text

    def to_meta(self) -> dict[str, Any]:
        """What goes to ``Dataset.meta``: rule, tolerance per input, scaled tolerance."""
        meta: dict[str, Any] = {"grouping": self.rule}
        if self.tolerance:
            meta["grouping_tolerance"] = dict(self.tolerance)
            meta["grouping_scaled_tolerance"] = self.scaled_tolerance
        return meta


def standardise(X: ArrayLike) -> NDArray[np.float64]:
    """Inputs centred and divided by their standard deviation (constant columns by 1)."""
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        X = X[:, None]
    scale = X.std(axis=0) if len(X) else np.ones(X.shape[1])
    scale = np.where(scale > 0, scale, 1.0)
    return (X - X.mean(axis=0)) / scale


def estimate_tolerance(X: ArrayLike, neighbours: int = NEIGHBOURS) -> float | None:
    """Distance (standardised inputs) below which two rows are readings of one pose.

    The distances from every row to its ``neighbours`` nearest rows are pooled
    and binned in steps of 0.05 decade. Readings of one pose and distinct poses
    give two clusters of distances; the tolerance is the middle (in log
    distance) of the longest empty run of bins, at least
    :data:`MIN_GAP_DECADES` long, with at least 1 % of the distances on each
    side. ``None`` when there is no such gap: nothing looks like a repeat.

    Parameters
    ----------
    X : array_like of shape (n, d)
        Inputs on a common scale (see :func:`standardise`).
    neighbours : int
        Nearest rows per row (more than the repeats per pose).

    Returns
    -------
    float or None

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> poses = rng.uniform(-1, 1, (200, 2))
    >>> X = np.repeat(poses, 5, axis=0) + rng.normal(0, 1e-4, (1000, 2))
    >>> tol = estimate_tolerance(X)
    >>> bool(1e-4 < tol < 0.02)
    True
    >>> estimate_tolerance(rng.uniform(-1, 1, (1000, 2))) is None
    True
    """
    X = np.asarray(X, dtype=float)
    n = len(X)
    if n < 4:
        return None
    k = min(int(neighbours), n - 1)
    dist, _ = cKDTree(X).query(X, k=k + 1)
    d = np.asarray(dist)[:, 1:].ravel()
    d = d[np.isfinite(d) & (d > 0)]
    if len(d) < 20:
        return None
    logs = np.log10(d)
    lo, hi = float(logs.min()), float(logs.max())
    if hi - lo < MIN_GAP_DECADES:
        return None
    edges = np.arange(lo, hi + _BIN_DECADES, _BIN_DECADES)
    counts, edges = np.histogram(logs, bins=edges)
    empty = counts <= 1e-4 * len(logs)
    below = np.cumsum(counts)  # distances at or below the end of each bin
    total = len(logs)
    best: tuple[float, float] | None = None  # (length, middle)
    # Runs of empty bins: starts where an empty run begins, ends where it stops.
    padded = np.concatenate([[False], empty, [False]])
    starts = np.flatnonzero(~padded[:-1] & padded[1:])
    ends = np.flatnonzero(padded[:-1] & ~padded[1:])
    for s, e in zip(starts, ends, strict=True):
        length = float(edges[e] - edges[s])
        mass_below = below[s - 1] if s > 0 else 0
        if length < MIN_GAP_DECADES or mass_below < 0.01 * total:
            continue
        if total - mass_below < 0.01 * total:
            continue
        if best is None or length > best[0]:
            best = (length, float(edges[s] + edges[e]) / 2)
    if best is None:
        return None
    return float(10 ** best[1])


def cluster_within(X: ArrayLike, tolerance: float) -> NDArray[np.int64]:
    """Connected components of the rows within ``tolerance`` of each other.

    Parameters
    ----------
    X : array_like of shape (n, d)
        Inputs on the scale of ``tolerance``.
    tolerance : float
        Largest distance between two rows joined directly (0: identical rows only).

    Returns
    -------
    ndarray of int64, shape (n,)
        Component of each row, numbered in order of first appearance.
    """
    X = np.asarray(X, dtype=float)
    n = len(X)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = cKDTree(X).query_pairs(max(float(tolerance), 0.0), output_type="ndarray")
    return connected_groups(n, pairs)


def connected_groups(n: int, pairs: NDArray[np.intp]) -> NDArray[np.int64]:
    """Labels 0, 1, 2, ... (first appearance) of the graph components over ``n`` rows.

    Parameters
    ----------
    n : int
        Number of rows (nodes).
    pairs : ndarray of shape (m, 2)
        Row index pairs that belong together (edges).
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    return first_appearance(labels)


def first_appearance(labels: ArrayLike) -> NDArray[np.int64]:
    """Relabel any labels 0, 1, 2, ... in order of first appearance."""
    codes, _ = pd.factorize(pd.Series(np.asarray(labels)), sort=False)
    return np.asarray(codes, dtype=np.int64)


def find_repeats(
    frame: pd.DataFrame,
    inputs: Sequence[str],
    outputs: Sequence[str],
    *,
    target_columns: Sequence[str] = (),
) -> Grouping:
    """Group the rows of ``frame`` into targets (see the module docstring for the rules).

    Parameters
    ----------
    frame : DataFrame
        Finite numeric ``inputs`` and ``outputs`` columns.
    inputs, outputs : sequence of str
        Model input and output columns.
    target_columns : sequence of str
        Commanded target columns present in the frame (rule 2), if any.

    Returns
    -------
    Grouping
    """
    n = len(frame)
    if n == 0:
        return Grouping(np.zeros(0, dtype=np.int64), "none (every row its own target)")
    if target_columns:
        ids = np.asarray(frame.groupby(list(target_columns), sort=False).ngroup(), np.int64)
        return Grouping(ids, "commanded target columns")
    X = frame[list(inputs)].to_numpy(dtype=float)
    scale = X.std(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    xs = (X - X.mean(axis=0)) / scale
    exact = cluster_within(xs, 0.0)
    if _shared_share(exact) >= GRID_SHARE:  # commands as inputs: repeats are identical
        return Grouping(exact, "identical inputs")
    Y = frame[list(outputs)].to_numpy(dtype=float)
    by_outputs = first_appearance(pd.MultiIndex.from_arrays(list(Y.T)).factorize()[0])
    if _shared_share(by_outputs) >= GRID_SHARE and _tight(xs, by_outputs):
        return Grouping(by_outputs, "identical outputs (command grid)")
    tol = estimate_tolerance(xs)
    if tol is not None:
        ids = cluster_within(xs, tol)
        if len(np.unique(ids)) < n:
            per_input = {c: float(tol * s) for c, s in zip(inputs, scale, strict=True)}
            return Grouping(ids, "inputs within an estimated tolerance", per_input, tol)
    if len(np.unique(exact)) < n:
        return Grouping(exact, "identical inputs")
    return Grouping(np.arange(n, dtype=np.int64), "none (every row its own target)")


def _tight(xs: NDArray[np.float64], ids: NDArray[np.int64]) -> bool:
    """Whether the rows of each group scatter little in the inputs (readings of one pose).

    Within-group variance of the standardised inputs under :data:`GRID_SCATTER`
    of the total: identical commands that reach one pose, not a constant output
    (a slack tendon) shared by poses far apart.
    """
    n_groups = int(ids.max()) + 1 if len(ids) else 0
    if n_groups < 2:
        return False
    sums = np.zeros((n_groups, xs.shape[1]))
    np.add.at(sums, ids, xs)
    means = sums / np.bincount(ids, minlength=n_groups)[:, None]
    within = float(np.mean((xs - means[ids]) ** 2))
    return within < GRID_SCATTER * float(np.mean(xs**2))


def _shared_share(ids: NDArray[np.int64]) -> float:
    """Share of rows whose id is shared with another row."""
    if not len(ids):
        return 0.0
    counts = np.bincount(ids)
    return float(np.sum(counts[ids] >= 2) / len(ids))


# -- columns the user names: groups and recording order ---------------------------------


def group_ids(frame: pd.DataFrame, column: str, source: str = "data") -> NDArray[np.int64]:
    """Target ids from a user's grouping column (numbers or labels), first appearance order."""
    if column not in frame.columns:
        raise DatasetError(
            f"{source}: --groups column {shorten(column)} is not in the file; "
            f"it has {', '.join(map(shorten, frame.columns[:12]))}"
        )
    values = frame[column]
    if values.isna().any():
        rows = np.flatnonzero(values.isna().to_numpy())
        raise DatasetError(f"{source}: --groups column {column!r} is empty in row {rows[0]}")
    return first_appearance(values.to_numpy())


def order_columns(
    frame: pd.DataFrame, order: Sequence[str], source: str = "data"
) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
    """Trajectory and step of every row from the user's order columns.

    The last column is the position along a recording (a step number or a
    timestamp: numbers, or dates pandas can read); any columns before it say
    which recording (trajectory) a row belongs to. Steps are the ranks of the
    positions within each trajectory (0, 1, 2, ...).

    Raises
    ------
    DatasetError
        A missing column, an unreadable position, or two rows of one
        trajectory at the same position.
    """
    order = list(order)
    if not order:
        raise DatasetError(f"{source}: --order needs at least one column")
    missing = [c for c in order if c not in frame.columns]
    if missing:
        raise DatasetError(
            f"{source}: --order column(s) {', '.join(map(shorten, missing))} not in the file; "
            f"it has {', '.join(map(shorten, frame.columns[:12]))}"
        )
    *keys, position = order
    if keys:
        traj = pd.MultiIndex.from_frame(frame[keys]).factorize()[0]
    else:
        traj = np.zeros(len(frame), dtype=np.int64)
    pos = pd.to_numeric(frame[position], errors="coerce")
    if pos.isna().any():
        try:
            stamps = pd.to_datetime(frame[position], errors="raise", format="mixed")
            pos = pd.Series(stamps.astype("int64"), index=frame.index)
        except (ValueError, TypeError):
            row = int(np.flatnonzero(pos.isna().to_numpy())[0])
            raise DatasetError(
                f"{source}: --order column {position!r} row {row}: "
                f"{shorten(frame[position].iat[row])} is neither a number nor a date"
            ) from None
    table = pd.DataFrame({"t": np.asarray(traj), "p": pos.to_numpy()})
    if table.duplicated().any():
        row = int(np.flatnonzero(table.duplicated().to_numpy())[0])
        raise DatasetError(
            f"{source}: rows of one recording share the position {position!r} = "
            f"{shorten(frame[position].iat[row])} (row {row}); each position along a path is "
            "measured once"
        )
    step = table.groupby("t")["p"].rank(method="first").to_numpy() - 1
    return np.asarray(traj, dtype=np.int64), step.astype(np.int64)
