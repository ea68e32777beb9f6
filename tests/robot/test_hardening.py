"""Issue 13 on the simulator: bad options and commands, limits, MuJoCo's warnings, long runs.

Every bad value raises the project's own error naming what is wrong; no pose past
a bend cone comes back as converged; MuJoCo prints nothing behind the project's back.
"""

from __future__ import annotations

import math
import warnings

import mujoco
import numpy as np
import pytest

from continuumlab.controllers import DecoupledTransferFunction
from continuumlab.errors import CommandError, DesignError, SimulationError
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.health import LIMIT_TOLERANCE_DEG, check_health
from continuumlab.robot.kinematics import tilt_deg
from continuumlab.robot.poses import Poses
from continuumlab.robot.simulator import RUN_WARN_S, Simulator
from continuumlab.robot.statics import StaticSolver

CTRL = DecoupledTransferFunction()


@pytest.fixture(scope="module")
def spine1() -> Simulator:
    return Simulator(RobotDesign.preset("tensegrity-spine", segments=1))


# ---------------------------------------------------------------- options
@pytest.mark.parametrize(
    "option, value",
    [
        ("tol_rad", 0),
        ("tol_rad", -1.0),
        ("tol_rad", math.nan),
        ("tol_rad", math.inf),
        ("tol_rad", 0.5),
        ("tol_rad", "1e-8"),
        ("tol_rad", True),
        ("tol_rad_per_s", 0.0),
        ("tol_rad_per_s", math.nan),
        ("threads", -1),
        ("threads", 0),
        ("threads", 2.5),
        ("threads", True),
        ("threads", 10**6),
        ("max_steps", 0),
        ("max_steps", -5),
        ("max_steps", 1.5e3),
        ("max_steps", "6000"),
        ("joint_order", "roll-yaw"),
        ("joint_order", None),
    ],
)
def test_bad_simulator_options_are_refused_naming_the_option(option, value):
    design = RobotDesign.preset(segments=1)
    with pytest.raises(CommandError, match=rf"^{option} must be .*, got "):
        Simulator(design, **{option: value})


@pytest.mark.parametrize("design", ["x", 3, {"segments": 2}, [RobotDesign.preset()]])
def test_simulator_needs_a_design_and_says_so(design):
    with pytest.raises(DesignError, match="needs a RobotDesign"):
        Simulator(design)


def test_tolerances_in_range_are_kept():
    sim = Simulator(
        RobotDesign.preset(segments=1), threads=2, tol_rad=1e-13, max_steps=5, tol_rad_per_s=1
    )
    assert (sim.threads, sim.tol_rad, sim.max_steps, sim.tol_rad_per_s) == (2, 1e-13, 5, 1.0)


# ---------------------------------------------------------------- commands
@pytest.mark.parametrize(
    "L, needle",
    [
        (["a", "b", "c"], "got texts"),
        (["1", "2", "3"], "got texts"),  # numbers as text are not converted
        ([True, False, True], "got booleans"),
        ([1.0, True, 0.0], "got booleans"),  # numpy would make this [1, 1, 0]
        (np.array([1.0, 2.0, None], dtype=object), "not numbers"),
        ([1j, 0, 0], "complex"),
        ([10**30, 0, 0], "not numbers"),
        (None, "not numbers"),
        ({"L1": 1.0}, "not numbers"),
        ([1.0, 2.0], r"shape \(3,\)"),
        ([[1.0, 2.0, 3.0]], r"shape \(3,\)"),
        ([np.nan, 0.0, 0.0], "not a finite number"),
    ],
)
def test_bad_commands_are_a_command_error(spine1, L, needle):
    with pytest.raises(CommandError, match=needle):
        spine1.settle(L)


@pytest.mark.parametrize(
    "L, needle",
    [
        ([[1.0, 2.0, 3.0], [1.0, 2.0]], "ragged"),
        ([["1", "2", "3"]], "texts"),
        ([[0.0, 0.0, 0.0], [0.0, False, 0.0]], "booleans"),
        (np.zeros(3), r"shape \(n, 3\)"),
        (np.zeros((2, 3, 1)), r"shape \(n, 3\)"),
    ],
)
def test_bad_command_batches_are_a_command_error(spine1, L, needle):
    with pytest.raises(CommandError, match=needle):
        spine1.settle_many(L)


