"""Checks of user input that every layer shares: one rule, one exception, one message.

Target angles of shape (n, 2), true/false flags, whole-number counts: each is
checked here and nowhere else, and a bad value raises the project's own
exception (:mod:`continuumlab.errors`) with one line naming the row, column or
parameter and what would be accepted.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.errors import CommandError, ContinuumLabError

#: Texts read as true / false in flag columns and options (after strip and lower-case).
TRUE_WORDS = frozenset({"true", "1", "yes", "y", "t"})
FALSE_WORDS = frozenset({"false", "0", "no", "n", "f"})


def as_numbers(value: ArrayLike, name: str, shape: str = "") -> NDArray[np.float64]:
    """An array of real numbers (int or float) as float64, or CommandError.

    Texts (``"1"``), booleans, None, objects, complex numbers and ragged nesting
    are refused rather than converted: a tendon length or an angle is a number.

    Examples
    --------
    >>> as_numbers([1, 2.5], "L")
    array([1. , 2.5])
    """
    where = f" {shape}" if shape else ""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):  # ragged nesting
        raise CommandError(f"{name} must be real numbers{where}, got a ragged sequence") from None
    kind = arr.dtype.kind
    if kind in "iuf" and isinstance(value, list | tuple) and _holds_bool(value):
        kind = "b"  # numpy turns [True, 2.0] into [1.0, 2.0]
    if kind not in "iuf":
        kinds = {"b": "booleans", "U": "texts", "S": "bytes", "c": "complex numbers"}
        what = kinds.get(kind, "values that are not numbers (None, objects, huge integers)")
        raise CommandError(f"{name} must be real numbers{where}, got {what}")
    return arr.astype(float)


def _holds_bool(seq: list[Any] | tuple[Any, ...]) -> bool:
    """Whether a nested list or tuple holds a boolean anywhere."""
    for item in seq:
        if isinstance(item, bool | np.bool_):
            return True
        if isinstance(item, list | tuple) and _holds_bool(item):
            return True
    return False


def check_targets(
    targets: ArrayLike, *, allow_single: bool = True
) -> tuple[NDArray[np.float64], bool]:
    """Targets as a float array of shape (n, 2); also says whether a (2,) was given.

    Parameters
    ----------
    targets : array_like of shape (n, 2) or (2,)
        Yaw α and pitch β in degrees.
    allow_single : bool
        Accept one target of shape (2,) (returned as (1, 2), with ``True``).

    Raises
    ------
    CommandError
        Wrong shape, or a NaN/infinite value (the message names row and column).

    Examples
    --------
    >>> check_targets([10.0, -5.0])
    (array([[10., -5.]]), True)
    """
    arr = as_numbers(targets, "targets", "of shape (n, 2) (alpha, beta in degrees)")
    single = arr.ndim == 1 and allow_single
    if single:
        if arr.shape != (2,):
            raise CommandError(f"targets must have shape (n, 2) or (2,), got {arr.shape}")
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[1] != 2:
        raise CommandError(
            f"targets must have shape (n, 2) (alpha, beta in degrees), got {arr.shape}"
        )
    bad = ~np.isfinite(arr)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise CommandError(
            f"targets row {row}, column {('alpha', 'beta')[col]} is not a finite number"
        )
    return arr, single


def parse_flag(value: Any) -> bool | None:
    """A true/false value as bool, or None when it is not a recognisable one.

    Booleans, the numbers 0 and 1, and the words of :data:`TRUE_WORDS` and
    :data:`FALSE_WORDS` in any case; nothing else is guessed (NaN, 2, "maybe"
    and None give None).

    Examples
    --------
    >>> parse_flag(" Yes "), parse_flag(0), parse_flag("maybe")
    (True, False, None)
    """
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, int | float | np.integer | np.floating):
        return True if value == 1 else False if value == 0 else None
    if isinstance(value, str):
        text = value.strip().lower()
        return True if text in TRUE_WORDS else False if text in FALSE_WORDS else None
    return None


def check_count(name: str, value: Any, *, low: int = 1, high: int | None = None) -> int:
    """A whole number from ``low`` to ``high``: ``repeats``, ``workers``, ``max_iter``...

    Raises
    ------
    ContinuumLabError
        Not an integer (booleans are not counts), or out of range.
    """
    ok = not isinstance(value, bool) and isinstance(value, int | np.integer)
    if ok and value >= low and (high is None or value <= high):
        return int(value)
    if high is None:
        raise ContinuumLabError(f"{name} must be an integer >= {low}, got {value!r}")
    raise ContinuumLabError(f"{name} must be an integer from {low} to {high}, got {value!r}")


#: Largest seed accepted: scikit-learn takes seeds from 0 to 2**32 - 1, and the stages
#: derive seeds from the user's by small offsets (``seed + 1`` for the search's folds,
#: ``seed + k`` for the k-th output of the GPR), so half that range keeps every derived
#: seed valid; numpy's SeedSequence and torch accept all of it.
SEED_MAX = 2**31 - 1


def check_seed(value: Any, name: str = "seed") -> int:
    """A seed: a whole number from 0 to :data:`SEED_MAX` (booleans and floats are not seeds).

    Raises
    ------
    ContinuumLabError
        Not an integer, negative, or above :data:`SEED_MAX` (named by ``name``).

    Examples
    --------
    >>> check_seed(7)
    7
    """
    ok = not isinstance(value, bool) and isinstance(value, int | np.integer)
    if ok and 0 <= value <= SEED_MAX:
        return int(value)
    shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:39] + "…"
    raise ContinuumLabError(
        f"{name}: must be an integer from 0 to {SEED_MAX} (2**31 - 1), got {shown}"
    )
