"""Time stepping: capstan friction in the dynamics and the damped settling fallback.

:class:`CapstanFriction` sets, before every step, the extra tension of every chord
of every tendon so that the tension falls along the tendon by e^(−σ·μ·Θ) from the
actuator (Θ the wrap summed over the holes from the base). σ is the friction state
of each tendon, a rate-independent elastic-plastic (Prandtl) law on its slide
through the base hole: σ ← clip(σ − Δℓ/x, −1, 1), i.e. +1 while the tendon is pulled
in, −1 while it is let out, in between while it sticks. The elastic slip x is
larger in the dynamics than in the static solve (``DYNAMIC_SLIP_M``), because the
law is integrated explicitly and its stiffness, μ·Θ·T/x, must stay near the
cable's for the step to be stable.

:class:`DampedSettler` is the fallback of the static solve when it stalls: the
same robot with heavy Rayleigh damping and a large step, stepped until the joint
velocities vanish (its bend cones are soft, so vertebrae resting on them pass
them by up to a few tenths of a degree).

:class:`HoldRollout` steps a frictionless robot through a held command in
MuJoCo's C rollout (``mujoco.rollout``): no Python per step, the GIL released, so
several robots step on several cores from Python threads. It starts each call
from the full physics state and warm start of its ``MjData`` and leaves the final
state there, so a sequence of calls gives the same bytes as ``mj_step`` did; a
blow-up (a MuJoCo warning, NaN, or the silent reset that sends the clock back to
zero) raises :class:`~continuumlab.errors.SimulationError` as ``check_health`` does.
Given ``settled_rad_per_s`` it rolls a hold out in checks of ``SETTLE_CHECK_S`` and
says when a whole check passed with every joint slower than that: the robot is at
rest, and ``Simulator.run`` records the rest of the hold at that state instead of
stepping it (the tolerance is stated at :data:`SETTLED_RAD_PER_S`).
"""

from __future__ import annotations

import mujoco
import numpy as np
from mujoco import rollout
from numpy.typing import NDArray

from continuumlab.errors import SimulationError
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.health import check_health
from continuumlab.robot.mjcf import Dynamics, build_mjcf, realistic_dynamics
from continuumlab.robot.statics import CapstanTendons

FloatArray = NDArray[np.float64]

#: Elastic slip of a sticking tendon in the dynamics, m.
DYNAMIC_SLIP_M = 2e-4
#: Rayleigh damping of the settling model: joint damping = a·diag(M) + b·stiffness,
#: cable damping = b·cable stiffness. Tuned (benchmarks/simulator.py) for the fewest
#: steps at N = 4 that stay within 0.05° of a tightly converged solve.
SETTLE_MASS_DAMPING_PER_S = 40.0
SETTLE_STIFFNESS_DAMPING_S = 0.03
#: Step of the settling model, s.
SETTLE_TIMESTEP_S = 0.005
#: Steps between convergence checks.
CHECK_EVERY = 5
#: Most steps rolled out in one call: bounds its state buffer (steps × state size ×
#: 8 bytes, about 2 MB per 1,000 steps at N = 8).
ROLLOUT_CHUNK_STEPS = 10_000
#: A hold of ``Simulator.run`` is at rest once no joint has moved faster than this
#: over a whole check (``SETTLE_CHECK_S``), rad/s; the rest of the hold is then
#: recorded at that state, not stepped. The motion left decays with the slowest
#: mode (about 70 ms at N = 4): under 1e-6 rad per joint, and the tip angles stay
#: within 1e-4° (the backbone within 0.01 mm) of stepping every hold in full
#: (tests/robot/test_hold_at_rest.py; benchmarks/results/dynamics.json has the sweep's).
#: A vertebra vibrating on its cone never passes the check and is stepped in full.
SETTLED_RAD_PER_S = 1e-5
#: Length of one settle check, s: longer than the slow modes' half period, so a
#: swing through zero speed at a turning point does not pass as rest.
SETTLE_CHECK_S = 0.05
#: What a rolled-out state holds: time, joint positions and velocities, actuator states.
STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS


