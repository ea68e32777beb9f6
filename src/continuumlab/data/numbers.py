"""What counts as a number in a dataset: one strict rule for CSV cells and table columns.

Python's ``float`` (and so numpy and pandas) reads more than a measurement file
should hold: ``1_000`` (a thousands separator), digits of other scripts
(``'٣'``, Arabic-Indic three), ``1e400`` (infinity). A model column must hold
plain ASCII decimal numbers within ±1e38 (:data:`MAX_ABS`: what float32, the
type of the tree models and networks, holds, and whose squares every error and
noise floor computes fit in float64); a whole-number column (``target_id``,
``repeat``, ``trajectory``, ``step``) must hold whole numbers that fit in
int64 exactly. Anything else is refused with what is wrong, never coerced.
"""

from __future__ import annotations

import re
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from continuumlab.data.columns import few
from continuumlab.errors import DatasetError

#: Largest magnitude accepted in a float column. Tree models (RF, GB) and the torch
#: networks (BNN, RNN) hold values as float32, whose largest is 3.4e38: beyond it a
#: value is infinite there, and (beyond 1.3e154) its square is infinite in float64 too,
#: so no error, variance or noise floor could be computed. 1e38 keeps every model finite.
MAX_ABS = 1e38
#: Whole numbers of float type are exact only up to 2**53 (beyond, neighbours merge).
MAX_EXACT_WHOLE = 2**53
_INT64 = np.iinfo(np.int64)
#: A number as a measurement file writes it: ASCII digits, optional sign, point and
#: exponent (or the words NaN/inf, refused later as "NaN or infinite").
NUMBER = re.compile(
    r"\s*[+-]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|nan|inf|infinity)\s*",
    re.ASCII | re.IGNORECASE,
)
_INTEGER = re.compile(r"\s*[+-]?\d+\s*", re.ASCII)
#: Longest piece of a user's value repeated in a message (a 100 MB cell is never echoed).
SHOWN = 40


def shorten(text: Any, n: int = SHOWN) -> str:
    """``repr`` of ``text``, cut to about ``n`` characters: ``'abc…' (100000000 characters)``."""
    s = str(text)
    if len(s) <= n:
        return repr(s)
    return f"{s[:n]!r}… ({len(s)} characters)"


def parse_number_texts(cells: NDArray[Any], *, whole: bool) -> tuple[NDArray[Any], NDArray[Any]]:
    """CSV cells (str) as numbers, and what is wrong with each ("" when nothing).

    Returns float64 values, or int64 when ``whole`` (0 where a cell is bad).
    """
    texts = pd.Series(cells, dtype=object)
    kinds = np.full(len(cells), "", dtype=object)
    syntax = texts.str.fullmatch(NUMBER).to_numpy(dtype=bool)
    empty = (texts.str.strip() == "").to_numpy(dtype=bool)
    kinds[~syntax] = "not a number"
    kinds[~syntax & empty] = "empty"
    values = np.full(len(cells), np.nan)
    if syntax.any():
        values[syntax] = texts[syntax].to_numpy(dtype=object).astype(np.float64)
    finite = np.isfinite(values)
    overflow = syntax & ~finite & ~texts.str.contains("n", case=False).to_numpy(dtype=bool)
    kinds[syntax & ~finite] = "NaN or infinite"
    kinds[overflow] = "beyond the float64 range"
    if not whole:
        kinds[(kinds == "") & (np.abs(values) > MAX_ABS)] = f"beyond ±{MAX_ABS:g}"
        return values, kinds
    out = np.zeros(len(cells), dtype=np.int64)
    integer = syntax & texts.str.fullmatch(_INTEGER).to_numpy(dtype=bool)
    for i in np.flatnonzero(integer):  # exact, whatever the size: int() of the digits
        v = int(cells[i])
        if _INT64.min <= v <= _INT64.max:
            out[i] = v
        else:
            kinds[i] = "beyond the int64 range"
    rest = syntax & ~integer & (kinds == "")
    with np.errstate(invalid="ignore"):
        fraction = rest & (values != np.trunc(values))
        inexact = rest & ~fraction & (np.abs(values) > MAX_EXACT_WHOLE)
    kinds[fraction] = "not a whole number"
    kinds[inexact] = "beyond ±2**53 written as a decimal (not exact; write the digits)"
    ok = rest & ~fraction & ~inexact
    out[ok] = values[ok].astype(np.int64)
    return out, kinds


