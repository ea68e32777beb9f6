"""The honest benchmark: every model on the same held-out targets, against the noise floor.

Protocol
--------
1. Only usable rows are learned from: targets the robot reached and whose
   simulation converged. The others are counted and reported, never fitted.
2. The targets are split once (seeded): a held-out test share, and k-fold
   cross-validation on the rest, both by target (:mod:`continuumlab.evaluate.splits`),
   so that repeats of one target are never on both sides.
3. Each model is fitted k times for cross-validation (the spread across folds
   is the ``*_std`` columns) and once on the whole training part; the held-out
   test figures come from that final fit, which is also the model handed on
   (``Leaderboard.fitted``). 6 fits per model, no more.
   Timing: ``fit_seconds`` is the wall time of the final fit on one thread
   (BLAS, OpenMP and torch capped to 1; with ``workers > 1`` each process has its
   own core on an idle machine), ``cv_fit_seconds`` the mean of the fold fits.
   ``predict_us_per_sample`` is a batched predict over the test rows divided by
   their number (median of 3); ``predict_us_single`` the median of up to
   :data:`SINGLE_QUERIES` predict calls of one row each, what a control loop pays
   per step, input checks included.
4. The noise floor (:func:`continuumlab.evaluate.metrics.noise_floor`) is the
   MSE no model can beat, from the scatter of repeats of the held-out test
   targets (all usable rows when those have too few repeats; a note says so);
   each model's test MSE is reported as a ratio to it. A ratio near 1 means
   nothing is left to learn. With tendon friction the scatter includes
   hysteresis, so the floor bounds history-free models only (a note says so).
5. The best model is chosen by cross-validated MSE (training part only), so the
   choice does not peek at the test set; its test MSE is then an honest estimate.
   Models whose CV MSE is not finite rank last. With ``tune=True`` the search
   selects on folds drawn with ``seed + 1`` and the table's CV is on the folds of
   ``seed``, so a tuned model's CV MSE is not the search's (optimistic) minimum.

The RNN reads a window of the model inputs along the collection trajectory
(:func:`continuumlab.models.rnn.lagged_targets` on the dataset's ``trajectory``
and ``step``): the same measured yaw and pitch columns every other model gets,
for this row and the ones before it on its path (in deployment that history
would be the commanded angles of the previous steps). Its history holds inputs
only, never measured outputs, so no output of a test target can leak into training through
it: the RNN is split by target exactly like the other seven models and tested on
the same rows, which keeps the comparison fair. (Grouping by trajectory would be
needed only if past outputs were fed back.) Unusable rows stay in the history,
since the robot passed through them too. Data without trajectory order give the
RNN a window of 1, and the leaderboard says so.
"""

from __future__ import annotations

import inspect
import json
import math
import os
import re
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray
from sklearn.base import clone

from continuumlab.errors import DatasetError, ModelError
from continuumlab.evaluate.metrics import (
    ERROR_METRICS,
    NoiseFloor,
    calibration,
    noise_floor,
    output_errors,
)
from continuumlab.evaluate.splits import TargetSplit, refold, split_by_target
from continuumlab.io import atomic_path

if TYPE_CHECKING:
    from continuumlab.data.dataset import Dataset

#: Single-row predict calls timed per model (median taken), as a control loop makes them.
SINGLE_QUERIES = 200
#: Wall-time cap of the single-query timing per model (s); at least 20 calls are always made.
SINGLE_QUERY_BUDGET_S = 0.5


