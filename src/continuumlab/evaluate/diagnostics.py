"""Warnings a user needs after a benchmark: low R², outputs not determined, poor calibration.

Each is one note in the leaderboard (``warning: ...``), printed by the CLI and
kept in ``leaderboard.json``:

* the best model explains little of the test outputs' variance (R² below
  :data:`LOW_R2`). A quick check then says which direction the data can teach
  (:func:`direction_scores`: k-nearest-neighbour regression, cross-validated by
  target, both ways): the other direction (the outputs determine the inputs but
  not the reverse, as when many commands reach one pose: learn that direction),
  this one (k-NN does better than the models: they underfit), or neither (the
  inputs barely determine the outputs either way: check that each row's inputs
  and outputs were recorded together);
* the outputs scatter between repeats of one input by more than
  :data:`UNDETERMINED_SHARE` of their variance: they are not determined by the
  inputs (typically more actuators than task dimensions: with 9 tendons and a
  3-D tip position, many tendon settings reach one pose);
* a probabilistic model's 95 % interval covers a share of the test rows far
  from 95 % (more than :data:`COVERAGE_SLACK` off): its std is not to be trusted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

#: Best test R² below which the benchmark warns.
LOW_R2 = 0.8
#: Share of the output variance between repeats above which outputs are "not determined".
UNDETERMINED_SHARE = 0.1
#: Largest distance of a 95 % interval's coverage from 0.95 before a warning.
COVERAGE_SLACK = 0.15
#: Neighbours, folds and most rows (a random subset beyond) of the direction check.
DIRECTION_NEIGHBOURS = 5
DIRECTION_FOLDS = 3
DIRECTION_MAX_ROWS = 4000
#: R² by which k-NN must beat the models before the note says they underfit.
UNDERFIT_MARGIN = 0.1
#: The CLI's named directions (``--direction``), by their (inputs, outputs).
_CLI_DIRECTIONS = {
    (("alpha", "beta"), ("L1", "L2", "L3")): "inverse",
    (("L1", "L2", "L3"), ("alpha", "beta")): "forward",
}


def within_group_share(Y: NDArray[np.float64], groups: NDArray[Any]) -> NDArray[np.float64]:
    """Per output, the share of its variance that lies between rows of one group.

    Pooled within-group variance (groups of two or more rows) over the total
    variance; 0 without repeats.
    """
    Y = np.asarray(Y, dtype=float)
    _, ids, counts = np.unique(np.asarray(groups), return_inverse=True, return_counts=True)
    rep = counts[ids] >= 2
    total = Y.var(axis=0)
    if rep.sum() <= len(np.unique(ids[rep])):
        return np.zeros(Y.shape[1])
    g = ids[rep]
    sums = np.zeros((ids.max() + 1, Y.shape[1]))
    np.add.at(sums, g, Y[rep])
    means = sums / np.maximum(np.bincount(g, minlength=ids.max() + 1), 1)[:, None]
    dof = rep.sum() - len(np.unique(g))
    within = np.sum((Y[rep] - means[g]) ** 2, axis=0) / dof
    return np.where(total > 0, within / np.where(total > 0, total, 1.0), 0.0)


def _standardised(A: NDArray[np.float64]) -> NDArray[np.float64]:
    scale = A.std(axis=0)
    return (A - A.mean(axis=0)) / np.where(scale > 0, scale, 1.0)


def direction_scores(
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    groups: NDArray[Any],
    *,
    seed: int = 0,
) -> tuple[float, float]:
    """How well each direction can be learnt: k-NN R², inputs -> outputs and back.

    A :data:`DIRECTION_NEIGHBOURS`-nearest-neighbour regression on standardised
    columns, :data:`DIRECTION_FOLDS`-fold cross-validated with the repeats of one
    target in one fold (so a prediction never comes from the target's own
    readings), on at most :data:`DIRECTION_MAX_ROWS` rows: a model-free measure
    of how much one side determines the other, in milliseconds.

    Parameters
    ----------
    X, Y : ndarray of shape (n, n_inputs), (n, n_outputs)
        Inputs and outputs of the usable rows.
    groups : ndarray of shape (n,)
        Target id of each row.
    seed : int
        Seed of the row subset and the fold shuffle.

    Returns
    -------
    (float, float)
        Cross-validated R² (mean over the predicted columns, 1 is perfect) of
        ``X -> Y`` and of ``Y -> X``; NaN both with fewer than two targets.
    """
    from sklearn.model_selection import GroupKFold
    from sklearn.neighbors import KNeighborsRegressor

    from continuumlab.evaluate.metrics import output_errors

    X, Y, groups = np.asarray(X, float), np.asarray(Y, float), np.asarray(groups)
    rng = np.random.default_rng(seed)
    if len(X) > DIRECTION_MAX_ROWS:
        keep = np.sort(rng.choice(len(X), DIRECTION_MAX_ROWS, replace=False))
        X, Y, groups = X[keep], Y[keep], groups[keep]
    folds = min(DIRECTION_FOLDS, len(np.unique(groups)))
    if folds < 2:
        return math.nan, math.nan
    splitter = GroupKFold(n_splits=folds, shuffle=True, random_state=seed)
    splits = list(splitter.split(X, groups=groups))
    scores = []
    for A, B in ((X, Y), (Y, X)):
        A, B = _standardised(A), _standardised(B)
        pred = np.empty_like(B)
        for fit, val in splits:
            k = min(DIRECTION_NEIGHBOURS, len(fit))
            pred[val] = KNeighborsRegressor(n_neighbors=k).fit(A[fit], B[fit]).predict(A[val])
        scores.append(float(np.mean(output_errors(B, pred)["r2"])))
    return scores[0], scores[1]


def direction_note(
    r2_given: float,
    r2_reverse: float,
    best_r2: float,
    inputs: Sequence[str],
    outputs: Sequence[str],
) -> str:
    """What the direction check says, as the end of the low-R² warning.

    Parameters
    ----------
    r2_given, r2_reverse : float
        :func:`direction_scores` of inputs -> outputs and outputs -> inputs.
    best_r2 : float
        The best model's test R².
    inputs, outputs : sequence of str
        Column names.
    """
    given = f"{', '.join(inputs)} -> {', '.join(outputs)}"
    reverse = f"{', '.join(outputs)} -> {', '.join(inputs)}"
    scores = (
        f"(cross-validated k-nearest-neighbour R²: {given} {r2_given:.2f}, "
        f"{reverse} {r2_reverse:.2f})"
    )
    if not (math.isfinite(r2_given) and math.isfinite(r2_reverse)):
        return ""
    if r2_given >= LOW_R2 and r2_given > best_r2 + UNDERFIT_MARGIN:
        return (
            f"; this direction is learnable {scores}: the models underfit, tune them "
            "(--tune) or try others"
        )
    if r2_reverse >= LOW_R2 and r2_reverse > r2_given:
        named = _CLI_DIRECTIONS.get((tuple(outputs), tuple(inputs)))
        how = f"--direction {named}" if named else "swap --inputs and --outputs"
        return (
            f"; the other direction is learnable {scores}: the outputs do not follow from "
            f"the inputs (e.g. many commands reach one pose), so learn {reverse} ({how}), "
            "add inputs, or collect with one command per pose"
        )
    if r2_given < LOW_R2 and r2_reverse < LOW_R2:
        return (
            f"; neither direction is learnable {scores}: the inputs barely determine the "
            "outputs, either way; check that each row's inputs and outputs were recorded "
            "together (one reading, one time stamp)"
        )
    return f" {scores}"


def diagnose(
    board: Any,
    data: Any,
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    groups: NDArray[Any],
    *,
    seed: int = 0,
) -> list[str]:
    """The warning notes for a finished benchmark (see the module docstring).

    Parameters
    ----------
    board : Leaderboard
        Ranked results, best first.
    data : Dataset
        The benchmarked data (its column names and grouping rule).
    X, Y : ndarray of shape (n, n_inputs), (n, n_outputs)
        Inputs and outputs of the usable rows.
    groups : ndarray of shape (n,)
        Target id of each row.
    seed : int
        Seed of the direction check (:func:`direction_scores`).
    """
    notes: list[str] = []
    n_out = Y.shape[1]
    best = board.rows[0]
    r2 = float(best["r2"])
    rule = str(data.meta.get("grouping", ""))
    share = np.zeros(n_out)
    if "outputs" not in rule:  # grouped by identical outputs, the outputs cannot scatter
        share = within_group_share(Y, groups)
    worst = int(np.argmax(share)) if n_out else 0
    if math.isfinite(r2) and r2 < LOW_R2:
        text = (
            f"warning: the best model ({best['model']}) explains only R² = {r2:.2f} of the "
            "test outputs' variance"
        )
        r2_given, r2_reverse = direction_scores(X, Y, groups, seed=seed)
        text += direction_note(r2_given, r2_reverse, r2, data.inputs, data.outputs)
        notes.append(text + ".")
    if share.size and share[worst] > UNDETERMINED_SHARE:
        notes.append(
            f"warning: {data.outputs[worst]} varies between repeats of one input by "
            f"{share[worst]:.0%} of its variance: the outputs are not determined by the inputs "
            "(e.g. more actuators than task dimensions), and no model can predict that part."
        )
    for row in board.rows:
        cov = float(row.get("coverage_95", math.nan))
        if math.isfinite(cov) and abs(cov - 0.95) > COVERAGE_SLACK:
            notes.append(
                f"warning: {row['model']}'s 95% interval covers {cov:.0%} of the test rows "
                "(nominal 95%): its predictive std is "
                + ("too narrow" if cov < 0.95 else "too wide")
                + ", do not use it as an error bar."
            )
    return notes
