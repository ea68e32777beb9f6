"""The Dataset: one table of (yaw, pitch) -> tendon-length measurements.

A :class:`Dataset` wraps a pandas DataFrame with one row per measurement:

========== ===== ==============================================================
column     unit  meaning
========== ===== ==============================================================
alpha      deg   measured yaw of the tip (model input)
beta       deg   measured pitch of the tip (model input)
L1..L3     mm    tendon length changes that produced it (model outputs)
target_id        rows measured for the same target share it (repeats)
repeat           number of the measurement of that target, 0, 1, ...
trajectory       which collection path the row was measured on (-1: unknown)
step             position along that path (-1: unknown)
converged        the simulator (or the user) says the pose settled
reachable        the target was reached within tolerance
========== ===== ==============================================================

Simulated datasets also carry ``target_alpha`` and ``target_beta`` (deg), the
commanded target of each row. They also record the settled pose beyond (α, β):
``twist_deg`` (twist about the tip axis, deg), ``tip_axis_x/y/z`` (the tip's z
axis in the base frame, unit vector) and ``tip_x_mm``, ``tip_y_mm``, ``tip_z_mm``
(tip position in the base frame, mm), as the simulator reports them: truth,
without measurement noise, and never model inputs
(:data:`~continuumlab.data.columns.POSE_COLUMNS`). Metadata (the robot design, the design of
experiment, the noise model, the seed, the package version, the source) travel
with the table, inside the Parquet file.

User files (CSV) are validated strictly (:mod:`~continuumlab.data.csvfile`):
every problem raises one :class:`~continuumlab.errors.DatasetError` that names
the file, the line as the user sees it in an editor (the header is line 1) and
the column. Nothing is dropped or coerced silently; ``drop_invalid=True`` drops
bad rows and records how many in ``meta["dropped_invalid"]``.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from continuumlab.data.columns import (
    BOOL_COLUMNS,
    EXTRA_FLOAT_COLUMNS,
    INPUTS,
    INT_COLUMNS,
    OUTPUTS,
    check_model_columns,
    column_map,
    column_names,
    few,
)
from continuumlab.data.csvfile import read_columns
from continuumlab.data.grouping import (
    Grouping,
    find_repeats,
    group_ids,
    order_columns,
)
from continuumlab.data.integrity import read_parquet, write_parquet
from continuumlab.data.numbers import float_column, shorten, whole_column
from continuumlab.data.units import parse_units, units_of
from continuumlab.errors import DatasetError
from continuumlab.io import atomic_path
from continuumlab.validation import parse_flag

log = logging.getLogger(__name__)

#: Fewest rows (and distinct targets) a file must have to train on part and test on the rest.
MIN_ROWS = 10
MIN_TARGETS = 2


class Dataset:
    """Measurements of tip angles and the tendon lengths that produced them.

    Parameters
    ----------
    frame : DataFrame
        One row per measurement. Must hold the ``inputs`` and ``outputs``
        columns (finite numbers). Missing bookkeeping columns are filled:
        ``target_id`` groups the rows of one commanded target (``target_alpha``,
        ``target_beta``) when the frame has those columns, else rows with
        identical inputs; ``repeat`` numbers the rows of a target,
        ``trajectory``/``step`` become -1 (order unknown), ``converged``/
        ``reachable`` become True. Given flags must be booleans, 0/1 or
        true/false/yes/no strings (any case). The rule used is recorded in
        ``meta["grouping"]`` ("target_id column", "commanded target columns"
        or "identical inputs"); when every row is its own target,
        ``meta["no_repeats"]`` is True: a split by target is then a split by
        row, and the data give no noise floor.
    meta : dict, optional
        Metadata that travels with the data (JSON-serialisable).
    inputs, outputs : sequence of str
        Column names of the model inputs (deg) and outputs (mm).

    Examples
    --------
    >>> import numpy as np
    >>> X = np.array([[0.0, 0.0], [0.0, 0.0], [10.0, 0.0]])
    >>> Y = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, -0.1], [6.7, -3.3, -3.3]])
    >>> ds = Dataset.from_arrays(X, Y)
    >>> len(ds), ds.groups.tolist(), ds.frame["repeat"].tolist()
    (3, [0, 0, 1], [0, 1, 0])
    """

    def __init__(
        self,
        frame: pd.DataFrame,
        meta: dict[str, Any] | None = None,
        inputs: Sequence[str] = INPUTS,
        outputs: Sequence[str] = OUTPUTS,
    ) -> None:
        self.inputs = column_names(inputs, "inputs")
        self.outputs = column_names(outputs, "outputs")
        if meta is not None and not isinstance(meta, Mapping):
            raise DatasetError(f"meta must be a dict, got {type(meta).__name__}")
        self.meta: dict[str, Any] = dict(meta or {})
        self.frame, grouping = _normalise_frame(frame, self.inputs, self.outputs)
        if grouping is not None:
            for key in ("grouping_tolerance", "grouping_scaled_tolerance"):
                self.meta.pop(key, None)
            self.meta.update(grouping.to_meta())
        else:
            # Ids derived earlier (a user file saved to Parquet, a subset) keep their rule.
            self.meta.setdefault("grouping", "target_id column")
        n_groups = self.frame["target_id"].nunique()
        if len(self.frame) and n_groups == len(self.frame):
            self.meta["no_repeats"] = True
        else:
            self.meta.pop("no_repeats", None)

    # ------------------------------------------------------------------ views
    @property
    def X(self) -> NDArray[np.float64]:
        """Inputs, ndarray of shape (n, n_inputs): yaw and pitch in degrees."""
        return self.frame[list(self.inputs)].to_numpy(dtype=float)

    @property
    def Y(self) -> NDArray[np.float64]:
        """Outputs, ndarray of shape (n, n_outputs): tendon length changes in mm."""
        return self.frame[list(self.outputs)].to_numpy(dtype=float)

    @property
    def groups(self) -> NDArray[np.int64]:
        """Target id of every row, ndarray of shape (n,): split by it, never across it."""
        return self.frame["target_id"].to_numpy(dtype=np.int64)

    @property
    def units(self) -> dict[str, str]:
        """Unit of every input and output column ('' when unknown).

        ``meta["units"]`` (what the user said: ``--input-units``/``--output-units``
        or :meth:`with_units`) first, else what the column name implies
        (:func:`continuumlab.data.units.default_unit`).
        """
        return units_of((*self.inputs, *self.outputs), self.meta.get("units"))

    def with_units(
        self,
        input_units: str | Sequence[str] | None = None,
        output_units: str | Sequence[str] | None = None,
    ) -> Dataset:
        """The same data with units named: one for all columns or one per column.

        Raises
        ------
        DatasetError
            Another number of units than columns.
        """
        meta = dict(self.meta)
        units = dict(meta.get("units") or {})
        units.update(parse_units(input_units, self.inputs, "--input-units"))
        units.update(parse_units(output_units, self.outputs, "--output-units"))
        meta["units"] = units
        return Dataset(self.frame, meta, self.inputs, self.outputs)

    def with_groups(self, column: str) -> Dataset:
        """The same rows grouped into targets by ``column`` (numbers or labels)."""
        if not isinstance(column, str) or not column:
            raise DatasetError(f"groups must be a column name, got {shorten(column)}")
        f = self.frame.copy()
        f["target_id"] = group_ids(f, column, str(self.meta.get("source", "data")))
        f["repeat"] = f.groupby("target_id", sort=False).cumcount()
        meta = {k: v for k, v in self.meta.items() if not k.startswith("grouping")}
        meta["grouping"] = "target_id column" if column == "target_id" else f"column {column!r}"
        return Dataset(f, meta, self.inputs, self.outputs)

    def with_order(self, columns: Sequence[str]) -> Dataset:
        """The same rows with ``trajectory``/``step`` from the recording-order columns.

        The last column is the position along a recording (step number or
        timestamp), any before it name the recording
        (:func:`continuumlab.data.grouping.order_columns`).
        """
        columns = list(column_names([columns] if isinstance(columns, str) else columns, "order"))
        f = self.frame.copy()
        traj, step = order_columns(f, columns, str(self.meta.get("source", "data")))
        f["trajectory"], f["step"] = traj, step
        meta = dict(self.meta)
        meta["order"] = list(columns)
        return Dataset(f, meta, self.inputs, self.outputs)

    @property
    def has_order(self) -> bool:
        """True when every row knows its trajectory and step along the collection path."""
        f = self.frame
        return len(f) > 0 and bool((f["trajectory"] >= 0).all() and (f["step"] >= 0).all())

    @property
    def n_dropped(self) -> int:
        """Rows dropped by :meth:`usable` or ``drop_invalid`` on the way to this dataset."""
        return int(self.meta.get("dropped_unusable", 0)) + int(self.meta.get("dropped_invalid", 0))

    def __len__(self) -> int:
        return len(self.frame)

    def __repr__(self) -> str:
        n_t = self.frame["target_id"].nunique()
        return (
            f"Dataset({len(self)} rows, {n_t} targets, inputs={list(self.inputs)}, "
            f"outputs={list(self.outputs)})"
        )

    def in_order(self) -> Dataset:
        """The rows sorted along the collection paths (trajectory, then step)."""
        if not self.has_order:
            return self
        f = self.frame.sort_values(["trajectory", "step"], kind="stable").reset_index(drop=True)
        return Dataset(f, self.meta, self.inputs, self.outputs)

    def usable_mask(self) -> NDArray[np.bool_]:
        """Which rows may be learned from, shape (n,): target reached and pose converged.

        The one statement of that rule; :meth:`usable` keeps these rows, and the
        benchmark picks the same rows out of the RNN's history features.
        """
        f = self.frame
        return f["reachable"].to_numpy(dtype=bool) & f["converged"].to_numpy(dtype=bool)

    def usable(self) -> Dataset:
        """Only the rows whose target was reached and whose pose converged.

        The count of dropped rows is in ``meta["dropped_unusable"]`` (and
        :attr:`n_dropped`) and is logged; nothing disappears silently.
        """
        keep = self.usable_mask()
        dropped = int((~keep).sum())
        meta = dict(self.meta)
        meta["dropped_unusable"] = int(meta.get("dropped_unusable", 0)) + dropped
        if dropped:
            log.info(
                "usable(): dropped %d of %d rows (unreachable or not converged)", dropped, len(self)
            )
        f = self.frame.loc[keep].reset_index(drop=True)
        return Dataset(f, meta, self.inputs, self.outputs)

    def summary(self) -> dict[str, Any]:
        """Rows, targets, reachable share, ranges and the noise floor from repeats.

        Returns
        -------
        dict
            ``rows``, ``targets``, ``reachable_targets``, ``reachable_share``
            (fraction of targets reached), ``unreachable_targets`` (list of
            [alpha, beta] targets in degrees), ``converged_share`` (rows),
            ``ranges`` (column -> [min, max] over usable rows), ``has_order``,
            ``noise_floor`` (per-output and mean MSE in mm², from the
            repeats of usable rows; None without repeats), ``integrity`` (of
            the Parquet file it was loaded from: content hash verified, or not
            verified for files older than the hash; None when not loaded from
            Parquet). The same as a saved result:
            :class:`~continuumlab.data.summary.DatasetSummary` (``DatasetSummary.of(ds)``).
        """
        from continuumlab.data.summary import DatasetSummary

        return DatasetSummary.of(self).to_dict()

    # ------------------------------------------------------------ constructors
    @classmethod
    def from_arrays(
        cls,
        X: ArrayLike,
        Y: ArrayLike,
        *,
        target_id: ArrayLike | None = None,
        repeat: ArrayLike | None = None,
        trajectory: ArrayLike | None = None,
        step: ArrayLike | None = None,
        inputs: Sequence[str] = INPUTS,
        outputs: Sequence[str] = OUTPUTS,
        meta: dict[str, Any] | None = None,
    ) -> Dataset:
        """Build a dataset from arrays.

        Parameters
        ----------
        X : array_like of shape (n, n_inputs)
            Inputs (deg).
        Y : array_like of shape (n, n_outputs)
            Outputs (mm).
        target_id, repeat, trajectory, step : array_like of shape (n,), optional
            Bookkeeping; filled as described in :class:`Dataset` when omitted.
        """
        try:
            X = np.asarray(X, dtype=float)
            Y = np.asarray(Y, dtype=float)
        except (ValueError, TypeError) as exc:
            raise DatasetError(f"X and Y must be arrays of numbers ({exc})") from None
        if X.ndim != 2 or X.shape[1] != len(inputs):
            raise DatasetError(f"X must have shape (n, {len(inputs)}), got {X.shape}")
        if Y.ndim != 2 or Y.shape[1] != len(outputs) or len(Y) != len(X):
            raise DatasetError(f"Y must have shape ({len(X)}, {len(outputs)}), got {Y.shape}")
        data: dict[str, Any] = {c: X[:, j] for j, c in enumerate(inputs)}
        data.update({c: Y[:, j] for j, c in enumerate(outputs)})
        for name, v in (
            ("target_id", target_id),
            ("repeat", repeat),
            ("trajectory", trajectory),
            ("step", step),
        ):
            if v is not None:
                v = np.asarray(v)
                if v.shape != (len(X),):
                    raise DatasetError(f"{name} must have shape ({len(X)},), got {v.shape}")
                data[name] = v
        return cls(pd.DataFrame(data), meta, inputs, outputs)

    # --------------------------------------------------------------------- I/O
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the dataset as Parquet, with its metadata (JSON) inside the file.

        With page checksums and a SHA-256 of the content
        (:mod:`~continuumlab.data.integrity`): :meth:`load` refuses a damaged file.
        """
        meta = {k: v for k, v in self.meta.items() if k != "integrity"}
        info = {"meta": meta, "inputs": list(self.inputs), "outputs": list(self.outputs)}
        final = _path_of(path, "path")
        with atomic_path(final) as tmp:
            write_parquet(self.frame, info, tmp)
        return final

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Dataset:
        """Read a dataset written by :meth:`save` (or a ``.csv`` via :meth:`from_csv`).

        ``meta["integrity"]`` says whether the content hash was verified (files
        written before hashes existed load unverified).

        Raises
        ------
        DatasetError
            A folder, a missing or unreadable file, not Parquet, a damaged file
            (page checksum or content hash mismatch), malformed metadata, or a
            table that is not a dataset.
        """
        p = _path_of(path, "path")
        if p.is_dir():
            raise DatasetError(f"{p} is a folder; give a .parquet file from 'continuumlab collect'")
        if not p.exists():
            raise DatasetError(f"{p}: no such file")
        if not p.is_file():
            raise DatasetError(f"{p}: not a regular file (a device, pipe or socket)")
        if p.suffix.lower() == ".csv":
            return cls.from_csv(p)
        frame, info, integrity = read_parquet(p)
        inputs = tuple(info.get("inputs", INPUTS))
        outputs = tuple(info.get("outputs", OUTPUTS))
        try:
            check_model_columns(inputs, outputs)
        except DatasetError as exc:
            raise DatasetError(f"{p}: {exc}") from None
        missing = [c for c in (*inputs, *outputs) if c not in frame.columns]
        if missing:
            raise DatasetError(
                f"{p}: missing column(s) {', '.join(map(shorten, missing))}; "
                f"found {', '.join(map(shorten, frame.columns[:12]))}"
            )
        meta = dict(info.get("meta", {}))
        meta.setdefault("source", str(p))
        meta["integrity"] = integrity
        try:
            return cls(frame, meta, inputs, outputs)
        except DatasetError as exc:
            raise DatasetError(f"{p}: {exc}") from None

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write the table as CSV (floats with full precision: the round trip is exact)."""
        final = _path_of(path, "path")
        with atomic_path(final) as tmp:
            # '%.17g' keeps every bit of a float64, so from_csv reads back the same numbers.
            self.frame.to_csv(tmp, index=False, float_format="%.17g")
        return final

    @classmethod
    def from_csv(
        cls,
        path: str | os.PathLike[str],
        inputs: Sequence[str] | Mapping[str, str] | None = None,
        outputs: Sequence[str] | Mapping[str, str] | None = None,
        *,
        drop_invalid: bool = False,
        groups: str | None = None,
        order: Sequence[str] | None = None,
    ) -> Dataset:
        """Read a user's own measurements from a CSV file, strictly validated.

        Parameters
        ----------
        path : path-like
            CSV with a header line. Columns are found by name.
        inputs, outputs : sequence of str or mapping, optional
            Names of the input (deg) and output (mm) columns; a mapping
            ``{"file column": "name"}`` renames them (e.g. ``{"yaw": "alpha"}``).
            Default ``alpha, beta`` and ``L1, L2, L3``.
        drop_invalid : bool
            Drop rows with non-numeric, empty, NaN or infinite values instead of
            raising; how many is logged and stored in ``meta["dropped_invalid"]``.
        groups : str, optional
            Column whose equal values mark repeats of one target (numbers or
            labels). Default: ``target_id`` when the file has it, else repeats
            are found from the data (:func:`continuumlab.data.grouping.find_repeats`).
        order : sequence of str, optional
            Recording-order columns, e.g. ``["trajectory", "step"]`` or
            ``["run", "time"]``: the last is the position along a recording.
            Default: ``trajectory``/``step`` when present, or ``timestamp``.

        Raises
        ------
        DatasetError
            Empty file, binary content, header only, duplicated or missing
            columns, ragged rows, non-numeric values, NaN/inf, too few rows.
        """
        p = _path_of(path, "path")
        in_map = column_map(inputs, INPUTS, "inputs")
        out_map = column_map(outputs, OUTPUTS, "outputs")
        try:
            check_model_columns(tuple(in_map.values()), tuple(out_map.values()))
        except DatasetError as exc:
            raise DatasetError(f"{p}: {exc}") from None
        for name, value in (("groups", groups), ("order", order)):
            if value is not None and not isinstance(value, str | list | tuple):
                raise DatasetError(f"{name} must be a column name (or names), got {value!r}")
        order = list(order) if order else None
        carry = [c for c in [groups, *(order or [])] if c]
        table = read_columns(p, in_map, out_map, drop_invalid=drop_invalid, carry=carry)
        frame, dropped = table.frame, len(table.dropped_lines)
        if len(frame) < MIN_ROWS or _n_targets(frame, list(in_map.values())) < MIN_TARGETS:
            n_t = _n_targets(frame, list(in_map.values()))
            extra = f" after dropping {dropped} invalid row(s)" if dropped else ""
            raise DatasetError(
                f"{p}: only {len(frame)} valid row(s) and {n_t} distinct target(s){extra}; "
                f"at least {MIN_ROWS} rows and {MIN_TARGETS} targets are needed to train and test"
            )
        meta: dict[str, Any] = {"source": str(p), "dropped_invalid": dropped}
        if dropped:
            meta["dropped_invalid_lines"] = table.dropped_lines[:50]
        if table.ignored:
            meta["ignored_columns"] = table.ignored
        if order is None and "timestamp" in frame.columns and "step" not in frame.columns:
            order = ["trajectory", "timestamp"] if "trajectory" in frame.columns else ["timestamp"]
        ds = cls(frame, meta, tuple(in_map.values()), tuple(out_map.values()))
        try:
            if groups:
                ds = ds.with_groups(groups)
            if order:
                ds = ds.with_order(order)
        except DatasetError as exc:
            raise DatasetError(f"{p}: {exc}") from None
        return ds


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------


def _normalise_frame(
    frame: pd.DataFrame, inputs: tuple[str, ...], outputs: tuple[str, ...]
) -> tuple[pd.DataFrame, Grouping | None]:
    """Check the model columns and fill the bookkeeping columns with their defaults.

    Returns the frame and, when ``target_id`` had to be found, how (else None).
    """
    if not isinstance(frame, pd.DataFrame):
        raise DatasetError(f"frame must be a pandas DataFrame, got {type(frame).__name__}")
    check_model_columns(inputs, outputs)
    dup = frame.columns[frame.columns.duplicated()].tolist()
    if dup:
        raise DatasetError(f"duplicated column(s) {dup}")
    missing = [c for c in (*inputs, *outputs) if c not in frame.columns]
    if missing:
        raise DatasetError(f"missing column(s) {missing}; found {list(frame.columns)}")
    f = frame.reset_index(drop=True).copy()
    for c in (*inputs, *outputs, *[e for e in EXTRA_FLOAT_COLUMNS if e in f.columns]):
        f[c] = float_column(f[c], c)
    grouping = None
    if "target_id" not in f.columns:
        # Repeats of one target share its commanded target; measured inputs are noisy, so
        # without those columns repeats are found within a tolerance estimated from the data.
        commanded = list(EXTRA_FLOAT_COLUMNS) if set(EXTRA_FLOAT_COLUMNS) <= set(f.columns) else []
        grouping = find_repeats(f, inputs, outputs, target_columns=commanded)
        f["target_id"] = grouping.ids
    if "repeat" not in f.columns:
        f["repeat"] = f.groupby("target_id", sort=False).cumcount() if len(f) else []
    for c in ("trajectory", "step"):
        if c not in f.columns:
            f[c] = -1
    for c in INT_COLUMNS:
        f[c] = whole_column(f[c], c)
    for c in BOOL_COLUMNS:
        f[c] = _as_flags(f[c], c) if c in f.columns else True
    known = [*inputs, *outputs, *INT_COLUMNS, *BOOL_COLUMNS]
    return f[known + [c for c in f.columns if c not in known]], grouping


def _path_of(path: Any, name: str) -> Path:
    """``path`` as a Path; anything but a str or path-like is a user error, not a TypeError."""
    if isinstance(path, bytes) or not isinstance(path, str | os.PathLike) or not str(path):
        raise DatasetError(f"{name} must be a file path (str or pathlib.Path), got {shorten(path)}")
    return Path(path)


def _n_targets(frame: pd.DataFrame, inputs: list[str]) -> int:
    if not len(frame):
        return 0
    if "target_id" in frame.columns:
        return int(frame["target_id"].nunique())
    return int(frame.groupby(_target_columns(frame, inputs)).ngroups)


def _target_columns(frame: pd.DataFrame, inputs: Sequence[str]) -> list[str]:
    """Columns whose equal values mark repeats of one target (when there is no target_id)."""
    if set(EXTRA_FLOAT_COLUMNS) <= set(frame.columns):
        return list(EXTRA_FLOAT_COLUMNS)
    return list(inputs)


def _as_flags(col: pd.Series, name: str) -> NDArray[np.bool_]:
    """Strict bool conversion: booleans, 0/1 and true/false-like strings; nothing guessed."""
    if col.dtype == bool:
        return col.to_numpy(dtype=bool)
    values = col.to_numpy(dtype=object)
    out = np.zeros(len(values), dtype=bool)
    bad = []
    for i, v in enumerate(values):
        b = parse_flag(v)
        if b is None:
            bad.append(i)
        else:
            out[i] = b
    if bad:
        raise DatasetError(
            f"column {name!r} must hold true/false values (booleans, 0/1, or true/false/yes/no "
            f"in any case); row {bad[0]} has {values[bad[0]]!r} "
            f"({len(bad)} bad row(s): {few(bad)})"
        )
    return out
