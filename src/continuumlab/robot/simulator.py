"""MuJoCo simulator of the tendon-driven continuum robot.

:class:`Simulator` builds and compiles the robot's MJCF once and answers three
questions:

``settle(L)`` / ``settle_many(L_array)``
    The static equilibrium (:class:`Pose` / :class:`Poses`) the robot comes to rest
    in under tendon length changes L. Without tendon friction the equilibrium is
    unique and independent of damping and inertia, so it is found by a quasi-Newton
    solve of the joint force balance: MuJoCo supplies the forces (springs, cable
    actuators, gravity), the stiffness is assembled analytically (joint springs,
    k·JᵀJ of every taut cable, and the exact Hessian of the gravity potential, which
    on a long horizontal arm is as large as the joint springs), bend limits are
    exact box bounds, and the solve starts from the constant-curvature prediction
    (2-11 iterations for N = 1..8). An equilibrium whose stiffness has a
    negative direction (e.g. cables saturated at ``max_tension_N`` compressing a
    soft chain, or an upright arm longer than its self-weight buckling length) is
    unstable and flagged buckled.
    With tendon friction the rest pose depends on the path: it is the quasi-static
    increment from the start state (Coulomb friction F on each tendon, opposing its
    slide from the start; a tendon that does not slide sticks), i.e. the edge of the
    friction band nearest the start. It is solved by the same quasi-Newton
    iteration, started from the frictionless equilibrium. Only if the static solve
    stalls is the robot settled dynamically, with heavy Rayleigh damping and a
    large step until the joint velocities vanish (its rest pose is checked for
    stability the same way; its bend limits are soft, so joints resting on them
    pass them by up to several degrees: an approximate answer there, several
    degrees off the exact one at N ≥ 5). ``settle_many`` runs the same
    solver over a batch, on ``threads`` threads; it returns the same bytes as
    ``settle``.
``run(commands, hold_s)``
    Real dynamics with the design's realistic damping: each command is held in
    turn and the motion recorded (:class:`Trajectory`).

A simulation that blows up (a MuJoCo warning, NaN, or the silent reset MuJoCo does
after a bad acceleration) raises :class:`SimulationError`; it never returns a
plausible-looking straight pose. A pose that did not converge, rests at a bend
limit, or folded away from the commanded bend is flagged, not hidden.

Examples
--------
>>> from continuumlab.robot.design import RobotDesign
>>> from continuumlab.robot.constant_curvature import discrete_tendon_lengths
>>> design = RobotDesign.preset("ideal", segments=1)
>>> sim = Simulator(design)
>>> L = discrete_tendon_lengths([30.0, 0.0], design.n_vertebrae, design.vertebra_spacing_mm)
>>> pose = sim.settle(L)   # the disk-chain lengths of a 30° yaw
>>> round(pose.alpha, 1), abs(round(pose.beta, 1)), pose.converged
(30.0, 0.0, True)
"""

from __future__ import annotations

import dataclasses
import math
import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import overload

import mujoco
import numpy as np
import scipy.linalg.lapack
from numpy.typing import ArrayLike, NDArray

from continuumlab.errors import CommandError, SimulationError
from continuumlab.robot.constant_curvature import bend_from_lengths
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.mjcf import _Dynamics, build_mjcf, realistic_dynamics

__all__ = ["Pose", "Poses", "SimulationError", "Simulator", "Trajectory"]

FloatArray = NDArray[np.float64]

#: Rayleigh damping of the settling model: joint damping = a·diag(M) + b·stiffness,
#: cable damping = b·cable stiffness. Tuned (benchmarks/simulator.py) for the fewest
#: steps at N = 4 that stay within 0.05° of a tightly converged solve.
_SETTLE_MASS_DAMPING_PER_S = 40.0
_SETTLE_STIFFNESS_DAMPING_S = 0.03
#: Step of the settling model, s.
_SETTLE_TIMESTEP_S = 0.005
#: Iteration budget of the quasi-Newton static solve.
_NEWTON_MAX_ITER = 150
#: Largest number of step halvings of the static solve's line search.
_LINE_SEARCH_HALVINGS = 12
#: Largest elastic slip of a sticking tendon in the static solve with friction, m.
_SLIP_M = 1e-6
#: Steps between convergence checks.
_CHECK_EVERY = 5
#: A settled pose whose tip is this far from the constant-curvature prediction of its
#: command, without resting on a bend limit, has folded: flagged as buckled.
_BUCKLE_DEG = 45.0


