"""The honest benchmark: every model on the same held-out targets, against the noise floor.

Protocol
--------
1. Only usable rows are learned from: targets the robot reached and whose
   simulation converged. The others are counted and reported, never fitted.
2. The targets are split once (seeded): a held-out test share, and k-fold
   cross-validation on the rest, both by target (:mod:`continuumlab.evaluate.splits`),
   so that repeats of one target are never on both sides. A leakage guard then
   counts the test rows with a near-duplicate in training (inputs within the
   repeat tolerance estimated from the data, :mod:`continuumlab.data.grouping`):
   above 5 % it joins the near-duplicates and splits again (``on_leak="group"``),
   refuses, or warns; the notes say which.
3. Each model is sized for the data (:func:`continuumlab.models.scaling.for_size`:
   the SVR's Nystroem form, the RNN's epoch cap; the GP switches to its sparse
   posterior itself), its memory is estimated, and a model that would not fit,
   or whose fit fails on these data, is skipped with a one-line reason while the
   others run.
4. Each model is fitted k times for cross-validation (the spread across folds
   is the ``*_std`` columns) and once on the whole training part; the held-out
   test figures come from that final fit, which is also the model handed on
   (``Leaderboard.fitted``). 6 fits per model, no more.
   Timing (:mod:`continuumlab.evaluate.fitting`): ``fit_seconds`` is the wall time
   of the final fit on one thread (BLAS, OpenMP and torch capped to 1; with
   ``workers > 1`` each process has its own core on an idle machine),
   ``cv_fit_seconds`` the mean of the fold fits. ``predict_us_per_sample`` is a
   batched predict over the test rows divided by their number (median of 3);
   ``predict_us_single`` the median of up to :data:`SINGLE_QUERIES` predict calls
   of one row each, what a control loop pays per step, input checks included.
5. The noise floor (:func:`continuumlab.evaluate.metrics.noise_floor`) is the
   MSE no model can beat, from the scatter of repeats of the held-out test
   targets (all usable rows when those have too few repeats; a note says so);
   each model's test MSE is reported as a ratio to it. A ratio near 1 means
   nothing is left to learn. With tendon friction the scatter includes
   hysteresis, so the floor bounds history-free models only (a note says so).
6. Warnings follow (:mod:`continuumlab.evaluate.diagnostics`): a low best R²,
   outputs not determined by the inputs, a probabilistic model's coverage far
   from 95 %, a GP noise level at its bound.
7. The rows are ranked by cross-validated MSE (training part only), so the
   order does not peek at the test set; the leading model's test MSE is then an
   honest estimate. Models whose CV MSE is not finite rank last. With
   ``tune=True`` the search selects on folds drawn with ``seed + 1`` and the
   table's CV is on the folds of ``seed``, so a tuned model's CV MSE is not the
   search's (optimistic) minimum. This is the
   benchmark's order, not the final choice: "best" is decided in closed loop on
   unseen targets (:data:`continuumlab.experiments.cost.BEST_RULE`), and
   :meth:`Leaderboard.ranked_by_closed_loop` re-ranks the table by it.
8. The leaderboard keeps the split (``Leaderboard.split``: the row positions of
   both parts and the target ids after the leakage guard's merging); the
   transfer functions, their compact forms, the closed loop's choice of unseen
   targets and the report all use that split and no other.

The steps live beside this module: the fits and their timing in
:mod:`~continuumlab.evaluate.fitting`, the results in
:mod:`~continuumlab.evaluate.leaderboard`.

The RNN reads a window of the model inputs along the collection trajectory
(:func:`continuumlab.models.rnn.lagged_targets` on the dataset's ``trajectory``
and ``step``): the same measured yaw and pitch columns every other model gets,
for this row and the ones before it on its path (in deployment that history
would be the commanded angles of the previous steps). Its history holds inputs
only, never measured outputs, so no output of a test target can leak into training through
it: the RNN is split by target exactly like the other seven models and tested on
the same rows, which keeps the comparison fair. (Grouping by trajectory would be
needed only if past outputs were fed back.) Unusable rows stay in the history,
since the robot passed through them too (``Dataset.usable_mask`` picks the rows
afterwards). Data without trajectory order give the RNN a window of 1, and the
leaderboard says so.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray
from sklearn.base import clone

from continuumlab.data.grouping import estimate_tolerance, standardise
from continuumlab.errors import DatasetError, ModelError
from continuumlab.evaluate.diagnostics import diagnose
from continuumlab.evaluate.fitting import (
    SINGLE_QUERIES,
    SINGLE_QUERY_BUDGET_S,
    FitKey,
    FitResult,
    fit_and_predict,
    machine_state,
    run_fits,
)
from continuumlab.evaluate.leaderboard import (
    Leaderboard,
    ModelScore,
    jsonable_params,
    leaderboard_row,
    rank_key,
)
from continuumlab.evaluate.leakage import leakage, merge_near_duplicates
from continuumlab.evaluate.splits import TargetSplit, refold, split_by_target
from continuumlab.models.rnn import lagged_targets
from continuumlab.models.scaling import available_memory, for_size, memory_bytes
from continuumlab.settings import DEFAULTS, LEAK_ACTIONS, LeakAction
from continuumlab.stats import NoiseFloor, noise_floor

if TYPE_CHECKING:
    from continuumlab.data.dataset import Dataset

__all__ = [
    "SINGLE_QUERIES",
    "SINGLE_QUERY_BUDGET_S",
    "FitResult",
    "Leaderboard",
    "ModelScore",
    "benchmark",
    "fit_and_predict",
]


def benchmark(
    data: Dataset,
    zoo: Mapping[str, Any],
    *,
    folds: int = DEFAULTS.benchmark.folds,
    test_size: float = DEFAULTS.benchmark.test_size,
    seed: int = 0,
    tune: bool = DEFAULTS.benchmark.tune,
    n_trials: int = DEFAULTS.benchmark.trials,
    workers: int = 1,
    progress: bool = True,
    on_leak: LeakAction = DEFAULTS.benchmark.on_leak,
    memory_budget: int | None = None,
) -> Leaderboard:
    """Cross-validate, test and time every model of ``zoo`` on ``data``.

    See the module docstring for the protocol.

    Parameters
    ----------
    data : Dataset
        A :class:`continuumlab.data.dataset.Dataset` (inputs in degrees, outputs in mm).
    zoo : mapping of str to estimator
        Name -> unfitted scikit-learn compatible estimator, e.g.
        :func:`continuumlab.models.zoo.default_zoo`. Estimators are cloned, never
        fitted in place.
    folds : int
        Cross-validation folds on the training part (at least 2).
    test_size : float
        Share of the targets held out for testing.
    seed : int
        Seed of the split and of the hyperparameter search (the models carry
        their own seeds).
    tune : bool
        Search hyperparameters with Optuna first (cross-validation on the
        training part only; :mod:`continuumlab.evaluate.tuning`).
    n_trials : int
        Optuna trials per model when tuning.
    workers : int
        Processes for the fits (joblib); each fit runs on one thread, so the
        fit times are single-thread times.
    progress : bool
        Show a Rich progress bar.
    on_leak : {"group", "refuse", "warn"}
        What the leakage guard does when more than 5 % of the test rows have a
        near-duplicate in training (inputs within the repeat tolerance estimated
        from the data, :mod:`continuumlab.data.grouping`): join the
        near-duplicates into one target each and split again (the default),
        raise :class:`~continuumlab.errors.DatasetError`, or keep the split
        with a warning note. Whatever it does is in the notes.
    memory_budget : int, optional
        Bytes one fit may use; a model whose estimate
        (:func:`continuumlab.models.scaling.memory_bytes`) is larger is skipped
        with a reason. Default: the available memory shared by ``workers + 1``
        processes.

    Returns
    -------
    Leaderboard

    Raises
    ------
    DatasetError
        Too little usable data for the split.
    ModelError
        An empty zoo.

    Examples
    --------
    A linear robot measured 3 times per target with 0.1 mm noise: a linear
    model is as good as the noise allows (ratio about 1), no better.

    >>> from sklearn.linear_model import LinearRegression
    >>> from continuumlab.data.dataset import Dataset
    >>> rng = np.random.default_rng(0)
    >>> X = np.repeat(rng.uniform(-90, 90, (60, 2)), 3, axis=0)
    >>> law = np.array([[1 / 1.5, -1 / 3, -1 / 3], [0.0, 1 / 1.732, -1 / 1.732]])
    >>> Y = X @ law + rng.normal(0, 0.1, (180, 3))
    >>> ds = Dataset.from_arrays(X, Y)  # repeats found by their identical inputs
    >>> board = benchmark(ds, {"linear": LinearRegression()}, folds=3, progress=False)
    >>> board.info["n_test"], round(board.noise_floor_mse, 3)  # floor of the 36 test rows
    (36, 0.011)
    >>> round(float(board.to_frame().loc["linear", "mse_ratio_to_noise_floor"]), 1)
    1.0
    """
    if not zoo:
        raise ModelError("no models to benchmark: the zoo is empty")
    if not isinstance(workers, int | np.integer) or workers < 1:
        raise ModelError(f"workers must be a positive integer, got {workers!r}")
    if on_leak not in LEAK_ACTIONS:
        raise DatasetError(f"on_leak must be one of {', '.join(LEAK_ACTIONS)}, got {on_leak!r}")
    notes: list[str] = []
    X, Y, groups = _usable_arrays(data, notes)
    groups, split = _guarded_split(data, X, groups, folds, test_size, seed, on_leak, notes)
    floor = _test_noise_floor(data, X, Y, groups, split, notes)
    models, features = _model_inputs(data, zoo, X, notes)
    budget = memory_budget if memory_budget is not None else available_memory() // (workers + 1)
    skipped = _fit_plan(models, features, Y, split, budget, seed, notes)
    tuned: dict[str, Any] = {}
    if tune:
        tuned = _tune(models, features, Y, groups, split, seed, n_trials, workers, notes)

    start = time.perf_counter()
    to_fit = {n: m for n, m in models.items() if n not in skipped}
    results = run_fits(to_fit, features, Y, groups, split, workers=workers, progress=progress)
    models = to_fit
    fit_phase = time.perf_counter() - start  # fits, predictions and latencies, wall time

    split = TargetSplit(split.train, split.test, split.folds, groups=groups)
    board = _leaderboard(data, models, results, X, Y, split, floor, notes, skipped)
    board.notes.extend(diagnose(board, data, X, Y, groups))
    board.info = {
        "n_rows": len(data),
        "n_usable": len(Y),
        "n_left_out": len(data) - len(Y),
        "n_targets": len(np.unique(groups)),
        "n_train": len(split.train),
        "n_test": len(split.test),
        "n_test_targets": len(np.unique(groups[split.test])),
        "folds": split.n_folds,
        "test_size": test_size,
        "seed": seed,
        "tuned": bool(tune),
        "n_trials": n_trials if tune else 0,
        "workers": workers,
        "fit_phase_seconds": fit_phase,
        "cores": machine_state()["cores"],
        "grouping": str(data.meta.get("grouping", "")),
        "tuning": {
            name: {
                "params": jsonable_params(r.params),
                "cv_mse": r.cv_mse,
                "default_cv_mse": r.default_cv_mse,
                "n_trials": r.n_trials,
            }
            for name, r in tuned.items()
        },
    }
    return board


# -- the steps of a benchmark ------------------------------------------------------------


def _usable_arrays(
    data: Any, notes: list[str]
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[Any]]:
    """Inputs, outputs and target ids of the usable rows (step 1 of the protocol)."""
    n_rows = len(data)
    if n_rows == 0:
        raise DatasetError("too little data: the dataset is empty (0 rows)")
    clean = data.usable()
    n_usable = len(clean)
    if n_usable < n_rows:
        notes.append(
            f"{n_rows - n_usable} of {n_rows} rows left out (target unreachable or simulation "
            f"not converged); trained and tested on the {n_usable} usable rows."
        )
    if n_usable == 0:
        raise DatasetError("too little data: no usable rows (all unreachable or not converged)")
    X = np.asarray(clean.X, dtype=float)
    Y = np.asarray(clean.Y, dtype=float)
    return X, Y, np.asarray(clean.groups)


def _model_inputs(
    data: Any, zoo: Mapping[str, Any], X: NDArray[np.float64], notes: list[str]
) -> tuple[dict[str, Any], dict[str, NDArray[np.float64]]]:
    """A clone of every model and its inputs: the angles, or their history for the RNN."""
    models: dict[str, Any] = {}
    features: dict[str, NDArray[np.float64]] = {}
    for name, estimator in zoo.items():
        model = clone(estimator)
        if "window" in model.get_params():
            model, features[name] = _history_features(name, model, data, X, notes)
        else:
            features[name] = X
        models[name] = model
    return models, features


def _tune(
    models: dict[str, Any],
    features: Mapping[str, NDArray[np.float64]],
    Y: NDArray[np.float64],
    groups: NDArray[Any],
    split: TargetSplit,
    seed: int,
    n_trials: int,
    workers: int,
    notes: list[str],
) -> dict[str, Any]:
    """Search hyperparameters (Optuna) and set them on ``models``; the studies' results."""
    from continuumlab.evaluate.tuning import tune_zoo

    # The search selects on folds of its own (seed + 1); the leaderboard's CV uses the
    # split's folds (seed). Reported on the folds it was picked on, the tuned model's CV
    # MSE would be the search's minimum: biased low, and it would rank the tuned models
    # ahead for that reason alone.
    search_split = refold(split, groups, seed + 1)
    tuned = tune_zoo(
        dict(models),
        features,
        Y,
        groups,
        search_split,
        n_trials=n_trials,
        seed=seed,
        workers=workers,
    )
    for name, result in tuned.items():
        models[name] = clone(models[name]).set_params(**result.params)
    skipped = sorted(set(models) - set(tuned))
    notes.append(
        f"hyperparameters tuned with Optuna (TPE, seed {seed}, {n_trials} trials, CV on the "
        f"training part only, on folds drawn with seed {seed + 1}); the CV MSE in the table "
        f"is on other folds (seed {seed}), not the search's own optimistic minimum"
        + (f"; no search space for {', '.join(skipped)}" if skipped else "")
        + "."
    )
    return tuned