class CapstanFriction:
    """Per-step capstan tensions of a model built with chord tendons and motors.

    Parameters
    ----------
    model : mujoco.MjModel
    design : RobotDesign
    """

    def __init__(self, model: mujoco.MjModel, design: RobotDesign) -> None:
        self.mu = design.tendon_friction_coefficient
        self.geometry = CapstanTendons(model, design)
        self.n_t = design.n_tendons
        self.sigma = np.zeros(self.n_t)
        self.last = np.full(self.n_t, np.nan)

    def reset(self) -> None:
        """Forget the friction state (a robot at rest, nothing sliding)."""
        self.sigma[:] = 0.0
        self.last[:] = np.nan

    def apply(self, d: mujoco.MjData) -> None:
        """Update σ from the slide since the last call and set the chord motors."""
        n_t = self.n_t
        ell = d.ten_length[:n_t]
        if np.isfinite(self.last).all():
            self.sigma = np.clip(self.sigma - (ell - self.last) / DYNAMIC_SLIP_M, -1.0, 1.0)
        self.last = ell.copy()
        theta = self.geometry.cumulative_wrap(d)
        tension = np.maximum(-d.actuator_force[:n_t], 0.0)
        e = np.exp(-self.sigma[:, None] * self.mu * theta)
        # motor force on a chord: −(extra tension); actuator forces are pulls < 0
        d.ctrl[n_t:] = self.geometry.chord_values(tension[:, None] * (1.0 - e))

    def step(self, m: mujoco.MjModel, d: mujoco.MjData, nstep: int) -> None:
        """``nstep`` steps with the friction forces refreshed before each."""
        for _ in range(nstep):
            mujoco.mj_kinematics(m, d)
            mujoco.mj_tendon(m, d)
            mujoco.mj_transmission(m, d)
            mujoco.mj_fwdActuation(m, d)
            self.apply(d)
            mujoco.mj_step(m, d)


class DampedSettler:
    """Heavily damped time stepping to rest (the static solve's fallback).

    Damping and inertia do not change a static equilibrium, so the settle may use
    whatever damping reaches it fastest: mass-proportional damping for the slow,
    heavy modes near the base and stiffness-proportional damping for the stiff
    cable modes, all integrated implicitly (implicitfast).
    """

    def __init__(self, design: RobotDesign, joint_order: str, tol_rad_per_s: float, max_steps: int):
        b = SETTLE_STIFFNESS_DAMPING_S
        dyn = Dynamics(
            timestep_s=SETTLE_TIMESTEP_S,
            joint_damping=b * design.joint_stiffness_Nm_per_rad,
            tendon_damping=b * design.cable_stiffness_N_per_m,
            armature=realistic_dynamics(design).armature,
            soft_limits=True,
        )
        model = mujoco.MjModel.from_xml_string(
            build_mjcf(design, dynamics=dyn, joint_order=joint_order)
        )
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        mass = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, mass)
        model.dof_damping[:] += SETTLE_MASS_DAMPING_PER_S * np.diag(mass)
        self.model = model
        self.data = mujoco.MjData(model)
        self.n_t = design.n_tendons
        self.tol = float(tol_rad_per_s)
        self.max_steps = int(max_steps)
        self.friction = (
            CapstanFriction(model, design) if design.tendon_friction_coefficient > 0 else None
        )

    def settle(self, L_mm: FloatArray, qfull0: FloatArray, index: int) -> tuple[bool, int]:
        """Step from hinge angles ``qfull0`` until at rest; returns (converged, steps).

        The final state is left in ``self.data``.
        """
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[:] = qfull0
        d.ctrl[: self.n_t] = L_mm * 1e-3
        if self.friction is not None:
            self.friction.reset()
        steps = 0
        while steps < self.max_steps:
            if self.friction is not None:
                self.friction.step(m, d, CHECK_EVERY)
            else:
                mujoco.mj_step(m, d, nstep=CHECK_EVERY)
            steps += CHECK_EVERY
            check_health(d, index, steps)
            if np.abs(d.qvel).max() < self.tol:
                return True, steps
        return False, steps


