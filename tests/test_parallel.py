"""parallel: the same results serially and on processes; capped threads; clear errors."""

from __future__ import annotations

import os

import numpy as np
import pandas.testing as pd_testing
import pytest

from continuumlab import parallel
from continuumlab.errors import ContinuumLabError
from continuumlab.parallel import (
    backend,
    check_workers,
    current_client,
    dask_client,
    imap,
    pmap,
    using,
)


def test_serial_runs_in_order():
    assert list(imap(abs, [-3, 1, -2])) == [(0, 3), (1, 1), (2, 2)]


@pytest.mark.parametrize("start_method", [None, "spawn"])
def test_processes_equal_serial_for_seeded_work(start_method):
    # every item carries its own seed: the draws cannot depend on who runs them
    seeds = [np.random.SeedSequence(7, spawn_key=(k,)) for k in range(5)]
    serial = [np.random.default_rng(s).random(3) for s in seeds]
    par = pmap(np.random.default_rng, seeds, workers=2, start_method=start_method)
    assert all(np.array_equal(a, g.random(3)) for a, g in zip(serial, par, strict=True))


def test_workers_have_their_threads_capped():
    names = ["OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS"]
    assert pmap(os.getenv, names, workers=2) == ["1", "1", "1"]


def test_imap_yields_every_index_once():
    got = dict(imap(abs, list(range(-6, 0)), workers=2))
    assert got == {i: 6 - i for i in range(6)}


@pytest.mark.parametrize("bad", [0, -1, 1.5, "2", True, 1000])
def test_bad_worker_counts(bad):
    with pytest.raises(ContinuumLabError, match="workers"):
        check_workers(bad)


def test_dask_missing_says_what_to_install(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "distributed", None)  # as if not installed
    for call in (dask_client, lambda: backend("local", 2).__enter__()):
        with pytest.raises(ContinuumLabError, match=r"continuumlab\[distributed\]"):
            call()
    with pytest.raises(ContinuumLabError, match="distributed"):
        list(imap(abs, [1], client=object()))


def test_no_scheduler_is_serial_or_local_processes():
    with backend(None, 1) as where:
        assert where.client is None and where.workers == 1 and where.describe() == "serial"
    with backend(None, 3) as where:
        assert where.workers == 3 and current_client() is None
    with pytest.raises(ContinuumLabError, match="empty"):  # "" is a mistake, not "none"
        backend("", 3).__enter__()
    with pytest.raises(ContinuumLabError, match="scheduler"):
        backend("tcp://host name:1").__enter__()


def test_local_cluster_listens_on_localhost_only_and_stops_after():
    with backend("local", 2) as where:
        client = where.client
        assert current_client() is client
        info = client.scheduler_info()
        assert len(info["workers"]) == 2 and where.workers == 2
        addresses = [info["address"], *info["workers"]]
        addresses += [w["nanny"] for w in info["workers"].values() if w.get("nanny")]
        assert all(a.startswith("tcp://127.0.0.1:") for a in addresses)
        # what the operating system says: every listening socket of the scheduler (this
        # process) and of the worker processes is on the loopback address
        import psutil

        pids = set(client.run(os.getpid).values())
        assert os.getpid() not in pids and len(pids) == 2
        for pid in (os.getpid(), *pids):
            for c in psutil.Process(pid).net_connections(kind="inet"):
                if c.status == psutil.CONN_LISTEN:
                    assert c.laddr.ip == "127.0.0.1", (pid, c)
        assert "tcp://127.0.0.1:" in where.describe()
        # the same answers as serially, from worker processes with one thread each
        seeds = [np.random.SeedSequence(7, spawn_key=(k,)) for k in range(5)]
        got = pmap(np.random.default_rng, seeds)  # the current client, not passed
        assert all(
            np.array_equal(g.random(3), np.random.default_rng(s).random(3))
            for g, s in zip(got, seeds, strict=True)
        )
    assert current_client() is None and client.status == "closed"


def test_unknown_start_method_is_refused_before_any_work():
    with pytest.raises(ContinuumLabError, match="start_method"):
        list(imap(abs, [1, 2], workers=2, start_method="fork"))


# --- every stage on Dask gives what it gives serially ---------------------------------------


@pytest.fixture(scope="module")
def dask_client_2():
    pytest.importorskip("distributed")
    with backend("local", 2) as where:
        yield where


def _timing_free(board):
    frame = board.to_frame()
    timing = [c for c in frame.columns if "seconds" in c or c.startswith("predict_us")]
    timing.append("load_average")  # the machine's state at the timing
    return frame.drop(columns=timing)


