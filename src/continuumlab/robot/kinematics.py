"""The chain's coordinates: vertebra bends, their cones, and poses read from MuJoCo.

Each vertebra bends by (a, b) = (yaw, pitch), radians; MuJoCo holds it as three
hinges (the split axis in halves around the other, see :mod:`.mjcf`).
:class:`JointMap` converts between the 2n bends and the 3n hinge angles, forces
and stiffnesses. The bend limit is a cone on the vertebra's tilt t (the angle
between its axis and its parent's): for the split joint

    cos t = (cos a + cos b + cos a · cos b − 1) / 2,

symmetric in a and b, so it is the same cone whichever axis is split.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import NDArray

from continuumlab.robot.constant_curvature import bend_from_lengths, segment_bends_from_lengths
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.mjcf import joint_names
from continuumlab.robot.poses import Pose, swing_twist

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class JointMap:
    """Bends (a_j, b_j) of n vertebrae (2n) ↔ MuJoCo's 3n hinge angles.

    Parameters
    ----------
    n : int
        Number of vertebrae.
    joint_order : {"yaw-pitch", "pitch-yaw"}
        Which bend is split in halves around the other.
    """

    def __init__(self, n: int, joint_order: str = "yaw-pitch") -> None:
        self.n = n
        self.joint_order = joint_order
        # w[h, c]: hinge h (of 3) of a vertebra moves by w[h, c] per unit of bend c
        if joint_order == "yaw-pitch":
            self.w = np.array([[0.5, 0.0], [0.0, 1.0], [0.5, 0.0]])
        else:
            self.w = np.array([[0.0, 0.5], [1.0, 0.0], [0.0, 0.5]])
        # the same map as one dense (3n, 2n) matrix P: one BLAS product per use instead
        # of n small ones (the static solve maps a 3n × 3n stiffness every iteration)
        self.P = np.kron(np.eye(n), self.w)
        self._split = 0 if joint_order == "yaw-pitch" else 1  # the bend split in halves

    def names(self, j: int) -> tuple[str, str, str]:
        """MuJoCo names of vertebra j's hinges (1-based)."""
        return joint_names(j, self.joint_order)

    def full(self, q: FloatArray) -> FloatArray:
        """Hinge angles (3n,) of the bends q (2n,)."""
        return self.P @ q

    def bends(self, qfull: FloatArray) -> FloatArray:
        """Bends (2n,) of hinge angles (3n,) (the split halves summed)."""
        h = qfull.reshape(self.n, 3)
        return (h @ (self.w > 0)).ravel().astype(float)

    def force(self, f: FloatArray) -> FloatArray:
        """Generalized force on the bends (2n,) of a hinge force (3n,) (Pᵀ f)."""
        return f @ self.P

    def rows(self, J: FloatArray) -> FloatArray:
        """Jacobian rows (m, 3n) in hinge angles -> (m, 2n) in bends (J P)."""
        return J @ self.P

    def matrix(self, K: FloatArray) -> FloatArray:
        """Stiffness (3n, 3n) in hinge angles -> (2n, 2n) in bends (Pᵀ K P).

        Formed by slices, not two dense products with P: each entry of Pᵀ K is one
        hinge's row or the mean of the split halves' rows, and a product with P rounds
        exactly so (its weights 1 and ½ are exact, its zeros add nothing), so the
        bytes are those of ``P.T @ K @ P``, at a fraction of the cost.
        """
        n, s = self.n, self._split
        rows = np.empty((n, 2, 3 * n))
        Kh = K.reshape(n, 3, 3 * n)
        rows[:, s] = 0.5 * (Kh[:, 0] + Kh[:, 2])
        rows[:, 1 - s] = Kh[:, 1]
        out = np.empty((2 * n, n, 2))
        Rh = rows.reshape(2 * n, n, 3)
        out[:, :, s] = 0.5 * (Rh[:, :, 0] + Rh[:, :, 2])
        out[:, :, 1 - s] = Rh[:, :, 1]
        return out.reshape(2 * n, 2 * n)


# ---------------------------------------------------------------- the bend cone
#: Clearance from the cone (rad, in |a| + |b|) below which ``project_onto_cone`` needs
#: no cosines: there cos t − cos limit > sin(limit)·1e-6, far above its 1e-12 margin.
CONE_CLEARANCE_RAD = 1e-6


