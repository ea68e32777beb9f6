"""The leakage guard: near-duplicates across a split, counted and merged."""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.data.grouping import estimate_tolerance, standardise
from continuumlab.evaluate.leakage import leakage, merge_near_duplicates
from realdata import tracker_repeats


def test_leakage_counts_near_duplicates_and_merging_removes_them():
    frame, pose = tracker_repeats()
    xs = standardise(frame[["yaw", "pitch"]].to_numpy())
    rows = np.arange(len(frame))
    train, test = rows[rows % 5 != 0], rows[rows % 5 == 0]  # one reading per pose held out
    tol = estimate_tolerance(xs)
    leak = leakage(xs, train, test, tol)
    assert leak.n_leaked == len(test) and leak.leaks
    merged = merge_near_duplicates(xs, np.arange(len(frame)), tol)
    assert merged.tolist() == pose.tolist()
    # split by the merged ids: nothing leaks
    held = np.isin(merged, np.arange(0, 70, 5))
    assert leakage(xs, rows[~held], rows[held], tol).n_leaked == 0


@pytest.mark.parametrize("tolerance", [None, 0.0])
def test_exact_duplicates_leak_at_zero_tolerance(tolerance):
    # Rows 1 and 4 repeat training rows 0 and 3 exactly; row 5 is new. Without a
    # tolerance a split still counts exact duplicates (distance 0 <= 0).
    xs = np.array([[0.0, 1.0], [0.0, 1.0], [2.0, 0.5], [1.0, 1.0], [1.0, 1.0], [1.0, 1.0 + 1e-12]])
    leak = leakage(xs, [0, 2, 3], [1, 4, 5], tolerance)
    assert (leak.n_leaked, leak.tolerance) == (2, 0.0)
    assert leak.leaks
    # ... and the merge joins exact duplicates only
    merged = merge_near_duplicates(xs, np.arange(6), tolerance)
    assert merged.tolist() == [0, 0, 1, 2, 2, 3]
