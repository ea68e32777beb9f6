"""A dataset's summary as a saved result: ``DIR/data/summary.json``.

What the data stage says about its dataset (rows, targets, reach, ranges, the
noise floor from repeats) and what the report's data section shows, written
and read through one schema (:class:`DatasetSummary`, see
:mod:`continuumlab.results` for the rules every saved result follows).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Any

import pandas as pd
from pydantic import BaseModel, ConfigDict, Field

from continuumlab.results import SavedResult
from continuumlab.stats import noise_floor

if TYPE_CHECKING:
    from continuumlab.data.dataset import Dataset

__all__ = ["DatasetSummary", "NoiseFloorSummary"]

#: ``[min, max]`` of one column.
Range = Annotated[list[float], Field(min_length=2, max_length=2)]


class NoiseFloorSummary(BaseModel):
    """The noise floor from repeated targets (:func:`continuumlab.stats.noise_floor`).

    Attributes
    ----------
    per_output_mse : dict of str to float
        Each output's repeat variance, its unit squared (mm² for tendon lengths).
    mean_mse : float
        Their mean: the lowest test MSE a model can reach on this data.
    targets_with_repeats : int
        Targets measured more than once.
    """

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)

    per_output_mse: dict[str, float]
    mean_mse: float
    targets_with_repeats: Annotated[int, Field(ge=0)]


class DatasetSummary(SavedResult):
    """Rows, targets, reachable share, ranges and the noise floor of one dataset.

    Version 1 is the layout ``data/summary.json`` had before versions were
    written, so a file without ``schema_version`` is read as version 1. Unknown
    keys are refused.

    Attributes
    ----------
    rows, targets, reachable_targets : int
    reachable_share : float
        Fraction of targets reached, 0 … 1.
    unreachable_targets : list of [alpha, beta]
        Targets out of reach, in the input unit (degrees).
    converged_share : float
        Fraction of rows whose solve converged, 0 … 1.
    ranges : dict of str to [min, max] or None
        Every input and output over the usable rows (None: no usable row).
    has_order : bool
        The collection order is known (drift and hysteresis can be looked for).
    noise_floor : NoiseFloorSummary or None
        None without repeats.
    integrity : str or None
        The Parquet file's content-hash check when loaded from one.

    Examples
    --------
    >>> from continuumlab.data.dataset import Dataset
    >>> ds = Dataset.from_arrays([[0, 0], [0, 0], [10, 0]],
    ...                          [[0, 0, 0], [0.2, 0, 0], [1, 1, 1]], target_id=[0, 0, 1])
    >>> s = DatasetSummary.of(ds)
    >>> s.rows, s.targets, s.noise_floor.targets_with_repeats
    (3, 2, 1)
    >>> s.to_frame().loc["L1", ["min", "max"]].tolist()
    [0.0, 1.0]
    """

    VERSION = 1
    FILE = "summary.json"
    WHAT = "dataset summary"
    UNVERSIONED_IS = 1

    rows: Annotated[int, Field(ge=0)]
    targets: Annotated[int, Field(ge=0)]
    reachable_targets: Annotated[int, Field(ge=0)]
    reachable_share: Annotated[float, Field(ge=0, le=1)]
    unreachable_targets: list[list[float]]
    converged_share: Annotated[float, Field(ge=0, le=1)]
    ranges: dict[str, Range | None]
    has_order: bool
    noise_floor: NoiseFloorSummary | None
    integrity: str | None = None

    @classmethod
    def of(cls, ds: Dataset) -> DatasetSummary:
        """Summarise a dataset (what :meth:`Dataset.summary` returns as a dict)."""
        f = ds.frame
        by_target = f.groupby("target_id", sort=True)
        reach = by_target["reachable"].all()
        n_targets = len(reach)
        unreachable = reach.index[~reach.to_numpy()]
        tcols = (
            ["target_alpha", "target_beta"]
            if {"target_alpha", "target_beta"} <= set(f.columns)
            else list(ds.inputs)
        )
        first = by_target[tcols].first()
        good = ds.usable()
        ranges: dict[str, list[float] | None] = {
            c: [float(good.frame[c].min()), float(good.frame[c].max())] if len(good) else None
            for c in (*ds.inputs, *ds.outputs)
        }
        floor = None
        if len(good):
            nf = noise_floor(good.X, good.Y, good.groups)
            if nf is not None:
                floor = NoiseFloorSummary(
                    per_output_mse={
                        o: float(v) for o, v in zip(ds.outputs, nf.per_output_mse, strict=True)
                    },
                    mean_mse=float(nf.mse),
                    targets_with_repeats=int(nf.n_targets),
                )
        integrity = ds.meta.get("integrity")
        return cls(
            rows=len(f),
            targets=n_targets,
            reachable_targets=int(reach.sum()),
            reachable_share=float(reach.mean()) if n_targets else 0.0,
            unreachable_targets=first.loc[unreachable].to_numpy(dtype=float).round(6).tolist(),
            converged_share=float(f["converged"].mean()) if len(f) else 0.0,
            ranges=ranges,
            has_order=bool(ds.has_order),
            noise_floor=floor,
            integrity=integrity if isinstance(integrity, str) else None,
        )

    def to_dict(self) -> dict[str, Any]:
        """The summary as plain Python values (the file's content, without its version)."""
        return self.model_dump(mode="python")

    def to_frame(self) -> pd.DataFrame:
        """One row per column (inputs, then outputs): ``min``, ``max`` and, for outputs,
        the repeat variance ``noise_floor_mse`` (NaN where there is none)."""
        per = self.noise_floor.per_output_mse if self.noise_floor else {}
        rows = [
            {
                "column": col,
                "min": float("nan") if rng is None else rng[0],
                "max": float("nan") if rng is None else rng[1],
                "noise_floor_mse": per.get(col, float("nan")),
            }
            for col, rng in self.ranges.items()
        ]
        frame = pd.DataFrame(rows, columns=["column", "min", "max", "noise_floor_mse"])
        return frame.set_index("column")