def _leaderboard(
    data: Any,
    models: Mapping[str, Any],
    results: Mapping[FitKey, FitResult],
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    split: TargetSplit,
    floor: NoiseFloor | None,
    notes: list[str],
    skipped: dict[str, str],
) -> Leaderboard:
    """The ranked rows, the final fits and what the figures need, from every fit's result.

    A model whose fit failed on these data is skipped, with its reason, and the
    others are ranked; only when every model failed is that an error.
    """
    rows: list[dict[str, Any]] = []
    predictions: dict[str, NDArray[np.float64]] = {}
    stds: dict[str, NDArray[np.float64]] = {}
    histories: dict[str, dict[str, list[float]]] = {}
    fitted: dict[str, Any] = {}
    Y_test = Y[split.test]
    for name in models:
        errors = [r.error for key, r in results.items() if key[0] == name and r.error]
        if errors:
            skipped[name] = errors[0]
            continue
        final = results[(name, "final")]
        model = final.model
        notes.extend(_model_notes(name, model))
        fitted[name] = model
        predictions[name] = final.pred
        if final.std is not None:
            stds[name] = final.std
        if isinstance(getattr(model, "history_", None), Mapping):
            histories[name] = {k: [float(v) for v in vals] for k, vals in model.history_.items()}
        batched_us, single_us = final.latency_us
        cv = [results[(name, k)] for k in range(split.n_folds)]
        rows.append(
            leaderboard_row(
                name,
                final,
                cv,
                Y_test,
                floor,
                data.outputs,
                fit_seconds=final.fit_seconds,
                batched_us=batched_us,
                single_us=single_us,
                load_average=final.load_average,
            )
        )
    for name, reason in skipped.items():
        notes.append(f"{name} skipped: {reason}")
    if not rows:
        raise ModelError(
            "no model could be fitted on these data: "
            + "; ".join(f"{n}: {r}" for n, r in skipped.items())
        )
    rows.sort(key=rank_key)
    return Leaderboard(
        rows=rows,
        noise_floor=floor,
        inputs=tuple(data.inputs),
        outputs=tuple(data.outputs),
        X_test=X[split.test],
        Y_test=Y_test,
        test_rows=split.test,
        predictions=predictions,
        std=stds,
        histories=histories,
        fitted=fitted,
        params={n: dict(m.get_params(deep=True)) for n, m in models.items() if n in fitted},
        notes=notes,
        units=dict(data.units),
        skipped=dict(skipped),
        split=split,
    )