def test_benchmark_leaderboard_is_the_same_on_dask(dask_client_2):
    from sklearn.ensemble import RandomForestRegressor
    from sklearn.linear_model import Ridge

    from continuumlab.collection.collect import collect
    from continuumlab.collection.designs import GridDesign
    from continuumlab.evaluate.benchmark import benchmark
    from doubles import AffineRobot

    robot = AffineRobot(gain=[[0.9, 0.1], [0.0, 1.1]], offset_deg=[1.0, -2.0])
    ds = collect(robot, GridDesign(step_deg=15), repeats=2, seed=3, progress=False)
    zoo = {"Ridge": Ridge(), "RF": RandomForestRegressor(n_estimators=8, random_state=0)}
    kw = dict(folds=2, seed=1, progress=False)
    serial = benchmark(ds, zoo, **kw)
    with using(dask_client_2.client):
        dask = benchmark(ds, zoo, **kw)  # fits on the cluster (per model and per fold)
    pd_testing.assert_frame_equal(_timing_free(dask), _timing_free(serial))
    np.testing.assert_array_equal(dask.predictions_frame(), serial.predictions_frame())


def test_closed_loop_is_the_same_on_processes_and_dask(dask_client_2):
    from continuumlab.controllers.decoupled import DecoupledTransferFunction
    from continuumlab.experiments.closed_loop import closed_loop
    from continuumlab.robot.design import RobotDesign
    from continuumlab.robot.simulator import Simulator

    sim = Simulator(RobotDesign.preset("ideal", segments=1))
    rng = np.random.default_rng(0)
    targets = rng.uniform(-50, 50, (70, 2))  # two chunks of settles
    ctrl = {"baseline": DecoupledTransferFunction()}
    kw = dict(refine=1, timing=False)
    serial = closed_loop(sim, ctrl, targets, **kw)
    procs = closed_loop(sim, ctrl, targets, workers=2, **kw)
    with using(dask_client_2.client):
        dask = closed_loop(sim, ctrl, targets, **kw)
    for other in (procs, dask):
        pd_testing.assert_frame_equal(other.per_target, serial.per_target, check_exact=True)
        assert other.refinement == serial.refinement


@pytest.mark.parametrize("address", ["bogus://x", "tcp://127.0.0.1:1"])
def test_a_bad_or_silent_scheduler_is_one_clear_error(address, monkeypatch):
    pytest.importorskip("distributed", reason="the Dask extra is not installed")
    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT_S", 1.0)
    with pytest.raises(ContinuumLabError, match=r"--scheduler .*(not supported|cannot connect)"):
        with parallel.backend(address, 1):
            pass


# ---------------------------------------------------------------------------
# misuse of the Python API: the project's own error, one line, before any work
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        ((None, 0), "workers"),
        ((None, -2), "workers"),
        ((None, 2.0), "workers"),
        ((None, "2"), "workers"),
        ((None, None), "workers"),
        ((None, False), "workers"),
        ((None, 10**100), "workers"),
        ((None, parallel.max_local_workers() + 1), "cores"),  # more than this machine runs
        (("local", parallel.max_local_workers() + 1), "cores"),  # a LocalCluster is local too
        (("tcp://host:8786", 0), "workers"),
        (("tcp://host:8786", parallel.MAX_WORKERS + 1), "workers"),
        ((3, 1), "--scheduler"),
        ((["tcp://host:8786"], 1), "--scheduler"),
        (("tcp://host 8786", 1), "--scheduler"),
        (("local\n", 1), "--scheduler"),
    ],
)
def test_backend_bad_arguments_are_one_line_errors_before_any_work(args, needle):
    with pytest.raises(ContinuumLabError, match=needle) as info:
        with backend(*args):
            raise AssertionError("the block must not run")
    assert "\n" not in str(info.value) and len(str(info.value)) < 300


def test_more_workers_than_this_machine_sensibly_runs_name_the_cores():
    most = parallel.max_local_workers()
    assert most >= 8 and check_workers(most) == most
    with pytest.raises(ContinuumLabError, match=f"at most {most}"):
        check_workers(most + 1, name="--workers")
    # an existing cluster's size is its own: only the absolute limit applies
    assert check_workers(most + 1, local=False) == most + 1


def test_workers_start_with_ctrl_c_blocked():
    """The terminal's Ctrl-C goes to the whole process group: the workers leave it to
    the main process (which stops them), so none prints a KeyboardInterrupt. Blocked,
    not only ignored: a task may install its own handler (asyncio.run does)."""
    import signal

    def sigint_blocked_here(_):
        import signal as s

        return s.SIGINT in s.pthread_sigmask(s.SIG_BLOCK, [])

    with using(None):  # local processes, whatever an earlier test left current
        assert set(pmap(sigint_blocked_here, [0, 1, 2, 3], workers=2)) == {True}
    assert signal.SIGINT not in signal.pthread_sigmask(signal.SIG_BLOCK, [])  # ours unblocked
