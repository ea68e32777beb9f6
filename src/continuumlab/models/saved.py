"""Checks of a saved torch model's description and tensors, before anything is built.

A ``.json`` description declares sizes (inputs, outputs, window, hidden units,
layers) and the ``.pt`` file holds the tensors. Every declared size is checked
against bounds first (a whole number, not a float, not a string, not 10^300), the
tensor shapes the sizes imply are computed with Python integers, and only when
every loaded tensor has exactly that shape and dtype is a network built, so a
tampered size is refused with a message naming the field instead of raising
``ZeroDivisionError`` or ``OverflowError`` or allocating hundreds of gigabytes.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import torch

from continuumlab.errors import ModelError
from continuumlab.io import JSONDocumentError, load_json_text

__all__ = [
    "MAX_SIZE",
    "check_saved_params",
    "check_tensors",
    "read_json_document",
    "saved_count",
]

#: Largest declared size (inputs, outputs, window, units per layer) a file may
#: carry: far above any robot's (2 angles in, 3 tendons out, 16 units), low enough
#: that products of sizes stay small integers.
MAX_SIZE = 1_000_000


def read_json_document(path: Path) -> Any:
    """Parse a JSON file; any way it can fail is a :class:`ModelError` naming it
    (deep nesting and 4,300-digit integers included: :func:`continuumlab.io.load_json_text`)."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ModelError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    try:
        return load_json_text(raw.removeprefix(b"\xef\xbb\xbf"))
    except JSONDocumentError as exc:
        raise ModelError(f"{path}: not a continuumlab model description ({exc})") from None


def saved_count(value: Any, field: str, low: int = 1, high: int = MAX_SIZE) -> int:
    """A declared size: a JSON whole number (not a bool or float) in ``[low, high]``.

    Raises
    ------
    ModelError
        Naming ``field`` and the accepted range.
    """
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:40] + "..."
        raise ModelError(f"{field} must be a whole number from {low} to {high}, got {shown}")
    return value


def _check_number(value: Any, field: str, bounds: tuple[float, float] | None) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ModelError(f"{field} must be a number, got {type(value).__name__}")
    if not math.isfinite(value):
        raise ModelError(f"{field} must be finite, got {value!r}")
    if bounds is not None and not bounds[0] <= value <= bounds[1]:
        raise ModelError(f"{field} must be from {bounds[0]} to {bounds[1]}, got {value!r}")


def check_saved_params(
    cls: type,
    params: Mapping[str, Any],
    limits: Mapping[str, tuple[float, float]],
    nullable: tuple[str, ...] = ("random_state",),
) -> dict[str, Any]:
    """Hyperparameters of a saved model, checked against the constructor's defaults.

    Every name must be a parameter of ``cls``; every value must have its
    default's type (an int for an int, a number for a float, a string for a
    string, a list of whole numbers for a tuple; None only where the default
    is None or the name is in ``nullable``, and then a whole number otherwise);
    numbers must be finite and
    within ``limits[name]`` where given (for a tuple, every entry).

    Returns
    -------
    dict
        Keyword arguments for ``cls`` (lists turned back into tuples).
    """
    defaults = {
        name: p.default for name, p in inspect.signature(cls).parameters.items() if name != "self"
    }
    out: dict[str, Any] = {}
    for name, value in params.items():
        field = f"params.{name}"
        if name not in defaults:
            raise ModelError(
                f"{field} is not a parameter of {cls.__name__} (known: {', '.join(defaults)})"
            )
        default, bounds = defaults[name], limits.get(name)
        if isinstance(default, tuple):
            if not isinstance(value, list) or not value or len(value) > 1000:
                raise ModelError(f"{field} must be a list of 1 to 1000 whole numbers")
            for i, item in enumerate(value):
                lo, hi = bounds if bounds is not None else (-MAX_SIZE, MAX_SIZE)
                saved_count(item, f"{field}[{i}]", int(lo), int(hi))
            out[name] = tuple(value)
        elif isinstance(default, str):
            if not isinstance(value, str) or len(value) > 100:
                raise ModelError(f"{field} must be a short string, got {type(value).__name__}")
            out[name] = value
        elif default is None or (isinstance(default, int) and not isinstance(default, bool)):
            if value is None and (default is None or name in nullable):
                out[name] = None
                continue
            lo, hi = bounds if bounds is not None else (-MAX_SIZE, MAX_SIZE)
            out[name] = saved_count(value, field, int(lo), int(hi))
        elif isinstance(default, float):
            _check_number(value, field, bounds)
            out[name] = value
        else:
            out[name] = value
    return out


def check_tensors(
    tensors: Mapping[str, torch.Tensor], expected: Mapping[str, tuple[int, ...]], owner: str
) -> None:
    """Every expected tensor present with exactly its shape, float32 and finite; no others.

    Raises
    ------
    ModelError
        Naming the tensor and the shape the declared sizes imply.
    """
    extra = sorted(set(tensors) - set(expected))
    if extra:
        raise ModelError(f"{owner} tensor file holds an unexpected tensor {extra[0]!r}")
    for name, shape in expected.items():
        tensor = tensors.get(name)
        if tensor is None:
            raise ModelError(f"{owner} tensor {name!r} is missing")
        if tuple(tensor.shape) != tuple(shape):
            raise ModelError(
                f"{owner} tensor {name!r} has shape {tuple(tensor.shape)}, the declared sizes "
                f"give {tuple(shape)}"
            )
        if tensor.dtype != torch.float32:
            raise ModelError(f"{owner} tensor {name!r} is {tensor.dtype}, expected torch.float32")
        if not bool(torch.isfinite(tensor).all()):
            raise ModelError(f"{owner} tensor {name!r} holds NaN or infinite values")
