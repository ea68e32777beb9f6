"""What the simulator returns: one pose, a batch of poses, a recorded motion.

The tip's orientation relative to the base is split into a **swing** (the
shortest rotation carrying the base's z axis onto the tip's z axis, i.e. where
the tip points) and a **twist** about the tip axis (swing-twist decomposition,
R = R_swing · R_z(twist)). The angles α and β are the y and x components of the
swing's rotation vector, in degrees: α > 0 bends the tip toward +x, β > 0 toward
−y. They say where the tip points, whatever the twist; for a bend in one plane
they equal the rotation angle, so the constant-curvature law holds for them
exactly as before.

:class:`Pose` holds one rest state; :class:`Poses` the same fields for a batch,
each with a leading batch axis (the fields are listed once in each class; every
conversion between them is generic over the dataclass fields).
:class:`RobotPoses` is a few solved poses as a saved result (``DIR/robot_poses.json``):
what the report draws, so that drawing the robot never runs the simulator.

Examples
--------
>>> import numpy as np
>>> swing_twist(np.eye(3))
(0.0, 0.0, array([0., 0., 1.]), 0.0)
>>> c, s = np.cos(0.3), np.sin(0.3)
>>> a, b, axis, tw = swing_twist(np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]))
>>> round(a, 6), round(b, 6), round(tw, 6)
(17.188734, 0.0, 0.0)
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Protocol, Self, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field, model_validator

from continuumlab.results import SavedResult

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["Pose", "Poses", "RobotPoses", "SolvedPose", "Trajectory", "swing_twist"]

FloatArray = NDArray[np.float64]


def swing_twist(rotation: FloatArray) -> tuple[float, float, FloatArray, float]:
    """Swing angles, tip axis and twist of a tip rotation relative to the base.

    Parameters
    ----------
    rotation : ndarray of shape (3, 3)
        Rotation matrix of the tip frame in the base frame (columns: tip axes).

    Returns
    -------
    alpha, beta : float
        y and x components of the swing's rotation vector, degrees.
    tip_axis : ndarray of shape (3,)
        The tip's z axis in the base frame (unit vector).
    twist : float
        Rotation about the tip axis left after the swing, degrees, in (−180, 180].
    """
    R = np.asarray(rotation, dtype=float)
    v = R[:, 2] / np.linalg.norm(R[:, 2])
    s = math.hypot(v[0], v[1])
    angle = math.atan2(s, v[2])  # swing angle, rad
    if s > 1e-15:
        ux, uy = -v[1] / s, v[0] / s  # swing axis e_z × v, normalised
    else:
        ux, uy = 0.0, 0.0
    alpha, beta = math.degrees(angle * uy), math.degrees(angle * ux)
    # swing as a matrix (Rodrigues about (ux, uy, 0)), then the twist R_z = Sᵀ R
    c, sn = math.cos(angle), math.sin(angle)
    S = np.array(
        [
            [c + ux * ux * (1 - c), ux * uy * (1 - c), uy * sn],
            [ux * uy * (1 - c), c + uy * uy * (1 - c), -ux * sn],
            [-uy * sn, ux * sn, c],
        ]
    )
    T = S.T @ R
    twist = math.degrees(math.atan2(T[1, 0] - T[0, 1], T[0, 0] + T[1, 1]))
    return alpha + 0.0, beta + 0.0, v, twist + 0.0


def _scalar(x: Any) -> Any:
    """A batch element as the scalar type of :class:`Pose` (float, bool, int) or an array copy."""
    a = np.asarray(x)
    return a.item() if a.ndim == 0 else a.copy()


@dataclass(frozen=True)
class Pose:
    """The robot at rest (or at the end of a hold).

    Attributes
    ----------
    alpha, beta : float
        Where the tip points: y and x components of the swing rotation carrying
        the base's z axis onto the tip's, degrees (alpha > 0 bends toward +x,
        beta > 0 toward −y).
    tip_axis : ndarray of shape (3,)
        The tip's z axis in the base frame (unit vector).
    twist_deg : float
        Twist of the tip about its own axis (swing-twist decomposition), degrees.
    tip_mm : ndarray of shape (3,)
        Tip disk centre in the base frame, mm.
    backbone_mm : ndarray of shape (n_vertebrae + 1, 3)
        Base disk and every vertebra centre in the base frame, mm.
    tensions_N : ndarray of shape (n_tendons,)
        Tendon tensions at the actuators, N (≥ 0; 0 = slack).
    converged : bool
        The solve met its tolerance (static: step; dynamic: joint velocities) and no
        vertebra rests past its bend cone by more than
        :data:`~continuumlab.robot.health.LIMIT_TOLERANCE_DEG`.
    steps : int
        Iterations (static solve) or integration steps taken.
    buckled : bool
        The robot folded away from the commanded bend (tip more than 45° from the
        constant-curvature prediction without resting on a bend limit), or the
        equilibrium is unstable (its stiffness has a negative direction): the
        real robot would buckle away from the returned pose.
    at_bend_limit : bool
        At least one vertebra rests on its bend limit (the cone of its tilt).
    qpos : ndarray of shape (2 n_vertebrae,)
        Each vertebra's bend (yaw, pitch) in rad: the state to start from.
    """

    alpha: float
    beta: float
    tip_axis: FloatArray
    twist_deg: float
    tip_mm: FloatArray
    backbone_mm: FloatArray
    tensions_N: FloatArray
    converged: bool
    steps: int
    buckled: bool
    at_bend_limit: bool
    qpos: FloatArray

    @property
    def angles(self) -> FloatArray:
        """(alpha, beta) in degrees, shape (2,)."""
        return np.array([self.alpha, self.beta])


@dataclass(frozen=True)
class Poses:
    """A batch of n poses: every field of :class:`Pose` with a leading axis of length n.

    Attributes
    ----------
    alpha, beta, twist_deg : ndarray of shape (n,)
    tip_axis, tip_mm : ndarray of shape (n, 3)
    tensions_N : ndarray of shape (n, n_tendons)
    backbone_mm : ndarray of shape (n, n_vertebrae + 1, 3)
    converged, buckled, at_bend_limit : ndarray of bool, shape (n,)
    steps : ndarray of int, shape (n,)
    qpos : ndarray of shape (n, 2 n_vertebrae)
    """

    alpha: FloatArray
    beta: FloatArray
    tip_axis: FloatArray
    twist_deg: FloatArray
    tip_mm: FloatArray
    backbone_mm: FloatArray
    tensions_N: FloatArray
    converged: NDArray[np.bool_]
    steps: NDArray[np.int64]
    buckled: NDArray[np.bool_]
    at_bend_limit: NDArray[np.bool_]
    qpos: FloatArray

    @property
    def angles(self) -> FloatArray:
        """(alpha, beta) in degrees, shape (n, 2)."""
        return np.column_stack([self.alpha, self.beta])

    def __len__(self) -> int:
        return len(self.alpha)

    @overload
    def __getitem__(self, i: int) -> Pose: ...
    @overload
    def __getitem__(self, i: slice | NDArray[Any]) -> Poses: ...
    def __getitem__(self, i: int | slice | NDArray[Any]) -> Pose | Poses:
        names = [f.name for f in fields(self)]
        if isinstance(i, slice | np.ndarray):
            return Poses(**{k: getattr(self, k)[i] for k in names})
        return Pose(**{k: _scalar(getattr(self, k)[i]) for k in names})

    @classmethod
    def stack(cls, poses: Sequence[Pose], template: Pose | None = None) -> Poses:
        """Stack poses into a batch; ``template`` gives the shapes when ``poses`` is empty."""
        if not poses and template is None:
            raise ValueError("stacking no poses needs a template pose for the shapes")
        out = {}
        for f in fields(Pose):
            if poses:
                out[f.name] = np.array([getattr(p, f.name) for p in poses])
            else:
                like = np.asarray(getattr(template, f.name))
                out[f.name] = np.empty((0, *like.shape), dtype=like.dtype)
        if out["steps"].dtype != np.int64:
            out["steps"] = out["steps"].astype(np.int64)
        return cls(**out)


@dataclass(frozen=True)
class Trajectory:
    """A recorded motion under a sequence of held commands (k samples, m commands).

    Attributes
    ----------
    t : ndarray of shape (k,)
        Time, s.
    alpha, beta : ndarray of shape (k,)
        Where the tip points (swing angles, as :class:`Pose`), degrees.
    tip_axis : ndarray of shape (k, 3)
        The tip's z axis in the base frame.
    twist_deg : ndarray of shape (k,)
        Twist of the tip about its axis, degrees.
    commands : ndarray of shape (k, n_tendons)
        The command (L1, L2, ... in mm or the data's units) active at each sample.
    command_index : ndarray of int, shape (k,)
        Row of the command schedule active at each sample.
    backbone_mm : ndarray of shape (k, n_vertebrae + 1, 3)
        Backbone points in the base frame, mm.
    tensions_N : ndarray of shape (k, n_tendons)
        Tendon tensions, N.
    end_poses : Poses
        The pose at the end of each hold (m of them), with converged flags.
    max_cone_penetration_deg : float
        Largest tilt of any vertebra beyond its bend limit over the whole run,
        degrees (the bend limits of the dynamics are stiff but not rigid).
    """

    t: FloatArray
    alpha: FloatArray
    beta: FloatArray
    tip_axis: FloatArray
    twist_deg: FloatArray
    commands: FloatArray
    command_index: NDArray[np.int64]
    backbone_mm: FloatArray
    tensions_N: FloatArray
    end_poses: Poses
    max_cone_penetration_deg: float = 0.0

    @property
    def angles(self) -> FloatArray:
        """(alpha, beta) in degrees, shape (k, 2)."""
        return np.column_stack([self.alpha, self.beta])


# ---------------------------------------------------------------------------
# a few solved poses as a saved result (what the report's robot picture draws)
# ---------------------------------------------------------------------------

#: A point or vector in the base frame, mm.
Point = Annotated[list[float], Field(min_length=3, max_length=3)]


class _Settles(Protocol):
    def settle(self, command: Any) -> Pose: ...


class SolvedPose(BaseModel):
    """One static equilibrium, as much of it as a picture needs.

    Attributes
    ----------
    label : str
        What the pose is ("at rest", "baseline command for α = 60°, β = 30°").
    target_deg : [alpha, beta] or None
        The target the command was made for, degrees (None: no target).
    command_mm : list of float
        Tendon length changes L1, L2, L3 that were held, mm.
    alpha, beta : float
        Where the tip points at equilibrium (as :class:`Pose`), degrees.
    tip_mm : [x, y, z]
        Tip disk centre in the base frame, mm.
    backbone_mm : list of [x, y, z]
        Base disk and every vertebra centre in the base frame, mm.
    converged : bool
        The solve met its tolerance.
    """

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)

    label: str
    target_deg: Annotated[list[float], Field(min_length=2, max_length=2)] | None
    command_mm: Annotated[list[float], Field(min_length=1, max_length=16)]
    alpha: float
    beta: float
    tip_mm: Point
    backbone_mm: Annotated[list[Point], Field(min_length=2)]
    converged: bool

    @property
    def backbone(self) -> FloatArray:
        """Backbone points, ndarray of shape (n_vertebrae + 1, 3), mm."""
        return np.asarray(self.backbone_mm, dtype=float)

    @property
    def tip(self) -> FloatArray:
        """Tip disk centre, ndarray of shape (3,), mm."""
        return np.asarray(self.tip_mm, dtype=float)


class RobotPoses(SavedResult):
    """A few static equilibria of one robot, saved: ``DIR/robot_poses.json``.

    Solved by the stage that owns the robot (the data stage, beside
    ``robot.json``); the report draws them and never simulates. Unknown keys
    are refused; a file without ``schema_version`` is refused (this result is
    versioned since it exists).

    Attributes
    ----------
    n_vertebrae : int
        Vertebrae of the robot they were solved for: every backbone has
        ``n_vertebrae + 1`` points (a reader checks this against its design).
    poses : list of SolvedPose

    Examples
    --------
    >>> from continuumlab.robot.design import RobotDesign
    >>> from continuumlab.robot.simulator import Simulator
    >>> design = RobotDesign.preset(segments=1, vertebrae_per_segment=4)
    >>> poses = RobotPoses.settle(Simulator(design), [[0, 0, 0]], labels=["at rest"])
    >>> poses.n_vertebrae, len(poses.poses[0].backbone_mm), poses.poses[0].label
    (4, 5, 'at rest')
    >>> round(float(poses.poses[0].tip[2]), 3) == round(design.length_mm, 3)
    True
    """

    VERSION = 1
    FILE = "robot_poses.json"
    WHAT = "robot-poses file"

    n_vertebrae: Annotated[int, Field(ge=1)]
    poses: Annotated[list[SolvedPose], Field(min_length=1)]

    @model_validator(mode="after")
    def _one_robot(self) -> Self:
        for k, pose in enumerate(self.poses):
            if len(pose.backbone_mm) != self.n_vertebrae + 1:
                raise ValueError(
                    f"pose {k} has {len(pose.backbone_mm)} backbone points; "
                    f"a robot of {self.n_vertebrae} vertebrae has {self.n_vertebrae + 1}"
                )
        return self

    def check_robot(self, n_vertebrae: int, where: str) -> RobotPoses:
        """These poses, if solved for a robot of ``n_vertebrae``; else a ResultFileError.

        A ``robot_poses.json`` beside another run's ``robot.json`` (copied,
        edited) would draw one robot's shape with another's disks.
        """
        if n_vertebrae != self.n_vertebrae:
            raise self.ERROR(
                f"{where}: solved for a robot of {self.n_vertebrae} vertebrae, but the design "
                f"has {n_vertebrae} (rerun the data stage)"
            )
        return self

    @classmethod
    def load_for(cls, folder: str | os.PathLike[str], n_vertebrae: int) -> RobotPoses | None:
        """The poses saved in ``folder`` for a robot of ``n_vertebrae``; None when none are.

        Raises
        ------
        ResultFileError
            A damaged file, or poses of another robot (see :meth:`check_robot`).
        """
        path = Path(folder) / cls.FILE
        if not path.is_file():
            return None
        return cls.load(path).check_robot(n_vertebrae, str(path))

    @classmethod
    def settle(
        cls,
        sim: _Settles,
        commands_mm: ArrayLike,
        *,
        targets_deg: ArrayLike | None = None,
        labels: Sequence[str] | None = None,
    ) -> RobotPoses:
        """Solve the static equilibrium under each held command and keep it.

        Parameters
        ----------
        sim : Simulator
            The robot (anything with ``settle(command) -> Pose``).
        commands_mm : array-like of shape (n, 3)
            Tendon length changes L1, L2, L3, mm.
        targets_deg : array-like of shape (n, 2), optional
            The target each command was made for, degrees.
        labels : sequence of str, optional
            What each pose is; ``"pose k"`` when not given.
        """
        commands = np.atleast_2d(np.asarray(commands_mm, dtype=float))
        targets = None if targets_deg is None else np.atleast_2d(np.asarray(targets_deg, float))
        names = list(labels) if labels is not None else [f"pose {k}" for k in range(len(commands))]
        if len(names) != len(commands) or (targets is not None and len(targets) != len(commands)):
            raise ValueError("one label and one target per command")
        poses = []
        for k, command in enumerate(commands):
            p = sim.settle(command)
            poses.append(
                SolvedPose(
                    label=names[k],
                    target_deg=None if targets is None else [float(v) for v in targets[k]],
                    command_mm=[float(v) for v in command],
                    alpha=float(p.alpha),
                    beta=float(p.beta),
                    tip_mm=np.asarray(p.tip_mm, dtype=float).tolist(),
                    backbone_mm=np.asarray(p.backbone_mm, dtype=float).tolist(),
                    converged=bool(p.converged),
                )
            )
        return cls(n_vertebrae=len(poses[0].backbone_mm) - 1, poses=poses)

    def to_frame(self) -> pd.DataFrame:
        """Tidy backbones: one row per pose and backbone point (``point`` 0 is the base).

        Columns: ``pose`` (its index), ``label``, ``alpha``, ``beta`` (reached, deg),
        ``point``, ``x_mm``, ``y_mm``, ``z_mm``.
        """
        import pandas as pd

        rows = [
            {
                "pose": k,
                "label": pose.label,
                "alpha": pose.alpha,
                "beta": pose.beta,
                "point": i,
                "x_mm": x,
                "y_mm": y,
                "z_mm": z,
            }
            for k, pose in enumerate(self.poses)
            for i, (x, y, z) in enumerate(pose.backbone_mm)
        ]
        return pd.DataFrame(rows)
