"""The low-R² warning says which direction the data can teach (evaluate/diagnostics.py)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from continuumlab.data.dataset import Dataset
from continuumlab.evaluate.diagnostics import diagnose, direction_scores

POSE, COMMANDS = ("alpha", "beta"), ("L1", "L2", "L3")
RNG = np.random.default_rng(3)
N = 400


def _poses():
    return RNG.uniform(-60, 60, (N, 2))


def _slack_commands(pose):
    """Many commands per pose: the decoupled lengths plus a common slack of ±30 mm that
    moves no pose (the tendons pulled in together). Pose -> commands is not a function."""
    a, b = pose[:, 0], pose[:, 1]
    base = np.c_[a / 1.5, b / 1.732 - a / 3, -b / 1.732 - a / 3]
    return base + RNG.uniform(-30, 30, (len(pose), 1))


def _low_board(r2=0.3):
    return SimpleNamespace(rows=[{"model": "RF", "r2": r2}])


def _warning(X, Y, inputs, outputs, r2=0.3):
    data = Dataset.from_arrays(X, Y, inputs=inputs, outputs=outputs)
    notes = diagnose(_low_board(r2), data, X, Y, np.arange(len(X)))
    assert len(notes) == 1 and notes[0].startswith("warning: the best model (RF) explains")
    return notes[0]


def test_many_commands_per_pose_the_forward_direction_is_learnable():
    # (b) the inverse (pose -> commands) run on a many-to-one map: the slack is
    # unpredictable, but the pose follows from the commands
    pose = _poses()
    L = _slack_commands(pose)
    given, reverse = direction_scores(pose, L, np.arange(N))
    assert given < 0.8 <= reverse
    text = _warning(pose, L, POSE, COMMANDS)
    assert "the other direction is learnable" in text
    assert "learn L1, L2, L3 -> alpha, beta (--direction forward)" in text


def test_poses_that_share_commands_the_inverse_direction_is_learnable():
    # (a) the forward direction (commands -> pose) run where the commands do not tell
    # the sign of the yaw (a mirror-symmetric robot): the pose does fix the commands
    pose = _poses()
    a, b = np.abs(pose[:, 0]), pose[:, 1]
    L = np.c_[a / 1.5, b / 1.732 - a / 3, -b / 1.732 - a / 3]
    text = _warning(L, pose, COMMANDS, POSE)
    assert "the other direction is learnable" in text
    assert "learn alpha, beta -> L1, L2, L3 (--direction inverse)" in text


def test_other_column_names_are_told_to_swap_inputs_and_outputs():
    pose = _poses()
    L = _slack_commands(pose)
    text = _warning(pose, L, ("x_mm", "y_mm"), ("d1", "d2", "d3"))
    assert "learn d1, d2, d3 -> x_mm, y_mm (swap --inputs and --outputs)" in text


def test_shuffled_rows_neither_direction_is_learnable():
    # (c) inputs and outputs not recorded together: every row's outputs belong to
    # another row, so neither side says anything about the other
    pose = _poses()
    L = np.c_[pose[:, 0] / 1.5, pose[:, 1] / 1.732 - pose[:, 0] / 3, -pose[:, 1] / 1.732]
    L = L[RNG.permutation(N)]
    given, reverse = direction_scores(pose, L, np.arange(N))
    assert given < 0.2 and reverse < 0.2
    text = _warning(pose, L, POSE, COMMANDS)
    assert "neither direction is learnable" in text
    assert "the inputs barely determine the outputs" in text
    assert "recorded together" in text
    assert "--direction" not in text


def test_a_learnable_direction_the_models_missed_says_they_underfit():
    pose = _poses()
    L = np.c_[pose[:, 0] / 1.5, pose[:, 1] / 1.732 - pose[:, 0] / 3, -pose[:, 1] / 1.732]
    text = _warning(pose, L, POSE, COMMANDS)
    assert "this direction is learnable" in text and "underfit" in text


def test_direction_scores_keep_the_repeats_of_one_target_in_one_fold():
    # Outputs that are noise, identical across the 5 readings of each target: with a
    # target's own readings as neighbours k-NN would score R² near 1
    targets = RNG.uniform(-60, 60, (80, 2))
    X = np.repeat(targets, 5, axis=0) + RNG.normal(0, 1e-3, (400, 2))
    Y = np.repeat(RNG.normal(size=(80, 3)), 5, axis=0)
    given, _ = direction_scores(X, Y, np.repeat(np.arange(80), 5))
    assert given < 0.2
    assert direction_scores(X, Y, np.zeros(400)) == pytest.approx((np.nan, np.nan), nan_ok=True)


def test_no_direction_check_when_the_best_model_explains_enough():
    pose = _poses()
    L = _slack_commands(pose)
    data = Dataset.from_arrays(pose, L)
    assert diagnose(_low_board(0.95), data, pose, L, np.arange(N)) == []