# ---------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class Pose:
    """The robot at rest (or at the end of a hold).

    Attributes
    ----------
    alpha, beta : float
        Tip rotation relative to the base, degrees: alpha is the y component of the
        rotation vector (positive bends toward +x), beta the x component (positive
        bends toward −y).
    tip_mm : ndarray of shape (3,)
        Tip disk centre in the base frame, mm.
    backbone_mm : ndarray of shape (n_vertebrae + 1, 3)
        Base disk and every vertebra centre in the base frame, mm.
    tensions_N : ndarray of shape (3,)
        Tendon tensions, N (≥ 0; 0 = slack).
    converged : bool
        Joint velocities fell below the tolerance.
    steps : int
        Integration steps taken.
    buckled : bool
        The robot folded away from the commanded bend (tip more than 45° from the
        constant-curvature prediction without resting on a bend limit), or the
        static solve found an unstable equilibrium (its stiffness has a negative
        direction, e.g. saturated cables compressing a soft chain): the real robot
        would buckle away from the returned pose.
    at_bend_limit : bool
        At least one joint rests on its bend limit.
    qpos : ndarray of shape (2 n_vertebrae,)
        Joint angles, rad (yaw then pitch per vertebra): the state to start from.
    """

    alpha: float
    beta: float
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
    """A batch of poses with array attributes (same meaning as :class:`Pose`).

    Attributes
    ----------
    alpha, beta : ndarray of shape (n,)
    tip_mm : ndarray of shape (n, 3)
    backbone_mm : ndarray of shape (n, n_vertebrae + 1, 3)
    tensions_N : ndarray of shape (n, 3)
    converged, buckled, at_bend_limit : ndarray of bool, shape (n,)
    steps : ndarray of int, shape (n,)
    qpos : ndarray of shape (n, 2 n_vertebrae)
    """

    alpha: FloatArray
    beta: FloatArray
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
    def __getitem__(self, i: slice) -> Poses: ...
    def __getitem__(self, i: int | slice) -> Pose | Poses:
        if isinstance(i, slice):
            return Poses(**{k: v[i] for k, v in self._fields().items()})
        return Pose(
            alpha=float(self.alpha[i]),
            beta=float(self.beta[i]),
            tip_mm=self.tip_mm[i].copy(),
            backbone_mm=self.backbone_mm[i].copy(),
            tensions_N=self.tensions_N[i].copy(),
            converged=bool(self.converged[i]),
            steps=int(self.steps[i]),
            buckled=bool(self.buckled[i]),
            at_bend_limit=bool(self.at_bend_limit[i]),
            qpos=self.qpos[i].copy(),
        )

    def _fields(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in self.__dataclass_fields__}

    @classmethod
    def _stack(cls, poses: Sequence[Pose]) -> Poses:
        return cls(
            alpha=np.array([p.alpha for p in poses], dtype=float),
            beta=np.array([p.beta for p in poses], dtype=float),
            tip_mm=np.array([p.tip_mm for p in poses], dtype=float).reshape(len(poses), 3),
            backbone_mm=np.array([p.backbone_mm for p in poses], dtype=float),
            tensions_N=np.array([p.tensions_N for p in poses], dtype=float).reshape(len(poses), 3),
            converged=np.array([p.converged for p in poses], dtype=bool),
            steps=np.array([p.steps for p in poses], dtype=np.int64),
            buckled=np.array([p.buckled for p in poses], dtype=bool),
            at_bend_limit=np.array([p.at_bend_limit for p in poses], dtype=bool),
            qpos=np.array([p.qpos for p in poses], dtype=float),
        )


@dataclass(frozen=True)
class Trajectory:
    """A recorded motion under a sequence of held commands.

    Attributes
    ----------
    t : ndarray of shape (k,)
        Time, s.
    alpha, beta : ndarray of shape (k,)
        Tip angles, degrees.
    commands : ndarray of shape (k, 3)
        The command (L1, L2, L3 in mm) active at each sample.
    command_index : ndarray of int, shape (k,)
        Row of the command schedule active at each sample.
    backbone_mm : ndarray of shape (k, n_vertebrae + 1, 3)
        Backbone points in the base frame, mm.
    tensions_N : ndarray of shape (k, 3)
        Tendon tensions, N.
    end_poses : Poses
        The pose at the end of each hold (m of them), with converged flags.
    """

    t: FloatArray
    alpha: FloatArray
    beta: FloatArray
    commands: FloatArray
    command_index: NDArray[np.int64]
    backbone_mm: FloatArray
    tensions_N: FloatArray
    end_poses: Poses

    @property
    def angles(self) -> FloatArray:
        """(alpha, beta) in degrees, shape (k, 2)."""
        return np.column_stack([self.alpha, self.beta])