def _test_noise_floor(
    data: Any,
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    groups: NDArray[Any],
    split: TargetSplit,
    notes: list[str],
) -> NoiseFloor | None:
    """The noise floor of the held-out test rows (what test MSE is compared with).

    Falls back to every usable row when the test targets carry too few repeats
    for an estimate, and adds notes on what the floor means for these data.
    """
    counts = np.unique(groups, return_counts=True)[1]
    # By the groups of the split (the leakage guard may have joined near-duplicates), not
    # by the dataset's own flag.
    if len(counts) and counts.max() < 2:
        notes.append(
            "the data have no repeated targets: every target is one row, so the split by "
            "target is effectively a split by row, and there is no noise floor to compare "
            "against."
        )
        return None
    test = split.test
    floor = noise_floor(X[test], Y[test], groups[test])
    if floor is None:
        floor = noise_floor(X, Y, groups)
        if floor is not None:
            notes.append(
                "the held-out test targets have too few repeats to estimate the noise floor, "
                "so it is estimated from the repeats of all usable rows."
            )
    if floor is None:
        notes.append("no target is repeated, so there is no noise floor to compare against.")
        return None
    design = data.meta.get("design")
    # Datasets written before the capstan model name the friction "tendon_friction_N".
    friction = isinstance(design, Mapping) and any(
        _positive(design.get(key)) for key in ("tendon_friction_coefficient", "tendon_friction_N")
    )
    if data.meta.get("approach") == "path" or friction:
        notes.append(
            "with tendon friction the scatter of repeats includes hysteresis (the lengths that "
            "hold a target depend on the path there): the noise floor then bounds static "
            "(history-free) models only, and a history-aware model (the RNN) may go below it."
        )
    return floor