def cos_tilt(a: FloatArray, b: FloatArray) -> FloatArray:
    """Cosine of each vertebra's tilt from its bends (rad)."""
    ca, cb = np.cos(a), np.cos(b)
    return (ca + cb + ca * cb - 1.0) / 2.0


def tilt_deg(q: FloatArray) -> FloatArray:
    """Tilt of each vertebra, degrees, from the bends q (2n,)."""
    qq = q.reshape(-1, 2)
    return np.degrees(np.arccos(np.clip(cos_tilt(qq[:, 0], qq[:, 1]), -1.0, 1.0)))


def cone_gradient(a: FloatArray, b: FloatArray) -> FloatArray:
    """Gradient (n, 2) of h = −cos t (h grows outward; the cone is h ≤ −cos limit)."""
    return np.column_stack([np.sin(a) * (1 + np.cos(b)) / 2, np.sin(b) * (1 + np.cos(a)) / 2])


def cone_hessian(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hessian (n, 2, 2) of h = −cos t."""
    ca, cb, sa, sb = np.cos(a), np.cos(b), np.sin(a), np.sin(b)
    H = np.empty((len(a), 2, 2))
    H[:, 0, 0] = ca * (1 + cb) / 2
    H[:, 1, 1] = cb * (1 + ca) / 2
    H[:, 0, 1] = H[:, 1, 0] = -sa * sb / 2
    return H


def project_onto_cone(q: FloatArray, limit_rad: float) -> tuple[FloatArray, BoolArray]:
    """Scale every vertebra tilted past ``limit_rad`` back onto its cone, radially.

    Returns the projected bends (2n,) and which vertebrae lie on the cone.
    """
    qq = q.reshape(-1, 2).copy()
    if not math.isfinite(limit_rad):
        return qq.ravel(), np.zeros(len(qq), dtype=bool)
    # a vertebra's tilt is at most |a| + |b| (the two rotations' angles add at most):
    # clear of the cone by CONE_CLEARANCE_RAD, none is on it or past it, and the
    # cosines below would say so (cos t - cos limit > 1e-12 there), so skip them
    if float(np.abs(qq).sum(axis=1).max(initial=0.0)) < limit_rad - CONE_CLEARANCE_RAD:
        return qq.ravel(), np.zeros(len(qq), dtype=bool)
    c_lim = math.cos(limit_rad)
    ca, cb = np.cos(qq[:, 0]), np.cos(qq[:, 1])
    c = (ca + cb + ca * cb - 1.0) / 2.0
    on = c <= c_lim + 1e-12
    out = c < c_lim
    if out.any():
        a, b = qq[out, 0], qq[out, 1]
        # Newton on the scale s of cos t(s·a, s·b) = cos limit, from the planar guess
        # (exact for a bend in one plane; three steps reach machine precision)
        s = limit_rad / np.maximum(np.hypot(a, b), 1e-300)
        for _ in range(3):
            csa, csb = np.cos(s * a), np.cos(s * b)
            g = (csa + csb + csa * csb - 1.0) / 2.0 - c_lim
            dg = -(a * np.sin(s * a) * (1 + csb) + b * np.sin(s * b) * (1 + csa)) / 2.0
            s = s - g / dg
        qq[out] *= s[:, None]
    return qq.ravel(), on


# ---------------------------------------------------------------- MuJoCo state
def kinematics(m: mujoco.MjModel, d: mujoco.MjData) -> None:
    """Body poses, centres of mass and tendons at d.qpos (the Jacobians need the COMs)."""
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_tendon(m, d)


class TendonJacobian:
    """Dense rows of MuJoCo's sparse tendon Jacobian for chosen tendons.

    Parameters
    ----------
    model : mujoco.MjModel
    tendon_ids : array_like of int
        The tendons wanted, in the order of the returned rows.
    """

    def __init__(self, model: mujoco.MjModel, tendon_ids: NDArray[np.int64]) -> None:
        ids = np.asarray(tendon_ids, dtype=np.int64).ravel()
        nnz = model.ten_J_rownnz[ids]
        adr = model.ten_J_rowadr[ids]
        self.src = np.concatenate([a + np.arange(k) for a, k in zip(adr, nnz, strict=True)])
        self.rows = np.repeat(np.arange(len(ids)), nnz)
        self.cols = model.ten_J_colind[self.src]
        self.shape = (len(ids), model.nv)

    def __call__(self, d: mujoco.MjData) -> FloatArray:
        """The rows (len(tendon_ids), nv) at d's kinematics (after ``mj_tendon``)."""
        J = np.zeros(self.shape)
        J[self.rows, self.cols] = d.ten_J[self.src]
        return J


class PoseReader:
    """Reads a :class:`Pose` out of an MjData (geometry, swing angles, flags).

    Geometry and angles are in the tracker's frame (the design's
    ``tracker_rotation_deg``; the base frame by default), as a tracker measures
    them; the buckling check compares the base-frame bend with the command's.

    Parameters
    ----------
    model : mujoco.MjModel
        Any of the simulator's models (they share the body names).
    design : RobotDesign
    jmap : JointMap
    """

    #: A settled pose whose tip is this far from the constant-curvature prediction of
    #: its command, without resting on a bend limit, has folded: flagged as buckled.
    BUCKLE_DEG = 45.0

    def __init__(self, model: mujoco.MjModel, design: RobotDesign, jmap: JointMap) -> None:
        self.design = design
        self.jmap = jmap
        n = design.n_vertebrae
        self.base_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")
        self.body_ids = np.array(
            [self.base_id]
            + [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"v{j}") for j in range(1, n + 1)]
        )
        lim = design.joint_limit_deg
        self.limit_deg = lim if lim is not None else math.inf
        self.tracker = design.tracker_matrix  # None: the tracker is the base frame
        self.tendons = design.tendon_layout
        self.n_tendons = len(self.tendons)
        self.default_routing = design.default_routing
        self.radius_mm = design.tendon_radius_mm

    def tip_rotation(self, d: mujoco.MjData) -> FloatArray:
        """Tip frame in the base frame (after kinematics)."""
        rb = d.xmat[self.base_id].reshape(3, 3)
        return rb.T @ d.xmat[self.body_ids[-1]].reshape(3, 3)

    def backbone_mm(self, d: mujoco.MjData) -> FloatArray:
        """Base and vertebra centres in the tracker's frame, mm (after kinematics)."""
        rb = d.xmat[self.base_id].reshape(3, 3)
        pts = (d.xpos[self.body_ids] - d.xpos[self.base_id]) @ rb * 1e3
        return pts if self.tracker is None else pts @ self.tracker

    def predicted_bend(self, L_mm: FloatArray) -> FloatArray:
        """The constant-curvature tip bend (α, β) of the cables' length changes, deg."""
        if self.default_routing:
            return bend_from_lengths(L_mm, self.radius_mm)
        segs = segment_bends_from_lengths(L_mm, self.tendons, self.design.segments)
        return np.asarray(segs.sum(axis=0))

    def pose(
        self,
        d: mujoco.MjData,
        q: FloatArray,
        tensions_N: FloatArray,
        L_mm: FloatArray,
        converged: bool,
        steps: int,
        *,
        unstable: bool = False,
    ) -> Pose:
        """The pose at d's kinematics, with bends q (2n,) and the given tensions.

        ``L_mm`` are the cables' length changes (after the drive), mm.
        """
        pts = self.backbone_mm(d)
        rot = self.tip_rotation(d)
        alpha, beta, axis, twist = swing_twist(
            rot if self.tracker is None else self.tracker.T @ rot
        )
        at_limit = bool(tilt_deg(q).max() >= self.limit_deg - 0.02) if q.size else False
        predicted = self.predicted_bend(L_mm)
        a_base, b_base = (alpha, beta) if self.tracker is None else swing_twist(rot)[:2]
        off = math.hypot(a_base - predicted[0], b_base - predicted[1])
        return Pose(
            alpha=alpha,
            beta=beta,
            tip_axis=axis,
            twist_deg=twist,
            tip_mm=pts[-1].copy(),
            backbone_mm=pts,
            tensions_N=np.asarray(tensions_N, dtype=float).copy(),
            converged=converged,
            steps=int(steps),
            buckled=bool(unstable or (off > self.BUCKLE_DEG and not at_limit)),
            at_bend_limit=at_limit,
            qpos=q.copy(),
        )
