"""Splitting by target: repeats of one target never sit on both sides of a split.

A dataset holds several measurements (repeats) of each commanded target. A row
split would put some repeats of a target in training and others in testing, and
a model that memorises targets would look as good as the noise: the split must
be by target. Rows are grouped by ``target_id``; a user's CSV without one is
grouped by identical inputs (:attr:`continuumlab.data.dataset.Dataset.groups`
does that).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray
from sklearn.model_selection import GroupKFold, GroupShuffleSplit

from continuumlab.errors import DatasetError

#: The parts a row of a split can be in (``split.csv``'s ``part`` column).
PARTS = ("train", "test")


@dataclass(frozen=True)
class TargetSplit:
    """A held-out test set and k cross-validation folds on the rest, all by target.

    Attributes
    ----------
    train : ndarray of int, shape (n_train,)
        Row indices of the training part (everything not held out), sorted.
    test : ndarray of int, shape (n_test,)
        Row indices of the held-out test set, sorted.
    folds : list of (ndarray, ndarray)
        ``(fit_rows, validation_rows)`` of each cross-validation fold, as row
        indices into the full data (subsets of ``train``), sorted.
    groups : ndarray of shape (n,), optional
        The target id of every row the split was drawn on: after the
        benchmark's leakage guard these are the merged targets, so the noise
        floor and any later fit group the rows exactly as the split did.
    """

    train: NDArray[np.intp]
    test: NDArray[np.intp]
    folds: list[tuple[NDArray[np.intp], NDArray[np.intp]]]
    groups: NDArray[Any] | None = None

    @property
    def n_folds(self) -> int:
        """Number of cross-validation folds."""
        return len(self.folds)

    @property
    def n_rows(self) -> int:
        """Rows the split was drawn on (train + test)."""
        return len(self.train) + len(self.test)

    def to_frame(self) -> pd.DataFrame:
        """One row per data row: ``row``, ``target`` (its group id), ``part``
        (``"train"``/``"test"``) and ``fold`` (the CV fold it validates; -1 for test rows)."""
        n = self.n_rows
        part = np.full(n, "train", dtype=object)
        part[self.test] = "test"
        fold = np.full(n, -1, dtype=int)
        for k, (_, val) in enumerate(self.folds):
            fold[val] = k
        groups = self.groups if self.groups is not None else np.arange(n)
        return pd.DataFrame(
            {"row": np.arange(n), "target": np.asarray(groups), "part": part, "fold": fold}
        )

    @classmethod
    def from_frame(cls, frame: pd.DataFrame, where: str = "split") -> TargetSplit:
        """The split of :meth:`to_frame`'s table, checked.

        Raises
        ------
        DatasetError
            A missing column, a row number out of order, a part other than
            train/test, a fold that is not one of the training rows', or a
            target on both sides.
        """
        missing = [c for c in ("row", "target", "part", "fold") if c not in frame]
        if missing:
            raise DatasetError(f"{where}: missing column(s) {', '.join(missing)}")
        rows = pd.to_numeric(frame["row"], errors="coerce").to_numpy()
        if not np.array_equal(rows, np.arange(len(frame))):
            raise DatasetError(f"{where}: column 'row' must number the rows 0, 1, 2, ...")
        part = frame["part"].astype(str).to_numpy()
        bad = sorted(set(part) - set(PARTS))
        if bad:
            raise DatasetError(f"{where}: part must be train or test, got {bad[0][:40]!r}")
        fold = pd.to_numeric(frame["fold"], errors="coerce").to_numpy()
        if not np.all(np.isfinite(fold)) or np.any((part == "test") != (fold < 0)):
            raise DatasetError(f"{where}: fold must be -1 for test rows and >= 0 for training rows")
        groups = frame["target"].to_numpy()
        train, test = np.flatnonzero(part == "train"), np.flatnonzero(part == "test")
        if np.intersect1d(groups[train], groups[test]).size:
            raise DatasetError(f"{where}: a target is on both sides of the split")
        n_folds = int(fold.max()) + 1 if len(train) else 0
        folds = [(train[fold[train] != k], train[fold[train] == k]) for k in range(max(n_folds, 0))]
        return cls(train=train, test=test, folds=folds, groups=groups)


def split_by_target(
    groups: ArrayLike, *, folds: int = 5, test_size: float = 0.2, seed: int = 0
) -> TargetSplit:
    """Hold out a share of the targets for testing and k-fold the rest, by target.

    The test set is drawn with :class:`~sklearn.model_selection.GroupShuffleSplit`
    (``test_size`` is a share of the targets, not of the rows); the rest is split
    with a shuffled :class:`~sklearn.model_selection.GroupKFold`. Both are seeded,
    so the same ``seed`` gives the same rows.

    Parameters
    ----------
    groups : array_like of shape (n,)
        Target id of each row; rows with the same id are repeats.
    folds : int
        Number of cross-validation folds, at least 2.
    test_size : float
        Share of targets held out, in (0, 1).
    seed : int
        Seed of both shuffles.

    Returns
    -------
    TargetSplit

    Raises
    ------
    DatasetError
        If there are too few targets for one test target plus ``folds`` folds.

    Examples
    --------
    >>> g = np.repeat(np.arange(20), 3)  # 20 targets, 3 repeats each
    >>> s = split_by_target(g, folds=4, test_size=0.25, seed=0)
    >>> len(np.unique(g[s.test])), s.n_folds
    (5, 4)
    >>> bool(np.intersect1d(g[s.train], g[s.test]).size)
    False
    """
    groups = np.asarray(groups)
    if groups.ndim != 1:
        raise ValueError(f"groups must be one-dimensional, got shape {groups.shape}")
    if not isinstance(folds, int | np.integer) or folds < 2:
        raise DatasetError(f"folds must be an integer of at least 2, got {folds!r}")
    if not 0.0 < test_size < 1.0:
        raise DatasetError(f"test_size must be a share of the targets in (0, 1), got {test_size}")
    n_targets = len(np.unique(groups))
    n_test = int(np.ceil(test_size * n_targets))
    if n_test < 1 or n_targets - n_test < folds:
        need = folds + 1
        while need - int(np.ceil(test_size * need)) < folds:
            need += 1
        raise DatasetError(
            f"too little data: {n_targets} distinct targets, need at least {need} for "
            f"{folds} cross-validation folds plus a held-out test share of {test_size:g}"
        )
    rows = np.arange(len(groups))
    outer = GroupShuffleSplit(n_splits=1, test_size=test_size, random_state=seed)
    train, test = next(outer.split(rows, groups=groups))
    train, test = np.sort(train), np.sort(test)
    inner = GroupKFold(n_splits=folds, shuffle=True, random_state=seed)
    cv = [
        (np.sort(train[fit]), np.sort(train[val]))
        for fit, val in inner.split(train, groups=groups[train])
    ]
    return TargetSplit(train=train, test=test, folds=cv, groups=groups)


def refold(split: TargetSplit, groups: ArrayLike, seed: int) -> TargetSplit:
    """The same training and test rows, with the training part k-folded afresh by ``seed``.

    The hyperparameter search picks its configuration on one set of folds; the
    leaderboard then reports cross-validation on folds drawn with another seed,
    so the reported CV MSE is not the minimum the search selected (which is
    biased low on the folds it was selected on).

    Parameters
    ----------
    split : TargetSplit
        A split from :func:`split_by_target`; its ``train`` and ``test`` are kept.
    groups : array_like of shape (n,)
        Target id of each row, as given to :func:`split_by_target`.
    seed : int
        Seed of the new shuffled :class:`~sklearn.model_selection.GroupKFold`.

    Returns
    -------
    TargetSplit
        ``train`` and ``test`` unchanged, ``n_folds`` new folds, still by target.

    Examples
    --------
    >>> g = np.repeat(np.arange(20), 3)
    >>> s = split_by_target(g, folds=4, test_size=0.25, seed=0)
    >>> t = refold(s, g, seed=1)
    >>> np.array_equal(s.test, t.test), t.n_folds
    (True, 4)
    >>> any(not np.array_equal(a[1], b[1]) for a, b in zip(s.folds, t.folds))
    True
    """
    groups = np.asarray(groups)
    train = split.train
    inner = GroupKFold(n_splits=split.n_folds, shuffle=True, random_state=seed)
    cv = [
        (np.sort(train[fit]), np.sort(train[val]))
        for fit, val in inner.split(train, groups=groups[train])
    ]
    return TargetSplit(train=train, test=split.test, folds=cv, groups=groups)
