"""The files of a variant set (``collect --vary``, the ``variants`` stage), as schemas.

* :class:`VariantManifest`: ``OUT/variants.json``, a versioned
  :class:`~continuumlab.results.SavedResult` (the rules of
  :mod:`continuumlab.results`; unknown keys refused; a manifest written before
  versions is version 1), raising :class:`~continuumlab.errors.DatasetError`.
* :class:`VariantSummary`: ``OUT/summary.csv``, one row per variant. A CSV file
  has no place for a version: its schema is its required columns and their
  types (:data:`SUMMARY_COLUMNS`), checked by :meth:`VariantSummary.load`; the
  varied parameters and the benchmark's columns (``best_model``, ...) are kept
  beside them.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import numpy as np
import pandas as pd
from pydantic import BaseModel, ConfigDict, Field, JsonValue

from continuumlab.errors import DatasetError
from continuumlab.results import SavedResult, check_columns, read_csv_table

__all__ = ["SUMMARY_COLUMNS", "VariantEntry", "VariantManifest", "VariantSummary"]


class VariantEntry(BaseModel):
    """One robot of the set: its name, parameters, dataset file and design.

    Attributes
    ----------
    name, slug : str
        ``segments=2, tendon_radius_mm=30`` and ``segments-2_tendon_radius_mm-30``.
    changes : dict
        The varied parameters and their values.
    file : str
        The dataset, relative to the manifest's folder.
    design : dict
        The whole design (:meth:`RobotDesign.to_dict`).
    seconds : float or None
        Time the collection took, s (None: not measured).
    """

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)

    name: str
    slug: Annotated[str, Field(pattern=r"^[A-Za-z0-9_.=,+-]+$", max_length=200)]
    changes: dict[str, JsonValue]
    file: Annotated[str, Field(pattern=r"^[^/\\]+\.parquet$")]
    design: dict[str, JsonValue]
    seconds: float | None = None


class VariantManifest(SavedResult):
    """``variants.json``: how a variant set was collected, and its variants.

    Attributes
    ----------
    axes : dict of str to list
        The ``--vary`` parameters and their values, in order.
    doe : dict
        The targets (:meth:`TargetDesign.to_dict`), the same for every variant.
    repeats, seed : int
    noise : dict
        The collection noise (:meth:`Noise.to_dict`).
    variants : list of VariantEntry
    complete : bool
        False while the sweep runs (an interrupted sweep keeps what it finished).
    """

    VERSION = 1
    UNVERSIONED_IS = 1
    FILE = "variants.json"
    WHAT = "variant manifest"
    ERROR = DatasetError

    axes: dict[str, list[JsonValue]]
    doe: dict[str, JsonValue]
    repeats: Annotated[int, Field(ge=1)]
    noise: dict[str, JsonValue]
    seed: int
    variants: list[VariantEntry]
    complete: bool = False

    def to_frame(self) -> pd.DataFrame:
        """One row per variant: ``name``, ``slug``, ``file``, ``seconds``, then the
        varied parameters (one column each)."""
        rows = [
            {"name": v.name, "slug": v.slug, "file": v.file, "seconds": v.seconds, **v.changes}
            for v in self.variants
        ]
        return pd.DataFrame(rows, columns=["name", "slug", "file", "seconds", *self.axes])


#: Columns every ``summary.csv`` has, and their kinds ("text", "number", "count").
SUMMARY_COLUMNS = {
    "variant": "text",
    "file": "text",
    "rows": "count",
    "targets": "count",
    "reachable_share": "number",
    "reach_deg": "number",
    "baseline_rmse_mm": "number",
    "noise_floor_mse_mm2": "number",
    "settles_per_target": "number",
    "seconds": "number",
}
#: Columns the ``variants`` stage adds (the best model of each variant's benchmark).
BEST_COLUMNS = {"best_model": "text", "best_mse_mm2": "number", "best_over_floor": "number"}


class VariantSummary:
    """``summary.csv`` of a variant set: one row per variant (see :data:`SUMMARY_COLUMNS`).

    Parameters
    ----------
    frame : DataFrame
        The table; its columns are checked (:meth:`check`).

    Examples
    --------
    >>> t = pd.DataFrame({"variant": ["segments=2"], "file": ["segments-2.parquet"],
    ...                   "segments": [2], "rows": [10], "targets": [5],
    ...                   "reachable_share": [1.0], "reach_deg": [80.0],
    ...                   "baseline_rmse_mm": [0.5], "noise_floor_mse_mm2": [0.01],
    ...                   "settles_per_target": [3.0], "seconds": [1.5]})
    >>> VariantSummary(t).parameters
    ['segments']
    """

    FILE = "summary.csv"

    def __init__(self, frame: pd.DataFrame, where: str = "variant summary") -> None:
        self.frame = self.check(frame, where)

    @property
    def parameters(self) -> list[str]:
        """The varied design parameters (the columns besides the summary's own)."""
        known = {*SUMMARY_COLUMNS, *BEST_COLUMNS}
        return [c for c in self.frame.columns if c not in known]

    @property
    def has_best(self) -> bool:
        """Whether the variants were benchmarked (the ``variants`` stage's columns)."""
        return set(BEST_COLUMNS) <= set(self.frame.columns)

    def closest_to_floor(self) -> str | None:
        """The variant whose best model comes closest to its noise floor (None: unknown)."""
        if not self.has_best:
            return None
        ratio = pd.to_numeric(self.frame["best_over_floor"], errors="coerce")
        if not ratio.notna().any():
            return None
        return str(self.frame["variant"].iloc[int(np.nanargmin(ratio.to_numpy(dtype=float)))])

    def to_frame(self) -> pd.DataFrame:
        """The table (tidy: one row per variant, one value per cell)."""
        return self.frame.copy()

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write ``summary.csv`` atomically (numbers to 6 significant digits)."""
        from continuumlab.io import atomic_path

        target = Path(path)
        target = target / self.FILE if target.is_dir() else target
        with atomic_path(target) as tmp:
            self.frame.to_csv(tmp, index=False, float_format="%.6g")
        return target

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> VariantSummary:
        """Read ``summary.csv`` (or its folder).

        Raises
        ------
        DatasetError
            Missing or unreadable, not a CSV table, a required column missing,
            or a column of the wrong kind (the message names it).
        """
        p = Path(path)
        p = p / cls.FILE if p.is_dir() else p
        return cls(read_csv_table(p, DatasetError), where=str(p))

    @staticmethod
    def check(frame: pd.DataFrame, where: str) -> pd.DataFrame:
        """The table, with every known column of its kind; else a DatasetError line."""
        return check_columns(
            frame,
            SUMMARY_COLUMNS,
            where,
            optional=BEST_COLUMNS,
            error=DatasetError,
            what="variant summary",
        )