def _positive(value: Any) -> bool:
    try:
        return float(value) > 0.0
    except (TypeError, ValueError):
        return False


def _history_features(
    name: str, model: Any, data: Any, X: NDArray[np.float64], notes: list[str]
) -> tuple[Any, NDArray[np.float64]]:
    """Lagged measured angles along the collection path for a model with a ``window`` (the RNN).

    ``X`` holds the usable rows' inputs (what the model gets without order).
    """
    window = int(model.get_params()["window"])
    if not data.has_order:
        if window != 1:
            model = clone(model).set_params(window=1)
            notes.append(
                f"{name}: the data have no trajectory order, so its window is 1 (it sees only "
                f"the current angles, not the {window} steps before)."
            )
        return model, X
    frame = data.frame
    # Lag over the whole collection path, unusable rows included (they were visited
    # too), then keep the rows Dataset.usable() keeps, in the same order.
    lagged = lagged_targets(
        np.asarray(data.X, dtype=float), frame["trajectory"], frame["step"], window
    )
    return model, np.asarray(lagged, dtype=float)[data.usable_mask()]


def _guarded_split(
    data: Any,
    X: NDArray[np.float64],
    groups: NDArray[Any],
    folds: int,
    test_size: float,
    seed: int,
    on_leak: str,
    notes: list[str],
) -> tuple[NDArray[Any], TargetSplit]:
    """The split by target, after the leakage guard has measured near-duplicates across it.

    Near-duplicate: a test row with a training row within the repeat tolerance
    estimated from the usable rows' standardised inputs (exact duplicates only
    when the data show no such tolerance).
    """
    split = split_by_target(groups, folds=folds, test_size=test_size, seed=seed)
    xs = standardise(X)
    tol = estimate_tolerance(xs)
    leak = leakage(xs, split.train, split.test, tol)
    if not leak.leaks:
        return groups, split
    within = "identical inputs" if tol is None else f"inputs within {tol:.3g} standard deviations"
    rule = data.meta.get("grouping", "target_id column")
    message = (
        f"leakage guard: {leak.n_leaked} of {leak.n_test} test rows ({leak.share:.0%}) have a "
        f"near-duplicate in training ({within}) under the grouping by {rule}"
    )
    if on_leak == "refuse":
        raise DatasetError(
            message + "; name the column that marks repeats with --groups COLUMN, or pass "
            "--on-leak group to group the near-duplicates"
        )
    if on_leak == "warn":
        notes.append(message + "; the split was kept (on_leak='warn'): test scores are optimistic.")
        return groups, split
    merged = merge_near_duplicates(xs, groups, tol)
    split = split_by_target(merged, folds=folds, test_size=test_size, seed=seed)
    after = leakage(xs, split.train, split.test, tol)
    notes.append(
        message + f"; near-duplicates were joined into {len(np.unique(merged))} targets and the "
        f"data split again ({after.n_leaked} test rows with a near-duplicate now)."
    )
    return merged, split


