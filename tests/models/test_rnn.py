"""The recurrent network: lagged inputs, history matters under hysteresis, not without it."""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.errors import ModelError
from continuumlab.models import RNNRegressor, lagged_targets
from continuumlab.models.zoo import make_model


def test_lagged_targets_orders_pads_and_keeps_trajectories_apart():
    # Rows deliberately out of order; two trajectories interleaved.
    X = np.array([[2.0, 20], [0, 0], [100, 1], [1, 10], [101, 2], [3, 30]])
    trajectory = np.array(["a", "a", "b", "a", "b", "a"])
    step = np.array([2, 0, 0, 1, 1, 3])
    out = lagged_targets(X, trajectory, step, window=3)
    assert out.shape == (6, 6)
    # Row 0 is step 2 of "a": targets at steps 0, 1, 2, oldest first.
    np.testing.assert_array_equal(out[0], [0, 0, 1, 10, 2, 20])
    # Row 1 is the start of "a": padded with its own target.
    np.testing.assert_array_equal(out[1], [0, 0, 0, 0, 0, 0])
    # Row 4 is step 1 of "b": never sees trajectory "a".
    np.testing.assert_array_equal(out[4], [100, 1, 100, 1, 101, 2])
    # The current target is always the last pair: window 1 gives X back.
    np.testing.assert_array_equal(out[:, -2:], X)
    np.testing.assert_array_equal(lagged_targets(X, trajectory, step, 1), X)


def test_lagged_targets_rejects_bad_shapes():
    with pytest.raises(ModelError, match="one entry per row"):
        lagged_targets(np.zeros((4, 2)), [0, 0, 0], [0, 1, 2], window=2)
    with pytest.raises(ModelError, match="window"):
        lagged_targets(np.zeros((4, 2)), [0] * 4, range(4), window=0)


def hysteresis_paths(n_paths=8, length=150, sigma=0.05, seed=0):
    """Smooth sweeps through the workspace; each tendon lags by friction.

    L = static map + 1.5 mm * tanh(velocity / 2 deg per step): the length at a
    target depends on the direction it was approached from, which only the
    previous target reveals.
    """
    rng = np.random.default_rng(seed)
    t = np.arange(length)
    X, Y, traj, step = [], [], [], []
    for p in range(n_paths):
        f1, f2 = rng.uniform(0.02, 0.06, 2)
        ph1, ph2 = rng.uniform(0, 2 * np.pi, 2)
        path = np.column_stack([80 * np.sin(f1 * t + ph1), 70 * np.sin(f2 * t + ph2)])
        velocity = np.diff(path, axis=0, prepend=path[:1])
        static = np.column_stack(
            [
                path[:, 0] / 1.5,
                path[:, 1] / 1.732 - path[:, 0] / 3,
                -path[:, 1] / 1.732 - path[:, 0] / 3,
            ]
        )
        lag = 1.5 * np.tanh(velocity / 2.0)
        lengths = static + np.column_stack([lag[:, 0], lag[:, 1], -lag[:, 0] - lag[:, 1]])
        X.append(path)
        Y.append(lengths + rng.normal(0, sigma, lengths.shape))
        traj.append(np.full(length, p))
        step.append(t)
    return np.concatenate(X), np.concatenate(Y), np.concatenate(traj), np.concatenate(step)


def test_history_beats_no_history_under_hysteresis():
    X, Y, traj, step = hysteresis_paths()
    test = traj >= 6  # whole trajectories held out
    errors = {}
    for window in (1, 3):
        lagged = lagged_targets(X, traj, step, window)
        model = RNNRegressor(window=window, max_epochs=300, random_state=0)
        model.fit(lagged[~test], Y[~test], groups=traj[~test])
        errors[window] = np.mean((model.predict(lagged[test]) - Y[test]) ** 2)
    # Without history the friction offset (up to +-1.5 mm) is unpredictable:
    # at best its mean square, about 1 mm^2; with the previous target it is learnable.
    assert errors[1] > 0.5, errors
    assert errors[3] < 0.25 * errors[1], errors


