"""A map inside a local worker runs in that worker: no pool of its own to outlive it."""

from __future__ import annotations

import os

from continuumlab.parallel import imap


def _pid(_: int) -> int:
    return os.getpid()


def _inner_pids(_: int) -> tuple[int, list[int]]:
    import multiprocessing

    pids = [pid for _, pid in imap(_pid, [0, 1, 2], workers=2)]
    return os.getpid(), pids + [p.pid for p in multiprocessing.active_children()]


def test_a_workers_own_map_runs_in_the_worker():
    for _, (worker, inner) in imap(_inner_pids, [0, 1], workers=2):
        assert worker != os.getpid()  # the outer map ran on a worker...
        assert inner == [worker] * 3  # ...whose own map ran in it, with no children
