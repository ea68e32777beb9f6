"""A hold at rest is recorded, not stepped: the same motion as stepping it in full.

``Simulator.run`` (without friction) rolls each hold out in checks of
``SETTLE_CHECK_S``; once every joint stayed slower than ``settled_rad_per_s``
through a whole check, the rest of the hold is recorded at that state. What it
leaves out is the decay of the motion left, so the tolerance against stepping every
hold in full (``settled_rad_per_s=None``) is stated and tested here: 1e-4° in the
tip angles, 0.01 mm in the backbone and 1e-3 N in the tensions, the same flags.

A hold that never comes to rest (a vertebra pressed onto its bend cone vibrates in a
limit cycle; flagged ``converged=False``) is stepped in full, but it starts from a
state that differs by the motion left out before it, and the limit cycle forgets
where it started: its end sample is another point of the same cycle. There the
tolerance is the cycle's band (0.43° wide at N = 1): the end pose lies in the band
that stepping in full sweeps through, and the band is the same.
"""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.controllers import DecoupledTransferFunction
from continuumlab.errors import CommandError
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.dynamics import SETTLED_RAD_PER_S
from continuumlab.robot.simulator import Simulator

ANGLE_TOL_DEG = 1e-4
LENGTH_TOL_MM = 1e-2
TENSION_TOL_N = 1e-3


@pytest.mark.parametrize("segments", [1, 2])
def test_rest_recorded_matches_stepping_in_full(segments):
    # off the bend cone (each hold comes to rest well within its second), back to
    # straight, and a hold past the cone at N = 1 (a vertebra pressed onto it)
    L = DecoupledTransferFunction()([[-20.0, 10.0], [0.0, 0.0], [35.0, -5.0], [60.0, 0.0]])
    sim = Simulator(RobotDesign.preset(segments=segments))
    early = sim.run(L, hold_s=1.0, record_hz=50.0)
    full = sim.run(L, hold_s=1.0, record_hz=50.0, settled_rad_per_s=None)
    assert np.array_equal(early.t, full.t)
    assert np.array_equal(early.command_index, full.command_index)
    for name, tol in (
        ("alpha", ANGLE_TOL_DEG),
        ("beta", ANGLE_TOL_DEG),
        ("twist_deg", ANGLE_TOL_DEG),
        ("backbone_mm", LENGTH_TOL_MM),
        ("tensions_N", TENSION_TOL_N),
    ):
        diff = np.abs(np.asarray(getattr(early, name)) - np.asarray(getattr(full, name))).max()
        assert diff <= tol, (name, diff)
    assert np.abs(early.end_poses.angles - full.end_poses.angles).max() <= ANGLE_TOL_DEG
    assert np.array_equal(early.end_poses.converged, full.end_poses.converged)
    assert np.array_equal(early.end_poses.at_bend_limit, full.end_poses.at_bend_limit)
    # the first hold did come to rest early: its last samples are one recorded state
    first = early.command_index == 0
    assert early.alpha[first][-1] == early.alpha[first][-2]
    assert full.alpha[first][-1] != full.alpha[first][-2]


def test_rest_threshold_is_checked():
    sim = Simulator(RobotDesign.preset(segments=1))
    with pytest.raises(CommandError, match="settled_rad_per_s"):
        sim.run([[0.0, 0.0, 0.0]], hold_s=0.1, settled_rad_per_s=0.0)


def test_default_threshold_is_below_the_converged_speed():
    # rest must be far stricter than the end pose's convergence test (0.05°/s)
    assert SETTLED_RAD_PER_S < np.radians(0.05) / 10


def test_a_hold_vibrating_on_the_cone_ends_in_the_same_band():
    # N = 1: 20° pitch comes to rest; 30° and 40° press the vertebrae onto their cone
    # and vibrate there (the validation sweep's rows that move)
    L = DecoupledTransferFunction()([[0.0, 20.0], [0.0, 30.0], [0.0, 40.0]])
    sim = Simulator(RobotDesign.preset(segments=1))
    early = sim.run(L, hold_s=1.5, record_hz=500.0)
    full = sim.run(L, hold_s=1.5, record_hz=500.0, settled_rad_per_s=None)
    assert early.end_poses.converged[0] and not full.end_poses.converged[1:].any()
    assert np.array_equal(early.end_poses.converged, full.end_poses.converged)
    for k in (1, 2):

        def band(traj, k=k):
            last = (traj.command_index == k) & (traj.t >= traj.t[traj.command_index == k][-1] - 0.5)
            return traj.beta[last].min(), traj.beta[last].max()

        (lo, hi), (lo_e, hi_e) = band(full), band(early)
        assert hi - lo > 0.05  # it does vibrate: a band, not a rest pose
        assert abs(lo_e - lo) <= 0.01 and abs(hi_e - hi) <= 0.01
        assert lo - 0.01 <= early.end_poses.beta[k] <= hi + 0.01
