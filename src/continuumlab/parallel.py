"""The one place that maps work over serial, local processes or a Dask cluster.

Determinism is the caller's side of the bargain: every item carries its own seed
(one per chunk of work, never one per worker), so the results are the same
bytes whether the items run serially, on 2 processes or on 20. This module only
decides *where* they run and hands the results back with their index.

Local processes are joblib's (the library the benchmark's fits use too): by
default its loky workers, which start fresh, never re-run the user's script (so
a script without an ``if __name__ == "__main__"`` guard still works) and are
kept for the next call. Starting them costs the first call a few seconds (each
worker imports the package and builds its own simulator, once; later calls
reuse them); a job that short is faster
serially. Their BLAS/OpenMP/torch threads are capped to one, so
``workers`` processes use ``workers`` cores, not ``workers`` times all of them.
Dask distributed is the third way, for work that outgrows one machine:
:func:`backend` turns the command line's ``--scheduler``/``--workers`` into one
of the three (an existing cluster at ``tcp://HOST:PORT``, a ``LocalCluster`` of
``workers`` processes on 127.0.0.1 started and stopped around the block, local
processes, or serial) and makes its client the *current* one, so every
:func:`imap` inside the block (collection chunks, benchmark fits, closed-loop
settles) runs there without passing it down. Dask retries a task whose worker
died on another worker; :func:`imap` also retries a task that raised
(``DASK_RETRIES`` times) before giving up.

Ctrl-C: a terminal sends SIGINT to every process of the job, workers included. Local
workers and a local cluster's processes start with it blocked (:func:`sigint_blocked`),
so only the main process sees it: it stops the workers and the command line prints one
line, never a worker's traceback.
"""

from __future__ import annotations

import contextlib
import contextvars
import logging
import os
import signal
import sys
import time
import warnings
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

from continuumlab.errors import ContinuumLabError
from continuumlab.scheduler_address import parse_scheduler, probe_scheduler

T = TypeVar("T")
R = TypeVar("R")

_THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMEXPR_NUM_THREADS")
#: Extra tries of a Dask task that raised (a lost worker is retried by the scheduler itself).
DASK_RETRIES = 2
#: How to install the Dask backend, named in every error about it.
DASK_EXTRA = "pip install 'continuumlab[distributed]'"
#: Seconds to wait for an existing scheduler to answer.
CONNECT_TIMEOUT_S = 30

#: The Dask client of the innermost :func:`backend` block (None: local).
_CLIENT: contextvars.ContextVar[Any] = contextvars.ContextVar("continuumlab_client", default=None)


#: Most worker processes of any kind (a cluster's size included).
MAX_WORKERS = 256


def max_local_workers() -> int:
    """Most local worker processes on this machine: 4 per core, at least 8.

    Each process imports the package and builds its own simulator (a few hundred
    MB); beyond a few per core they only add start-up time and memory, and
    hundreds of them can exhaust a laptop's memory before the first result.
    """
    return max(8, 4 * (os.cpu_count() or 1))


def check_workers(workers: int, *, name: str = "workers", local: bool = True) -> int:
    """Validate a worker count: an integer from 1 to :data:`MAX_WORKERS`, and for
    processes on this machine (``local``) at most :func:`max_local_workers`.

    Raises
    ------
    ContinuumLabError
        Not an integer (booleans are not counts) or out of range; the message
        starts with ``name`` (``"--workers"`` from the command line).

    Examples
    --------
    >>> check_workers(2)
    2
    """
    if isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= MAX_WORKERS:
        shown = repr(workers) if len(repr(workers)) <= 40 else repr(workers)[:39] + "…"
        raise ContinuumLabError(f"{name} must be an integer from 1 to {MAX_WORKERS}, got {shown}")
    most = max_local_workers()
    if local and workers > most:
        raise ContinuumLabError(
            f"{name} {workers}: this machine has {os.cpu_count()} cores; use at most {most} "
            "local processes (more only cost start-up time and memory), or a Dask cluster "
            "(--scheduler tcp://HOST:PORT)"
        )
    return workers


