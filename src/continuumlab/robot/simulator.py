"""MuJoCo simulator of the tendon-driven continuum robot.

:class:`Simulator` builds and compiles the robot's MJCF once and answers:

``settle(L)`` / ``settle_many(L_array)``
    The static equilibrium (:class:`Pose` / :class:`Poses`) the robot comes to rest
    in under tendon length changes L: the quasi-Newton solve of
    :mod:`continuumlab.robot.statics` (exact bend cones, a few iterations, their
    mean per N in ``benchmarks/simulator.py``, started from the constant-curvature
    prediction). An equilibrium whose
    stiffness has a negative direction (e.g. cables saturated at ``max_tension_N``
    compressing a soft chain, or an upright arm longer than its self-weight
    buckling length) is unstable and flagged buckled. With tendon friction the rest
    pose depends on the path: it is the quasi-static increment from the start state
    (capstan law), started from the frictionless equilibrium. Only if the static
    solve stalls is the robot settled dynamically (:mod:`.dynamics`), its rest pose
    checked for stability the same way. ``settle_many`` runs the same solver over
    a batch and returns the same bytes as ``settle``.
``run(commands, hold_s)``
    Real dynamics with the design's realistic damping: each command is held in
    turn and the motion recorded (:class:`Trajectory`), with the bend cones as
    stiff MuJoCo limits and the capstan friction applied every step. Without
    friction each hold is stepped in MuJoCo's C rollout (:class:`.HoldRollout`:
    no Python per step, the GIL released, so robots on several threads share the
    cores), bit for bit the motion of stepping with ``mj_step``; once a hold is at
    rest (every joint slower than ``settled_rad_per_s`` through a check) the rest of
    it is recorded at that state instead of stepped: within 1e-4° of stepping it for
    the holds that come to rest (``benchmarks/results/dynamics.json``); a later hold
    that vibrates on its cone starts from a state 1e-8 away and, being chaotic, ends at
    another point of the same band (0.27° wide at most in that JSON).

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
>>> round(pose.alpha, 1), abs(round(pose.beta, 1)), abs(round(pose.twist_deg, 1)), pose.converged
(30.0, 0.0, 0.0, True)
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings
from concurrent.futures import ThreadPoolExecutor

import mujoco
import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.errors import CommandError, SimulationError
from continuumlab.robot.constant_curvature import bend_from_lengths, segment_bends_from_lengths
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.dynamics import (
    SETTLED_RAD_PER_S,
    CapstanFriction,
    DampedSettler,
    HoldRollout,
)
from continuumlab.robot.health import (
    LIMIT_TOLERANCE_DEG,
    capture_mujoco_warnings,
    check_health,
    limit_excess_deg,
    take_mujoco_warnings,
)
from continuumlab.robot.kinematics import (
    JointMap,
    PoseReader,
    project_onto_cone,
    tilt_deg,
)
from continuumlab.robot.mjcf import JOINT_ORDERS, build_mjcf
from continuumlab.robot.options import (
    MAX_SAMPLES,
    MAX_STEPS_RANGE,
    THREADS_RANGE,
    TOL_DEG_PER_S_RANGE,
    TOL_RAD_PER_S_RANGE,
    TOL_RAD_RANGE,
    check_choice,
    check_count,
    check_design,
    check_holds,
    check_number,
    duration_words,
)
from continuumlab.robot.poses import Pose, Poses, Trajectory
from continuumlab.robot.routing import check_commands
from continuumlab.robot.statics import StaticSolver
from continuumlab.validation import as_numbers

__all__ = ["Pose", "Poses", "SimulationError", "Simulator", "Trajectory"]

FloatArray = NDArray[np.float64]

#: ``run`` warns before it starts when it expects to take longer than this, s of wall
#: time (a ±90° sweep's time grows with the number of vertebrae and of holds).
RUN_WARN_S = 300.0
#: Steps timed to estimate the cost of one step of the real dynamics.
PROBE_STEPS = 20


class Simulator:
    """MuJoCo simulation of one robot design.

    Parameters
    ----------
    design : RobotDesign, optional
        The robot; default ``RobotDesign.preset("tensegrity-spine")``.
    threads : int
        Threads used by :meth:`settle_many`, 1 to 256 (results do not depend on it). The
        default is 1: up to N = 4 the quasi-Newton solve spends most of its time in
        Python, so threads contend for the GIL. For parallel work across cores use
        processes, as ``collect(..., workers=2)`` does.
    tol_rad : float
        Convergence tolerance of the static solve: it stops when no bend moves more
        than this per iteration, rad, 1e-15 to 1e-3.
    tol_rad_per_s : float
        Convergence tolerance of the damped dynamic settle (the fallback when the
        static solve stalls): every joint slower than this, rad/s, 1e-9 to 1.
    max_steps : int
        Step budget of one damped settle, 5 to 10⁷; a pose that needs more is flagged
        not converged.
    joint_order : {"yaw-pitch", "pitch-yaw"}
        Which bend axis the vertebra joints split around the other (the same
        mechanism to third order; a check, not a design choice).

    Raises
    ------
    DesignError
        ``design`` is not a :class:`RobotDesign`.
    CommandError
        An option is not a number (or an integer) in its range.

    Notes
    -----
    No pose past a bend limit is reported as converged: every returned pose whose
    most tilted vertebra passes its cone by more than
    :data:`~continuumlab.robot.health.LIMIT_TOLERANCE_DEG` (the static solve puts
    them on it exactly; the damped fallback and the real dynamics have compliant
    limits) comes back with ``converged=False`` (and ``at_bend_limit=True``), so that
    collections count it unusable and sweeps flag it.

    Attributes
    ----------
    design : RobotDesign
    xml : str
        The MJCF of the model (realistic damping), as exported by ``export-mjcf``.
    model : mujoco.MjModel
        The compiled model with realistic damping and the bend cones, used by :meth:`run`.
    """

    #: Step :meth:`run` in Python (``mj_step`` per recording interval) even without
    #: friction: the path before the C rollout, kept as the reference of the tests
    #: and benchmarks/dynamics.py.
    _stepped = False

    def __init__(
        self,
        design: RobotDesign | None = None,
        *,
        threads: int = 1,
        tol_rad: float = 1e-8,
        tol_rad_per_s: float = 1e-3,
        max_steps: int = 6000,
        joint_order: str = "yaw-pitch",
    ) -> None:
        self.design = check_design(design)
        self.threads = check_count("threads", threads, *THREADS_RANGE)
        self.tol_rad = check_number("tol_rad", tol_rad, *TOL_RAD_RANGE)
        self.tol_rad_per_s = check_number("tol_rad_per_s", tol_rad_per_s, *TOL_RAD_PER_S_RANGE)
        self.max_steps = check_count("max_steps", max_steps, *MAX_STEPS_RANGE)
        self.joint_order = check_choice("joint_order", joint_order, JOINT_ORDERS)
        capture_mujoco_warnings()
        self.xml = build_mjcf(self.design, joint_order=joint_order)
        self.model = mujoco.MjModel.from_xml_string(self.xml)
        self._n = self.design.n_vertebrae
        self._n_t = self.design.n_tendons
        self._drive = self.design.drive
        self.jmap = JointMap(self._n, joint_order)
        self.reader = PoseReader(self.model, self.design, self.jmap)
        self._static_model = mujoco.MjModel.from_xml_string(
            build_mjcf(self.design, joint_order=joint_order, cone=False)
        )
        self._settler_args = (self.design, joint_order, self.tol_rad_per_s, self.max_steps)
        lim = self.design.joint_limit_deg
        self._limit_rad = math.radians(lim) if lim is not None else math.inf
        self._solvers: dict[int, tuple[StaticSolver, DampedSettler | None]] = {}
        self._step_cost_s: float | None = None

    # ---------------------------------------------------------------- helpers
    def _solver(self) -> StaticSolver:
        """One solver per thread (MjData is not thread-safe)."""
        import threading

        key = threading.get_ident()
        if key not in self._solvers:
            self._solvers[key] = (
                StaticSolver(self._static_model, self.design, self.jmap, self.reader, self.tol_rad),
                None,
            )
        return self._solvers[key][0]

    def _settler(self) -> DampedSettler:
        import threading

        key = threading.get_ident()
        solver, settler = self._solvers.get(key, (self._solver(), None))
        if settler is None:
            settler = DampedSettler(*self._settler_args)
            self._solvers[key] = (solver, settler)
        return settler

    def _check_commands(self, L: ArrayLike, *, single: bool) -> FloatArray:
        """Commands (n, n_tendons) in the data's units, checked; the drive's stroke too."""
        return check_commands(L, self._drive, self.design.max_stroke_mm, single=single)

    def cable_lengths_mm(self, commands: ArrayLike) -> FloatArray:
        """The cables' length changes (mm, shaped as given) of commands in the data's units:
        the design's drive (:class:`~continuumlab.robot.routing.TendonDrive`)."""
        arr = np.asarray(commands, dtype=float)
        return np.asarray(self._drive.lengths_mm(arr), dtype=float)

    def _check_start(self, start: object, n: int, kind: type[Pose] | type[Poses]) -> FloatArray:
        if not isinstance(start, kind):
            raise CommandError(
                f"start must be a {kind.__name__} returned by this simulator, "
                f"got {type(start).__name__}"
            )
        qpos = np.asarray(start.qpos)
        if qpos.dtype.kind != "f" or qpos.size != n * 2 * self._n:
            raise CommandError(
                f"start must be pose(s) of this robot ({2 * self._n} joint angles each, n={n})"
            )
        q = qpos.astype(float).reshape(n, 2 * self._n)
        if not np.isfinite(q).all():
            raise CommandError("start holds joint angles that are not finite numbers")
        return q

    def _limit_checked(self, pose: Pose) -> Pose:
        """The pose, flagged not converged if a vertebra is past its bend cone."""
        excess = limit_excess_deg(tilt_deg(pose.qpos), self.reader.limit_deg)
        if pose.converged and excess > LIMIT_TOLERANCE_DEG:
            return dataclasses.replace(pose, converged=False)
        return pose

    def initial_qpos(self, L_mm: FloatArray) -> FloatArray:
        """Warm start (2n,): the constant-curvature bend of the cables' lengths L_mm (mm).

        The default routing: the tip bend spread evenly over every vertebra. Any
        other: each segment's own bend (:func:`segment_bends_from_lengths`, the
        least-squares bends of minimum norm) spread over its vertebrae.
        """
        q = np.empty(2 * self._n)
        if self.design.default_routing:
            alpha, beta = bend_from_lengths(L_mm, self.design.tendon_radius_mm)
            q[0::2] = math.radians(alpha) / self._n
            q[1::2] = math.radians(beta) / self._n
        else:
            vps = self.design.vertebrae_per_segment
            segs = segment_bends_from_lengths(L_mm, self.design.tendon_layout, self.design.segments)
            per = np.radians(np.repeat(segs, vps, axis=0)) / vps  # (n, 2)
            q[:] = per.ravel()
        return project_onto_cone(q, 0.999 * self._limit_rad)[0]

    def _start_qpos(self, L_mm: FloatArray, start: FloatArray | None) -> FloatArray:
        """Start bends for cable lengths L_mm (mm): ``start``, rest, or the warm start."""
        if start is not None:
            return start
        if self.design.tendon_friction_coefficient > 0:
            # with friction the rest pose depends on where the robot comes from:
            # start from the straight rest state, as the robot would
            return np.zeros(2 * self._n)
        return self.initial_qpos(L_mm)

    # ---------------------------------------------------------------- settle
    def _settle_one(self, L_mm: FloatArray, q0: FloatArray, index: int) -> Pose:
        solver = self._solver()
        pose: Pose | None
        if self.design.tendon_friction_coefficient == 0:
            pose = solver.solve(L_mm, q0, index)
        else:
            # the frictionless equilibrium is within the friction band's width of
            # the answer: start there; the slide is measured from the start state q0
            free = solver.solve(L_mm, self.initial_qpos(L_mm), index)
            pose = None
            if free is not None:
                ell0 = solver.tendon_lengths(q0)
                pose = solver.solve(L_mm, free.qpos, index, ell0=ell0)
                if pose is not None:
                    pose = dataclasses.replace(pose, steps=pose.steps + free.steps)
        if pose is not None:
            return self._limit_checked(pose)
        # the static solve stalled (tendons switching between slack and taut):
        # settle dynamically from the start instead
        return self._settle_dynamic(L_mm, q0, index)

    def settle_dynamic(self, L_mm: FloatArray, q0: FloatArray, index: int = 0) -> Pose:
        """Heavily damped time stepping from bends q0 until the joints stop (the fallback).

        ``L_mm`` is one command in the data's units (as :meth:`settle`). Its bend
        cones are soft: a pose that comes to rest past one by more than
        :data:`~continuumlab.robot.health.LIMIT_TOLERANCE_DEG` is not the robot's rest
        state and comes back with ``converged=False``.
        """
        L_mm = self._check_commands(L_mm, single=True)[0]
        q0 = as_numbers(q0, "q0", f"({2 * self._n} bends in rad)")
        if q0.shape != (2 * self._n,) or not np.isfinite(q0).all():
            raise CommandError(f"q0 must be {2 * self._n} finite bends (rad), got shape {q0.shape}")
        return self._settle_dynamic(self._drive.lengths_mm(L_mm), q0, index)

    def _settle_dynamic(self, L_mm: FloatArray, q0: FloatArray, index: int) -> Pose:
        """:meth:`settle_dynamic` for the cables' lengths L_mm (mm), arguments checked."""
        settler = self._settler()
        converged, steps = settler.settle(L_mm, self.jmap.full(q0), index)
        d = settler.data
        mujoco.mj_forward(settler.model, d)
        q = self.jmap.bends(d.qpos.copy())
        unstable = self._solver().unstable_at(L_mm, q)
        pose = self.reader.pose(
            d, q, -d.actuator_force[: self._n_t], L_mm, converged, steps, unstable=unstable
        )
        return self._limit_checked(pose)

    def settle(self, L: ArrayLike, start: Pose | None = None) -> Pose:
        """Static equilibrium under tendon length changes L.

        Parameters
        ----------
        L : array_like of shape (n_tendons,)
            L1, L2, L3 (one per tendon) in mm from the straight pretensioned state
            (negative = pulled in), or in the data's units when the design's tendons
            have a spool scale, offset or slack (applied here: the cables get
            :meth:`cable_lengths_mm`).
        start : Pose, optional
            The state the robot starts from (matters with tendon friction: hysteresis).
            Default: the straight rest state (without friction the solver starts from
            the constant-curvature prediction instead, which reaches the same unique
            equilibrium faster).

        Returns
        -------
        Pose
        """
        L_mm = self._drive.lengths_mm(self._check_commands(L, single=True)[0])
        q0 = None if start is None else self._check_start(start, 1, Pose)[0]
        return self._settle_one(L_mm, self._start_qpos(L_mm, q0), 0)

    def settle_many(self, L: ArrayLike, start: Poses | None = None) -> Poses:
        """Static equilibria for many commands, on ``threads`` threads.

        Every command is solved independently from its own start, so the result
        is identical to calling :meth:`settle` on each row, whatever the threading.

        Parameters
        ----------
        L : array_like of shape (n, n_tendons)
            Commands, mm (or the data's units: see :meth:`settle`).
        start : Poses, optional
            Start state per row (length n).

        Returns
        -------
        Poses
        """
        L_mm = self._drive.lengths_mm(self._check_commands(L, single=False))
        n = len(L_mm)
        q0 = None if start is None else self._check_start(start, n, Poses)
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
            return Poses.stack([], template=self._rest_pose())
        return Poses.stack(poses)

    def _rest_pose(self) -> Pose:
        """The straight state, read without solving (shapes for an empty batch)."""
        m = self.model
        d = mujoco.MjData(m)
        mujoco.mj_forward(m, d)
        zeros = np.zeros(self._n_t)
        return self.reader.pose(d, np.zeros(2 * self._n), zeros, zeros, True, 0)

    # ---------------------------------------------------------------- run
    @property
    def timestep_s(self) -> float:
        """Step of the real dynamics (:meth:`run`), s: set by the design's fastest mode."""
        return float(self.model.opt.timestep)

    def step_cost_s(self) -> float:
        """Wall time of one step of the real dynamics on this machine, s (timed once)."""
        if self._step_cost_s is None:
            m = self.model
            d = mujoco.MjData(m)
            friction = (
                CapstanFriction(m, self.design) if self.design.tendon_friction_coefficient else None
            )
            t0 = time.perf_counter()
            if friction is not None:
                friction.step(m, d, PROBE_STEPS)
            else:
                mujoco.mj_step(m, d, nstep=PROBE_STEPS)
            self._step_cost_s = (time.perf_counter() - t0) / PROBE_STEPS
            # a design that blows up says so in its own run, for its own command row
            take_mujoco_warnings()
        return self._step_cost_s

    def estimate_run_s(self, hold_s: float | ArrayLike, n_commands: int = 1) -> float:
        """Expected wall time of :meth:`run` for ``n_commands`` holds of ``hold_s``, s."""
        holds = check_holds(hold_s, check_count("n_commands", n_commands, 1, 10**9))
        dt = self.timestep_s
        steps = sum(max(1, round(h / dt)) for h in holds)
        return steps * self.step_cost_s()

    def _warn_if_slow(self, n_steps: int, simulated_s: float) -> None:
        """Warn before a run expected to take more than :data:`RUN_WARN_S` of wall time."""
        cost = self.step_cost_s()
        expected = n_steps * cost
        if expected <= RUN_WARN_S:
            return
        warnings.warn(
            f"Simulator.run: {simulated_s:g} s of motion takes {n_steps:.3g} steps of "
            f"{self.timestep_s:.3g} s (the step resolves the design's fastest mode: cable "
            f"stiffness and joint stiffness against the tip disk's inertia), about "
            f"{duration_words(expected)} at {cost * 1e6:.3g} µs per step; shorten hold_s, or use "
            "settle() for rest poses (the static solve does not depend on the step)",
            RuntimeWarning,
            stacklevel=3,
        )

    def run(
        self,
        commands: ArrayLike,
        hold_s: float | ArrayLike = 1.0,
        record_hz: float = 50.0,
        start: Pose | None = None,
        tol_deg_per_s: float = 0.05,
        settled_rad_per_s: float | None = SETTLED_RAD_PER_S,
    ) -> Trajectory:
        """Real dynamics under a sequence of held commands.

        Parameters
        ----------
        commands : array_like of shape (m, n_tendons)
            L1, L2, L3 (one per tendon) in mm or the data's units (see :meth:`settle`),
            each held for ``hold_s`` in turn; the robot starts at
            rest, straight (or at ``start``) and moves through the sequence.
        hold_s : float or array_like of shape (m,)
            Hold time of each command, s.
        record_hz : float
            Sampling rate of the recording, Hz (samples at t = 0, 1/record_hz, ...).
        start : Pose, optional
            Initial shape (at rest).
        tol_deg_per_s : float
            A hold's end pose counts as converged when no joint moves faster than this.
        settled_rad_per_s : float or None
            Without friction, a hold whose joints all stayed slower than this (rad/s)
            through a check of :data:`~.dynamics.SETTLE_CHECK_S` is at rest: the rest
            of it is recorded at that state, not stepped (tip angles within 1e-4° of
            stepping in full at the default :data:`~.dynamics.SETTLED_RAD_PER_S` on the
            default robot, whose slowest mode is about 70 ms: the motion left out is about
            the speed times that time constant, so a design with much slower modes needs a
            lower threshold). None steps every hold in full.

        Returns
        -------
        Trajectory
        """
        cmds = self._check_commands(commands, single=False)
        cables = self._drive.lengths_mm(cmds)  # what the actuators hold, mm
        m_cmd = len(cmds)
        if m_cmd == 0:
            raise CommandError("commands must hold at least one command (shape (m, 3), m >= 1)")
        m = self.model
        dt = m.opt.timestep
        holds = check_holds(hold_s, m_cmd)
        record_hz = check_number("record_hz", record_hz, 1e-6, 1.0 / dt)
        tol_deg_per_s = check_number("tol_deg_per_s", tol_deg_per_s, *TOL_DEG_PER_S_RANGE)
        settled = settled_rad_per_s
        if settled is not None:
            settled = check_number("settled_rad_per_s", settled, *TOL_RAD_PER_S_RANGE)
        q_start = None if start is None else self._check_start(start, 1, Pose)[0]
        every = max(1, round(1.0 / (record_hz * dt)))  # steps between samples
        n_steps_total = int(sum(max(1, round(h / dt)) for h in holds))
        if n_steps_total // every + 1 > MAX_SAMPLES:
            raise CommandError(
                f"run would record {n_steps_total // every + 1} samples (more than "
                f"{MAX_SAMPLES}); lower record_hz ({record_hz:g} Hz) or shorten hold_s"
            )
        self._warn_if_slow(n_steps_total, float(holds.sum()))
        d = mujoco.MjData(m)
        if q_start is not None:
            d.qpos[:] = self.jmap.full(q_start)
        friction = (
            CapstanFriction(m, self.design) if self.design.tendon_friction_coefficient else None
        )
        # without friction the controls are constant over a hold: MuJoCo's C rollout
        # steps it (no Python per step, the GIL released); the capstan law needs
        # Python before every step
        roller = HoldRollout(m, d, settled) if friction is None and not self._stepped else None
        scratch = mujoco.MjData(m)  # a rolled-out state is read here
        t_rec: list[float] = []
        idx_rec: list[int] = []
        frames: list[Pose] = []
        end: list[Pose] = []
        step = 0
        tol_v = math.radians(tol_deg_per_s)
        limit = self.reader.limit_deg
        penetration = 0.0

        def now(k: int, converged: bool, dd: mujoco.MjData = d) -> Pose:
            mujoco.mj_forward(m, dd)
            q = self.jmap.bends(dd.qpos.copy())
            return self.reader.pose(
                dd, q, -dd.actuator_force[: self._n_t], cables[k], converged, step
            )

        def record(k: int, dd: mujoco.MjData) -> None:
            nonlocal penetration
            pose = now(k, True, dd)
            frames.append(pose)
            t_rec.append(step * dt)
            idx_rec.append(k)
            if math.isfinite(limit):
                penetration = max(penetration, float(tilt_deg(pose.qpos).max() - limit))

        for k in range(m_cmd):
            d.ctrl[: self._n_t] = cables[k] * 1e-3
            n_steps = max(1, round(holds[k] / dt))
            if k == 0:
                frames.append(now(0, True))
                t_rec.append(0.0)
                idx_rec.append(0)
            done = 0
            while done < n_steps:
                if roller is not None:
                    chunk = roller.chunk_steps(n_steps - done)
                    states = roller.step(chunk, k, step)
                    if roller.at_rest(states) and done + chunk < n_steps:
                        # at rest: the rest of the hold is recorded at this state (a
                        # broadcast view: an hour's hold must not copy the state per step)
                        roller.skip(n_steps - done - chunk)
                        chunk = n_steps - done
                        states = np.broadcast_to(states[-1], (chunk, states.shape[1]))
                    base = step
                    # the samples inside the chunk: global steps that are multiples of every
                    for i in range(every - base % every - 1, chunk, every):
                        roller.set_state(scratch, states[i])
                        step = base + i + 1
                        record(k, scratch)
                    step = base + chunk
                    done += chunk
                    continue
                chunk = min(every - step % every, n_steps - done)
                if friction is not None:
                    friction.step(m, d, chunk)
                else:
                    mujoco.mj_step(m, d, nstep=chunk)
                step += chunk
                done += chunk
                check_health(d, k, step)
                if step % every == 0:
                    record(k, d)
            converged = bool(np.abs(d.qvel).max() < tol_v)
            end.append(self._limit_checked(now(k, converged)))
        return Trajectory(
            t=np.array(t_rec),
            alpha=np.array([p.alpha for p in frames]),
            beta=np.array([p.beta for p in frames]),
            tip_axis=np.array([p.tip_axis for p in frames]),
            twist_deg=np.array([p.twist_deg for p in frames]),
            commands=cmds[np.array(idx_rec)],
            command_index=np.array(idx_rec, dtype=np.int64),
            backbone_mm=np.array([p.backbone_mm for p in frames]),
            tensions_N=np.array([p.tensions_N for p in frames]),
            end_poses=Poses.stack(end),
            max_cone_penetration_deg=max(0.0, penetration),
        )
