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

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.validation import check_targets

if TYPE_CHECKING:
    from continuumlab.robot.design import RobotDesign

#: The paper's three divisors (deg/mm): L1 = α/A, L2 = β/C − α/B, L3 = −β/C − α/B.
A, B, C = 1.5, 3.0, 1.732

#: Matrix form of the same law: L = targets @ COEFFICIENTS.T (mm/deg), rows L1..L3,
#: columns (alpha, beta). Built from A, B, C like ``__call__``, and used by the
#: collector's inverse solve, so the law is written once.
COEFFICIENTS = np.array(
    [
        [1 / A, 0.0],
        [-1 / B, 1 / C],
        [-1 / B, -1 / C],
    ]
)
COEFFICIENTS.setflags(write=False)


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
        # Divisions, not targets @ COEFFICIENTS.T: the paper's numbers to the last bit.
        out = np.column_stack([alpha / A, beta / C - alpha / B, -beta / C - alpha / B])
        return out[0] if single else out

    def equations(self) -> list[str]:
        """The three equations as text."""
        return [f"L1 = α/{A:g}", f"L2 = β/{C:g} − α/{B:g}", f"L3 = −β/{C:g} − α/{B:g}"]

    def __repr__(self) -> str:
        return "DecoupledTransferFunction()"


class RoutingBaseline:
    """The baseline of any tendon routing: the constant-curvature law of a uniform bend.

    The paper's law is for its three tendons; a robot with another routing
    (4 tendons at 90°, 3 segments × 3 tendons, ...) gets the same idea: the length
    changes of the whole robot bent uniformly to the target (each of N segments
    by target/N; :func:`~continuumlab.robot.constant_curvature.uniform_influence`),
    the redundancy resolved as the inverse solve resolves it
    (:mod:`continuumlab.collection.inverse`), turned into commands in the data's
    units by the design's drive. For the default routing with a spool scale,
    offset or slack it is the paper's law through that drive.

    Parameters
    ----------
    design : RobotDesign

    Examples
    --------
    >>> from continuumlab.robot.design import RobotDesign
    >>> four = [{"angle_deg": a} for a in (0, 90, 180, 270)]
    >>> d = RobotDesign.preset("ideal", segments=1, tendons=four, tendon_radius_mm=20.0)
    >>> RoutingBaseline(d)([[10.0, 0.0]]).round(3) + 0.0  # tendon 1 (+x) in, tendon 3 out
    array([[-3.491,  0.   ,  3.491,  0.   ]])
    """

    #: Label in tables, legends and file names.
    name = "baseline"

    def __init__(self, design: RobotDesign) -> None:
        from continuumlab.robot.constant_curvature import uniform_influence

        self.design = design
        if design.default_routing:
            self.coefficients = COEFFICIENTS
        else:
            self.coefficients = uniform_influence(design.tendon_layout, design.segments)
        self.drive = design.drive

    def __call__(self, targets: ArrayLike) -> NDArray[np.float64]:
        arr, single = check_targets(targets)
        M = self.coefficients
        L = arr[:, 0, None] * M[None, :, 0] + arr[:, 1, None] * M[None, :, 1]
        out = np.asarray(self.drive.commands(L), dtype=float)
        return out[0] if single else out

    def equations(self) -> list[str]:
        """One equation per tendon, as text (lengths in mm before the drive)."""
        return [f"L{i + 1} = {a:+.4g}·α {b:+.4g}·β" for i, (a, b) in enumerate(self.coefficients)]

    def __repr__(self) -> str:
        return f"RoutingBaseline({self.design.n_tendons} tendons)"


def baseline_controller(
    design: RobotDesign | None,
) -> DecoupledTransferFunction | RoutingBaseline:
    """The design's baseline: the paper's law for its robot, else :class:`RoutingBaseline`."""
    if design is None or (design.default_routing and design.drive.identity):
        return DecoupledTransferFunction()
    return RoutingBaseline(design)
