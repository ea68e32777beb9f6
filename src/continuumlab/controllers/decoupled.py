"""The paper's decoupled transfer function (the baseline controller).

    L1 = α/1.5,   L2 = β/1.732 − α/3,   L3 = −β/1.732 − α/3

with α (yaw) and β (pitch) in degrees and L in mm. With a tendon radius of
38.2 mm it is the constant-curvature law (see
:mod:`continuumlab.robot.constant_curvature`).

Examples
--------
>>> ctrl = DecoupledTransferFunction()
>>> ctrl([[90.0, 0.0], [0.0, 17.32]]).round(3)
array([[ 60., -30., -30.],
       [  0.,  10., -10.]])
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.errors import CommandError

#: Matrix form: L = targets @ COEFFICIENTS.T, rows L1..L3, columns (alpha, beta).
COEFFICIENTS = np.array(
    [
        [1 / 1.5, 0.0],
        [-1 / 3, 1 / 1.732],
        [-1 / 3, -1 / 1.732],
    ]
)


def check_targets(targets: ArrayLike) -> tuple[NDArray[np.float64], bool]:
    """Targets as a float array of shape (n, 2); also says whether a (2,) was given.

    Raises
    ------
    CommandError
        Wrong shape, or a NaN/infinite value (the message names row and column).
    """
    try:
        arr = np.asarray(targets, dtype=float)
    except (TypeError, ValueError) as exc:
        raise CommandError(
            f"targets must be numbers of shape (n, 2) (alpha, beta in degrees): {exc}"
        ) from None
    single = arr.ndim == 1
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


class DecoupledTransferFunction:
    """The paper's baseline: exact, fixed coefficients (no parameters to fit).

    ``__call__(targets)``: targets of shape (n, 2) (alpha, beta in degrees) or (2,)
    -> tendon length changes of shape (n, 3) or (3,) in mm.
    """

    coefficients = COEFFICIENTS
    #: Label in tables, legends and file names.
    name = "baseline"

    def __call__(self, targets: ArrayLike) -> NDArray[np.float64]:
        arr, single = check_targets(targets)
        alpha, beta = arr[:, 0], arr[:, 1]
        out = np.column_stack([alpha / 1.5, beta / 1.732 - alpha / 3, -beta / 1.732 - alpha / 3])
        return out[0] if single else out

    def equations(self) -> list[str]:
        """The three equations as text."""
        return ["L1 = α/1.5", "L2 = β/1.732 − α/3", "L3 = −β/1.732 − α/3"]

    def __repr__(self) -> str:
        return "DecoupledTransferFunction()"