def float_column(values: pd.Series, name: str, where: str = "") -> NDArray[np.float64]:
    """A model column as float64: numbers only (no text, dates, flags), finite, within ±MAX_ABS.

    Raises
    ------
    DatasetError
        Naming the column, the first bad row and its value (shortened).
    """
    prefix = f"{where}: " if where else ""
    values = _numbers_of_objects(values)
    dtype = values.dtype
    if pd.api.types.is_bool_dtype(dtype) or not pd.api.types.is_numeric_dtype(dtype):
        kind = _kind(values)
        raise DatasetError(
            f"{prefix}column {name!r} holds {kind}, not numbers; choose a numeric column"
        )
    v = values.to_numpy(dtype=np.float64, na_value=np.nan)
    finite = np.isfinite(v)
    if not finite.all():
        rows = np.flatnonzero(~finite)
        raise DatasetError(
            f"{prefix}column {name!r} has NaN or infinite values in rows {few(rows)}"
        )
    big = np.abs(v) > MAX_ABS
    if big.any():
        rows = np.flatnonzero(big)
        raise DatasetError(
            f"{prefix}column {name!r} has values beyond ±{MAX_ABS:g} in rows {few(rows)} "
            f"(e.g. {v[rows[0]]:.3g}): beyond float32, which tree models and networks use, "
            "no model or error could be computed; rescale the column (other units)"
        )
    return v


def whole_column(values: pd.Series, name: str, where: str = "") -> NDArray[np.int64]:
    """A bookkeeping column as int64: whole numbers that fit exactly, nothing wrapped around.

    Raises
    ------
    DatasetError
        Text, flags or dates, fractions, NaN, or values beyond int64 (or beyond
        2**53 when stored as floats, where neighbouring ids merge).
    """
    prefix = f"{where}: " if where else ""
    dtype = values.dtype
    what = f"{prefix}column {name!r} must hold whole numbers"
    if pd.api.types.is_bool_dtype(dtype):
        raise DatasetError(f"{what}; it holds true/false flags")
    if pd.api.types.is_integer_dtype(dtype):
        if pd.api.types.is_unsigned_integer_dtype(dtype) and len(values):
            top = values.to_numpy().max()
            if int(top) > _INT64.max:
                raise DatasetError(f"{what} within int64; it has {int(top)}")
        return values.to_numpy(dtype=np.int64)
    if pd.api.types.is_float_dtype(dtype):
        v = values.to_numpy(dtype=np.float64, na_value=np.nan)
    else:
        # object columns (Python ints of any size, or text): each value on its own terms
        items = values.to_list()
        if any(isinstance(x, bool | np.bool_) for x in items):
            raise DatasetError(f"{what}; it holds true/false flags")
        if all(isinstance(x, int | np.integer) for x in items):
            big = [i for i, x in enumerate(items) if not _INT64.min <= int(x) <= _INT64.max]
            if big:
                raise DatasetError(
                    f"{what} within int64; row {big[0]} has {shorten(items[big[0]])}"
                )
            return np.array([int(x) for x in items], dtype=np.int64)
        kind = _kind(values)
        raise DatasetError(f"{what}; it holds {kind}")
    bad = ~np.isfinite(v)
    with np.errstate(invalid="ignore"):
        bad |= v != np.trunc(v)
        bad |= np.abs(v) > MAX_EXACT_WHOLE
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise DatasetError(f"{what} (exact below 2**53 as floats); row {i} has {v[i]:.17g}")
    return v.astype(np.int64)


def _numbers_of_objects(values: pd.Series) -> pd.Series:
    """An object column of Python numbers (not flags, not text) as float64; others as given."""
    if values.dtype != object:
        return values
    items = values.to_list()
    if items and all(
        isinstance(x, int | float | np.integer | np.floating) and not isinstance(x, bool)
        for x in items
    ):
        try:
            return pd.Series(np.array(items, dtype=np.float64), index=values.index)
        except OverflowError:  # a Python int beyond float64
            return pd.Series(np.full(len(items), np.inf), index=values.index)
    return values


def _kind(values: pd.Series) -> str:
    """What a non-numeric column holds, in words."""
    dtype = values.dtype
    if pd.api.types.is_bool_dtype(dtype):
        return "true/false flags"
    if pd.api.types.is_datetime64_any_dtype(dtype) or pd.api.types.is_timedelta64_dtype(dtype):
        return "timestamps"
    first = next((x for x in values.to_list() if x is not None), None)
    if first is None:
        return "no values"
    if isinstance(first, str):
        return f"text (e.g. {shorten(first)})"
    return f"{type(first).__name__} values"
