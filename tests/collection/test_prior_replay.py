"""A residual learned against the prior replaying the collection's paths (tendon friction).

With friction the lengths that reach a target depend on the approach: the collection
approaches each row's target from the previous target on its path, a closed loop from
rest. A residual fitted to ``measured - prior(from rest)`` learns that hysteresis
(averaged over predecessors) and adds it to every command from rest. Fitted to
``measured - prior.along_paths(rows)`` it learns only what the prior's physics leaves
out. Known answer: when the prior *is* the robot, the replay reproduces the measured
lengths (the same experiment on the same robot), the residual is nothing, and the
controller is the prior's own solve from rest.
"""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.linear_model import LinearRegression

from continuumlab.collection.collect import collect
from continuumlab.collection.designs import SobolDesign
from continuumlab.collection.noise import Noise
from continuumlab.collection.prior import PriorInverse
from continuumlab.errors import ContinuumLabError, ModelError
from continuumlab.models.residual import PriorResidual
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.simulator import Simulator

BOX = (-25.0, 25.0)  # deg: within the two-segment robot's reach


@pytest.fixture(scope="module")
def friction_lab():
    design = RobotDesign.preset("tensegrity-spine", segments=2).replace(
        tendon_friction_coefficient=0.2
    )
    sim = Simulator(design)
    # solved to 0.005 deg (the replay to 0.01 deg): what remains between them is the solves'
    data = collect(sim, SobolDesign(6, BOX, BOX, seed=2), repeats=3, tol_deg=0.005,
                   noise=Noise(angle_deg=0.0, length_mm=0.0), seed=5, progress=False)  # fmt: skip
    frame = data.frame
    assert frame["reachable"].all() and frame["converged"].all()
    return sim, PriorInverse(design, name="itself", tol_deg=0.01), frame


def _lengths(frame):
    return frame[["L1", "L2", "L3"]].to_numpy(float)


def _targets(frame):
    return frame[["target_alpha", "target_beta"]].to_numpy(float)


def test_the_replay_on_the_robot_itself_reproduces_the_measured_lengths(friction_lab):
    _, prior, frame = friction_lab
    Y = _lengths(frame)
    rest = prior(_targets(frame))
    replay = prior.along_paths(frame)
    hysteresis = np.abs(Y - rest).max()
    assert hysteresis > 0.03  # mm: the approach matters on this robot
    # the same experiment on the same robot: within the solves' tolerances
    assert np.abs(Y - replay).max() < 0.2 * hysteresis
    # a frame in another row order replays row for row
    shuffled = frame.sample(frac=1.0, random_state=0)
    assert np.allclose(prior.along_paths(shuffled), replay[frame.index.get_indexer(shuffled.index)])


def test_a_residual_against_the_replay_leaves_the_prior_from_rest(friction_lab):
    sim, prior, frame = friction_lab
    X, Y, T = frame[["alpha", "beta"]].to_numpy(float), _lengths(frame), _targets(frame)
    against_rest = PriorResidual(LinearRegression(), prior).fit(X, Y)
    against_replay = PriorResidual(LinearRegression(), prior).fit(
        X, Y, prior_outputs=prior.along_paths(frame)
    )
    targets = np.unique(T, axis=0)
    rest = prior(targets)

    def from_rest_error(model):  # deg: each target commanded from rest, as a closed loop does
        reached = sim.settle_many(model.predict(targets)).angles
        return float(np.sqrt(np.mean(np.sum((reached - targets) ** 2, axis=1))))

    # the residual of the path data from rest is the hysteresis, learned and added back
    bias = np.abs(against_rest.predict(targets) - rest).max()
    assert bias > 0.02
    assert np.abs(against_replay.predict(targets) - rest).max() < 0.25 * bias
    oracle = float(np.sqrt(np.mean(np.sum((sim.settle_many(rest).angles - targets) ** 2, axis=1))))
    assert from_rest_error(against_replay) < 0.5 * from_rest_error(against_rest)
    assert from_rest_error(against_replay) < oracle + 0.5 * (from_rest_error(against_rest) - oracle)


def test_bad_prior_outputs_and_frames_are_refused(friction_lab):
    _, prior, frame = friction_lab
    X, Y = frame[["alpha", "beta"]].to_numpy(float), _lengths(frame)
    with pytest.raises(ModelError, match="prior_outputs must be finite"):
        PriorResidual(LinearRegression(), prior).fit(X, Y, prior_outputs=Y[:-1])
    with pytest.raises(ContinuumLabError, match="needs the columns step"):
        prior.along_paths(frame.drop(columns="step"))
    with pytest.raises(ContinuumLabError, match="no previous step in the frame"):
        prior.along_paths(frame[frame["step"] != 0])
