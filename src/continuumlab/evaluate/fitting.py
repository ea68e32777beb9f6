"""The fitting engine of the benchmark: fit, predict and time one model on given rows.

Every fit runs on one thread (BLAS, OpenMP and torch capped to 1 by
:func:`continuumlab.parallel.capped_threads`), so ``fit_seconds`` is a
single-core time, whether the fits run in this process, in joblib workers or
on Dask workers.
The final fit's prediction latency is timed in the process that fitted it:
batched (``predict`` over all rows divided by their number, median of 3) and
one query at a time (the median of :data:`SINGLE_QUERIES_MIN` to :data:`SINGLE_QUERIES`
calls of one row each, input checks included: what a control loop pays per step).
Every timing carries the machine's state when it was taken
(:func:`machine_state`: the 1-minute load average and the core count), since a
wall time on a shared machine varies many-fold with the load.
"""

from __future__ import annotations

import inspect
import math
import os
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sklearn.base import clone

from continuumlab.errors import ContinuumLabError
from continuumlab.evaluate.metrics import output_errors
from continuumlab.evaluate.splits import TargetSplit
from continuumlab.parallel import capped_threads, imap
from continuumlab.progress import Progress

#: Single-row predict calls timed per model (median taken), as a control loop makes them.
SINGLE_QUERIES = 200
#: Single-row calls always made, whatever they cost. Measured at load 6 (issue 22): the
#: median of 20 was within 6 % of the median of 200 for Ridge, RF, GB and SVR, the median
#: of 10 up to 21 % off, so 20 stay.
SINGLE_QUERIES_MIN = 20
#: Wall-time cap of the single-query timing per model (s), once SINGLE_QUERIES_MIN are made
#: (0.5 before issue 22: past 20 calls the median hardly moves, and every model paid it).
SINGLE_QUERY_BUDGET_S = 0.15


@dataclass
class FitResult:
    """One fit of one model and its prediction of the evaluation rows.

    Attributes
    ----------
    fit_seconds : float
        Wall time of ``fit`` on one thread (s).
    pred : ndarray of shape (n_eval, n_outputs)
        Prediction of the evaluation rows (mm).
    std : ndarray of shape (n_eval, n_outputs) or None
        Predictive standard deviation (mm) of a probabilistic model.
    errors : dict of str to ndarray of shape (n_outputs,)
        :func:`~continuumlab.evaluate.metrics.output_errors` of ``pred``.
    model : estimator or None
        The fitted model (kept for the final fit only).
    latency_us : (float, float)
        Batched µs/sample and single-query µs/query (NaN unless the model is kept).
    error : str or None
        Why the model could not be fitted on these data (one line), else None;
        the benchmark then skips the model and says why.
    load_average : float
        1-minute load average of the machine when the fit and its timing ended.
    """

    fit_seconds: float
    pred: NDArray[np.float64]
    std: NDArray[np.float64] | None
    errors: dict[str, NDArray[np.float64]]
    model: Any
    latency_us: tuple[float, float]
    error: str | None = None
    load_average: float = math.nan


def machine_state() -> dict[str, float | int]:
    """The machine's load when a timing is taken: what a wall time must be read with.

    Returns
    -------
    dict
        ``load_average`` (1-minute load average, processes; NaN where the
        platform has none) and ``cores`` (``os.cpu_count()``).

    Examples
    --------
    >>> state = machine_state()
    >>> sorted(state), state["cores"] >= 1
    (['cores', 'load_average'], True)
    """
    try:
        load = float(os.getloadavg()[0])
    except (AttributeError, OSError):  # not on a Unix
        load = math.nan
    return {"load_average": load, "cores": int(os.cpu_count() or 1)}


def accepts(method: Any, name: str) -> bool:
    """Whether ``method`` takes a parameter called ``name``."""
    try:
        return name in inspect.signature(method).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins without a signature
        return False


def predicts_std(model: Any) -> bool:
    """Whether ``model.predict(X, return_std=True)`` gives a predictive spread.

    A Pipeline passes ``return_std`` on to its last step, and its transformers act
    on the inputs only, so the spread is still in output units.
    """
    from sklearn.pipeline import Pipeline

    if isinstance(model, Pipeline):
        return predicts_std(model.steps[-1][1])
    return accepts(model.predict, "return_std")


def fit_and_predict(
    model: Any,
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    groups: NDArray[Any],
    fit_rows: NDArray[np.intp],
    eval_rows: NDArray[np.intp],
    *,
    keep_model: bool,
) -> FitResult:
    """Fit a clone on ``fit_rows`` (one thread, timed) and predict ``eval_rows``.

    Parameters
    ----------
    model : estimator
        Unfitted; cloned, never fitted in place. Gets ``groups`` (target ids of
        the fit rows) when its ``fit`` takes them.
    X : ndarray of shape (n, n_features)
        Model inputs of every usable row (deg).
    Y : ndarray of shape (n, n_outputs)
        Outputs (mm).
    groups : ndarray of shape (n,)
        Target id of each row.
    fit_rows, eval_rows : ndarray of int
        Rows to fit on and to predict.
    keep_model : bool
        Keep the fitted model and time its predictions (the final fit).
    """
    try:
        return _fit_and_predict(model, X, Y, groups, fit_rows, eval_rows, keep_model=keep_model)
    except (
        ValueError,
        TypeError,
        ArithmeticError,
        MemoryError,
        RuntimeError,
        ContinuumLabError,
    ) as exc:
        # A model that cannot run on these data (too few rows, a shape it does not take,
        # memory) is skipped with this reason; the others go on.
        nan = np.full((len(eval_rows), Y.shape[1]), math.nan)
        reason = " ".join(f"{type(exc).__name__}: {exc}".split())[:300]
        return FitResult(math.nan, nan, None, {}, None, (math.nan, math.nan), error=reason)


