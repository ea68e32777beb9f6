"""Reading a dataset for learning: collect's Parquet or a user's CSV, grouped, ordered, with units.

One place for the rules the ``inspect``/``benchmark`` commands and ``run --data``
share: which files are accepted, which columns are the inputs and outputs, how
repeats are grouped and the recording order is read, and the units.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from continuumlab.data.dataset import Dataset
from continuumlab.data.numbers import shorten
from continuumlab.errors import DatasetError


def read_measurements(
    path: str | os.PathLike[str],
    inputs: Sequence[str],
    outputs: Sequence[str],
    *,
    drop_invalid: bool = False,
    groups: str | None = None,
    order: Sequence[str] | None = None,
    input_units: str | Sequence[str] | None = None,
    output_units: str | Sequence[str] | None = None,
    any_parquet: bool = False,
    where: str | None = None,
) -> Dataset:
    """A dataset with the given input and output columns, from a ``.csv`` or ``.parquet``.

    Parameters
    ----------
    path : path-like
        A Parquet file from :meth:`Dataset.save` or a CSV of one's own measurements.
    inputs, outputs : sequence of str
        Column names of the model's inputs and outputs.
    drop_invalid : bool
        CSV only: drop bad rows instead of failing (counted in ``meta["dropped_invalid"]``).
    groups : str, optional
        Column whose equal values mark repeats of one target.
    order : sequence of str, optional
        Recording-order columns (the last is the position along a recording).
    input_units, output_units : str or sequence of str, optional
        One unit for all columns or one per column; default from the names.
    any_parquet : bool
        Read a file of any other suffix as Parquet (``inspect``).
    where : str, optional
        How the file is named in messages (default: its path).

    Raises
    ------
    DatasetError
        A folder, a missing file, another kind of file, missing columns, or any of
        :meth:`Dataset.from_csv`'s and :meth:`Dataset.load`'s errors.
    """
    if isinstance(path, bytes) or not isinstance(path, str | os.PathLike) or not str(path):
        raise DatasetError(f"path must be a file path (str or pathlib.Path), got {path!r:.40}")
    p = Path(path)
    where = where or str(p)
    if p.is_dir():
        raise DatasetError(f"{where} is a folder; give a .parquet or .csv file")
    if not p.exists():
        raise DatasetError(f"{where}: no such file")
    if not p.is_file():
        raise DatasetError(f"{where}: not a regular file (a device, pipe or socket)")
    suffix = p.suffix.lower()
    order = list(order) if order else None
    if suffix == ".csv":
        ds = Dataset.from_csv(
            p,
            inputs=list(inputs),
            outputs=list(outputs),
            drop_invalid=drop_invalid,
            groups=groups or None,
            order=order,
        )
    elif suffix in (".parquet", ".pq") or any_parquet:
        ds = Dataset.load(p)
        if not len(ds):
            raise DatasetError(
                f"{where}: the dataset is empty (0 rows); collect it again or give another file"
            )
        if list(ds.inputs) != list(inputs) or list(ds.outputs) != list(outputs):
            missing = [c for c in (*inputs, *outputs) if c not in ds.frame.columns]
            if missing:
                raise DatasetError(
                    f"{where}: no column(s) {', '.join(map(shorten, missing))}; "
                    f"it has {', '.join(map(shorten, ds.frame.columns))}"
                )
            try:
                ds = Dataset(ds.frame, ds.meta, list(inputs), list(outputs))
            except DatasetError as exc:
                raise DatasetError(f"{where}: {exc}") from None
        if groups:
            ds = ds.with_groups(groups)
        if order:
            ds = ds.with_order(order)
    else:
        raise DatasetError(
            f"{where}: expected a .parquet file from 'continuumlab collect' or a .csv"
        )
    return ds.with_units(input_units or None, output_units or None)