def imap(
    fn: Callable[[T], R],
    items: Sequence[T],
    *,
    workers: int = 1,
    client: Any = None,
    start_method: str | None = None,
) -> Iterator[tuple[int, R]]:
    """Apply ``fn`` to every item; yield ``(index, result)`` as each one finishes.

    Parameters
    ----------
    fn : callable
        A module-level function (it is pickled by name for worker processes).
    items : sequence
        Picklable work items, each carrying whatever seed it needs.
    workers : int
        1 runs in this process, in order; more starts that many local processes.
    client : distributed.Client, optional
        Run on a Dask cluster instead (``workers`` is then ignored); default the
        current one of :func:`backend` (None outside such a block). Dask is an
        optional dependency: ``pip install 'continuumlab[distributed]'``.
    start_method : {"loky", "spawn"}, optional
        How local worker processes start: joblib's loky workers (the default; "spawn"
        names the same), started fresh without re-running the caller's script, and
        kept for the next call.

    Yields
    ------
    (int, result)
        In completion order; sort by index for the input order. Stopping the
        iteration (or Ctrl-C) cancels the work not yet started.

    Examples
    --------
    >>> sorted(imap(abs, [-1, 2, -3]))
    [(0, 1), (1, 2), (2, 3)]
    """
    check_workers(workers)
    if client is None:
        client = _CLIENT.get()
    if client is not None:
        yield from _imap_dask(fn, items, client)
    elif workers == 1 or len(items) <= 1 or _IN_WORKER:
        # A worker's own map runs in it: the cores are busy with its siblings, and a
        # pool of its own would keep it from ever exiting (a process joins its children
        # at exit, and idle pool workers never end), which hung a stopping pool.
        for i, item in enumerate(items):
            yield i, fn(item)
    else:
        yield from _imap_processes(fn, items, min(workers, len(items)), start_method)


def pmap(
    fn: Callable[[T], R],
    items: Sequence[T],
    *,
    workers: int = 1,
    client: Any = None,
    start_method: str | None = None,
) -> list[R]:
    """Like :func:`imap`, but return the results as a list in input order.

    Examples
    --------
    >>> pmap(abs, [-1, 2, -3])
    [1, 2, 3]
    """
    out: list[Any] = [None] * len(items)
    for i, r in imap(fn, items, workers=workers, client=client, start_method=start_method):
        out[i] = r
    return out


def dask_client(address: str | None = None) -> Any:
    """Connect to a Dask scheduler (``tcp://HOST:PORT``), or start a local one when None.

    The address is checked first (:func:`parse_scheduler`), the listener probed
    (:func:`probe_scheduler`), and the connection given :data:`CONNECT_TIMEOUT_S`
    in all: nothing here waits longer.

    Raises
    ------
    ContinuumLabError
        Dask is not installed (the message names the extra), the address is
        malformed, or no Dask scheduler answers at it within the timeout.
    """
    Client = _distributed().Client
    if not address:
        return Client(processes=False, dashboard_address=None)
    parsed = parse_scheduler(address)
    if parsed is None:
        raise ContinuumLabError("--scheduler local: a local cluster is started by backend()")
    host, port = parsed
    started = time.monotonic()
    probe_scheduler(host, port, CONNECT_TIMEOUT_S, address)
    left = max(CONNECT_TIMEOUT_S - (time.monotonic() - started), 1.0)
    target = f"tcp://{host if ':' not in host else f'[{host}]'}:{port}"
    try:
        return Client(target, timeout=left)
    except ValueError as exc:  # distributed's word for an address it cannot parse
        raise ContinuumLabError(
            f"--scheduler {address}: not a scheduler address ({exc}); use tcp://HOST:PORT "
            "or 'local'"
        ) from None
    except (OSError, TimeoutError) as exc:
        raise ContinuumLabError(
            f"--scheduler {address}: no Dask scheduler answered within {CONNECT_TIMEOUT_S:g} s "
            f"({exc}); start one with 'dask scheduler' and 'dask worker ADDRESS' on the "
            "cluster's machines"
        ) from None


@dataclass(frozen=True)
class Backend:
    """Where the work of a :func:`backend` block runs.

    Attributes
    ----------
    workers : int
        Local processes (1: serial); what to pass as ``workers=`` to the stages.
    client : distributed.Client or None
        The Dask client (then ``workers`` only sized a local cluster).
    scheduler : str or None
        The scheduler's address, as given (``"local"`` for a LocalCluster).
    """

    workers: int = 1
    client: Any = None
    scheduler: str | None = None

    def describe(self) -> str:
        """One line for the console: 'serial', '2 local processes', 'Dask at tcp://...'."""
        if self.client is not None:
            n = len(self.client.scheduler_info().get("workers", {}))
            return f"Dask at {self.client.scheduler.address} ({n} workers)"
        return "serial" if self.workers == 1 else f"{self.workers} local processes"


