"""Splitting by target: no target on both sides, seeded, clear errors."""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.errors import DatasetError
from continuumlab.evaluate.splits import split_by_target


def _groups(n_targets=50, repeats=4, seed=0):
    # Shuffled rows, uneven repeats: a row split would surely straddle targets.
    rng = np.random.default_rng(seed)
    g = np.repeat(np.arange(n_targets), repeats)
    g = np.concatenate([g, rng.integers(0, n_targets, 20)])
    return rng.permutation(g)


def test_no_target_straddles_train_and_test_or_any_fold():
    g = _groups()
    s = split_by_target(g, folds=5, test_size=0.2, seed=3)
    assert not set(g[s.train]) & set(g[s.test])
    np.testing.assert_array_equal(np.sort(np.concatenate([s.train, s.test])), np.arange(len(g)))
    assert len(set(g[s.test])) == 10  # 20 % of 50 targets
    validation = []
    for fit, val in s.folds:
        assert not set(g[fit]) & set(g[val])
        assert set(fit) | set(val) == set(s.train)
        validation.append(val)
    # The validation folds partition the training part.
    np.testing.assert_array_equal(np.sort(np.concatenate(validation)), s.train)


def test_split_is_seeded():
    g = _groups()
    a = split_by_target(g, seed=7)
    b = split_by_target(g, seed=7)
    c = split_by_target(g, seed=8)
    np.testing.assert_array_equal(a.test, b.test)
    for (fa, va), (fb, vb) in zip(a.folds, b.folds, strict=True):
        np.testing.assert_array_equal(fa, fb)
        np.testing.assert_array_equal(va, vb)
    assert not np.array_equal(a.test, c.test)


def test_too_few_targets_is_a_clear_error():
    g = np.repeat(np.arange(5), 3)
    with pytest.raises(DatasetError, match="too little data: 5 distinct targets, need at least 7"):
        split_by_target(g, folds=5, test_size=0.2)
    split_by_target(np.repeat(np.arange(7), 3), folds=5, test_size=0.2)  # just enough
    with pytest.raises(DatasetError, match="folds"):
        split_by_target(g, folds=1)
    with pytest.raises(DatasetError, match="test_size"):
        split_by_target(g, test_size=1.0)
