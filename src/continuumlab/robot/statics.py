"""The static solve: equilibrium of the joint force balance, with exact bend cones.

Without tendon friction the equilibrium is unique and independent of damping and
inertia, so it is found by a quasi-Newton solve of the force balance in the
vertebrae's bends (a_j, b_j): MuJoCo supplies the forces (springs, cable actuators,
gravity); the stiffness is assembled analytically (joint springs, k·JᵀJ of every
taut cable, the tension's chord-shortening term and the exact Hessian of the
gravity potential, which on a long horizontal arm is as large as the joint
springs); the bend cones are exact constraints handled by an active set (a
vertebra on its cone moves along it, with the constraint's curvature times its
multiplier in the Newton matrix, and leaves it when the multiplier turns
inward); and every step is a descent step of the potential energy (line search).

With tendon friction (capstan law, ``tendon_friction_coefficient`` μ) the tension
falls along the tendon by e^(−σ·μ·Θ), Θ the wrap angle summed over the holes from
the base, σ = +1 for a tendon sliding toward its actuator (being pulled in), −1
sliding away, in between while it sticks. The rest pose then depends on the path:
it is the quasi-static increment from the start state, σ following the slide of
each tendon from the start (a stiff elastic-plastic law, 1 µm of elastic slip),
i.e. the edge of the friction band nearest the start. Its forces have no
potential, so the line search uses the norm of the force instead.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import scipy.linalg.lapack
from numpy.typing import NDArray

from continuumlab.errors import SimulationError
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.health import check_health
from continuumlab.robot.kinematics import (
    JointMap,
    PoseReader,
    TendonJacobian,
    cone_gradient,
    cone_hessian,
    kinematics,
    project_onto_cone,
)
from continuumlab.robot.poses import Pose

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

#: Iteration budget of the quasi-Newton static solve.
NEWTON_MAX_ITER = 150
#: Largest number of step halvings of the line search.
LINE_SEARCH_HALVINGS = 12
#: Elastic slip of a sticking tendon in the static solve with friction, m.
STATIC_SLIP_M = 1e-6
#: Largest change of any bend in one iteration, rad (trust region).
TRUST_RAD = 0.1


class CapstanTendons:
    """Wrap angles and chord geometry of every tendon (models with chord tendons).

    Chord c of tendon i runs from hole c to hole c + 1 (hole 0 on the base disk);
    the tendon enters the base hole along the base's axis. The wrap at hole c is
    the angle between the tendon's direction before and after it. A tendon that
    ends before the tip has fewer chords: its rows are padded (no wrap, no length,
    a zero Jacobian) to the same (n_tendons, n) shape.
    """

    def __init__(self, model: mujoco.MjModel, design: RobotDesign) -> None:
        n = design.n_vertebrae
        self.n = n
        vps = design.vertebrae_per_segment
        ends = [(t.end_segment or design.segments) * vps for t in design.tendon_layout]
        n_t = len(ends)
        self.mask = np.arange(n)[None, :] < np.array(ends)[:, None]  # (n_t, n): chord exists
        self.full = bool(self.mask.all())
        sid = []
        for i, end in enumerate(ends):
            row = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"base_t{i + 1}")] + [
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"v{j}_t{i + 1}")
                for j in range(1, end + 1)
            ]
            sid.append(row + [row[-1]] * (n - end))  # padded with the anchor: no chord
        self.site_ids = np.array(sid)  # (n_t, n + 1)
        self.chord_jac = TendonJacobian(model, n_t + np.arange(sum(ends)))  # the chords' ids
        self.base_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "base")

    def cumulative_wrap(self, d: mujoco.MjData) -> FloatArray:
        """Θ (n_tendons, n): wrap summed from the base hole to chord c's proximal hole, rad."""
        p = d.site_xpos[self.site_ids]  # (n_t, n + 1, 3)
        u = np.diff(p, axis=1)
        n_t = len(u)
        if self.full:
            u /= np.linalg.norm(u, axis=2, keepdims=True)
        else:
            u /= np.maximum(np.linalg.norm(u, axis=2, keepdims=True), 1e-300)
        z = d.xmat[self.base_id].reshape(3, 3)[:, 2]
        before = np.concatenate([np.broadcast_to(z, (n_t, 1, 3)), u[:, :-1]], axis=1)
        wrap = np.arccos(np.clip(np.einsum("ijk,ijk->ij", before, u), -1.0, 1.0))
        if not self.full:
            wrap = np.where(self.mask, wrap, 0.0)
        return np.cumsum(wrap, axis=1)

    def chord_jacobian(self, d: mujoco.MjData) -> FloatArray:
        """∂(chord length)/∂(hinge angle), shape (n_tendons, n, nv) (zero past an anchor)."""
        J = self.chord_jac(d)
        if self.full:
            return J.reshape(len(self.mask), self.n, -1)
        out = np.zeros((*self.mask.shape, J.shape[1]))
        out[self.mask] = J
        return out

    def chord_values(self, values: FloatArray) -> FloatArray:
        """The entries (n_tendons, n) of the chords that exist, flat in the motors' order."""
        return values.ravel() if self.full else values[self.mask]