@dataclass
class Leaderboard:
    """Results of :func:`benchmark`: one row per model, and what the figures need.

    Attributes
    ----------
    rows : list of dict
        One dict per model, ranked by cross-validated MSE (best first); the keys
        are the columns of :meth:`to_frame`.
    noise_floor : NoiseFloor or None
        The floor estimated from the repeats of the held-out test targets (from
        all usable rows when those have too few repeats; None without repeats).
    inputs, outputs : tuple of str
        Column names, e.g. ``("alpha", "beta")`` (degrees) and ``("L1", "L2", "L3")`` (mm).
    X_test, Y_test : ndarray of shape (n_test, n_inputs), (n_test, n_outputs)
        The held-out test rows (measured inputs and outputs), in dataset order.
    test_rows : ndarray of int, shape (n_test,)
        Their positions in the usable rows of the dataset.
    predictions : dict of str to ndarray of shape (n_test, n_outputs)
        Each model's prediction of ``Y_test`` from its final fit (mm).
    std : dict of str to ndarray of shape (n_test, n_outputs)
        Predictive standard deviation (mm) of the probabilistic models.
    histories : dict of str to dict
        ``history_`` (epoch, train_mae, val_mae) of the final fit of the networks.
    fitted : dict of str to estimator
        Each model fitted on the whole training part (empty after :meth:`load`).
    params : dict of str to dict
        Hyperparameters each model was run with (after tuning, if any).
    notes : list of str
        What the reader must know: rows left out, windows changed, tuning.
    info : dict
        Protocol figures: rows, targets, rows left out, folds, test share, seed.
    """

    rows: list[dict[str, Any]]
    noise_floor: NoiseFloor | None
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    X_test: NDArray[np.float64]
    Y_test: NDArray[np.float64]
    test_rows: NDArray[np.intp]
    predictions: dict[str, NDArray[np.float64]]
    std: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    histories: dict[str, dict[str, list[float]]] = field(default_factory=dict)
    fitted: dict[str, Any] = field(default_factory=dict)
    params: dict[str, dict[str, Any]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def models(self) -> list[str]:
        """Model names, best (lowest cross-validated MSE) first."""
        return [r["model"] for r in self.rows]

    @property
    def best(self) -> str:
        """Name of the model with the lowest cross-validated MSE."""
        return self.rows[0]["model"]

    @property
    def noise_floor_mse(self) -> float | None:
        """The noise floor averaged over the outputs (mm²), or None."""
        return None if self.noise_floor is None else self.noise_floor.mse

    def to_frame(self) -> pd.DataFrame:
        """The leaderboard as a DataFrame, one row per model (index ``model``), best first.

        Columns: test figures averaged over the outputs (``mse``, ``mae``,
        ``rmse``, ``r2``; ``max_error`` is the largest over the outputs) and per
        output (``mse_L1``, ...); cross-validation means and spreads
        (``cv_mse``, ``cv_mse_std``, ``cv_mse_L1``, ``cv_mse_L1_std``, ...);
        ``mse_ratio_to_noise_floor`` (also per output); ``fit_seconds``,
        ``cv_fit_seconds``, ``predict_us_per_sample`` (batched),
        ``predict_us_single`` (one query at a time); ``coverage_95`` and ``nll``
        for probabilistic models (NaN otherwise).
        """
        return pd.DataFrame(self.rows).set_index("model")

    def to_json_dict(self) -> dict[str, Any]:
        """The content of ``leaderboard.json`` (NaN written as null)."""
        nf = self.noise_floor
        return _json_clean(
            {
                "noise_floor_mse": self.noise_floor_mse,
                "noise_floor_per_output": (
                    None
                    if nf is None
                    else {o: float(v) for o, v in zip(self.outputs, nf.per_output_mse, strict=True)}
                ),
                "best": self.best,
                "ranked_by": "cv_mse",
                "inputs": list(self.inputs),
                "outputs": list(self.outputs),
                **self.info,
                "notes": list(self.notes),
                "params": {m: _jsonable_params(p) for m, p in self.params.items()},
                "models": self.rows,
            }
        )

    def save(self, out_dir: str | os.PathLike[str], *, models: bool = True) -> list[Path]:
        """Write the leaderboard files (and the fitted models) into ``out_dir``.

        Files: ``leaderboard.csv`` (every column), ``leaderboard.md`` and
        ``leaderboard.tex`` (the main columns), ``leaderboard.json`` (see
        :meth:`to_json_dict`), ``test_predictions.csv`` (test inputs, outputs and
        every model's prediction, for figures and the report), ``histories.json``
        and, when ``models`` and the fits are at hand, ``models/<NAME>.*`` through
        :func:`continuumlab.models.zoo.save_model`. Every file is written atomically.

        Returns
        -------
        list of Path
            The files written.
        """
        out = Path(out_dir)
        written: list[Path] = []

        def write_text(name: str, text: str) -> None:
            with atomic_path(out / name) as tmp:
                tmp.write_text(text, encoding="utf-8")
            written.append(out / name)

        frame = self.to_frame()
        with atomic_path(out / "leaderboard.csv") as tmp:
            frame.to_csv(tmp, float_format="%.6g")
        written.append(out / "leaderboard.csv")
        write_text("leaderboard.md", self.to_markdown())
        write_text("leaderboard.tex", self.to_latex())
        write_text("leaderboard.json", json.dumps(self.to_json_dict(), indent=2) + "\n")
        with atomic_path(out / "test_predictions.csv") as tmp:
            self.predictions_frame().to_csv(tmp, index=False, float_format="%.9g")
        written.append(out / "test_predictions.csv")
        write_text("histories.json", json.dumps(_json_clean(self.histories), indent=2) + "\n")
        if models and self.fitted:
            from continuumlab.models.zoo import save_model

            for name, model in self.fitted.items():
                main = Path(save_model(model, out / "models" / name))
                # Torch models write tensors (.pt) beside their description (.json).
                written += [main] + [p for p in [main.with_suffix(".pt")] if p.exists()]
        return written

    @classmethod
    def load(cls, out_dir: str | os.PathLike[str]) -> Leaderboard:
        """Read a leaderboard written by :meth:`save` (without the fitted models).

        Raises
        ------
        DatasetError
            If ``leaderboard.json`` is missing or not a leaderboard.
        """
        out = Path(out_dir)
        path = out / "leaderboard.json"
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
            rows = [
                {k: (math.nan if v is None else v) for k, v in r.items()} for r in doc["models"]
            ]
            inputs, outputs = tuple(doc["inputs"]), tuple(doc["outputs"])
        except FileNotFoundError:
            raise DatasetError(f"{path}: no leaderboard.json in this folder") from None
        except (json.JSONDecodeError, KeyError, TypeError, UnicodeDecodeError) as exc:
            raise DatasetError(f"{path}: not a continuumlab leaderboard ({exc})") from None
        nf = None
        if doc.get("noise_floor_per_output"):
            per = np.array([doc["noise_floor_per_output"][o] for o in outputs])
            nf = NoiseFloor(per, per * np.nan, per * np.nan, n_targets=0, dof=0)
        preds_path = out / "test_predictions.csv"
        X_test = np.empty((0, len(inputs)))
        Y_test = np.empty((0, len(outputs)))
        test_rows = np.empty(0, dtype=np.intp)
        predictions: dict[str, NDArray[np.float64]] = {}
        std: dict[str, NDArray[np.float64]] = {}
        if preds_path.exists():
            table = pd.read_csv(preds_path)
            test_rows = table["row"].to_numpy(np.intp) if "row" in table else np.arange(len(table))
            X_test = table[list(inputs)].to_numpy(float)
            Y_test = table[list(outputs)].to_numpy(float)
            for r in rows:
                m = r["model"]
                cols = [f"{m}_{o}" for o in outputs]
                if all(c in table for c in cols):
                    predictions[m] = table[cols].to_numpy(float)
                scols = [f"{m}_{o}_std" for o in outputs]
                if all(c in table for c in scols):
                    std[m] = table[scols].to_numpy(float)
        hist_path = out / "histories.json"
        histories = json.loads(hist_path.read_text()) if hist_path.exists() else {}
        info_keys = ("n_rows", "n_usable", "n_left_out", "n_targets", "n_train", "n_test")
        info_keys += ("n_test_targets",)
        info_keys += ("folds", "test_size", "seed", "tuned", "n_trials", "workers")
        info_keys += ("fit_phase_seconds", "tuning")
        return cls(
            rows=rows,
            noise_floor=nf,
            inputs=inputs,
            outputs=outputs,
            X_test=X_test,
            Y_test=Y_test,
            test_rows=test_rows,
            predictions=predictions,
            std=std,
            histories=histories,
            params=doc.get("params", {}),
            notes=list(doc.get("notes", [])),
            info={k: doc[k] for k in info_keys if k in doc},
        )

    def predictions_frame(self) -> pd.DataFrame:
        """Test rows: ``row`` (position among the usable rows), inputs, outputs, and each
        model's prediction ``<model>_<output>`` (and ``<model>_<output>_std``)."""
        cols: dict[str, Any] = {"row": self.test_rows}
        for j, name in enumerate(self.inputs):
            cols[name] = self.X_test[:, j]
        for j, name in enumerate(self.outputs):
            cols[name] = self.Y_test[:, j]
        for m in self.models:
            if m in self.predictions:
                for j, o in enumerate(self.outputs):
                    cols[f"{m}_{o}"] = self.predictions[m][:, j]
            if m in self.std:
                for j, o in enumerate(self.outputs):
                    cols[f"{m}_{o}_std"] = self.std[m][:, j]
        return pd.DataFrame(cols)

    # -- human-readable tables ------------------------------------------------------

    def summary_table(self) -> tuple[list[str], list[list[str]]]:
        """Header and formatted rows of the main columns (what md, tex and the CLI show)."""
        header = [
            "model",
            "test MSE (mm²)",
            "MAE (mm)",
            "RMSE (mm)",
            "R²",
            "max err (mm)",
            "CV MSE (mm²)",
            "MSE / floor",
            "fit (s)",
            "µs/sample",
            "µs/query",
            "cov. 95%",
            "NLL",
        ]
        body = []
        for r in self.rows:
            body.append(
                [
                    r["model"],
                    _fmt(r["mse"]),
                    _fmt(r["mae"]),
                    _fmt(r["rmse"]),
                    _fmt(r["r2"], 4, fixed=True),
                    _fmt(r["max_error"]),
                    f"{_fmt(r['cv_mse'])} ± {_fmt(r['cv_mse_std'], 2)}",
                    _fmt(r["mse_ratio_to_noise_floor"], 3),
                    _fmt(r["fit_seconds"], 3),
                    _fmt(r["predict_us_per_sample"], 3),
                    _fmt(r["predict_us_single"], 3),
                    _fmt(r["coverage_95"], 3),
                    _fmt(r["nll"], 3),
                ]
            )
        return header, body

    def caption(self) -> str:
        """One sentence saying what the table shows and how it was measured."""
        info = self.info
        floor = self.noise_floor_mse
        floor_txt = (
            "no repeats, no noise floor" if floor is None else f"noise floor {floor:.4g} mm²"
        )
        n_test, n_targets = info.get("n_test", "?"), info.get("n_test_targets", "?")
        share, folds, seed = (
            info.get("test_size", "?"),
            info.get("folds", "?"),
            info.get("seed", "?"),
        )
        return (
            f"{n_test} held-out test rows of {n_targets} unseen targets (test share {share}), "
            f"{folds}-fold CV by target on the rest; {floor_txt}; ranked by CV MSE; seed {seed}."
        )

    def to_markdown(self) -> str:
        """The main columns as a Markdown table, with the protocol and notes below."""
        header, body = self.summary_table()
        lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
        lines += ["| " + " | ".join(row) + " |" for row in body]
        lines += ["", self.caption()]
        lines += [f"- {n}" for n in self.notes]
        return "\n".join(lines) + "\n"

    def to_latex(self) -> str:
        """The main columns as a booktabs LaTeX table."""
        header, body = self.summary_table()
        header = [
            "Model",
            r"MSE (mm$^2$)",
            "MAE (mm)",
            "RMSE (mm)",
            r"$R^2$",
            "Max err.\\ (mm)",
            r"CV MSE (mm$^2$)",
            "MSE/floor",
            "Fit (s)",
            r"$\mu$s/sample",
            r"$\mu$s/query",
            r"Cov.\ 95\%",
            "NLL",
        ]
        lines = [
            r"\begin{table}[htbp]",
            r"\centering",
            r"\caption{" + _latex_escape(self.caption()) + "}",
            r"\label{tab:leaderboard}",
            r"\begin{tabular}{l" + "r" * (len(header) - 1) + "}",
            r"\toprule",
            " & ".join(header) + r" \\",
            r"\midrule",
        ]
        for row in body:
            cells = [_latex_escape(c).replace("±", r"$\pm$") for c in row]
            lines.append(" & ".join(cells) + r" \\")
        lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
        return "\n".join(lines) + "\n"


def benchmark(
    data: Dataset,
    zoo: Mapping[str, Any],
    folds: int = 5,
    test_size: float = 0.2,
    seed: int = 0,
    tune: bool = False,
    n_trials: int = 20,
    workers: int = 1,
    progress: bool = True,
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
    n_rows = len(data)
    clean = data.usable()
    n_usable = len(clean)
    notes: list[str] = []
    if n_usable < n_rows:
        notes.append(
            f"{n_rows - n_usable} of {n_rows} rows left out (target unreachable or simulation "
            f"not converged); trained and tested on the {n_usable} usable rows."
        )
    if n_usable == 0:
        raise DatasetError("too little data: no usable rows (all unreachable or not converged)")
    X = np.asarray(clean.X, dtype=float)
    Y = np.asarray(clean.Y, dtype=float)
    groups = np.asarray(clean.groups)
    split = split_by_target(groups, folds=folds, test_size=test_size, seed=seed)
    floor = _test_noise_floor(data, X, Y, groups, split, notes)
    models: dict[str, Any] = {}
    features: dict[str, NDArray[np.float64]] = {}
    for name, estimator in zoo.items():
        model = clone(estimator)
        if "window" in model.get_params():
            model, features[name] = _history_features(name, model, data, X, notes)
        else:
            features[name] = X
        models[name] = model

    tuned: dict[str, Any] = {}
    if tune:
        from continuumlab.evaluate.tuning import tune_zoo

        # The search selects on folds of its own (seed + 1); the leaderboard's CV below
        # uses the split's folds (seed). Reported on the folds it was picked on, the
        # tuned model's CV MSE would be the search's minimum: biased low, and it would
        # rank the tuned models ahead for that reason alone.
        search_split = refold(split, groups, seed + 1)
        tuned = tune_zoo(
            {n: models[n] for n in models},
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

    start = time.perf_counter()
    results = _run_fits(models, features, Y, groups, split, workers=workers, progress=progress)
    fit_phase = time.perf_counter() - start  # fits, predictions and latencies, wall time

    rows: list[dict[str, Any]] = []
    predictions: dict[str, NDArray[np.float64]] = {}
    stds: dict[str, NDArray[np.float64]] = {}
    histories: dict[str, dict[str, list[float]]] = {}
    fitted: dict[str, Any] = {}
    Y_test = Y[split.test]
    for name in models:
        final = results[(name, "final")]
        model = final["model"]
        fitted[name] = model
        predictions[name] = final["pred"]
        if final["std"] is not None:
            stds[name] = final["std"]
        if isinstance(getattr(model, "history_", None), Mapping):
            histories[name] = {k: [float(v) for v in vals] for k, vals in model.history_.items()}
        batched_us, single_us = final["latency_us"]
        cv = [results[(name, k)] for k in range(split.n_folds)]
        rows.append(
            _row(
                name,
                final,
                cv,
                Y_test,
                floor,
                data.outputs,
                fit_seconds=final["fit_seconds"],
                batched_us=batched_us,
                single_us=single_us,
            )
        )
    rows.sort(key=_rank_key)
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
        params={n: dict(m.get_params(deep=True)) for n, m in models.items()},
        notes=notes,
        info={
            "n_rows": n_rows,
            "n_usable": n_usable,
            "n_left_out": n_rows - n_usable,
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
            "tuning": {
                name: {
                    "params": _jsonable_params(r.params),
                    "cv_mse": r.cv_mse,
                    "default_cv_mse": r.default_cv_mse,
                    "n_trials": r.n_trials,
                }
                for name, r in tuned.items()
            },
        },
    )


# -- fitting ----------------------------------------------------------------------------


def _rank_key(row: Mapping[str, Any]) -> tuple[bool, float, str]:
    """Order of the leaderboard: finite CV MSE first (lowest first), NaN or inf last."""
    cv = float(row["cv_mse"])
    finite = math.isfinite(cv)
    return (not finite, cv if finite else math.inf, str(row["model"]))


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
    if bool(data.meta.get("no_repeats")) or (len(counts) and counts.max() < 2):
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
    friction = isinstance(design, Mapping) and _positive(design.get("tendon_friction_N"))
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
    from continuumlab.models.rnn import lagged_targets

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
    keep = frame["reachable"].to_numpy(dtype=bool) & frame["converged"].to_numpy(dtype=bool)
    return model, np.asarray(lagged, dtype=float)[keep]


def _accepts(method: Any, name: str) -> bool:
    try:
        return name in inspect.signature(method).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins without a signature
        return False


def _predicts_std(model: Any) -> bool:
    """Whether ``model.predict(X, return_std=True)`` gives a predictive spread.

    A Pipeline passes ``return_std`` on to its last step, and its transformers act
    on the inputs only, so the spread is still in output units.
    """
    from sklearn.pipeline import Pipeline

    if isinstance(model, Pipeline):
        return _predicts_std(model.steps[-1][1])
    return _accepts(model.predict, "return_std")


def _fit_and_predict(
    model: Any,
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    groups: NDArray[Any],
    fit_rows: NDArray[np.intp],
    eval_rows: NDArray[np.intp],
    keep_model: bool,
) -> dict[str, Any]:
    """Fit a clone on ``fit_rows`` (one thread, timed) and predict ``eval_rows``."""
    with _single_thread():
        est = clone(model)
        kwargs = {"groups": groups[fit_rows]} if _accepts(est.fit, "groups") else {}
        start = time.perf_counter()
        est.fit(X[fit_rows], Y[fit_rows], **kwargs)
        fit_seconds = time.perf_counter() - start
        std = None
        if _predicts_std(est):
            pred, std = est.predict(X[eval_rows], return_std=True)
            std = np.asarray(std, dtype=float).reshape(len(eval_rows), -1)
        else:
            pred = est.predict(X[eval_rows])
        # The final fit's latency is timed here, in the process that fitted it, on one
        # thread: what a control loop running this model on one core would pay.
        latency = _latency(est, X[eval_rows]) if keep_model else (math.nan, math.nan)
    pred = np.asarray(pred, dtype=float).reshape(len(eval_rows), -1)
    return {
        "fit_seconds": fit_seconds,
        "pred": pred,
        "std": std,
        "errors": output_errors(Y[eval_rows], pred),
        "model": est if keep_model else None,
        "latency_us": latency,
    }


def _run_fits(
    models: Mapping[str, Any],
    features: Mapping[str, NDArray[np.float64]],
    Y: NDArray[np.float64],
    groups: NDArray[Any],
    split: TargetSplit,
    *,
    workers: int,
    progress: bool,
) -> dict[tuple[str, Any], dict[str, Any]]:
    """Every CV fit and every final fit, in parallel over processes when ``workers > 1``."""
    from joblib import Parallel, delayed

    tasks: list[tuple[tuple[str, Any], tuple[Any, ...]]] = []
    # Longest tasks first balances the pool: the networks (trained for epochs) before the
    # rest, and each model's final fit (most rows) before its folds.
    order = sorted(models, key=lambda n: "max_epochs" not in models[n].get_params())
    for name in order:
        model, X = models[name], features[name]
        tasks.append(((name, "final"), (model, X, Y, groups, split.train, split.test, True)))
        for k, (fit_rows, val_rows) in enumerate(split.folds):
            tasks.append(((name, k), (model, X, Y, groups, fit_rows, val_rows, False)))

    keys = [key for key, _ in tasks]
    parallel = Parallel(n_jobs=min(workers, len(tasks)), return_as="generator")
    jobs = parallel(delayed(_fit_and_predict)(*args) for _, args in tasks)
    results: dict[tuple[str, Any], dict[str, Any]] = {}
    with _progress_bar(progress, len(tasks)) as advance:
        for key, result in zip(keys, jobs, strict=True):
            results[key] = result
            advance(f"{key[0]} {'final fit' if key[1] == 'final' else f'fold {key[1] + 1}'}")
    return results


def _latency(model: Any, X: NDArray[np.float64]) -> tuple[float, float]:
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
        if i >= 19 and time.perf_counter() > budget_end:
            break
    return float(np.median(batched) * 1e6), float(np.median(single) * 1e6)


def _row(
    name: str,
    final: dict[str, Any],
    cv: Sequence[dict[str, Any]],
    Y_test: NDArray[np.float64],
    floor: NoiseFloor | None,
    outputs: Sequence[str],
    *,
    fit_seconds: float,
    batched_us: float,
    single_us: float,
) -> dict[str, Any]:
    """One leaderboard row: overall figures, then per-output ones beside them."""
    row: dict[str, Any] = {"model": name}
    err = final["errors"]
    per_overall = {"max_error": np.max}
    for metric in ERROR_METRICS:
        row[metric] = float(per_overall.get(metric, np.mean)(err[metric]))
    ratio = err["mse"] / floor.per_output_mse if floor is not None else None
    row["mse_ratio_to_noise_floor"] = (
        row["mse"] / floor.mse if floor is not None and floor.mse > 0 else math.nan
    )
    row["fit_seconds"] = fit_seconds
    row["cv_fit_seconds"] = float(np.mean([f["fit_seconds"] for f in cv]))
    row["predict_us_per_sample"] = batched_us
    row["predict_us_single"] = single_us
    for metric in ERROR_METRICS:
        per_fold = np.array([f["errors"][metric] for f in cv])  # (folds, outputs)
        overall = per_fold.max(axis=1) if metric == "max_error" else per_fold.mean(axis=1)
        row[f"cv_{metric}"] = float(overall.mean())
        row[f"cv_{metric}_std"] = float(overall.std(ddof=1)) if len(cv) > 1 else math.nan
    cal = None
    if final["std"] is not None:
        cal = calibration(Y_test, final["pred"], np.maximum(final["std"], 1e-12))
    row["coverage_95"] = float(np.mean(cal.coverage)) if cal is not None else math.nan
    row["nll"] = float(np.mean(cal.nll)) if cal is not None else math.nan
    for j, out in enumerate(outputs):
        for metric in ERROR_METRICS:
            row[f"{metric}_{out}"] = float(err[metric][j])
        row[f"mse_ratio_to_noise_floor_{out}"] = (
            float(ratio[j]) if ratio is not None and np.isfinite(ratio[j]) else math.nan
        )
        for metric in ERROR_METRICS:
            per_fold = np.array([f["errors"][metric][j] for f in cv])
            row[f"cv_{metric}_{out}"] = float(per_fold.mean())
            row[f"cv_{metric}_{out}_std"] = float(per_fold.std(ddof=1)) if len(cv) > 1 else math.nan
        row[f"coverage_95_{out}"] = float(cal.coverage[j]) if cal is not None else math.nan
        row[f"nll_{out}"] = float(cal.nll[j]) if cal is not None else math.nan
    return row


# -- helpers ----------------------------------------------------------------------------


class _single_thread:
    """Run a block on one thread (BLAS/OpenMP via threadpoolctl, and torch), then restore."""

    def __enter__(self) -> _single_thread:
        from threadpoolctl import threadpool_limits

        self._limits = threadpool_limits(limits=1)
        self._torch = sys.modules.get("torch")
        if self._torch is not None:
            self._torch_threads = self._torch.get_num_threads()
            self._torch.set_num_threads(1)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._torch is not None:
            self._torch.set_num_threads(self._torch_threads)
        self._limits.restore_original_limits()


class _progress_bar:
    """A Rich progress bar over the fits, or nothing when ``enabled`` is false."""

    def __init__(self, enabled: bool, total: int) -> None:
        self.enabled, self.total = enabled, total

    def __enter__(self):
        if not self.enabled:
            return lambda _label: None
        from continuumlab.progress import progress_bar

        self._bar = progress_bar("[bold]benchmark[/] ", transient=True)
        self._bar.__enter__()
        task = self._bar.add_task("fitting", total=self.total)
        return lambda label: self._bar.update(task, advance=1, description=label)

    def __exit__(self, *exc: object) -> None:
        if self.enabled:
            self._bar.__exit__(*exc)


def _fmt(value: Any, digits: int = 4, fixed: bool = False) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "–"
    return f"{value:.{digits}f}" if fixed else f"{value:.{digits}g}"


def _latex_escape(text: str) -> str:
    for a, b in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"), ("_", r"\_")):
        text = text.replace(a, b)
    text = text.replace("–", "--").replace("²", "$^2$").replace("µ", r"$\mu$")
    return re.sub(r"e([+-])0*(\d+)", _latex_power, text)


def _latex_power(match: re.Match[str]) -> str:
    """``e+03`` -> ``$\\times 10^{3}$``, ``e-05`` -> ``$\\times 10^{-5}$``."""
    sign = "-" if match[1] == "-" else ""
    return rf"$\times 10^{{{sign}{match[2]}}}$"


def _json_clean(obj: Any) -> Any:
    """Floats that JSON can hold: NaN and inf become null, numpy scalars become Python ones."""
    if isinstance(obj, Mapping):
        return {str(k): _json_clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_clean(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _json_clean(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _jsonable_params(params: Mapping[str, Any]) -> dict[str, Any]:
    """Hyperparameters as JSON: plain values kept, anything else by its repr."""
    out = {}
    for k, v in params.items():
        v = v.item() if isinstance(v, np.generic) else v
        out[k] = v if isinstance(v, bool | int | float | str | type(None)) else repr(v)
    return out