class HoldRollout:
    """A frictionless robot stepped through held commands in MuJoCo's C rollout.

    Parameters
    ----------
    model : mujoco.MjModel
        A model whose controls stay constant over a hold (no per-step Python forces,
        i.e. no capstan friction).
    data : mujoco.MjData
        The state to step from; every call leaves the final state in it (time,
        positions, velocities and the solver's warm start), exactly as
        ``mujoco.mj_step`` would.
    settled_rad_per_s : float, optional
        Joint speed below which a check counts as rest (:meth:`at_rest`); None
        rolls every hold out in one piece and never calls it rest.
    """

    def __init__(
        self, model: mujoco.MjModel, data: mujoco.MjData, settled_rad_per_s: float | None = None
    ) -> None:
        self.model = model
        self.data = data
        self._state = np.empty(mujoco.mj_stateSize(model, STATE_SPEC))
        self.settled_rad_per_s = settled_rad_per_s
        self._check_steps = max(1, round(SETTLE_CHECK_S / model.opt.timestep))
        self._qvel = slice(1 + model.nq, 1 + model.nq + model.nv)  # in a FULLPHYSICS state

    def chunk_steps(self, remaining: int) -> int:
        """Steps of the next rollout call when ``remaining`` steps of the hold are left."""
        if self.settled_rad_per_s is None:
            return min(ROLLOUT_CHUNK_STEPS, remaining)
        return min(self._check_steps, remaining)

    def at_rest(self, states: FloatArray) -> bool:
        """Whether every joint stayed slower than ``settled_rad_per_s`` through ``states``.

        Only a whole check counts: a shorter piece (the end of a hold) is never rest.
        """
        if self.settled_rad_per_s is None or len(states) < self._check_steps:
            return False
        return bool(np.abs(states[:, self._qvel]).max() < self.settled_rad_per_s)

    def skip(self, nstep: int) -> None:
        """The robot at rest for ``nstep`` steps: only the clock moves on."""
        self.data.time += nstep * self.model.opt.timestep

    def step(self, nstep: int, index: int, steps_before: int) -> FloatArray:
        """``nstep`` steps under the data's current ``ctrl``.

        Parameters
        ----------
        nstep : int
            Steps to take, ≥ 1.
        index : int
            Command row (named in the error).
        steps_before : int
            Steps already taken (named in the error).

        Returns
        -------
        ndarray of shape (nstep, nstate)
            The state (:data:`STATE_SPEC`, time first) after each step.

        Raises
        ------
        SimulationError
            MuJoCo warned, the state holds NaN, or the clock went back (MuJoCo's
            silent reset after a blown-up acceleration).
        """
        m, d = self.model, self.data
        mujoco.mj_getState(m, d, self._state, STATE_SPEC)
        t0 = float(d.time)
        # one data: the rollout runs in this thread, the GIL released while it steps
        states, _ = rollout.rollout(
            m,
            d,
            self._state[None],
            d.ctrl.copy()[None, None],
            nstep=nstep,
            initial_warmstart=d.qacc_warmstart.copy()[None],
        )
        out: FloatArray = states[0]
        check_health(d, index, steps_before + nstep)
        # a reset MuJoCo did not count (or counted in a reset data) shows in the clock
        expected = t0 + m.opt.timestep * np.arange(1, nstep + 1)
        bad = ~np.isfinite(out).all(axis=1) | (np.abs(out[:, 0] - expected) > 0.5 * m.opt.timestep)
        if bad.any():
            at = steps_before + int(np.argmax(bad)) + 1
            raise SimulationError(
                f"simulation of command row {index} blew up after {at} steps (the state was "
                "reset or holds NaN); the design is numerically unstable (too stiff or too "
                "light for the step)"
            )
        return out

    def set_state(self, scratch: mujoco.MjData, state: FloatArray) -> None:
        """Put one rolled-out ``state`` (and the data's controls) into ``scratch``."""
        mujoco.mj_setState(self.model, scratch, state, STATE_SPEC)
        scratch.ctrl[:] = self.data.ctrl
