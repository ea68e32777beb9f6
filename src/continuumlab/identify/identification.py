"""Identify transfer functions from every model, and a compact controller of each.

:func:`identify` does the paper's "transfer function identification" honestly:

* ``direct``: a polynomial fitted to the training measurements.
* one polynomial per model, *distilled* from that model's own predictions on a
  dense grid over the reachable domain (so different models give different
  equations), with its fidelity (R² against the model on the grid);
* ``compact:<model>``: each model distilled into the lowest-degree polynomial
  whose squared difference from the model is a small share of the noise floor,
  so it is as accurate as the model and cheap enough for a microcontroller.
  Which one is *the* compact controller is decided in closed loop, by the one
  definition of "best" (:data:`continuumlab.experiments.cost.BEST_RULE`): the
  compact of the best raw model. Identification runs before the closed loop,
  so it distils every candidate.

Every function is scored on the benchmark's held-out targets, through the
benchmark's own split (``Leaderboard.split``: the rows after the leakage guard's
merging), as test MSE and as a multiple of the noise floor of those rows.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from continuumlab.controllers.codegen import ExportLimits
from continuumlab.controllers.model import ModelController
from continuumlab.controllers.polynomial import PolynomialTransferFunction, TransferFunctionError
from continuumlab.errors import DatasetError
from continuumlab.evaluate.splits import TargetSplit
from continuumlab.identify.export import (
    equations_latex,
    equations_markdown,
    load_transfer_functions,
    transfer_functions_document,
    write_c_headers,
)
from continuumlab.identify.polynomial import distill, fit_polynomial, reachable_grid, select_degree
from continuumlab.io import atomic_path
from continuumlab.settings import DEFAULTS

if TYPE_CHECKING:
    import pandas as pd

    from continuumlab.data.dataset import Dataset

__all__ = ["FunctionReport", "Identification", "identify"]


@dataclass(frozen=True)
class FunctionReport:
    """How one identified function does.

    Attributes
    ----------
    kind : {"direct", "distilled", "compact"}
    source : str
        ``"measurements"`` or the model's name.
    fidelity_r2 : float or None
        R² of the polynomial against its model on the grid (None for ``direct``).
    fidelity_mse : float or None
        Mean squared polynomial - model difference on the grid (mm²).
    test_mse : float
        MSE against the held-out measurements (mm², averaged over outputs).
    test_mse_per_output : dict of str to float
    mse_ratio_to_noise_floor : float or None
        ``test_mse`` / noise floor of the held-out rows.
    model_test_mse : float or None
        The source model's own test MSE, used as a static controller (mm²).
    """

    kind: str
    source: str
    fidelity_r2: float | None
    fidelity_mse: float | None
    test_mse: float
    test_mse_per_output: dict[str, float]
    mse_ratio_to_noise_floor: float | None
    model_test_mse: float | None = None

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class Identification:
    """Result of :func:`identify`.

    Attributes
    ----------
    functions : dict of str to PolynomialTransferFunction
        By the names users see (the closed loop's, the report's, the files'):
        ``"poly2:direct"``, one ``"poly2:<model>"`` per model and one
        ``"compact:<model>"`` per model (``poly2`` for degree 2).
    reports : dict of str to FunctionReport
        Same keys.
    noise_floor_mse : float or None
        Noise floor of the held-out rows (mm²).
    best : str
        Name of the paper-form (``degree``) function with the lowest test MSE
        (the identification's own ranking; the controller to use is chosen in
        closed loop).
    compacts : dict of str to str
        Source model -> name of its compact controller (``"GPR": "compact:GPR"``).
    info : dict
        Degree, split, grid, degree selection, the reachable hull (deg).
    """

    functions: dict[str, PolynomialTransferFunction]
    reports: dict[str, FunctionReport]
    noise_floor_mse: float | None
    best: str
    compacts: dict[str, str] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def terms(self) -> tuple[str, ...]:
        """Terms of the paper-form functions (``direct``'s)."""
        return self.functions["direct"].terms

    @property
    def fidelity_r2(self) -> dict[str, float | None]:
        """R² of each function against its model (None for ``direct``), by key."""
        return {k: r.fidelity_r2 for k, r in self.reports.items()}

    @property
    def test_mse(self) -> dict[str, float]:
        """Held-out MSE of each function (mm²), by key."""
        return {k: r.test_mse for k, r in self.reports.items()}

    @property
    def mse_ratio_to_noise_floor(self) -> dict[str, float | None]:
        """Held-out MSE of each function as a multiple of the noise floor, by key."""
        return {k: r.mse_ratio_to_noise_floor for k, r in self.reports.items()}

    @property
    def controllers(self) -> dict[str, PolynomialTransferFunction]:
        """The functions as controllers, by name: :attr:`functions` (a copy).

        Kept beside ``functions`` for the closed loop's vocabulary
        (``closed_loop(robot, ident.controllers, targets)``); the keys are the same.
        """
        return dict(self.functions)

    def __post_init__(self) -> None:
        for key, tf in self.functions.items():
            if key != tf.name:
                raise TransferFunctionError(
                    f"function {tf.name!r} is filed under {key!r}: key every function by its name"
                )

    def to_frame(self) -> pd.DataFrame:
        """One row per function (index: its name): degree, terms and its report's figures."""
        import pandas as pd

        rows = []
        for key, tf in self.functions.items():
            rep = self.reports[key].to_dict()
            per = rep.pop("test_mse_per_output")
            rows.append(
                {"name": key, "degree": tf.degree, "n_terms": len(tf.terms)}
                | rep
                | {f"test_mse_{o}": v for o, v in per.items()}
            )
        return pd.DataFrame(rows).set_index("name")

    def to_json_dict(self) -> dict[str, Any]:
        """The content of ``transfer_functions.json``."""
        reports = {k: r.to_dict() for k, r in self.reports.items()}
        extra = {
            "noise_floor_mse": self.noise_floor_mse,
            "best": self.best,
            "compacts": dict(self.compacts),
            **self.info,
        }
        return transfer_functions_document(self.functions, reports, extra)

    def save(self, out_dir: str | os.PathLike[str]) -> list[Path]:
        """Write ``transfer_functions.json``, ``equations.md``, ``equations.tex`` and
        ``c/<name>.h`` (one header per function) into ``out_dir``, each atomically.

        Returns
        -------
        list of Path
        """
        out = Path(out_dir)
        written = []
        reports = {k: r.to_dict() for k, r in self.reports.items()}
        texts = {
            "transfer_functions.json": json.dumps(self.to_json_dict(), indent=2) + "\n",
            "equations.md": equations_markdown(self.functions, reports, self.noise_floor_mse),
            "equations.tex": equations_latex(self.functions),
        }
        for name, text in texts.items():
            with atomic_path(out / name) as tmp:
                tmp.write_text(text, encoding="utf-8")
            written.append(out / name)
        hull = self.info.get("reachable_hull_deg")
        # the headers clamp onto the valid region, as the safety envelope does
        limits = ExportLimits(region=tuple(map(tuple, hull))) if hull else None
        written += write_c_headers(self.functions, out / "c", limits)
        return written

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Identification:
        """Read a folder (or its ``transfer_functions.json``) written by :meth:`save`.

        Raises
        ------
        TransferFunctionError
            Missing or malformed file.
        """
        functions, doc = load_transfer_functions(path)
        where = str(path)
        reports = {key: _report_from(entry, key, where) for key, entry in doc["functions"].items()}
        known = {"terms", "inputs", "outputs", "functions", "noise_floor_mse", "best", "compacts"}
        best, compacts = doc.get("best"), doc.get("compacts")
        best = best if isinstance(best, str) and best in functions else next(iter(functions))
        if not isinstance(compacts, Mapping):
            compacts = {}
        compacts = {str(m): k for m, k in compacts.items() if isinstance(k, str) and k in functions}
        return cls(
            functions=functions,
            reports=reports,
            noise_floor_mse=_number_or_none(doc.get("noise_floor_mse"), "noise_floor_mse", where),
            best=best,
            compacts=compacts,
            info={k: v for k, v in doc.items() if k not in known},
        )


def _number_or_none(value: Any, field: str, where: str) -> float | None:
    """A figure of the file: null or a number (a JSON integer too large for a double is not)."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise TransferFunctionError(f"{where}: {field} must be a number or null, got {value!r:.40}")
    try:
        return float(value)
    except OverflowError:
        raise TransferFunctionError(f"{where}: {field} is too large for a number") from None


def _report_from(entry: Mapping[str, Any], key: str, where: str) -> FunctionReport:
    """The figures of one function in ``transfer_functions.json``, checked."""
    label = f"function {key!r}"
    kind, source = entry.get("kind"), entry.get("source")
    for name, value in (("kind", kind), ("source", source)):
        if value is not None and not isinstance(value, str):
            raise TransferFunctionError(f"{where}: {label}: {name} must be a string")
    direct = key == "direct" or key.endswith(":direct")
    per_output = entry.get("test_mse_per_output") or {}
    if not isinstance(per_output, Mapping):
        raise TransferFunctionError(
            f"{where}: {label}: test_mse_per_output must map outputs to numbers"
        )
    test_mse = _number_or_none(entry.get("test_mse"), f"{label}: test_mse", where)
    return FunctionReport(
        kind=kind or ("direct" if direct else "distilled"),
        source=source or ("measurements" if direct else key.partition(":")[2] or key),
        fidelity_r2=_number_or_none(entry.get("fidelity_r2"), f"{label}: fidelity_r2", where),
        fidelity_mse=_number_or_none(entry.get("fidelity_mse"), f"{label}: fidelity_mse", where),
        test_mse=math.nan if test_mse is None else test_mse,
        test_mse_per_output={
            str(o): math.nan if v is None else float(v)
            for o, v in (
                (o, _number_or_none(v, f"{label}: test_mse_per_output.{o}", where))
                for o, v in per_output.items()
            )
        },
        mse_ratio_to_noise_floor=_number_or_none(
            entry.get("mse_ratio_to_noise_floor"), f"{label}: mse_ratio_to_noise_floor", where
        ),
        model_test_mse=_number_or_none(
            entry.get("model_test_mse"), f"{label}: model_test_mse", where
        ),
    )


def _test_scores(
    tf: Any, X: NDArray[np.float64], Y: NDArray[np.float64], outputs: Sequence[str], floor: Any
) -> tuple[float, dict[str, float], float | None]:
    err = np.mean((np.asarray(tf(X)) - Y) ** 2, axis=0)
    mse = float(np.mean(err))
    ratio = None if not floor else mse / floor
    return mse, {o: float(e) for o, e in zip(outputs, err, strict=True)}, ratio


def identify(
    data: Dataset,
    models: Mapping[str, Any],
    *,
    split: TargetSplit,
    degree: int | str = DEFAULTS.identify.degree,
    sparse: bool = DEFAULTS.identify.sparse,
    seed: int = 0,
    grid_step_deg: float = DEFAULTS.identify.grid_step_deg,
    compact: bool = True,
    compact_max_degree: int = 10,
    compact_fidelity_share: float = 0.1,
    cv_degrees: Sequence[int] = tuple(range(1, 9)),
) -> Identification:
    """Identify polynomial transfer functions from measurements and from every model.

    Parameters
    ----------
    data : Dataset
        The measurements (its usable rows are used, as in the benchmark).
    models : mapping of str to estimator
        Fitted models by leaderboard name (e.g. from the benchmark's ``models/``
        folder, fitted on the training part only).
    split : TargetSplit
        The benchmark's split (``Leaderboard.split``): positions among the
        usable rows of the training and held-out parts, and the target id of
        every row after the leakage guard. The direct fit and the degree search
        use its training rows, every score its held-out rows, the noise floor
        its target ids.
    degree : int or "cv"
        Degree of the paper-form functions (2: terms 1, α, β, α², αβ, β²); "cv"
        picks it by cross-validation by target on the training measurements.
    sparse : bool
        Select terms (orthogonal matching pursuit with CV) instead of keeping all.
    seed : int
        Seed of the sparse term selection and of the degree search's folds.
    grid_step_deg : float
        Step of the distillation grid over the reachable domain (deg).
    compact : bool
        Make a compact controller of every model (``compact:<model>``).
    compact_max_degree : int
        Highest degree tried for it.
    compact_fidelity_share : float
        The compact degree is the lowest whose mean squared difference from the
        model is at most this share of the noise floor (of the model's own test
        MSE without a floor), so it adds almost nothing to the model's error.
    cv_degrees : sequence of int
        Degrees tried with ``degree="cv"``.

    Returns
    -------
    Identification

    Raises
    ------
    TransferFunctionError
        Bad ``degree``.
    DatasetError
        A split that was not drawn on these data's usable rows.
    """
    from continuumlab.evaluate.metrics import noise_floor

    clean = data.usable()
    X = np.asarray(clean.X, dtype=float)
    Y = np.asarray(clean.Y, dtype=float)
    inputs, outputs = tuple(clean.inputs), tuple(clean.outputs)
    groups = _split_groups(split, clean)
    tr, te = split.train, split.test
    nf = noise_floor(X[te], Y[te], groups[te]) or noise_floor(X, Y, groups)
    floor = None if nf is None else nf.mse
    info: dict[str, Any] = {
        "split": {
            "source": "the benchmark's split (after its leakage guard)",
            "n_train": len(tr),
            "n_test": len(te),
            "n_test_targets": len(np.unique(groups[te])),
        },
        "sparse": bool(sparse),
        # The commanded neighbourhood the models were fitted on: the closed loop keeps
        # its validation targets away from these (one point per training target, deg).
        "training_targets_deg": _target_means(X[tr], groups[tr]).round(6).tolist(),
        "grouping_tolerance_deg": _tolerance_deg(X),
    }
    if degree == "cv":
        folds = max(2, split.n_folds)
        sel = select_degree(X[tr], Y[tr], groups[tr], degrees=cv_degrees, folds=folds, seed=seed)
        deg = sel.degree
        info["degree_selection"] = {"degree": deg, "cv_mse": sel.cv_mse}
    elif isinstance(degree, int | np.integer) and not isinstance(degree, bool) and degree >= 1:
        deg = int(degree)
    else:
        raise TransferFunctionError(f"degree must be a whole number >= 1 or 'cv', got {degree!r}")
    info["degree"] = deg
    grid = reachable_grid(X, step_deg=grid_step_deg)
    info["grid"] = {"step_deg": grid_step_deg, "points": len(grid)}
    if X.shape[1] == 2:
        from scipy.spatial import ConvexHull

        info["reachable_hull_deg"] = X[ConvexHull(X).vertices].round(6).tolist()
    tag = f"poly{deg}"
    functions: dict[str, PolynomialTransferFunction] = {}
    reports: dict[str, FunctionReport] = {}
    common: dict[str, Any] = {
        "degree": deg,
        "sparse": sparse,
        "inputs": inputs,
        "outputs": outputs,
        "seed": seed,
    }

    direct = fit_polynomial(X[tr], Y[tr], **common, name=f"{tag}:direct")
    functions[direct.name] = direct
    mse, per, ratio = _test_scores(direct, X[te], Y[te], outputs, floor)
    reports[direct.name] = FunctionReport("direct", "measurements", None, None, mse, per, ratio)

    predictions: dict[str, NDArray[np.float64]] = {}
    model_mse: dict[str, float] = {}
    for name, model in models.items():
        ctrl = ModelController(model, name=name, n_inputs=len(inputs))
        predictions[name] = ctrl(grid)
        model_mse[name] = _test_scores(ctrl, X[te], Y[te], outputs, floor)[0]
        d = distill(None, grid, predictions=predictions[name], **common, name=f"{tag}:{name}")
        functions[d.function.name] = d.function
        mse, per, ratio = _test_scores(d.function, X[te], Y[te], outputs, floor)
        reports[d.function.name] = FunctionReport(
            "distilled", name, d.fidelity_r2, d.fidelity_mse, mse, per, ratio, model_mse[name]
        )
    best_key = min(functions, key=lambda k: reports[k].test_mse)
    compacts: dict[str, str] = {}
    for source in models if compact else ():
        budget = compact_fidelity_share * (floor if floor else model_mse[source])
        chosen = None
        for d_c in range(max(deg, 2), compact_max_degree + 1):
            chosen = distill(
                None,
                grid,
                predictions=predictions[source],
                degree=d_c,
                inputs=inputs,
                outputs=outputs,
                name=f"compact:{source}",
            )
            if chosen.fidelity_mse <= budget:
                break
        assert chosen is not None
        key = f"compact:{source}"
        compacts[source] = key
        functions[key] = chosen.function
        mse, per, ratio = _test_scores(chosen.function, X[te], Y[te], outputs, floor)
        reports[key] = FunctionReport(
            "compact",
            source,
            chosen.fidelity_r2,
            chosen.fidelity_mse,
            mse,
            per,
            ratio,
            model_mse[source],
        )
    if compacts:
        info["compact_rule"] = (
            f"lowest degree <= {compact_max_degree} whose mean squared difference from "
            f"its model on the grid is <= {compact_fidelity_share:g} x "
            + ("the noise floor" if floor else "the model's test MSE")
        )
    return Identification(
        functions=functions,
        reports=reports,
        noise_floor_mse=floor,
        best=best_key,
        compacts=compacts,
        info=info,
    )


def _split_groups(split: TargetSplit, clean: Any) -> NDArray[Any]:
    """The target id of every usable row under ``split``, after checking it fits the data."""
    n = len(clean)
    if split.n_rows != n or (len(split.test) and int(split.test.max()) >= n):
        raise DatasetError(
            f"the benchmark's split covers {split.n_rows} rows but these data have {n} usable "
            "rows: identify the models on the data the benchmark ran on"
        )
    return np.asarray(split.groups) if split.groups is not None else np.asarray(clean.groups)


def _tolerance_deg(X: NDArray[np.float64]) -> float | None:
    """The repeat tolerance of the inputs (:mod:`continuumlab.data.grouping`) in their units."""
    from continuumlab.data.grouping import estimate_tolerance, standardise

    tol = estimate_tolerance(standardise(X)) if len(X) > 1 else None
    return None if tol is None else float(tol * np.max(X.std(axis=0)))


def _target_means(X: NDArray[np.float64], groups: NDArray[Any]) -> NDArray[np.float64]:
    """The mean inputs of each target (one row per distinct group), in first-seen order."""
    _, first, inverse = np.unique(groups, return_index=True, return_inverse=True)
    sums = np.zeros((len(first), X.shape[1]))
    np.add.at(sums, inverse.ravel(), X)
    counts = np.bincount(inverse.ravel(), minlength=len(first))[:, None]
    return np.asarray(sums / counts, dtype=float)[np.argsort(first)]
