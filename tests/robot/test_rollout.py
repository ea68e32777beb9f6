"""The real dynamics in MuJoCo's C rollout: the same motion as stepping in Python.

``Simulator.run`` steps a frictionless robot through ``mujoco.rollout`` (each hold in
C, the GIL released); ``Simulator._stepped`` keeps the old path (``mj_step`` per
recording interval). Both integrate the same equations from the same state and warm
start, so they agree to the last bit; the tolerance stated (and tested) is 1e-9° in
angle and 1e-9 mm / N in backbone and tensions.
"""

from __future__ import annotations

import threading

import mujoco
import numpy as np
import pytest

from continuumlab.controllers import DecoupledTransferFunction
from continuumlab.errors import SimulationError
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.dynamics import STATE_SPEC, HoldRollout
from continuumlab.robot.simulator import Simulator

#: Largest difference allowed between the rollout and step-by-step runs.
TOL = 1e-9


def _pair(segments: int) -> tuple[Simulator, Simulator]:
    design = RobotDesign.preset(segments=segments)
    stepped = Simulator(design)
    stepped._stepped = True
    return Simulator(design), stepped


@pytest.mark.parametrize("segments", [1, 2])
def test_rollout_run_equals_step_by_step(segments):
    # holds that end on the bend cone (N = 1 at 40°), off it, and a hold whose
    # length is not a multiple of the recording interval (samples across chunks)
    L = DecoupledTransferFunction()([[40.0, 0.0], [-15.0, 10.0], [0.0, 25.0]])
    fast, slow = _pair(segments)
    a = fast.run(L, hold_s=[0.31, 0.2, 0.25], record_hz=40.0)
    b = slow.run(L, hold_s=[0.31, 0.2, 0.25], record_hz=40.0)
    assert np.array_equal(a.t, b.t) and np.array_equal(a.command_index, b.command_index)
    for name in ("alpha", "beta", "twist_deg", "backbone_mm", "tensions_N", "tip_axis"):
        diff = np.abs(np.asarray(getattr(a, name)) - np.asarray(getattr(b, name))).max()
        assert diff <= TOL, (name, diff)
    assert np.abs(a.end_poses.qpos - b.end_poses.qpos).max() <= TOL
    assert np.array_equal(a.end_poses.converged, b.end_poses.converged)
    assert a.max_cone_penetration_deg == pytest.approx(b.max_cone_penetration_deg, abs=TOL)


def test_rollout_leaves_the_state_mj_step_would():
    sim = Simulator(RobotDesign.preset(segments=1))
    m = sim.model
    ref, d = mujoco.MjData(m), mujoco.MjData(m)
    ref.ctrl[:3] = d.ctrl[:3] = [-0.004, 0.002, 0.002]
    mujoco.mj_step(m, ref, nstep=300)
    roller = HoldRollout(m, d)
    states = roller.step(100, 0, 0)
    states = roller.step(200, 0, 100)
    assert states.shape == (200, mujoco.mj_stateSize(m, STATE_SPEC))
    assert np.array_equal(d.qpos, ref.qpos) and np.array_equal(d.qvel, ref.qvel)
    assert np.array_equal(d.qacc_warmstart, ref.qacc_warmstart) and d.time == ref.time
    assert np.array_equal(states[-1, 1 : 1 + m.nq], ref.qpos)


def test_rollout_blow_up_raises_never_a_reset_pose():
    # absurd, explicitly integrated joint springs: MuJoCo warns and silently resets
    sim = Simulator(RobotDesign.preset(segments=1))
    sim.model.jnt_stiffness[:] *= 1e9
    roller = HoldRollout(sim.model, mujoco.MjData(sim.model))
    roller.data.ctrl[:3] = [-0.005, 0.0025, 0.0025]
    with pytest.raises(SimulationError, match="row 3 blew up"):
        roller.step(200, 3, 0)


def test_rollout_reset_is_caught_by_the_clock_alone(monkeypatch):
    # MuJoCo's silent reset sends the clock back to 0: caught even with the warning
    # check switched off (the belt-and-braces guard of a reset MuJoCo did not count)
    import continuumlab.robot.dynamics as dynamics

    monkeypatch.setattr(dynamics, "check_health", lambda d, index, steps: None)
    sim = Simulator(RobotDesign.preset(segments=1))
    sim.model.jnt_stiffness[:] *= 1e9
    roller = HoldRollout(sim.model, mujoco.MjData(sim.model))
    roller.data.ctrl[:3] = [-0.005, 0.0025, 0.0025]
    with pytest.raises(SimulationError, match="reset or holds NaN"):
        roller.step(200, 0, 0)


def test_rollouts_on_threads_give_the_same_bytes_as_in_turn():
    L = DecoupledTransferFunction()([[20.0, 0.0], [0.0, -20.0]])
    sims = [Simulator(RobotDesign.preset(segments=n)) for n in (1, 2)]
    alone = [s.run(L, hold_s=0.2).alpha for s in sims]
    together: list = [None, None]

    def go(k: int) -> None:
        together[k] = sims[k].run(L, hold_s=0.2).alpha

    threads = [threading.Thread(target=go, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert all(np.array_equal(a, b) for a, b in zip(alone, together, strict=True))