def _fit_and_predict(
    model: Any,
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    groups: NDArray[Any],
    fit_rows: NDArray[np.intp],
    eval_rows: NDArray[np.intp],
    *,
    keep_model: bool,
) -> FitResult:
    with capped_threads(1):
        est = clone(model)
        kwargs = {"groups": groups[fit_rows]} if accepts(est.fit, "groups") else {}
        start = time.perf_counter()
        est.fit(X[fit_rows], Y[fit_rows], **kwargs)
        fit_seconds = time.perf_counter() - start
        std = None
        if predicts_std(est):
            pred, std = est.predict(X[eval_rows], return_std=True)
            std = np.asarray(std, dtype=float).reshape(len(eval_rows), -1)
        else:
            pred = est.predict(X[eval_rows])
        # The final fit's latency is timed here, in the process that fitted it, on one
        # thread: what a control loop running this model on one core would pay.
        latency = prediction_latency(est, X[eval_rows]) if keep_model else (math.nan, math.nan)
    pred = np.asarray(pred, dtype=float).reshape(len(eval_rows), -1)
    return FitResult(
        fit_seconds=fit_seconds,
        pred=pred,
        std=std,
        errors=output_errors(Y[eval_rows], pred),
        model=est if keep_model else None,
        latency_us=latency,
        load_average=float(machine_state()["load_average"]),
    )


#: Key of one fit in :func:`run_fits`' result: (model name, "final" or fold number).
FitKey = tuple[str, Any]


def run_fits(
    models: Mapping[str, Any],
    features: Mapping[str, NDArray[np.float64]],
    Y: NDArray[np.float64],
    groups: NDArray[Any],
    split: TargetSplit,
    *,
    workers: int,
    progress: bool,
) -> dict[FitKey, FitResult]:
    """Every CV fit and every final fit: serially, on ``workers`` processes, or on Dask.

    Each fit is one task of :func:`continuumlab.parallel.imap` (per model and per
    fold); inside :func:`continuumlab.parallel.backend` with a scheduler they run
    on the Dask cluster (``workers`` then does not matter). A fit is the same
    whoever runs it (every model carries its own seed), so the leaderboard is
    the same apart from the timings.

    Returns
    -------
    dict
        ``(name, "final")`` -> the fit on the whole training part, predicting the
        test rows; ``(name, k)`` -> the fit of fold ``k``, predicting its rows.
    """
    tasks: list[tuple[FitKey, tuple[Any, ...], bool]] = []
    # Longest tasks first balances the pool: the networks (trained for epochs) before the
    # rest, and each model's final fit (most rows) before its folds.
    order = sorted(models, key=lambda n: "max_epochs" not in models[n].get_params())
    for name in order:
        model, X = models[name], features[name]
        tasks.append(((name, "final"), (model, X, Y, groups, split.train, split.test), True))
        for k, (fit_rows, val_rows) in enumerate(split.folds):
            tasks.append(((name, k), (model, X, Y, groups, fit_rows, val_rows), False))

    items = [(args, keep) for _, args, keep in tasks]
    results: dict[FitKey, FitResult] = {}
    with Progress(progress, "[bold]benchmark[/] ", transient=True) as bar:
        task_id = bar.add("fitting", len(tasks))
        for i, result in imap(fit_task, items, workers=min(workers, max(1, len(tasks)))):
            key = tasks[i][0]
            results[key] = result
            label = "final fit" if key[1] == "final" else f"fold {key[1] + 1}"
            bar.advance(task_id, 1, label=f"{key[0]} {label}")
    # in the order the tasks were made, whoever finished first
    return {key: results[key] for key, _, _ in tasks}


def fit_task(item: tuple[tuple[Any, ...], bool]) -> FitResult:
    """One fit as a work item: ``((model, X, Y, groups, fit_rows, eval_rows), keep_model)``."""
    args, keep = item
    # Fresh copies of the arrays: one unpickled from a message may be unaligned, and
    # numpy then multiplies with its own loop instead of BLAS (other last bits).
    args = tuple(np.array(a, copy=True) if isinstance(a, np.ndarray) else a for a in args)
    return fit_and_predict(*args, keep_model=keep)


def prediction_latency(model: Any, X: NDArray[np.float64]) -> tuple[float, float]:
    """Prediction time per sample: batched (µs/sample) and one query at a time (µs/query)."""
    batched = []
    for _ in range(3):
        start = time.perf_counter()
        model.predict(X)
        batched.append((time.perf_counter() - start) / len(X))
    single = []
    budget_end = time.perf_counter() + SINGLE_QUERY_BUDGET_S
    for i in range(SINGLE_QUERIES):
        row = X[i % len(X)][None, :]
        start = time.perf_counter()
        model.predict(row)
        single.append(time.perf_counter() - start)
        if i + 1 >= SINGLE_QUERIES_MIN and time.perf_counter() > budget_end:
            break
    return float(np.median(batched) * 1e6), float(np.median(single) * 1e6)
