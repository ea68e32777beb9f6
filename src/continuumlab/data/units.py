"""Units of a dataset's columns: what the user says, else what the names say.

Every figure, table and report labels a column with its unit. The user names
them (``--input-units``, ``--output-units``, kept in ``Dataset.meta["units"]``);
without that, a unit is read from the column name (``x_mm``, ``yaw_deg``,
``z [mm]``, ``force(N)``) or from the project's own columns (``alpha``/``beta``
in degrees, ``L1``.. in mm); otherwise it is unknown and shown as such.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

from continuumlab.errors import DatasetError

#: The project's own columns and their units.
KNOWN_UNITS: dict[str, str] = {
    "alpha": "deg",
    "beta": "deg",
    "target_alpha": "deg",
    "target_beta": "deg",
    "yaw": "deg",
    "pitch": "deg",
    "twist": "deg",
}
_TENDON = re.compile(r"^L\d+$")
_BRACKETS = re.compile(r"[\[(]\s*([^\])]+?)\s*[\])]\s*$")
_SUFFIX = re.compile(r"_(mm|cm|m|deg|rad|N|Nm|s|ms|V|A|um|µm)$")


def default_unit(column: str) -> str:
    """The unit a column name implies, '' when it says nothing.

    Examples
    --------
    >>> [default_unit(c) for c in ("alpha", "L7", "x_mm", "z [mm]", "tip_x")]
    ['deg', 'mm', 'mm', 'mm', '']
    """
    if column in KNOWN_UNITS:
        return KNOWN_UNITS[column]
    if _TENDON.match(column):
        return "mm"
    for pattern in (_BRACKETS, _SUFFIX):
        m = pattern.search(column)
        if m:
            return m.group(1)
    return ""


def parse_units(text: str | Sequence[str] | None, columns: Sequence[str], option: str) -> dict:
    """``"mm"`` (one for all) or ``"mm,mm,deg"`` (one per column) -> column -> unit.

    Raises
    ------
    DatasetError
        Another number of units than columns.
    """
    if text is None or (isinstance(text, str) and not text.strip()):
        return {}
    if not isinstance(text, str | Sequence) or not all(isinstance(u, str) for u in text):
        raise DatasetError(
            f"{option} takes units as text, e.g. 'mm' or 'mm,mm,deg'; got {text!r:.40}"
        )
    parts = [p.strip() for p in text.split(",")] if isinstance(text, str) else list(text)
    if len(parts) == 1:
        parts = parts * len(columns)
    if len(parts) != len(columns):
        raise DatasetError(
            f"{option} gives {len(parts)} unit(s) for {len(columns)} column(s) "
            f"({', '.join(columns)}); give one unit for all or one per column"
        )
    return dict(zip(columns, parts, strict=True))


def units_of(columns: Sequence[str], given: Mapping[str, str] | None = None) -> dict[str, str]:
    """Unit of each column: ``given`` first, else :func:`default_unit`."""
    given = given or {}
    return {c: str(given.get(c, default_unit(c))) for c in columns}


def label(column: str, unit: str) -> str:
    """``"x [mm]"``, or just ``"x"`` when the unit is unknown (or already in the name)."""
    if not unit or unit in column:
        return column
    return f"{column} [{unit}]"


def common_unit(units: Sequence[str], power: int = 1) -> str:
    """The unit all ``units`` share (``"mm²"`` with ``power=2``); "output units" when they
    differ or are not known.

    Examples
    --------
    >>> common_unit(["mm", "mm"], power=2), common_unit(["mm", "deg"]), common_unit([""])
    ('mm²', 'output units', 'output units')
    """
    distinct = set(units)
    base = distinct.pop() if len(distinct) == 1 else ""
    base = base or "output units"
    return f"{base}²" if power == 2 else base