# ---------------------------------------------------------------------------
# Simulator
# ---------------------------------------------------------------------------
class Simulator:
    """MuJoCo simulation of one robot design.

    Parameters
    ----------
    design : RobotDesign, optional
        The robot; default ``RobotDesign.preset("tensegrity-spine")``.
    threads : int
        Threads used by :meth:`settle_many` (results do not depend on it). The
        default is 1: up to N = 4 the quasi-Newton solve spends over 80 % of its
        time in Python, so threads contend for the GIL (measured: 2 threads ran
        at 0.4–0.6× the speed of 1). For parallel work across cores use
        processes, as ``collect(..., workers=2)`` does.
    tol_rad : float
        Convergence tolerance of the static (quasi-Newton) solve: it stops when no
        joint moves more than this per iteration, rad. The iteration's step is its
        joint velocity; tip angles are not used to judge convergence.
    tol_rad_per_s : float
        Convergence tolerance of the damped dynamic settle (the fallback when the
        static solve stalls): every joint slower than this, rad/s.
    max_steps : int
        Step budget of one settle; a pose that needs more is flagged not converged.

    Attributes
    ----------
    design : RobotDesign
    xml : str
        The MJCF of the model (realistic damping), as exported by ``export-mjcf``.
    model : mujoco.MjModel
        The compiled model with realistic damping, used by :meth:`run`.
    """

    def __init__(
        self,
        design: RobotDesign | None = None,
        *,
        threads: int = 1,
        tol_rad: float = 1e-8,
        tol_rad_per_s: float = 1e-3,
        max_steps: int = 6000,
    ) -> None:
        self.design = design if design is not None else RobotDesign.preset()
        self.threads = max(1, int(threads))
        self.tol_rad_per_s = float(tol_rad_per_s)
        self._newton_tol_rad = float(tol_rad)
        self.max_steps = int(max_steps)
        self.xml = build_mjcf(self.design)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self._settle_model = self._build_settle_model()
        self._n = self.design.n_vertebrae
        self._base_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, "base")
        self._body_ids = np.array(
            [self._base_id]
            + [
                mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, f"v{j}")
                for j in range(1, self._n + 1)
            ]
        )
        self._stroke_mm = self.design.max_stroke_mm
        # for the gravity stiffness of the static solve: each hinge's body, the mass
        # it carries, and the upper triangle (joint i proximal of joint j)
        self._dof_body = self.model.jnt_bodyid.copy()
        self._dof_subtree_mass = self.model.body_subtreemass[self._dof_body].copy()
        self._upper = np.triu(np.ones((self.model.nv, self.model.nv), dtype=bool))
        self._local = threading.local()
        lim = self.design.joint_limit_deg
        self._joint_limit_rad = math.radians(lim) if lim is not None else math.inf

    # ---------------------------------------------------------------- settle
    def _build_settle_model(self) -> mujoco.MjModel:
        """The same robot with heavy Rayleigh damping and a large step.

        Damping and inertia do not change a static equilibrium, so the settle may
        use whatever damping reaches it fastest: mass-proportional damping for the
        slow, heavy modes near the base and stiffness-proportional damping for the
        stiff cable modes, all integrated implicitly (implicitfast).
        """
        d = self.design
        b = _SETTLE_STIFFNESS_DAMPING_S
        dyn = _Dynamics(
            timestep_s=_SETTLE_TIMESTEP_S,
            joint_damping=b * d.joint_stiffness_Nm_per_rad,
            tendon_damping=b * d.cable_stiffness_N_per_m,
            armature=realistic_dynamics(d).armature,
            soft_limits=True,
        )
        model = mujoco.MjModel.from_xml_string(build_mjcf(d, _dynamics=dyn))
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        mass = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, mass)
        model.dof_damping[:] += _SETTLE_MASS_DAMPING_PER_S * np.diag(mass)
        return model

    def _data(self, which: str) -> mujoco.MjData:
        """One MjData per thread and model (MjData is not thread-safe)."""
        key = f"data_{which}"
        data = getattr(self._local, key, None)
        if data is None:
            model = self._settle_model if which == "settle" else self.model
            data = mujoco.MjData(model)
            setattr(self._local, key, data)
        return data

    def _check_commands(self, L: ArrayLike, *, single: bool) -> FloatArray:
        arr = np.asarray(L, dtype=float) if not isinstance(L, np.ndarray) else L.astype(float)
        if single:
            if arr.shape != (3,):
                raise CommandError(f"L must have shape (3,) (L1, L2, L3 in mm), got {arr.shape}")
            arr = arr[None, :]
        elif arr.ndim != 2 or arr.shape[1] != 3:
            raise CommandError(f"L must have shape (n, 3) (L1, L2, L3 in mm), got {arr.shape}")
        bad = ~np.isfinite(arr)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            raise CommandError(f"L row {row}, column L{col + 1} is not a finite number")
        over = np.abs(arr) > self._stroke_mm
        if over.any():
            row, col = np.argwhere(over)[0]
            raise CommandError(
                f"L row {row}, column L{col + 1} = {arr[row, col]:.6g} mm is outside the actuator "
                f"range ±{self._stroke_mm:g} mm (max_stroke_mm)"
            )
        return np.ascontiguousarray(arr)

    def _initial_qpos(self, L_mm: FloatArray) -> FloatArray:
        """Warm start: the constant-curvature bend of the command, spread evenly."""
        alpha, beta = bend_from_lengths(L_mm, self.design.tendon_radius_mm)
        q = np.empty(2 * self._n)
        q[0::2] = math.radians(alpha) / self._n
        q[1::2] = math.radians(beta) / self._n
        lim = 0.999 * self._joint_limit_rad
        return np.clip(q, -lim, lim)

    def _start_qpos(self, L_mm: FloatArray, start: FloatArray | None) -> FloatArray:
        if start is not None:
            return start
        if self.design.tendon_friction_N > 0:
            # with friction the rest pose depends on where the robot comes from:
            # start from the straight rest state, as the robot would
            return np.zeros(2 * self._n)
        return self._initial_qpos(L_mm)

    def _settle_one(self, L_mm: FloatArray, q0: FloatArray, index: int) -> Pose:
        if self.design.tendon_friction_N == 0:
            pose = self._settle_newton(L_mm, q0, index)
        else:
            # the frictionless equilibrium (from the constant-curvature warm start) is
            # within the friction band's width of the answer: start the friction
            # solve there; the slip is still measured from the start state q0
            free = self._settle_newton(L_mm, self._initial_qpos(L_mm), index)
            pose = None
            if free is not None:
                ell0 = self._tendon_lengths(q0)
                pose = self._settle_newton(L_mm, free.qpos, index, ell0=ell0)
                if pose is not None:
                    pose = dataclasses.replace(pose, steps=pose.steps + free.steps)
        if pose is not None:
            return pose
        # Newton stalled (tendons switching between slack and taut): settle
        # dynamically from the warm start instead
        return self._settle_dynamic(L_mm, q0, index)

    def _tendon_lengths(self, q: FloatArray) -> FloatArray:
        """Lengths of the three tendons at joint angles q, m."""
        m, d = self.model, self._data("run")
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        mujoco.mj_tendon(m, d)
        return d.ten_length.copy()

    def _settle_newton(
        self, L_mm: FloatArray, q0: FloatArray, index: int, ell0: FloatArray | None = None
    ) -> Pose | None:
        """Quasi-Newton solve of the joint force balance, with hard bend limits.

        The force f(q) = springs + cable actuators + gravity comes from MuJoCo (at
        zero velocity, without constraint forces). The stiffness is approximated
        analytically: joint springs + k·JᵀJ of every taut cable (J: the tendon's
        length Jacobian) − the tension's chord-shortening term + the gravity
        Hessian (:meth:`_gravity_stiffness`; leaving it out made the iteration
        stop contracting at N ≥ 7, where the weight's stiffness reaches the joint
        springs', and every solve fell back to time stepping). Bend limits are
        box bounds handled by an active set. Returns None if it does not converge.

        With ``ell0`` (the tendon lengths at the start state, m) tendon friction
        (Coulomb, ``tendon_friction_N``) is solved as the quasi-static increment
        from the start: each tendon's friction force is
        λ = clamp(k_s·(ℓ − ell0), −F, F), a stiff elastic-plastic slip law (k_s
        makes the elastic slip at most 1 µm) that adds λ to the tendon's tension.
        A tendon that slides ends with |λ| = F opposing its slide from the start,
        one that sticks keeps its length: the edge of the friction band nearest
        the start, as a slow motion from q0 would find it.
        """
        m = self.model
        d = self._data("run")
        nv = m.nv
        friction = self.design.tendon_friction_N if ell0 is not None else 0.0
        k_slip = 0.0
        if ell0 is not None:
            k_slip = max(100.0 * self.design.cable_stiffness_N_per_m, friction / _SLIP_M)
        mujoco.mj_resetData(m, d)
        d.ctrl[:] = L_mm * 1e-3
        lim = self._joint_limit_rad
        q = np.clip(q0, -lim, lim)
        k_joint = m.jnt_stiffness.copy()
        kp = self.design.cable_stiffness_N_per_m
        f_max = self.design.max_tension_N
        geo = self.design.vertebra_spacing_mm * 1e-3 / 4.0
        tol = self._newton_tol_rad
        was_taut = np.zeros(3, dtype=bool)
        was_stick = np.zeros(3, dtype=bool)
        gravity = np.zeros(nv)
        has_gravity = bool(np.any(m.opt.gravity != 0))
        energy = math.nan  # potential at q once known (from the line search)
        for it in range(1, _NEWTON_MAX_ITER + 1):
            # only the pipeline stages a static force balance needs (no mass matrix,
            # no constraints); qvel = 0, so the bias force is gravity alone. The
            # line search leaves the kinematics and tendons of the accepted q in d.
            if math.isnan(energy):
                d.qpos[:] = q
                self._kinematics(m, d)
                energy = self._energy(m, d, ell0, k_slip, friction)
            mujoco.mj_transmission(m, d)
            mujoco.mj_passive(m, d)
            mujoco.mj_rne(m, d, 0, gravity)
            mujoco.mj_fwdActuation(m, d)
            f = d.qfrc_passive + d.qfrc_actuator - gravity
            if not np.isfinite(f).all():
                raise SimulationError(
                    f"simulation of command row {index} blew up in the static solve (NaN force)"
                )
            J = d.ten_J.reshape(3, nv)
            tension = -d.actuator_force
            taut = (tension > 1e-9) & (tension < f_max - 1e-9)
            # a cable that was taut last iteration keeps its stiffness in K: without
            # this hysteresis the iteration cycles between slack and taut states
            stiff = taut | was_taut
            was_taut = taut
            K = (J[stiff].T * kp) @ J[stiff]
            if friction > 0:
                slip = d.ten_length - ell0
                lam = np.clip(k_slip * slip, -friction, friction)
                f = f - J.T @ lam
                stick = np.abs(k_slip * slip) < friction
                sticky = stick | was_stick
                was_stick = stick
                K += (J[sticky].T * k_slip) @ J[sticky]
                tension = tension + lam
            K[np.diag_indices(nv)] += k_joint - geo * tension.sum()
            if has_gravity:
                K += self._gravity_stiffness(d)
            # active set: a joint on its limit stays there while the force left on it
            # after the free joints have moved (its multiplier) still pushes outward;
            # judging by f alone ignores the coupling and makes the set cycle
            at_upper = q >= lim - 1e-12
            at_lower = q <= -lim + 1e-12
            free = ~(at_upper | at_lower)
            dq = self._solve_free(K, f, free)
            residual = f - K @ dq
            release = (at_upper & (residual < 0)) | (at_lower & (residual > 0))
            if release.any():
                dq = self._solve_free(K, f, free | release)
            # trust region: no joint moves more than 0.1 rad in one iteration
            big = np.abs(dq).max()
            if big > 0.1:
                dq *= 0.1 / big
            step = dq
            q_new = np.clip(q + step, -lim, lim)
            # line search on the potential energy: the piecewise stiffness (cables
            # slack, taut or saturated; joints on or off their limits) can make a
            # full step overshoot into another piece and the iteration cycle
            # between two states; halving until the energy does not rise makes
            # every iteration a descent step
            if big >= tol:
                for _ in range(_LINE_SEARCH_HALVINGS):
                    d.qpos[:] = q_new
                    self._kinematics(m, d)
                    e_new = self._energy(m, d, ell0, k_slip, friction)
                    if e_new - energy <= 1e-12 * (1.0 + abs(energy)):
                        break
                    step *= 0.5
                    q_new = np.clip(q + step, -lim, lim)
                else:  # no descent found: take the smallest step, evaluate afresh
                    e_new = math.nan
                energy = e_new
            q = q_new
            if big < tol:
                d.qpos[:] = q
                d.qvel[:] = 0
                self._check_health(d, index, it)
                free = ~((q >= lim - 1e-12) | (q <= -lim + 1e-12))
                return self._pose(m, d, L_mm, True, it, unstable=self._unstable(K, free))
        return None

    def _gravity_stiffness(self, d: mujoco.MjData) -> FloatArray:
        """Hessian of the gravity potential at d's kinematics (after ``mj_comPos``), N·m/rad.

        For the hinge chain the potential is V = −Σ m_b g·x_b. Joint i, proximal of
        (or equal to) joint j, turns j's moment arm rigidly, so

            ∂²V/∂q_i∂q_j = −(g × a_i)·(a_j × r_j)
                         = (a_i·a_j)(g·r_j) − (a_i·r_j)(g·a_j),

        with a the joint axes and r_j the mass moment (kg·m) of everything distal
        to joint j about its anchor. The weight of a long horizontal arm changes
        its stiffness by up to about M·g·ℓ per radian, as much as the joint
        springs at N = 7..8: without this term the quasi-Newton step overshoots
        and the iteration stops contracting.

        Returns
        -------
        ndarray of shape (nv, nv)
        """
        g = self.model.opt.gravity
        a = d.xaxis  # (nv, 3): one hinge per dof, in tree order
        r = self._dof_subtree_mass[:, None] * (d.subtree_com[self._dof_body] - d.xanchor)
        h = (a @ a.T) * (r @ g) - (a @ r.T) * (a @ g)  # h[i, j] exact for i <= j
        return np.where(self._upper, h, h.T)

    @staticmethod
    def _kinematics(m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """Body poses, centres of mass and tendons at d.qpos (the Jacobians need the COMs)."""
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_tendon(m, d)

    def _energy(
        self,
        m: mujoco.MjModel,
        d: mujoco.MjData,
        ell0: FloatArray | None,
        k_slip: float,
        friction: float,
    ) -> float:
        """Potential of the static solve at d's kinematics (after ``mj_tendon``), J.

        Joint springs + gravity + the cables' clamped elastic potential (the
        integral of tension over length: zero while slack, quadratic while taut,
        linear once saturated) + the friction slip's (Huber) potential.
        """
        des = self.design
        e = 0.5 * float(m.jnt_stiffness @ d.qpos**2)
        e -= float(m.body_mass @ (d.xipos @ m.opt.gravity))
        kp, t0, t_max = des.cable_stiffness_N_per_m, des.pretension_N, des.max_tension_N
        stretch = d.ten_length - m.tendon_length0 - d.ctrl
        e_slack = -t0 / kp
        e_sat = (t_max - t0) / kp
        taut = np.clip(stretch, e_slack, e_sat) - e_slack
        e += float(0.5 * kp * taut @ taut + t_max * np.maximum(stretch - e_sat, 0.0).sum())
        if ell0 is not None and friction > 0:
            x = np.abs(d.ten_length - ell0)
            x_el = friction / k_slip
            e += float(
                np.where(x < x_el, 0.5 * k_slip * x**2, friction * x - 0.5 * friction * x_el).sum()
            )
        return e

    @staticmethod
    def _solve_free(K: FloatArray, f: FloatArray, free: NDArray[np.bool_]) -> FloatArray:
        """Newton step of the free joints, with the stiffness made positive definite.

        Cables pulling hard (saturated at ``max_tension_N``, so without axial
        stiffness) load the chain in compression; their chord-shortening term can
        exceed the joint springs and make K indefinite. A plain Newton step then
        climbs the energy, away from the bend limits the cables press the joints
        onto, and never converges. Shifting K's spectrum (Levenberg) keeps every
        step a descent step; the equilibrium it finds is checked for stability
        afterwards (:meth:`_unstable`).
        """
        dq = np.zeros(len(f))
        if free.any():
            Kf = K[np.ix_(free, free)]
            _, x, info = scipy.linalg.lapack.dposv(Kf, f[free])  # Cholesky solve
            if info != 0:  # not positive definite
                lam = np.linalg.eigvalsh(Kf)
                shift = -lam[0] + 0.1 * max(abs(lam[-1]), 1e-9)
                x = np.linalg.solve(Kf + shift * np.eye(len(Kf)), f[free])
            dq[free] = x
        return dq

    @staticmethod
    def _unstable(K: FloatArray, free: NDArray[np.bool_]) -> bool:
        """Whether the stiffness of the free joints has a negative direction.

        An equilibrium there is a saddle (e.g. cables saturated at ``max_tension_N``
        compressing a soft chain): the robot would buckle away from it sideways.
        """
        if not free.any():
            return False
        _, info = scipy.linalg.lapack.dpotrf(K[np.ix_(free, free)])
        return info != 0  # the Cholesky factorisation exists iff K is positive definite

    def _settle_dynamic(self, L_mm: FloatArray, q0: FloatArray, index: int) -> Pose:
        """Heavily damped time stepping until the joint velocities vanish."""
        m = self._settle_model
        d = self._data("settle")
        mujoco.mj_resetData(m, d)
        d.qpos[:] = q0
        d.ctrl[:] = L_mm * 1e-3
        tol_v = self.tol_rad_per_s
        steps = 0
        converged = False
        while steps < self.max_steps:
            mujoco.mj_step(m, d, nstep=_CHECK_EVERY)
            steps += _CHECK_EVERY
            self._check_health(d, index, steps)
            if np.abs(d.qvel).max() < tol_v:
                converged = True
                break
        return self._pose(
            m, d, L_mm, converged, steps, unstable=self._unstable_at(L_mm, d.qpos.copy())
        )

    def _unstable_at(self, L_mm: FloatArray, q: FloatArray) -> bool:
        """Whether the rest pose q (e.g. from the damped settle) is an unstable equilibrium.

        Time stepping from a symmetric start stays on a symmetric saddle (an upright
        arm above its self-weight buckling length, commanded in one plane, never
        falls sideways): the same stiffness test as the static solve's tells it.
        Joints on or past a bend limit count as held. With tendon friction a
        sticking tendon adds stiffness this test does not know, so it is skipped
        (returns False) rather than raise false alarms.
        """
        if self.design.tendon_friction_N > 0:
            return False
        m = self.model
        d = self._data("run")
        nv = m.nv
        d.qpos[:] = q
        d.ctrl[:] = L_mm * 1e-3
        self._kinematics(m, d)
        mujoco.mj_transmission(m, d)
        mujoco.mj_fwdActuation(m, d)
        J = d.ten_J.reshape(3, nv)
        tension = -d.actuator_force
        taut = (tension > 1e-9) & (tension < self.design.max_tension_N - 1e-9)
        K = (J[taut].T * self.design.cable_stiffness_N_per_m) @ J[taut]
        geo = self.design.vertebra_spacing_mm * 1e-3 / 4.0
        K[np.diag_indices(nv)] += m.jnt_stiffness - geo * tension.sum()
        if np.any(m.opt.gravity != 0):
            K += self._gravity_stiffness(d)
        free = np.abs(q) < self._joint_limit_rad - 1e-12
        return self._unstable(K, free)

    def _check_health(self, d: mujoco.MjData, index: int, steps: int) -> None:
        warned = [
            mujoco.mjtWarning(i).name
            for i in range(len(d.warning))
            if d.warning[i].number > 0 and i != mujoco.mjtWarning.mjWARN_BADCTRL
        ]
        if d.warning[mujoco.mjtWarning.mjWARN_BADCTRL].number > 0:
            warned.append("mjWARN_BADCTRL")
        if warned or not (np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all()):
            what = ", ".join(warned) if warned else "NaN in the state"
            raise SimulationError(
                f"simulation of command row {index} blew up after {steps} steps ({what}); "
                "the design is numerically unstable (too stiff or too light for the step)"
            )

    def _pose(
        self,
        m: mujoco.MjModel,
        d: mujoco.MjData,
        L_mm: FloatArray,
        converged: bool,
        steps: int,
        *,
        unstable: bool = False,
    ) -> Pose:
        mujoco.mj_forward(m, d)
        rb = d.xmat[self._base_id].reshape(3, 3)
        pb = d.xpos[self._base_id]
        pts = (d.xpos[self._body_ids] - pb) @ rb * 1e3  # base frame, mm
        r_rel = rb.T @ d.xmat[self._body_ids[-1]].reshape(3, 3)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, r_rel.ravel())
        rotvec = np.empty(3)
        mujoco.mju_quat2Vel(rotvec, quat, 1.0)
        beta, alpha = np.degrees(rotvec[0]), np.degrees(rotvec[1])
        q = d.qpos.copy()
        at_limit = bool(np.abs(q).max() >= self._joint_limit_rad - math.radians(0.02))
        predicted = bend_from_lengths(L_mm, self.design.tendon_radius_mm)
        off = math.hypot(alpha - predicted[0], beta - predicted[1])
        return Pose(
            alpha=float(alpha),
            beta=float(beta),
            tip_mm=pts[-1].copy(),
            backbone_mm=pts,
            tensions_N=-d.actuator_force.copy(),
            converged=converged,
            steps=steps,
            buckled=bool(unstable or (off > _BUCKLE_DEG and not at_limit)),
            at_bend_limit=at_limit,
            qpos=q,
        )

    def settle(self, L: ArrayLike, start: Pose | None = None) -> Pose:
        """Static equilibrium under tendon length changes L.

        Parameters
        ----------
        L : array_like of shape (3,)
            L1, L2, L3 in mm from the straight pretensioned state (negative = pulled in).
        start : Pose, optional
            The state the robot starts from (matters with tendon friction: hysteresis).
            Default: the straight rest state (without friction the solver starts from
            the constant-curvature prediction instead, which reaches the same unique
            equilibrium faster).

        Returns
        -------
        Pose
        """
        L_mm = self._check_commands(L, single=True)[0]
        q0 = None if start is None else self._check_start(start.qpos, 1)[0]
        return self._settle_one(L_mm, self._start_qpos(L_mm, q0), 0)

    def settle_many(self, L: ArrayLike, start: Poses | None = None) -> Poses:
        """Static equilibria for many commands, on ``threads`` threads.

        Every command is solved independently from its own start, so the result
        is identical to calling :meth:`settle` on each row, whatever the threading.

        Parameters
        ----------
        L : array_like of shape (n, 3)
            Commands, mm.
        start : Poses, optional
            Start state per row (length n).

        Returns
        -------
        Poses
        """
        L_mm = self._check_commands(L, single=False)
        n = len(L_mm)
        q0 = None if start is None else self._check_start(start.qpos, n)
        starts = [self._start_qpos(L_mm[i], None if q0 is None else q0[i]) for i in range(n)]

        def work(rows: range) -> list[Pose]:
            return [self._settle_one(L_mm[i], starts[i], i) for i in rows]

        if self.threads == 1 or n < 2 * self.threads:
            poses = work(range(n))
        else:
            bounds = np.linspace(0, n, self.threads + 1).astype(int)
            chunks = [range(bounds[k], bounds[k + 1]) for k in range(self.threads)]
            with ThreadPoolExecutor(self.threads) as pool:
                poses = [p for part in pool.map(work, chunks) for p in part]
        if n == 0:
            return self._empty_poses()
        return Poses._stack(poses)

    def _empty_poses(self) -> Poses:
        nv = self._n
        return Poses(
            alpha=np.zeros(0),
            beta=np.zeros(0),
            tip_mm=np.zeros((0, 3)),
            backbone_mm=np.zeros((0, nv + 1, 3)),
            tensions_N=np.zeros((0, 3)),
            converged=np.zeros(0, bool),
            steps=np.zeros(0, np.int64),
            buckled=np.zeros(0, bool),
            at_bend_limit=np.zeros(0, bool),
            qpos=np.zeros((0, 2 * nv)),
        )

    def _check_start(self, qpos: ArrayLike, n: int) -> FloatArray:
        q = np.asarray(qpos, dtype=float).reshape(n, -1) if np.size(qpos) else np.zeros((n, 0))
        if q.shape != (n, 2 * self._n) or not np.isfinite(q).all():
            raise CommandError(
                f"start must be pose(s) of this robot ({2 * self._n} joint angles each, n={n})"
            )
        return q

    # ---------------------------------------------------------------- run
    def run(
        self,
        commands: ArrayLike,
        hold_s: float | ArrayLike = 1.0,
        record_hz: float = 50.0,
        start: Pose | None = None,
        tol_deg_per_s: float = 0.05,
    ) -> Trajectory:
        """Real dynamics under a sequence of held commands.

        Parameters
        ----------
        commands : array_like of shape (m, 3)
            L1, L2, L3 in mm, each held for ``hold_s`` in turn; the robot starts at
            rest, straight (or at ``start``) and moves through the sequence.
        hold_s : float or array_like of shape (m,)
            Hold time of each command, s.
        record_hz : float
            Sampling rate of the recording, Hz (samples at t = 0, 1/record_hz, ...).
        start : Pose, optional
            Initial shape (at rest).
        tol_deg_per_s : float
            A hold's end pose counts as converged when no joint moves faster than this.

        Returns
        -------
        Trajectory
        """
        cmds = self._check_commands(commands, single=False)
        m_cmd = len(cmds)
        holds = np.broadcast_to(np.asarray(hold_s, dtype=float), (m_cmd,)).copy()
        if not np.isfinite(holds).all() or (holds <= 0).any():
            raise CommandError("hold_s must be positive and finite for every command")
        if not (math.isfinite(record_hz) and record_hz > 0):
            raise CommandError(f"record_hz must be positive, got {record_hz!r}")
        m, d = self.model, self._data("run")
        mujoco.mj_resetData(m, d)
        if start is not None:
            d.qpos[:] = self._check_start(start.qpos, 1)[0]
        dt = m.opt.timestep
        # samples are taken every `every` steps (record_hz rounded to the step)
        every = max(1, round(1.0 / (record_hz * dt)))
        t_rec, idx_rec, frames = [], [], []
        end: list[Pose] = []
        step = 0
        tol_v = math.radians(tol_deg_per_s)

        def record(k: int) -> None:
            pose = self._pose(m, d, cmds[k], True, step)
            t_rec.append(step * dt)
            idx_rec.append(k)
            frames.append(pose)

        for k in range(m_cmd):
            d.ctrl[:] = cmds[k] * 1e-3
            n_steps = max(1, round(holds[k] / dt))
            if k == 0:
                record(0)
            done = 0
            while done < n_steps:
                chunk = min(every - step % every, n_steps - done)
                mujoco.mj_step(m, d, nstep=chunk)
                step += chunk
                done += chunk
                self._check_health(d, k, step)
                if step % every == 0:
                    record(k)
            converged = bool(np.abs(d.qvel).max() < tol_v)
            end.append(self._pose(m, d, cmds[k], converged, step))
        return Trajectory(
            t=np.array(t_rec),
            alpha=np.array([p.alpha for p in frames]),
            beta=np.array([p.beta for p in frames]),
            commands=cmds[np.array(idx_rec)],
            command_index=np.array(idx_rec, dtype=np.int64),
            backbone_mm=np.array([p.backbone_mm for p in frames]),
            tensions_N=np.array([p.tensions_N for p in frames]),
            end_poses=Poses._stack(end),
        )