def _fit_plan(
    models: dict[str, Any],
    features: Mapping[str, NDArray[np.float64]],
    Y: NDArray[np.float64],
    split: TargetSplit,
    budget: int,
    seed: int,
    notes: list[str],
) -> dict[str, str]:
    """Swap models for their large-data form where the size asks for it, and check memory.

    Returns the models to skip, each with its reason (one line).
    """
    skipped: dict[str, str] = {}
    n_train = len(split.train)
    for name in list(models):
        model, note = for_size(name, models[name], n_train, seed)
        if note:
            models[name] = model
            notes.append(note)
        need = memory_bytes(model, n_train, features[name].shape[1], Y.shape[1])
        if need > budget:
            skipped[name] = (
                f"a fit on {n_train} rows would need about {need / 2**30:.2g} GiB of memory, "
                f"{budget / 2**30:.2g} GiB are available to it"
            )
    return skipped


def _model_notes(name: str, model: Any) -> list[str]:
    """What a fitted model says about itself: an approximation used, convergence warnings."""
    out = []
    approx = getattr(model, "approximation_", None)
    if isinstance(approx, str) and approx != "exact":
        out.append(f"{name}: {approx}.")
    warned = [" ".join(str(w).split()) for w in getattr(model, "convergence_warnings_", []) or []]
    if warned:
        # A noise level pinned at its lower bound means the fit explains the repeats'
        # scatter by the function itself (interpolating noise); say so apart.
        noise = [w for w in warned if "noise_level" in w and "lower bound" in w]
        if noise:
            out.append(
                f"warning: {name}'s noise level sits at its lower bound ({noise[0][:160]}): it "
                "interpolates the scatter; give the repeats (--groups) so the bound follows them."
            )
        out.append(
            f"{name}: {len(warned)} convergence warning(s) in the hyperparameter search, "
            f"e.g. {warned[0][:200]}"
        )
    return out