def test_start_must_be_a_pose_of_this_simulator(spine1):
    pose = spine1.settle([-2.0, 1.0, 1.0])
    with pytest.raises(CommandError, match="start must be a Pose"):
        spine1.settle([0.0, 0.0, 0.0], start="straight")
    with pytest.raises(CommandError, match="start must be a Poses"):
        spine1.settle_many([[0.0, 0.0, 0.0]], start=pose)
    other = Simulator(RobotDesign.preset(segments=2)).settle([0.0, 0.0, 0.0])
    with pytest.raises(CommandError, match="pose"):
        spine1.settle([0.0, 0.0, 0.0], start=other)
    # and a proper one is taken
    batch = spine1.settle_many([[-2.0, 1.0, 1.0]])
    assert isinstance(batch, Poses)
    again = spine1.settle_many([[-2.0, 1.0, 1.0]], start=batch)
    assert np.allclose(again.angles, batch.angles, atol=1e-6)


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"hold_s": 1e12}, "hold_s must be > 0 and at most 3600 s"),
        ({"hold_s": 0.0}, "hold_s must be > 0"),
        ({"hold_s": -1.0}, "hold_s must be > 0"),
        ({"hold_s": math.nan}, "hold_s must be > 0"),
        ({"hold_s": "1"}, "hold_s must be real numbers"),
        ({"hold_s": True}, "hold_s must be real numbers"),
        ({"hold_s": [0.1, 0.1, 0.1]}, "one per command"),
        ({"record_hz": 0.0}, "record_hz must be a number"),
        ({"record_hz": 1e9}, "record_hz must be a number"),  # above the step rate
        ({"record_hz": math.nan}, "record_hz must be a number"),
        ({"tol_deg_per_s": -1.0}, "tol_deg_per_s must be a number"),
        ({"start": [0.0] * 10}, "start must be a Pose"),
    ],
)
def test_bad_run_arguments_are_refused_before_stepping(spine1, kwargs, needle):
    # refused up front: hold_s = 1e12 s would otherwise step for ever
    with pytest.raises(CommandError, match=needle):
        spine1.run([[0.0, 0.0, 0.0], [-1.0, 0.5, 0.5]], **kwargs)


def test_run_needs_a_command(spine1):
    with pytest.raises(CommandError, match="at least one command"):
        spine1.run(np.zeros((0, 3)))


def test_too_many_samples_are_refused(spine1):
    with pytest.raises(CommandError, match="samples"):
        spine1.run([[0.0, 0.0, 0.0]] * 200, hold_s=3000.0, record_hz=5000.0)


# ---------------------------------------------------------------- bend limits
def test_damped_fallback_past_the_bend_limit_is_not_converged(spine1):
    # The fallback's soft cones let a 90° command push one 24° segment to ~73° (the
    # old code called that converged). Inside the limit the fallback stays valid.
    limit = spine1.design.joint_limit_deg
    for target, inside in ((90.0, False), (10.0, True)):
        L = CTRL([target, 0.0])
        pose = spine1.settle_dynamic(L, spine1.initial_qpos(L))
        excess = tilt_deg(pose.qpos).max() - limit
        assert (excess <= LIMIT_TOLERANCE_DEG) == inside, excess
        assert pose.converged == inside
        assert pose.at_bend_limit == (not inside)


def test_stalled_static_solve_never_returns_a_pose_past_the_limit(monkeypatch):
    # a static solve that stalls (as it did with tol_rad=0) falls back to damped
    # stepping: a pose from there past a cone must come back not converged
    sim = Simulator(RobotDesign.preset(segments=1))
    monkeypatch.setattr(StaticSolver, "solve", lambda self, *args, **kwargs: None)
    targets = np.array([[90.0, 0.0], [0.0, -60.0], [45.0, 45.0], [10.0, 0.0]])
    poses = sim.settle_many(CTRL(targets))
    excess = tilt_deg(poses.qpos.ravel()).reshape(len(targets), -1).max(axis=1)
    excess -= sim.design.joint_limit_deg
    assert (excess[:3] > 1.0).all()  # the soft cones were pushed through
    assert not poses.converged[:3].any()
    assert poses.converged[3]  # 10°: inside the limit, a valid rest pose