@contextlib.contextmanager
def backend(scheduler: str | None = None, workers: int = 1) -> Iterator[Backend]:
    """Run a block serially, on local processes or on Dask, as ``--scheduler``/``--workers`` say.

    Parameters
    ----------
    scheduler : str, optional
        ``"tcp://HOST:PORT"`` (or ``HOST:PORT``; see :func:`parse_scheduler`): an existing Dask
        scheduler; ``"local"``: a ``LocalCluster`` of ``workers`` single-threaded
        worker processes listening on 127.0.0.1 only (the scheduler's dashboard
        too, on a free port), stopped when the block ends; None: no Dask.
    workers : int
        Local processes when ``scheduler`` is None (1: serial); the size of the
        local cluster for ``"local"``; ignored for an existing cluster.

    Yields
    ------
    Backend
        Inside the block its client is the current one: every :func:`imap`
        (and joblib ``Parallel``, through joblib's Dask backend) runs on it.

    Raises
    ------
    ContinuumLabError
        A bad worker count or address, or Dask not installed (naming the extra).
    """
    check_workers(workers, local=scheduler in (None, "local"))
    if scheduler is None:
        yield Backend(workers)
        return
    parse_scheduler(scheduler)
    dist = _distributed()
    from joblib import parallel_config

    with contextlib.ExitStack() as stack:
        if scheduler == "local":
            # Its processes leave Ctrl-C to this one (as local workers do): they start
            # with SIGINT blocked, and close with the cluster.
            with sigint_blocked():
                cluster = dist.LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    # the scheduler's HTTP endpoint (dashboard, health) on a free loopback
                    # port: never another interface, no clash with a cluster on 8787
                    dashboard_address="127.0.0.1:0",
                    protocol="tcp",
                    # its workers log nothing on our stderr: cancelling the rest of the
                    # work (Ctrl-C, an error) logs a warning per task and, the scheduler
                    # gone first, a heartbeat traceback; task errors reach us as results
                    silence_logs=logging.CRITICAL,
                )
                stack.callback(cluster.close)
                client = dist.Client(cluster)
        else:
            client = dask_client(scheduler)
        stack.callback(client.close)
        _cap_worker_threads(client, dist)
        token = _CLIENT.set(client)
        stack.callback(_CLIENT.reset, token)
        # joblib's own Parallel calls inside the block (e.g. a search) go to the cluster too.
        stack.enter_context(parallel_config(backend="dask"))
        yield Backend(workers if scheduler == "local" else 1, client, scheduler)


def _cap_worker_threads(client: Any, dist: Any) -> None:
    """One BLAS/OpenMP/torch thread in every worker of the cluster, now and when one joins.

    A cluster's worker processes are its parallelism (as local processes are),
    and a matrix product's last bit can depend on how many threads split it.
    """

    class CapThreads(dist.WorkerPlugin):
        name = "continuumlab-cap-threads"

        def setup(self, worker: Any) -> None:
            limit_threads()

    client.register_plugin(CapThreads())


@contextlib.contextmanager
def using(client: Any) -> Iterator[Any]:
    """Make ``client`` (a ``distributed.Client`` you manage) the current one for a block.

    What :func:`backend` does after connecting; for code that already holds a
    client: every :func:`imap` inside the block runs on it.
    """
    token = _CLIENT.set(client)
    try:
        yield client
    finally:
        _CLIENT.reset(token)


def current_client() -> Any:
    """The Dask client of the innermost :func:`backend` block, or None."""
    return _CLIENT.get()


def _distributed() -> Any:
    """The ``distributed`` module, or the error that names the extra to install."""
    try:
        import distributed
    except ImportError:
        raise ContinuumLabError(
            f"the Dask backend (--scheduler) needs the optional 'distributed' package: "
            f"{DASK_EXTRA}; or use --workers N for local processes"
        ) from None
    return distributed


def limit_threads() -> None:
    """Cap BLAS, OpenMP and torch to one thread in this process for good (worker initialiser)."""
    for var in _THREAD_VARS:
        os.environ[var] = "1"
    _cap_threads(1)  # for the worker's whole life: nothing to restore


@contextlib.contextmanager
def capped_threads(n: int = 1) -> Iterator[None]:
    """Run a block on ``n`` threads (BLAS/OpenMP via threadpoolctl, and torch), then restore.

    The one thread capper of continuumlab: the benchmark times each fit inside it,
    the torch models train inside it, worker processes start inside it.
    """
    restore = _cap_threads(n)
    try:
        yield
    finally:
        restore()


