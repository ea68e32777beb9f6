"""The columns of a dataset: names, units and the bookkeeping every table carries.

See :mod:`continuumlab.data.dataset` for what each column means.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from continuumlab.errors import DatasetError

#: Default model inputs (deg) and outputs (mm).
INPUTS: tuple[str, ...] = ("alpha", "beta")
OUTPUTS: tuple[str, ...] = ("L1", "L2", "L3")
#: Bookkeeping columns with their dtype and the value used when a file lacks them.
INT_COLUMNS: tuple[str, ...] = ("target_id", "repeat", "trajectory", "step")
BOOL_COLUMNS: tuple[str, ...] = ("converged", "reachable")
#: Optional float columns kept when present (commanded targets of simulated data).
EXTRA_FLOAT_COLUMNS: tuple[str, ...] = ("target_alpha", "target_beta")
#: Optional float columns of the settled pose in simulated data (simulator truth, no
#: noise; never model inputs): twist about the tip axis (deg), the tip axis in the base
#: frame (unit vector), the tip position in the base frame (mm).
POSE_COLUMNS: tuple[str, ...] = (
    "twist_deg",
    "tip_axis_x",
    "tip_axis_y",
    "tip_axis_z",
    "tip_x_mm",
    "tip_y_mm",
    "tip_z_mm",
)


def few(items: Iterable[Any], n: int = 5) -> str:
    """'3, 7, 9, ...': the first few row or line numbers of a list."""
    items = [int(i) for i in items]
    s = ", ".join(map(str, items[:n]))
    return s + (", ..." if len(items) > n else "")


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:40] + "…"


def column_names(names: Any, what: str) -> tuple[str, ...]:
    """``names`` as a tuple of column names; a bare string or a non-sequence is refused.

    (A string would otherwise be split into its characters: ``"ab"`` -> ``("a", "b")``.)
    """
    if isinstance(names, str) or not isinstance(names, Sequence):
        raise DatasetError(f"{what} must be a list of column names, got {_short(names)}")
    bad = [n for n in names if not isinstance(n, str) or not n]
    if bad:
        raise DatasetError(f"{what} must be a list of column names, got {_short(bad[0])} in it")
    return tuple(names)


def check_model_columns(inputs: Sequence[str], outputs: Sequence[str]) -> None:
    """The model's columns: names, none twice, none both, none of the bookkeeping columns.

    Raises
    ------
    DatasetError
        Empty or repeated names, a column that is input and output, or
        ``target_id``/``repeat``/``trajectory``/``step``/``converged``/``reachable``.
    """
    names = (*inputs, *outputs)
    if not inputs or not outputs or not all(isinstance(c, str) and c for c in names):
        raise DatasetError(
            f"inputs {list(inputs)} and outputs {list(outputs)} must be non-empty column names"
        )
    if len(set(inputs)) != len(inputs) or len(set(outputs)) != len(outputs):
        raise DatasetError(f"inputs {list(inputs)} and outputs {list(outputs)} name a column twice")
    if set(inputs) & set(outputs):
        raise DatasetError(f"columns {sorted(set(inputs) & set(outputs))} are inputs and outputs")
    bookkeeping = [c for c in names if c in (*INT_COLUMNS, *BOOL_COLUMNS)]
    if bookkeeping:
        raise DatasetError(
            f"column(s) {', '.join(map(repr, bookkeeping))} cannot be model inputs or outputs: "
            "they are bookkeeping (which target, repeat or path; whether it settled); "
            "choose measured columns"
        )


def column_map(
    spec: Sequence[str] | Mapping[str, str] | None, default: tuple[str, ...], option: str
) -> dict[str, str]:
    """File column -> dataset column name."""
    if spec is None:
        return {c: c for c in default}
    if isinstance(spec, str):
        spec = [s.strip() for s in spec.split(",") if s.strip()]
    if isinstance(spec, Mapping):
        out = {str(k): str(v) for k, v in spec.items()}
    elif isinstance(spec, Sequence) and all(isinstance(c, str) for c in spec):
        out = {str(c): str(c) for c in spec}
    else:
        raise DatasetError(f"{option} must be column names, got {_short(spec)}")
    names = list(spec.values()) if isinstance(spec, Mapping) else list(spec)
    if not out or any(not str(c).strip() for c in names):
        raise DatasetError(f"{option} must name at least one column, got {_short(spec)}")
    if len(out) != len(names) or len(set(out.values())) != len(out):
        raise DatasetError(f"{option} names a column twice: {_short(spec)}")
    return out