def test_run_end_pose_past_the_limit_is_not_converged(spine1):
    # with a lax speed tolerance a hold pressed through its compliant cone would
    # count as settled; it must not count as converged
    L = CTRL([[90.0, 0.0], [10.0, 0.0]])
    traj = spine1.run(L, hold_s=0.6, tol_deg_per_s=100.0)
    end = traj.end_poses
    excess = np.array([tilt_deg(q).max() for q in end.qpos]) - spine1.design.joint_limit_deg
    assert excess[0] > LIMIT_TOLERANCE_DEG and not end.converged[0]
    assert excess[1] < 0 and end.converged[1]


# ---------------------------------------------------------------- MuJoCo's warnings
def test_mujoco_warning_goes_into_the_error_not_to_stderr(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)  # MuJoCo's default handler writes MUJOCO_LOG.TXT here
    sim = Simulator(RobotDesign.preset(segments=1))
    sim.model.jnt_stiffness[:] *= 1e9  # explicitly integrated: blows up at once
    capfd.readouterr()
    with pytest.raises(SimulationError, match=r"MuJoCo: Nan, Inf or huge value in QACC") as err:
        sim.run([[-5.0, 2.5, 2.5]], hold_s=0.2)
    assert "\n" not in str(err.value)
    out, errout = capfd.readouterr()
    assert "WARNING" not in out + errout, errout
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_a_mujoco_warning_without_a_blow_up_becomes_a_python_warning(spine1):
    handler = mujoco.get_mju_user_warning()
    assert handler is not None  # installed by the simulator
    handler("a warning about another model")
    d = mujoco.MjData(spine1.model)
    with pytest.warns(RuntimeWarning, match="MuJoCo: a warning about another model"):
        check_health(d, 0, 0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_health(d, 0, 0)  # said once


# ---------------------------------------------------------------- long runs
def _stiff_light_design() -> RobotDesign:
    # a stiff backbone on light, small disks: the fastest mode needs a 2e-7 s step
    return RobotDesign.preset(
        segments=1,
        bending_stiffness_Nm2=1e3,
        vertebra_spacing_mm=5.0,
        vertebra_mass_g=1.0,
        tendon_radius_mm=5.0,
        disk_radius_mm=5.0,
    )


def test_a_tiny_timestep_warns_with_an_estimate_before_the_run():
    sim = Simulator(_stiff_light_design())
    assert sim.timestep_s <= 3e-7
    commands = CTRL(np.zeros((38, 2)))  # the sweep's 38 holds of 1.5 s
    assert sim.estimate_run_s(1.5, 38) > RUN_WARN_S
    with warnings.catch_warnings():
        # as an error, so the test stops at the warning instead of running for an hour
        warnings.simplefilter("error", RuntimeWarning)
        with pytest.raises(RuntimeWarning, match=r"steps of 2e-07 s .* about \d"):
            sim.run(commands, hold_s=1.5)
    # the design itself is valid: its static solve does not depend on the step
    pose = sim.settle([-1.0, 0.5, 0.5])
    assert pose.converged and pose.steps < 50


def test_an_ordinary_run_does_not_warn(spine1):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        traj = spine1.run([[-2.0, 1.0, 1.0]], hold_s=0.1)
    assert spine1.estimate_run_s(1.5, 38) < RUN_WARN_S
    assert len(traj.end_poses) == 1


def test_the_public_fallback_checks_its_inputs(spine1):
    q0 = np.zeros(2 * spine1.design.n_vertebrae)
    with pytest.raises(CommandError, match="L must be real numbers"):
        spine1.settle_dynamic(["a", "b", "c"], q0)
    with pytest.raises(CommandError, match="q0 must be 10 finite bends"):
        spine1.settle_dynamic(np.zeros(3), np.zeros(4))
    with pytest.raises(CommandError, match="q0 must be real numbers"):
        spine1.settle_dynamic(np.zeros(3), ["x"] * 10)