def test_window_one_is_fine_on_static_data(synthetic_map):
    data = synthetic_map(step=10, repeats=5, sigma=0.1, seed=0)
    train, test = data.split(test_share=0.2, seed=1)
    rnn = RNNRegressor(window=1, random_state=0).fit(
        data.X[train], data.Y[train], groups=data.target_id[train]
    )
    rnn_mse = np.mean((rnn.predict(data.X[test]) - data.Y[test]) ** 2)
    ridge = make_model("Ridge").fit(data.X[train], data.Y[train])
    ridge_mse = np.mean((ridge.predict(data.X[test]) - data.Y[test]) ** 2)
    # Near the noise floor sigma^2 = 0.01 mm^2, and far better than the linear law.
    assert rnn_mse < 4 * data.sigma**2, rnn_mse
    assert rnn_mse < 0.05 * ridge_mse
    h = rnn.history_
    assert len(h["epoch"]) == len(h["train_mae"]) == len(h["val_mae"]) > 0
    assert min(h["val_mae"]) < 0.2  # mm: MAE of the noise alone is 0.08 mm


def test_same_seed_same_predictions_and_lstm_works():
    X, Y, traj, step = hysteresis_paths(n_paths=2, length=80)
    lagged = lagged_targets(X, traj, step, 2)
    for cell in ("gru", "lstm"):
        a = (
            RNNRegressor(window=2, cell=cell, max_epochs=40, random_state=3)
            .fit(lagged, Y)
            .predict(lagged)
        )
        b = (
            RNNRegressor(window=2, cell=cell, max_epochs=40, random_state=3)
            .fit(lagged, Y)
            .predict(lagged)
        )
        np.testing.assert_array_equal(a, b)
    c = RNNRegressor(window=2, max_epochs=40, random_state=4).fit(lagged, Y).predict(lagged)
    assert not np.array_equal(a, c)


def test_wrong_number_of_columns_names_the_fix():
    X = np.zeros((40, 2))
    with pytest.raises(ModelError, match="lagged_targets"):
        RNNRegressor(window=4).fit(X, np.zeros((40, 3)))
    with pytest.raises(ModelError, match="cell"):
        RNNRegressor(cell="transformer").fit(X, np.zeros((40, 3)))


def test_lagged_targets_refuses_duplicate_steps():
    X = np.arange(8.0).reshape(4, 2)
    with pytest.raises(ModelError, match="trajectory 0 has two rows at step 1"):
        lagged_targets(X, [0, 0, 0, 1], [0, 1, 1, 1], window=2)
    with pytest.raises(ModelError, match="integer"):
        lagged_targets(X, [0, 0, 0, 0], [0, 0.5, 1, 2], window=2)


def test_lagged_targets_pads_across_a_gap_with_the_last_row_before_it():
    # Steps 2 and 3 were dropped from this trajectory. The row at step 4 must see
    # steps 2, 3, 4: the missing two filled with step 1 (the last row before the gap),
    # never step 1 as if it were the step just before.
    X = np.array([[0.0, 0], [10, 1], [40, 4], [50, 5]])
    step = np.array([0, 1, 4, 5])
    out = lagged_targets(X, np.zeros(4), step, window=3)
    np.testing.assert_array_equal(out[2], [10, 1, 10, 1, 40, 4])  # steps 2, 3 -> step 1
    np.testing.assert_array_equal(out[3], [10, 1, 40, 4, 50, 5])  # step 3 -> step 1
    # Without the gap, the same rows are plain neighbours.
    full = lagged_targets(X, np.zeros(4), np.arange(4), window=3)
    np.testing.assert_array_equal(full[3], [10, 1, 40, 4, 50, 5])
    np.testing.assert_array_equal(full[2], [0, 0, 10, 1, 40, 4])
