"""The simulator's poses for measured commands: recordings replayed whole, in order."""

from __future__ import annotations

import numpy as np

from continuumlab.calibration.measurements import measurements
from continuumlab.calibration.simulate import PoseSimulator
from continuumlab.data.dataset import Dataset
from continuumlab.robot.simulator import Simulator
from simulated_lab import small_design


def test_rows_of_a_recording_are_replayed_with_the_whole_path():
    design = small_design(vertebrae_per_segment=3, tendon_friction_coefficient=0.3)
    s = np.linspace(0.0, 1.0, 5)
    out = np.column_stack([-8 * s, 4 * s, 4 * s])
    path = np.vstack([out, out[::-1]])  # out and back: the way back is on the band's other side
    sim, pose, truth = Simulator(design), None, []
    for L in path:
        pose = sim.settle(L, start=pose)
        truth.append([pose.alpha, pose.beta])
    truth = np.asarray(truth)
    ds = Dataset.from_arrays(truth, path, trajectory=np.zeros(10, int), step=np.arange(10))
    m = measurements(ds)
    every = PoseSimulator(m, np.arange(10)).poses([design])[0]
    np.testing.assert_allclose(every, truth, atol=1e-9)
    # some rows only (a fit that holds others out): the same poses for them
    some = np.array([1, 4, 8])
    np.testing.assert_allclose(PoseSimulator(m, some).poses([design])[0], truth[some], atol=1e-9)
    # the band is there: the same command reached from elsewhere lands elsewhere
    rest = Simulator(design).settle_many(path)
    assert np.abs(np.column_stack([rest.alpha, rest.beta]) - truth).max() > 0.01


def test_pose_columns_in_radians_are_compared_in_radians():
    design = small_design()
    L = np.random.default_rng(0).uniform(-5, 5, (12, 3))
    p = Simulator(design).settle_many(L)
    X = np.radians(np.column_stack([p.alpha, p.beta]))
    ds = Dataset.from_arrays(X, L, inputs=("yaw_rad", "pitch_rad"))
    m = measurements(ds)
    assert m.quantities == ("alpha", "beta") and m.units == ("rad", "rad")
    np.testing.assert_allclose(PoseSimulator(m, np.arange(12)).poses([design])[0], X, atol=1e-9)
