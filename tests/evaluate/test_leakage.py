"""The leakage guard: near-duplicates across a split, counted and merged."""

from __future__ import annotations

import numpy as np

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