class StaticSolver:
    """Quasi-Newton static solve on a model without MuJoCo bend limits.

    Parameters
    ----------
    model : mujoco.MjModel
        Built with ``cone=False`` (the cone is exact here); with chord tendons
        when the design has tendon friction.
    design : RobotDesign
    jmap : JointMap
    reader : PoseReader
    tol_rad : float
        Stop when no bend moves more than this in an iteration, rad.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        design: RobotDesign,
        jmap: JointMap,
        reader: PoseReader,
        tol_rad: float,
    ) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.design = design
        self.jmap = jmap
        self.reader = reader
        self.tol = float(tol_rad)
        lim = design.joint_limit_deg
        self.limit_rad = math.radians(lim) if lim is not None else math.inf
        self.nv = model.nv
        self.dof_body = model.jnt_bodyid.copy()
        self.dof_subtree_mass = model.body_subtreemass[self.dof_body].copy()
        self.upper = np.triu(np.ones((model.nv, model.nv), dtype=bool))
        self.has_gravity = bool(np.any(model.opt.gravity != 0))
        self.n_t = design.n_tendons
        self.tendon_jac = TendonJacobian(model, np.arange(self.n_t))
        self.mu = design.tendon_friction_coefficient
        self.capstan = CapstanTendons(model, design) if self.mu > 0 else None
        # model constants read on every iteration, as plain arrays
        self.g = model.opt.gravity.copy()
        self.jnt_stiffness = model.jnt_stiffness.copy()
        self.body_mass = model.body_mass.copy()
        self.length0 = model.tendon_length0[: self.n_t].copy()
        # passes[i, j]: tendon i runs through vertebra j's joint (None: all do, the default)
        vps = design.vertebrae_per_segment
        ends = np.array([(t.end_segment or design.segments) * vps for t in design.tendon_layout])
        passes = np.arange(jmap.n)[None, :] < ends[:, None]
        self.passes: FloatArray | None = None if passes.all() else passes.astype(float)
        # the design's constants, read once (some are properties computed on each read)
        self.kp = float(design.cable_stiffness_N_per_m)
        self.t0 = float(design.pretension_N)
        self.t_max = float(design.max_tension_N)
        self.k_joint = float(design.joint_stiffness_Nm_per_rad)
        self.geo = design.vertebra_spacing_mm * 1e-3 / 4.0

    # ---------------------------------------------------------------- pieces
    def gravity_stiffness(self, d: mujoco.MjData) -> FloatArray:
        """Hessian of the gravity potential in hinge angles (after ``mj_comPos``), N·m/rad.

        For the hinge chain V = −Σ m_b g·x_b. Hinge i, proximal of (or equal to)
        hinge j, turns j's moment arm rigidly, so

            ∂²V/∂q_i∂q_j = (a_i·a_j)(g·r_j) − (a_i·r_j)(g·a_j),

        with a the hinge axes and r_j the mass moment (kg·m) of everything distal
        to hinge j about its anchor. Without it the quasi-Newton step overshoots
        on long horizontal arms (N = 7..8) and the iteration stops contracting.
        """
        g = self.g
        a = d.xaxis
        r = self.dof_subtree_mass[:, None] * (d.subtree_com[self.dof_body] - d.xanchor)
        h = (a @ a.T) * (r @ g) - (a @ r.T) * (a @ g)
        return np.where(self.upper, h, h.T)

    def energy(self, d: mujoco.MjData) -> float:
        """Potential at d's kinematics (after ``mj_tendon``), J: springs, gravity, cables.

        The cables' clamped elastic potential is the integral of tension over
        length: zero while slack, quadratic while taut, linear once saturated.
        """
        qpos = d.qpos
        e = 0.5 * float(self.jnt_stiffness @ (qpos * qpos))
        if self.has_gravity:
            e -= float(self.body_mass @ (d.xipos @ self.g))
        kp, t0, t_max = self.kp, self.t0, self.t_max
        n_t = self.n_t
        stretch = d.ten_length[:n_t] - self.length0 - d.ctrl[:n_t]
        e_slack, e_sat = -t0 / kp, (t_max - t0) / kp
        # min/max rather than np.clip: the same numbers (NaN too), without clip's overhead
        taut = np.minimum(np.maximum(stretch, e_slack), e_sat) - e_slack
        e += float(0.5 * kp * taut @ taut + t_max * np.maximum(stretch - e_sat, 0.0).sum())
        return e

    def forces(
        self, q: FloatArray, ell0: FloatArray | None, L_mm: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Force on the bends and its pieces at q (kinematics must be current in self.data).

        Returns f (2n,), the actuator tensions (n_t,), J in bends (n_t, 2n), the
        friction stiffness in bends (2n, 2n), and the tension at each last chord (n_t,).
        """
        m, d, nv = self.model, self.data, self.nv
        mujoco.mj_transmission(m, d)
        mujoco.mj_passive(m, d)
        gravity = np.zeros(nv)
        mujoco.mj_rne(m, d, 0, gravity)
        mujoco.mj_fwdActuation(m, d)
        f = d.qfrc_passive + d.qfrc_actuator - gravity
        n_t = self.n_t
        tension = -d.actuator_force[:n_t].copy()
        J = self.tendon_jac(d)
        k_fric = np.zeros((2 * self.jmap.n, 2 * self.jmap.n))
        tip_tension = tension.copy()
        if self.capstan is not None and ell0 is not None:
            theta = self.capstan.cumulative_wrap(d)  # (n_t, n)
            Jc = self.capstan.chord_jacobian(d)  # (n_t, n, nv)
            slip = d.ten_length[:n_t] - ell0
            sigma = np.clip(-slip / STATIC_SLIP_M, -1.0, 1.0)
            e = np.exp(-sigma[:, None] * self.mu * theta)  # (3, n)
            dT = tension[:, None] * (e - 1.0)
            f = f - np.einsum("ic,icv->v", dT, Jc)
            tip_tension = tension * e[:, -1]
            # sticking tendons: σ follows the slip, a stiff spring on the tendon length
            stick = np.abs(slip) < STATIC_SLIP_M
            if stick.any():
                g_sigma = np.einsum("ic,icv->iv", tension[:, None] * self.mu * theta * e, Jc)
                Jr = self.jmap.rows(J)
                Gr = self.jmap.rows(g_sigma)
                k_fric = (Gr[stick].T @ Jr[stick]) / STATIC_SLIP_M
                k_fric = 0.5 * (k_fric + k_fric.T)
        return self.jmap.force(f), tension, self.jmap.rows(J), k_fric, tip_tension

    def stiffness(self, tension: FloatArray, Jr: FloatArray, stiff: BoolArray) -> FloatArray:
        """Newton matrix in bends: springs, taut cables, chord shortening, gravity."""
        d = self.data
        Js = Jr if stiff.all() else Jr[stiff]
        K = (Js.T * self.kp) @ Js
        if self.passes is None:
            K.flat[:: len(K) + 1] += self.k_joint - self.geo * tension.sum()
        else:
            # the chord-shortening term of a joint counts the tendons running through it
            K.flat[:: len(K) + 1] += self.k_joint - self.geo * np.repeat(tension @ self.passes, 2)
        if self.has_gravity:
            K += self.jmap.matrix(self.gravity_stiffness(d))
        return K

    # ---------------------------------------------------------------- active set
    def basis(self, q: FloatArray, active: BoolArray) -> FloatArray | None:
        """Columns spanning the allowed motions: both bends of a free vertebra, the
        cone's tangent of one on its cone. Shape (2n, m); None when all are free."""
        if not active.any():
            return None
        n = self.jmap.n
        qq = q.reshape(n, 2)
        grad = cone_gradient(qq[:, 0], qq[:, 1])
        t = np.column_stack([-grad[:, 1], grad[:, 0]])
        t /= np.maximum(np.linalg.norm(t, axis=1, keepdims=True), 1e-300)
        n_cols = int(2 * n - active.sum())
        B = np.zeros((2 * n, n_cols))
        col = 0
        for j in range(n):
            if active[j]:
                B[2 * j : 2 * j + 2, col] = t[j]
                col += 1
            else:
                B[2 * j, col] = 1.0
                B[2 * j + 1, col + 1] = 1.0
                col += 2
        return B

    def multipliers(self, q: FloatArray, r: FloatArray) -> FloatArray:
        """Cone multipliers ν_j (n,) that balance the force r: r_j ≈ ν_j ∇h_j (≥ 0 holds)."""
        n = self.jmap.n
        qq = q.reshape(n, 2)
        grad = cone_gradient(qq[:, 0], qq[:, 1])
        rr = r.reshape(n, 2)
        return np.einsum("ij,ij->i", rr, grad) / np.maximum(
            np.einsum("ij,ij->i", grad, grad), 1e-300
        )

    def curvature(self, q: FloatArray, nu: FloatArray, active: BoolArray) -> FloatArray | float:
        """Σ ν_j ∇²h_j over the active vertebrae, as a (2n, 2n) block diagonal (0.0 if none)."""
        idx = np.flatnonzero(active)
        if idx.size == 0:
            return 0.0
        n = self.jmap.n
        qq = q.reshape(n, 2)[idx]
        H = cone_hessian(qq[:, 0], qq[:, 1]) * np.maximum(nu[idx], 0.0)[:, None, None]
        out = np.zeros((n, 2, n, 2))
        out[idx, :, idx, :] = H
        return out.reshape(2 * n, 2 * n)

    @staticmethod
    def solve_reduced(K: FloatArray, f: FloatArray, B: FloatArray | None) -> FloatArray:
        """Newton step dq = B x with (Bᵀ K B) x = Bᵀ f, K's spectrum shifted if needed.

        Cables saturated at ``max_tension_N`` load the chain in compression and can
        make K indefinite; a plain Newton step would then climb the energy. Shifting
        the spectrum (Levenberg) keeps every step a descent step; the equilibrium
        is checked for stability afterwards.
        """
        if B is not None and B.shape[1] == 0:
            return np.zeros(len(f))
        Kr = K if B is None else B.T @ K @ B
        fr = f if B is None else B.T @ f
        _, x, info = scipy.linalg.lapack.dposv(Kr, fr)
        if info != 0:
            lam = np.linalg.eigvalsh(Kr)
            shift = -lam[0] + 0.1 * max(abs(lam[-1]), 1e-9)
            x = np.linalg.solve(Kr + shift * np.eye(len(Kr)), fr)
        return np.asarray(x if B is None else B @ x)

    @staticmethod
    def unstable(K: FloatArray, B: FloatArray | None) -> bool:
        """Whether the stiffness along the allowed motions has a negative direction."""
        if B is not None and B.shape[1] == 0:
            return False
        _, info = scipy.linalg.lapack.dpotrf(K if B is None else B.T @ K @ B)
        return bool(info != 0)

    # ---------------------------------------------------------------- the solve
    def _set(self, q: FloatArray) -> None:
        d = self.data
        d.qpos[:] = self.jmap.full(q)
        kinematics(self.model, d)

    def tendon_lengths(self, q: FloatArray) -> FloatArray:
        """Lengths of the tendons (n_t,) at bends q, m."""
        self._set(q)
        return self.data.ten_length[: self.n_t].copy()

    def solve(
        self, L_mm: FloatArray, q0: FloatArray, index: int, ell0: FloatArray | None = None
    ) -> Pose | None:
        """Equilibrium under command L_mm from the bends q0; None if it does not converge.

        ``ell0`` (the tendon lengths at the start state, m) switches on the capstan
        friction, measured from that state.
        """
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.ctrl[: self.n_t] = L_mm * 1e-3
        lim = self.limit_rad
        q, active = project_onto_cone(np.asarray(q0, dtype=float), lim)
        friction = self.capstan is not None and ell0 is not None
        was_taut = np.zeros(self.n_t, dtype=bool)
        f_max = self.t_max
        merit = math.nan  # energy (frictionless) or |free force|² at q, once known
        fresh = False  # whether self.data's kinematics are those of q
        for it in range(1, NEWTON_MAX_ITER + 1):
            if not fresh:
                self._set(q)
            f, tension, Jr, k_fric, _ = self.forces(q, ell0, L_mm)
            if not np.isfinite(f).all():
                raise SimulationError(
                    f"simulation of command row {index} blew up in the static solve (NaN force)"
                )
            taut = (tension > 1e-9) & (tension < f_max - 1e-9)
            # a cable that was taut last iteration keeps its stiffness: without this
            # hysteresis the iteration cycles between slack and taut states
            stiff = taut | was_taut
            was_taut = taut
            K = self.stiffness(tension, Jr, stiff)
            if friction:
                K = K + k_fric
            if active.any():
                nu = self.multipliers(q, f)
                Kc = K + self.curvature(q, nu, active)
                B = self.basis(q, active)
                dq = self.solve_reduced(Kc, f, B)
                # a vertebra on its cone stays there while the force left on it after
                # the others have moved still pushes outward
                release = active & (self.multipliers(q, f - Kc @ dq) < 0)
                if release.any():
                    active = active & ~release
                    B = self.basis(q, active)
                    Kc = K + self.curvature(q, nu, active)
                    dq = self.solve_reduced(Kc, f, B)
            else:
                nu = np.zeros(self.jmap.n)
                Kc, B = K, None
                dq = self.solve_reduced(K, f, None)
            big = float(np.abs(dq).max()) if dq.size else 0.0
            if big > TRUST_RAD:
                dq *= TRUST_RAD / big
            if big < self.tol:
                check_health(d, index, it)
                return self.reader.pose(
                    d,
                    q,
                    tension,
                    L_mm,
                    True,
                    it,
                    unstable=self.unstable(Kc, B) and not friction,
                )
            if math.isnan(merit):
                merit = self._merit(f, B, friction)
            step = dq
            # line search: the piecewise stiffness (cables slack, taut or saturated;
            # vertebrae on or off their cones) can make a full step overshoot into
            # another piece and the iteration cycle; halving until the merit does
            # not rise makes every iteration a descent step
            for _ in range(LINE_SEARCH_HALVINGS):
                q_new, on = project_onto_cone(q + step, lim)
                self._set(q_new)
                if friction:
                    f_new = self.forces(q_new, ell0, L_mm)[0]
                    m_new = self._merit(f_new, self.basis(q_new, active | on), True)
                else:
                    m_new = self.energy(d)
                if m_new - merit <= 1e-12 * (1.0 + abs(merit)):
                    break
                step = step * 0.5
            else:  # no descent found: take the smallest step, evaluate afresh
                m_new = math.nan
            merit = m_new
            q, active = q_new, on
            fresh = True
        return None

    def unstable_at(self, L_mm: FloatArray, q: FloatArray) -> bool:
        """Whether the rest pose q (e.g. from the damped settle) is an unstable equilibrium.

        Time stepping from a symmetric start stays on a symmetric saddle (an upright
        arm above its self-weight buckling length, commanded in one plane, never
        falls sideways): the static solve's stiffness test tells it. Vertebrae on or
        past their cone count as held. With tendon friction a sticking tendon adds
        stiffness this test does not know, so it is skipped (returns False).
        """
        if self.capstan is not None:
            return False
        d = self.data
        mujoco.mj_resetData(self.model, d)
        d.ctrl[: self.n_t] = L_mm * 1e-3
        q_in, on = project_onto_cone(q, self.limit_rad)
        self._set(q)
        _, tension, Jr, _, _ = self.forces(q, None, L_mm)
        taut = (tension > 1e-9) & (tension < self.t_max - 1e-9)
        K = self.stiffness(tension, Jr, taut)
        return self.unstable(K, self.basis(q_in, on))

    def _merit(self, f: FloatArray, B: FloatArray | None, friction: bool) -> float:
        if friction:
            fr = f if B is None else B.T @ f
            return float(fr @ fr)
        return self.energy(self.data)
