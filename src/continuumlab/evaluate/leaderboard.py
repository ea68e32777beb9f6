"""The results of a benchmark: the :class:`Leaderboard`, its rows and its files.

One row per model, ranked by cross-validated MSE until the closed loop has
measured the models on the robot (:meth:`Leaderboard.ranked_by_closed_loop` then
ranks them by the one definition of "best",
:data:`continuumlab.experiments.cost.BEST_RULE`); test figures (overall and per
output), CV means and spreads, the ratio to the noise floor, timings with the
machine's load when they were taken and, for the probabilistic models, coverage
and negative log-likelihood. The leaderboard carries the split it was measured
on (:class:`~continuumlab.evaluate.splits.TargetSplit`, after the leakage
guard), which every later stage uses. It writes and reads its data files (CSV,
JSON, the split, test predictions, histories, fitted models); the Markdown and
LaTeX tables are rendered by :mod:`continuumlab.report.tables`.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from continuumlab.data.units import common_unit, default_unit
from continuumlab.errors import DatasetError, ModelError
from continuumlab.evaluate.fitting import FitResult
from continuumlab.evaluate.metrics import ERROR_METRICS, calibration
from continuumlab.evaluate.splits import TargetSplit
from continuumlab.io import atomic_path, jsonable
from continuumlab.stats import NoiseFloor

#: Version of ``leaderboard.json``'s layout; :meth:`Leaderboard.load` reads this one
#: (and version 1, the files written before the split was saved, without their split).
SCHEMA_VERSION = 2

#: How a leaderboard's rows are ordered before and after the closed loop.
RANKINGS = ("cv_mse", "closed_loop_rms_unseen")

#: Protocol figures a leaderboard keeps in ``info`` (and in ``leaderboard.json``).
INFO_KEYS: tuple[str, ...] = (
    "n_rows",
    "n_usable",
    "n_left_out",
    "n_targets",
    "n_train",
    "n_test",
    "n_test_targets",
    "folds",
    "test_size",
    "seed",
    "tuned",
    "n_trials",
    "workers",
    "fit_phase_seconds",
    "tuning",
    "grouping",
    "cores",
)


@dataclass(frozen=True)
class ModelScore:
    """The main figures of one model's row (NaN where a figure does not apply).

    Attributes
    ----------
    model : str
        Short name.
    mse, mae, rmse, r2, max_error : float
        Held-out test figures, mean over the outputs (``max_error`` the largest), mm² / mm.
    cv_mse, cv_mse_std : float
        Cross-validated MSE (mm²), mean and spread over the folds.
    mse_ratio_to_noise_floor : float
        Test MSE over the noise floor (1 is as good as the data allow).
    fit_seconds, predict_us_per_sample, predict_us_single : float
        Final fit on one thread (s); batched and single-query prediction (µs).
    load_average : float
        1-minute load average of the machine when those were timed.
    coverage_95, nll : float
        Calibration of a probabilistic model (share inside its 95 % interval; nats).
    """

    model: str
    mse: float
    mae: float
    rmse: float
    r2: float
    max_error: float
    cv_mse: float
    cv_mse_std: float
    mse_ratio_to_noise_floor: float
    fit_seconds: float
    predict_us_per_sample: float
    predict_us_single: float
    load_average: float
    coverage_95: float
    nll: float


@dataclass
class Leaderboard:
    """Results of :func:`benchmark`: one row per model, and what the figures need.

    Attributes
    ----------
    rows : list of dict
        One dict per model, ranked by ``ranked_by`` (best first); the keys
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
        What the reader must know: rows left out, windows changed, tuning,
        approximations, skipped models, warnings.
    info : dict
        Protocol figures: rows, targets, rows left out, folds, test share, seed.
    units : dict of str to str
        Unit of every input and output column ('' when unknown).
    skipped : dict of str to str
        Models that could not run on these data, each with its reason.
    split : TargetSplit or None
        The split the benchmark trained and tested on (row positions among the
        usable rows, target ids after the leakage guard); None only for a
        version-1 file.
    ranked_by : {"cv_mse", "closed_loop_rms_unseen"}
        What orders ``rows``: cross-validated MSE (the benchmark's own order),
        or the one definition of "best" once the closed loop has measured the
        models (:meth:`ranked_by_closed_loop`).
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
    units: dict[str, str] = field(default_factory=dict)
    skipped: dict[str, str] = field(default_factory=dict)
    split: TargetSplit | None = None
    ranked_by: str = "cv_mse"

    def unit(self, column: str) -> str:
        """Unit of one column ('' when unknown)."""
        return self.units.get(column, default_unit(column))

    @property
    def output_unit(self) -> str:
        """The outputs' common unit ('output units' when they differ)."""
        return common_unit([self.unit(o) for o in self.outputs])

    @property
    def mse_unit(self) -> str:
        """Unit of an MSE of the outputs, e.g. 'mm²'."""
        return common_unit([self.unit(o) for o in self.outputs], power=2)

    @property
    def models(self) -> list[str]:
        """Model names in the order of ``ranked_by``, best first."""
        return [r["model"] for r in self.rows]

    @property
    def best(self) -> str:
        """The first model under ``ranked_by``.

        Before the closed loop this is the lowest cross-validated MSE (the
        benchmark cannot drive a robot); after :meth:`ranked_by_closed_loop` it is
        the model with the lowest closed-loop error on unseen targets among those
        within the operation budget: the one definition of "best".
        """
        return self.rows[0]["model"]

    def ranked_by_closed_loop(
        self, rms_deg: Mapping[str, float], within_budget: Mapping[str, bool]
    ) -> Leaderboard:
        """The same leaderboard ranked by the one definition of "best".

        Parameters
        ----------
        rms_deg : mapping of str to float
            Each model's mean closed-loop RMS tip-angle error on unseen targets
            (deg), e.g. from
            :meth:`continuumlab.experiments.loop_result.ClosedLoopResult.model_scores`.
        within_budget : mapping of str to bool
            Whether the model's command fits the operation budget.

        Returns
        -------
        Leaderboard
            A copy whose rows carry ``closed_loop_rms_deg`` and
            ``within_budget`` and are ordered: within the budget with a finite
            closed-loop error first (lowest first), then the rest by CV MSE.

        Examples
        --------
        >>> board = Leaderboard([{"model": "A", "cv_mse": 1.0}, {"model": "B", "cv_mse": 2.0}],
        ...                     None, ("alpha", "beta"), ("L1",), np.empty((0, 2)),
        ...                     np.empty((0, 1)), np.empty(0, dtype=np.intp), {})
        >>> ranked = board.ranked_by_closed_loop({"A": 0.3, "B": 0.2}, {"A": True, "B": True})
        >>> board.best, ranked.best
        ('A', 'B')
        """
        rows = []
        for r in self.rows:
            m = str(r["model"])
            rms = float(rms_deg.get(m, math.nan))
            rows.append(
                r | {"closed_loop_rms_deg": rms, "within_budget": bool(within_budget.get(m))}
            )

        def key(r: Mapping[str, Any]) -> tuple[bool, float, tuple[bool, float, str]]:
            ok = r["within_budget"] and math.isfinite(r["closed_loop_rms_deg"])
            return (not ok, r["closed_loop_rms_deg"] if ok else math.inf, rank_key(r))

        from dataclasses import replace

        return replace(self, rows=sorted(rows, key=key), ranked_by="closed_loop_rms_unseen")

    def score(self, name: str) -> ModelScore:
        """The main figures of one model (what the printed and rendered tables show)."""
        for r in self.rows:
            if r["model"] == name:
                return ModelScore(**{f: r[f] for f in ModelScore.__dataclass_fields__})
        raise ModelError(f"no model {name!r} in this leaderboard; it has {', '.join(self.models)}")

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
        return jsonable(
            {
                "noise_floor_mse": self.noise_floor_mse,
                "noise_floor_per_output": (
                    None
                    if nf is None
                    else {o: float(v) for o, v in zip(self.outputs, nf.per_output_mse, strict=True)}
                ),
                "schema_version": SCHEMA_VERSION,
                "best": self.best,
                "ranked_by": self.ranked_by,
                "inputs": list(self.inputs),
                "outputs": list(self.outputs),
                "units": {c: self.unit(c) for c in (*self.inputs, *self.outputs)},
                "skipped": dict(self.skipped),
                **self.info,
                "notes": list(self.notes),
                "params": {m: jsonable_params(p) for m, p in self.params.items()},
                "models": self.rows,
            }
        )

    def save(self, out_dir: str | os.PathLike[str], *, models: bool = True) -> list[Path]:
        """Write the leaderboard files (and the fitted models) into ``out_dir``.

        Files: ``leaderboard.csv`` (every column), ``leaderboard.json`` (see
        :meth:`to_json_dict`), ``split.csv`` (the split,
        :meth:`~continuumlab.evaluate.splits.TargetSplit.to_frame`),
        ``test_predictions.csv`` (test inputs, outputs and
        every model's prediction, for figures and the report), ``histories.json``
        and, when ``models`` and the fits are at hand, ``models/<NAME>.*`` through
        :func:`continuumlab.models.zoo.save_model`. Every file is written atomically.
        The human-readable tables (``leaderboard.md``, ``leaderboard.tex``) are the
        report's: :func:`continuumlab.report.tables.save_leaderboard` writes both.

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
        write_text("leaderboard.json", json.dumps(self.to_json_dict(), indent=2) + "\n")
        if self.split is not None:
            with atomic_path(out / "split.csv") as tmp:
                self.split.to_frame().to_csv(tmp, index=False)
            written.append(out / "split.csv")
        with atomic_path(out / "test_predictions.csv") as tmp:
            self.predictions_frame().to_csv(tmp, index=False, float_format="%.9g")
        written.append(out / "test_predictions.csv")
        write_text("histories.json", json.dumps(jsonable(self.histories), indent=2) + "\n")
        if models and self.fitted:
            # Imported here: the zoo pulls in torch, which reading a leaderboard never needs.
            from continuumlab.models.zoo import remember_saved_model, save_model

            for name, model in self.fitted.items():
                main = Path(save_model(model, out / "models" / name))
                # the stages after the benchmark in this process need not read it back
                remember_saved_model(out / "models" / name, model)
                # Torch models write tensors (.pt) beside their description (.json).
                written += [main] + [p for p in [main.with_suffix(".pt")] if p.exists()]
        return written

    @classmethod
    def load(cls, out_dir: str | os.PathLike[str]) -> Leaderboard:
        """Read a leaderboard written by :meth:`save` (without the fitted models).

        Raises
        ------
        DatasetError
            If ``leaderboard.json`` is missing, damaged, of another schema
            version, or its ``split.csv`` does not match it (one line naming the file).
        """
        out = Path(out_dir)
        path = out / "leaderboard.json"
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            raise DatasetError(f"{path}: no leaderboard.json in this folder") from None
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise DatasetError(f"{path}: not a continuumlab leaderboard ({exc})") from None
        rows, inputs, outputs, version = _checked_document(doc, path)
        split = None
        if version >= 2:
            split_path = out / "split.csv"
            try:
                split = TargetSplit.from_frame(pd.read_csv(split_path), str(split_path))
            except FileNotFoundError:
                raise DatasetError(f"{split_path}: missing (the benchmark's split)") from None
            except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
                raise DatasetError(f"{split_path}: not a split table ({exc})") from None
            n_test = doc.get("n_test")
            if isinstance(n_test, int) and n_test != len(split.test):
                raise DatasetError(
                    f"{split_path}: {len(split.test)} test rows, leaderboard.json says {n_test}"
                )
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
                m = str(r["model"])
                cols = [f"{m}_{o}" for o in outputs]
                if all(c in table for c in cols):
                    predictions[m] = table[cols].to_numpy(float)
                scols = [f"{m}_{o}_std" for o in outputs]
                if all(c in table for c in scols):
                    std[m] = table[scols].to_numpy(float)
        hist_path = out / "histories.json"
        histories = json.loads(hist_path.read_text()) if hist_path.exists() else {}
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
            info={k: doc[k] for k in INFO_KEYS if k in doc},
            units={str(k): str(v) for k, v in (doc.get("units") or {}).items()},
            skipped={str(k): str(v) for k, v in (doc.get("skipped") or {}).items()},
            split=split,
            ranked_by=str(doc.get("ranked_by", "cv_mse")),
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

    def caption(self) -> str:
        """One sentence saying what the table shows and how it was measured."""
        info = self.info
        floor = self.noise_floor_mse
        floor_txt = (
            "no repeats, no noise floor"
            if floor is None
            else f"noise floor {floor:.4g} {self.mse_unit}"
        )
        n_test, n_targets = info.get("n_test", "?"), info.get("n_test_targets", "?")
        ranked = (
            "ranked by closed-loop error on unseen targets (within the operation budget)"
            if self.ranked_by == "closed_loop_rms_unseen"
            else "ranked by CV MSE"
        )
        loads = [float(r.get("load_average", math.nan)) for r in self.rows]
        loads = [v for v in loads if math.isfinite(v)]
        machine = (
            f"; timed at load average {min(loads):.2g}–{max(loads):.2g} on "
            f"{info.get('cores', '?')} cores"
            if loads
            else ""
        )
        share, folds, seed = (
            info.get("test_size", "?"),
            info.get("folds", "?"),
            info.get("seed", "?"),
        )
        text = (
            f"{n_test} held-out test rows of {n_targets} unseen targets (test share {share}), "
            f"{folds}-fold CV by target on the rest; {floor_txt}; {ranked}; seed {seed}{machine}."
        )
        if self.skipped:
            text += f" Skipped: {', '.join(self.skipped)} (see the notes)."
        return text


def leaderboard_row(
    name: str,
    final: FitResult,
    cv: Sequence[FitResult],
    Y_test: NDArray[np.float64],
    floor: NoiseFloor | None,
    outputs: Sequence[str],
    *,
    fit_seconds: float,
    batched_us: float,
    single_us: float,
    load_average: float = math.nan,
) -> dict[str, Any]:
    """One leaderboard row: overall figures, then per-output ones beside them."""
    row: dict[str, Any] = {"model": name}
    err = final.errors
    per_overall = {"max_error": np.max}
    for metric in ERROR_METRICS:
        row[metric] = float(per_overall.get(metric, np.mean)(err[metric]))
    ratio = None
    if floor is not None:
        # a floor of 0 (identical repeats, e.g. encoder commands) has no ratio: NaN, not a warning
        per_floor = np.asarray(floor.per_output_mse, dtype=float)
        ratio = np.full(per_floor.shape, math.nan)
        np.divide(err["mse"], per_floor, out=ratio, where=per_floor > 0)
    row["mse_ratio_to_noise_floor"] = (
        row["mse"] / floor.mse if floor is not None and floor.mse > 0 else math.nan
    )
    row["fit_seconds"] = fit_seconds
    row["cv_fit_seconds"] = float(np.mean([f.fit_seconds for f in cv]))
    row["predict_us_per_sample"] = batched_us
    row["predict_us_single"] = single_us
    row["load_average"] = load_average
    for metric in ERROR_METRICS:
        per_fold = np.array([f.errors[metric] for f in cv])  # (folds, outputs)
        overall = per_fold.max(axis=1) if metric == "max_error" else per_fold.mean(axis=1)
        row[f"cv_{metric}"] = float(overall.mean())
        row[f"cv_{metric}_std"] = float(overall.std(ddof=1)) if len(cv) > 1 else math.nan
    cal = None
    if final.std is not None:
        cal = calibration(Y_test, final.pred, np.maximum(final.std, 1e-12))
    row["coverage_95"] = float(np.mean(cal.coverage)) if cal is not None else math.nan
    row["nll"] = float(np.mean(cal.nll)) if cal is not None else math.nan
    for j, out in enumerate(outputs):
        for metric in ERROR_METRICS:
            row[f"{metric}_{out}"] = float(err[metric][j])
        row[f"mse_ratio_to_noise_floor_{out}"] = (
            float(ratio[j]) if ratio is not None and np.isfinite(ratio[j]) else math.nan
        )
        for metric in ERROR_METRICS:
            per_fold = np.array([f.errors[metric][j] for f in cv])
            row[f"cv_{metric}_{out}"] = float(per_fold.mean())
            row[f"cv_{metric}_{out}_std"] = float(per_fold.std(ddof=1)) if len(cv) > 1 else math.nan
        row[f"coverage_95_{out}"] = float(cal.coverage[j]) if cal is not None else math.nan
        row[f"nll_{out}"] = float(cal.nll[j]) if cal is not None else math.nan
    return row


def rank_key(row: Mapping[str, Any]) -> tuple[bool, float, str]:
    """Order of the leaderboard: finite CV MSE first (lowest first), NaN or inf last."""
    cv = float(row["cv_mse"])
    finite = math.isfinite(cv)
    return (not finite, cv if finite else math.inf, str(row["model"]))


def jsonable_params(params: Mapping[str, Any]) -> dict[str, Any]:
    """Hyperparameters as JSON: plain values kept, anything else by its repr."""
    out = {}
    for k, v in params.items():
        v = v.item() if isinstance(v, np.generic) else v
        out[k] = v if isinstance(v, bool | int | float | str | type(None)) else repr(v)
    return out


def _checked_document(
    doc: Any, path: Path
) -> tuple[list[dict[str, Any]], tuple[str, ...], tuple[str, ...], int]:
    """The rows, inputs, outputs and schema version of ``leaderboard.json``, checked."""
    if not isinstance(doc, Mapping):
        raise DatasetError(f"{path}: not a continuumlab leaderboard (not a JSON object)")
    version = doc.get("schema_version", 1)
    if isinstance(version, bool) or not isinstance(version, int) or not 1 <= version <= 2:
        raise DatasetError(
            f"{path}: schema_version {version!r:.20} is not one this version reads "
            f"(1 or {SCHEMA_VERSION}); run the benchmark again"
        )
    names = doc.get("inputs"), doc.get("outputs")
    if not all(isinstance(n, list) and n and all(isinstance(c, str) for c in n) for n in names):
        raise DatasetError(f"{path}: inputs and outputs must be lists of column names")
    models = doc.get("models")
    if not isinstance(models, list) or not models:
        raise DatasetError(f"{path}: 'models' must be a non-empty list of rows")
    rows = []
    for k, r in enumerate(models):
        if not isinstance(r, Mapping) or not isinstance(r.get("model"), str):
            raise DatasetError(f"{path}: models[{k}] must be an object with a 'model' name")
        for key, v in r.items():
            if key != "model" and v is not None and not isinstance(v, int | float | str):
                raise DatasetError(f"{path}: models[{k}].{key} must be a number or null")
        rows.append({k2: (math.nan if v is None else v) for k2, v in r.items()})
    inputs, outputs = (tuple(str(c) for c in n or ()) for n in names)
    return rows, inputs, outputs, int(version)
