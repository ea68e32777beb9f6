"""The static solve's active set lets a vertebra leave its bend cone (default robot)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize

from continuumlab.controllers import DecoupledTransferFunction
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.kinematics import cos_tilt, project_onto_cone, tilt_deg
from continuumlab.robot.simulator import Simulator


def _scipy_rest_pose(sim: Simulator, L_mm: np.ndarray) -> tuple[np.ndarray, float]:
    """Bends (rad) and energy (J) of the minimum found by SLSQP on the simulator's own
    potential, the cones as inequality constraints, started from the straight arm."""
    solver = sim._solver()
    d = solver.data
    lim = math.radians(sim.design.joint_limit_deg)

    def setup(q):
        d.ctrl[:] = 0.0
        d.ctrl[:3] = L_mm * 1e-3
        solver._set(q)

    def energy(q):
        setup(q)
        return solver.energy(d)

    def gradient(q):
        setup(q)
        return -solver.forces(q, None, L_mm)[0]

    res = scipy.optimize.minimize(
        energy,
        np.zeros(2 * sim.design.n_vertebrae),
        jac=gradient,
        constraints=[{"type": "ineq", "fun": lambda q: cos_tilt(q[0::2], q[1::2]) - math.cos(lim)}],
        method="SLSQP",
        options={"ftol": 1e-16, "maxiter": 2000},
    )
    q = project_onto_cone(res.x, lim)[0]
    return q, energy(q)


@pytest.mark.parametrize("segments", [1, 4])
def test_vertebrae_leave_their_cones_when_the_command_relaxes(segments):
    # Bent to its limit, every vertebra sits on its cone; started from there, a
    # smaller command's rest pose has them all inside again. The solve must release
    # them as soon as the force pulls them inward (a negative cone multiplier): a
    # vertebra held on its cone moves only along it, and the solve stalls at a
    # constrained point that is no equilibrium. SLSQP from the straight arm on the
    # same energy is the independent answer.
    design = RobotDesign.preset("tensegrity-spine", segments=segments)
    sim = Simulator(design)
    ctrl = DecoupledTransferFunction()
    far = sim.settle(ctrl([30.0 * segments, 0.0]))
    assert np.allclose(tilt_deg(far.qpos), design.joint_limit_deg, atol=1e-6)
    targets = [[5.0, 0.0], [-10.0, 5.0], [15.0, -20.0]] if segments == 1 else [[40.0, -30.0]]
    for target in targets:
        L = ctrl(target)
        pose = sim.settle(L, start=far)
        q_ref, e_ref = _scipy_rest_pose(sim, L)
        solver = sim._solver()
        solver._set(q_ref)
        ref = sim.reader.pose(solver.data, q_ref, np.zeros(3), L, True, 0)
        assert pose.converged
        assert tilt_deg(pose.qpos).max() < design.joint_limit_deg - 0.1, target
        assert abs(pose.alpha - ref.alpha) < 1e-4 and abs(pose.beta - ref.beta) < 1e-4, (
            target,
            pose.angles,
            ref.angles,
        )
        solver.data.ctrl[:3] = L * 1e-3
        solver._set(pose.qpos)
        assert solver.energy(solver.data) <= e_ref + 1e-12
        # off every cone, the rest pose is a plain equilibrium: the force left on any
        # bend moves it by less than 1e-6 rad against its joint spring
        residual = np.abs(solver.forces(pose.qpos, None, L)[0]).max()
        assert residual / design.joint_stiffness_Nm_per_rad < 1e-6, residual
