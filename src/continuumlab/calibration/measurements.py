"""What a calibration compares: the measured commands and the poses they produced.

A dataset maps poses (its inputs: α, β and maybe the tip position) to commands
(its outputs: one tendon length per tendon). A calibration runs it the other way,
as the robot did: the simulator is driven by each measured command and its pose
is compared with the measured one. So here the data's *outputs* are the
simulator's inputs and the data's *inputs* are what is compared.

Which pose quantity a column is, is read from its name (``alpha``/``yaw``: α,
``beta``/``pitch``: β, ``twist``: the twist, ``tip_x``.. / ``x_mm``..: the tip
position); a pair of unnamed columns is (α, β). Units: angles in degrees (``rad``
converted), positions in mm (``m``, ``cm`` converted); the commands go to the
simulator in the data's own units (a design's spool scale, where it has one,
turns them into mm).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from continuumlab.data.dataset import Dataset
from continuumlab.errors import DatasetError

#: Pose quantities a column can be, and how to recognise it by name.
_QUANTITIES: tuple[tuple[str, re.Pattern[str]], ...] = (
    ("alpha", re.compile(r"^(alpha|yaw)\b|^(alpha|yaw)[_ \[(]", re.I)),
    ("beta", re.compile(r"^(beta|pitch)\b|^(beta|pitch)[_ \[(]", re.I)),
    ("twist_deg", re.compile(r"^twist", re.I)),
    ("tip_x", re.compile(r"^(tip_)?x([_ \[(]|$)", re.I)),
    ("tip_y", re.compile(r"^(tip_)?y([_ \[(]|$)", re.I)),
    ("tip_z", re.compile(r"^(tip_)?z([_ \[(]|$)", re.I)),
)
#: Unit conversions to the simulator's degrees and millimetres.
_ANGLE_UNITS = {"deg": 1.0, "": 1.0, "°": 1.0, "degree": 1.0, "degrees": 1.0, "rad": 180 / np.pi}
_LENGTH_UNITS = {"mm": 1.0, "": 1.0, "cm": 10.0, "m": 1000.0, "um": 1e-3, "µm": 1e-3}


@dataclass(frozen=True)
class Measurements:
    """The rows a calibration fits: commands in, poses out.

    Attributes
    ----------
    commands : ndarray of shape (n, k)
        Measured commands, one column per tendon, in the data's units.
    poses : ndarray of shape (n, m)
        Measured pose quantities, in the data's units.
    quantities : tuple of str
        What each pose column is (``"alpha"``, ``"beta"``, ``"twist_deg"``,
        ``"tip_x"``, ``"tip_y"``, ``"tip_z"``).
    to_sim : ndarray of shape (m,)
        Factor from each pose column's unit to the simulator's (deg, mm).
    columns, units : tuple of str
        Names and units of the pose columns, as in the data.
    groups : ndarray of shape (n,)
        Target id of every row (repeats share it).
    paths : list of ndarray
        Row indices of each recording in its recorded order; None when the data
        have no order (every row then starts from the straight rest state).
    """

    commands: NDArray[np.float64]
    poses: NDArray[np.float64]
    quantities: tuple[str, ...]
    to_sim: NDArray[np.float64]
    columns: tuple[str, ...]
    units: tuple[str, ...]
    groups: NDArray[np.int64]
    paths: list[NDArray[np.intp]] | None

    def __len__(self) -> int:
        return len(self.commands)

    @property
    def bend_deg(self) -> NDArray[np.float64] | None:
        """Measured bend √(α² + β²) of every row, degrees; None without both angles."""
        if "alpha" not in self.quantities or "beta" not in self.quantities:
            return None
        a = (
            self.poses[:, self.quantities.index("alpha")]
            * self.to_sim[self.quantities.index("alpha")]
        )
        b = (
            self.poses[:, self.quantities.index("beta")]
            * self.to_sim[self.quantities.index("beta")]
        )
        return np.asarray(np.hypot(a, b))


def quantity_of(column: str) -> str | None:
    """The pose quantity a column's name says, or None.

    Examples
    --------
    >>> [quantity_of(c) for c in ("alpha", "yaw_deg", "pitch", "tip_x_mm", "z [mm]", "L1")]
    ['alpha', 'alpha', 'beta', 'tip_x', 'tip_z', None]
    """
    for quantity, pattern in _QUANTITIES:
        if pattern.search(column):
            return quantity
    return None


def measurements(data: Dataset) -> Measurements:
    """The commands and poses of ``data`` (its outputs and inputs), recognised and checked.

    Raises
    ------
    DatasetError
        A pose column whose quantity or unit is not known (naming the column and
        what is accepted), or a pose quantity given twice.
    """
    columns = tuple(data.inputs)
    found = [quantity_of(c) for c in columns]
    if len(columns) == 2 and found.count(None) == 2:
        found = ["alpha", "beta"]  # two unnamed pose columns: the two tip angles
    unknown = [c for c, q in zip(columns, found, strict=True) if q is None]
    if unknown:
        raise DatasetError(
            f"input column {unknown[0]!r}: not a pose quantity a simulator reports; calibration "
            "compares alpha/yaw, beta/pitch, twist and the tip position tip_x, tip_y, tip_z"
        )
    quantities = tuple(str(q) for q in found)
    twice = sorted({q for q in quantities if quantities.count(q) > 1})
    if twice:
        raise DatasetError(f"two input columns are the pose quantity {twice[0]!r}")
    units = data.units
    factors = []
    for column, quantity in zip(columns, quantities, strict=True):
        unit = units.get(column, "")
        table = _LENGTH_UNITS if quantity.startswith("tip_") else _ANGLE_UNITS
        if unit not in table:
            raise DatasetError(
                f"input column {column!r}: unit {unit!r} is not one calibration converts; "
                f"use one of {', '.join(u for u in table if u)}"
            )
        factors.append(table[unit])
    frame = data.frame
    paths = None
    if data.has_order:
        ordered = frame.sort_values(["trajectory", "step"], kind="stable")
        paths = [
            np.asarray(rows.index.to_numpy(), dtype=np.intp)
            for _, rows in ordered.groupby("trajectory", sort=True)
        ]
    return Measurements(
        commands=frame[list(data.outputs)].to_numpy(dtype=float),
        poses=frame[list(columns)].to_numpy(dtype=float),
        quantities=quantities,
        to_sim=np.asarray(factors, dtype=float),
        columns=columns,
        units=tuple(units.get(c, "") for c in columns),
        groups=data.groups,
        paths=paths,
    )
