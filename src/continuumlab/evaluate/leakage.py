"""The leakage guard: near-duplicate rows on both sides of a split.

A split by target keeps the readings of one target together, but a user's file
may give one pose several ids (one per reading, say), so its readings can still
sit on both sides. :func:`leakage` counts the test rows with a training row within
the repeats' tolerance (:func:`continuumlab.data.grouping.estimate_tolerance`), and
:func:`merge_near_duplicates` joins such groups so that a second split is honest.
The benchmark (:mod:`continuumlab.evaluate.benchmark`) is its one user.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from continuumlab.data.grouping import connected_groups, first_appearance

#: Share of test rows with a near-duplicate in training above which a split leaks.
LEAK_SHARE = 0.05


@dataclass(frozen=True)
class Leakage:
    """Near-duplicates across a split.

    Attributes
    ----------
    n_test : int
        Test rows.
    n_leaked : int
        Test rows with a training row within ``tolerance`` (standardised inputs).
    tolerance : float
        The distance used (0: exact duplicates only).
    """

    n_test: int
    n_leaked: int
    tolerance: float

    @property
    def share(self) -> float:
        """Share of test rows with a near-duplicate in training."""
        return self.n_leaked / self.n_test if self.n_test else 0.0

    @property
    def leaks(self) -> bool:
        """True when the share exceeds :data:`LEAK_SHARE`."""
        return self.share > LEAK_SHARE


def leakage(xs: ArrayLike, train: ArrayLike, test: ArrayLike, tolerance: float | None) -> Leakage:
    """How many test rows have a near-duplicate among the training rows.

    Parameters
    ----------
    xs : array_like of shape (n, d)
        Standardised inputs of all rows.
    train, test : array_like of int
        Row indices of the two sides of the split.
    tolerance : float or None
        Near-duplicate distance (from :func:`estimate_tolerance`); None counts
        exact duplicates only.

    Examples
    --------
    >>> x = np.array([[0.0], [1e-5], [1.0], [2.0]])
    >>> leakage(x, [0, 2], [1, 3], 1e-3).n_leaked
    1
    """
    xs = np.asarray(xs, dtype=float)
    train = np.asarray(train, dtype=np.intp)
    test = np.asarray(test, dtype=np.intp)
    tol = 0.0 if tolerance is None else float(tolerance)
    if not len(train) or not len(test):
        return Leakage(len(test), 0, tol)
    d, _ = cKDTree(xs[train]).query(xs[test], k=1)
    return Leakage(len(test), int(np.sum(np.asarray(d) <= tol)), tol)


def merge_near_duplicates(
    xs: ArrayLike, groups: ArrayLike, tolerance: float | None
) -> NDArray[np.int64]:
    """Groups joined wherever two of their rows lie within ``tolerance``.

    The components of the graph whose edges are the given groups (rows of one
    group chained in order) and the near-duplicate pairs.
    """
    xs = np.asarray(xs, dtype=float)
    groups = np.asarray(groups)
    n = len(xs)
    pairs = cKDTree(xs).query_pairs(
        0.0 if tolerance is None else float(tolerance), output_type="ndarray"
    )
    codes = first_appearance(groups)
    order = np.argsort(codes, kind="stable")
    same = codes[order][1:] == codes[order][:-1]
    chain = np.column_stack([order[:-1][same], order[1:][same]])
    return connected_groups(n, np.concatenate([np.asarray(pairs).reshape(-1, 2), chain]))