@contextlib.contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Only torch's intra-op threads, set to ``n`` for a block (cheap: no library scan).

    What a torch model's own ``n_threads`` uses around every fit and predict; a
    no-op when torch is not imported.
    """
    restore = _cap_torch(n)
    try:
        yield
    finally:
        restore()


def _cap_threads(n: int) -> Callable[[], None]:
    """Cap the thread pools now; return the function that puts them back."""
    from threadpoolctl import threadpool_limits

    limits = threadpool_limits(limits=int(n))
    restore_torch = _cap_torch(n)

    def restore() -> None:
        restore_torch()
        limits.restore_original_limits()

    return restore


def _cap_torch(n: int) -> Callable[[], None]:
    torch = sys.modules.get("torch")
    if torch is None:
        return lambda: None
    old = torch.get_num_threads()
    torch.set_num_threads(int(n))
    return lambda: torch.set_num_threads(old)


def _imap_processes(
    fn: Callable[[T], R], items: Sequence[T], workers: int, start_method: str | None
) -> Iterator[tuple[int, R]]:
    """Local processes through joblib; each worker starts with its threads capped to one."""
    from joblib import Parallel, delayed, parallel_config

    if start_method not in (None, "loky", "spawn"):
        raise ContinuumLabError(
            f"start_method must be 'loky' or 'spawn' (the same: joblib's loky workers), "
            f"got {start_method!r}"
        )
    # loky: spawn-like workers that never re-run the caller's script; the thread
    # variables are set in them before any library loads (inner_max_num_threads).
    config = parallel_config(backend="loky", inner_max_num_threads=1, initializer=_worker_start)
    # loky replaces a worker whose memory grew (a fitted network, a GP) and says so with
    # this warning; the replaced worker's tasks are run again, and a worker that really
    # died raises TerminatedWorkerError: the warning tells a user nothing to act on.
    warnings.filterwarnings(
        "ignore", message="A worker stopped while some jobs were given", category=UserWarning
    )
    # on Ctrl-C or SIGTERM joblib says it cancelled the tasks still running; the command
    # has said "interrupted; rerun to resume" in one line, and their chunks rerun then
    warnings.filterwarnings(
        "ignore", message=r"\d+ tasks which were still being processed", category=UserWarning
    )
    with config:
        run = Parallel(n_jobs=workers, return_as="generator_unordered")
        # Workers started inside this block inherit a blocked SIGINT: the terminal's Ctrl-C
        # reaches the whole process group, and a worker still importing would print its
        # own KeyboardInterrupt traceback. This process takes it (the signal waits the
        # few milliseconds of the start) and stops the workers.
        with sigint_blocked():
            results = run(delayed(_indexed)(fn, i, item) for i, item in enumerate(items))
        # Closing this generator (the caller stops, or Ctrl-C) cancels what has not started.
        yield from results


@contextlib.contextmanager
def sigint_blocked() -> Iterator[None]:
    """Block SIGINT in this thread for a block: processes and threads started inside keep
    it blocked (loky starts its resource tracker the same way); a Ctrl-C meanwhile
    is delivered when the block ends. A no-op where signal masks do not exist."""
    if not hasattr(signal, "pthread_sigmask"):
        yield
        return
    # Python's own resource tracker unblocks SIGINT when it starts (3.11's
    # multiprocessing.resource_tracker): started first, it leaves the mask alone.
    from multiprocessing import resource_tracker

    resource_tracker.ensure_running()
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def _worker_start() -> None:
    """Initialiser of a local worker process: one thread per library, and Ctrl-C left to
    the main process (which stops the workers), so a worker never prints a traceback;
    SIGTERM (how a pool stops its workers) ends it plainly, not as the command line's
    Ctrl-C that a forked worker would otherwise inherit."""
    global _IN_WORKER
    _IN_WORKER = True
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    limit_threads()


#: True in a local worker process (set by :func:`_worker_start`): its own maps run in it.
_IN_WORKER = False


def _indexed(fn: Callable[[T], R], i: int, item: T) -> tuple[int, R]:
    return i, fn(item)


def _imap_dask(fn: Callable[[T], R], items: Iterable[T], client: Any):
    """Every item as a Dask task; results as they finish; the rest cancelled on exit."""
    as_completed = _distributed().as_completed
    futures = client.map(fn, list(items), pure=False, retries=DASK_RETRIES)
    index = {f.key: i for i, f in enumerate(futures)}
    try:
        for fut in as_completed(futures):
            yield index[fut.key], fut.result()
    finally:
        client.cancel(futures)
