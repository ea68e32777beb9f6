"""Early stopping that fires on a plateau: a score creeping down by a hair is not progress."""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.errors import ModelError
from continuumlab.models.rnn import RNNRegressor
from continuumlab.models.torch_base import EarlyStopping


def _plateau(n_fall: int = 5, n_flat: int = 200, creep: float = 1e-6) -> list[float]:
    """A score that falls for ``n_fall`` epochs, then creeps down by ``creep`` per epoch."""
    fall = [1.0 / (k + 1) for k in range(n_fall)]
    return fall + [fall[-1] - creep * (k + 1) for k in range(n_flat)]


def _stop_epoch(stopper: EarlyStopping, scores: list[float]) -> int | None:
    for k, score in enumerate(scores):
        if stopper.update(k, score, score):
            return k
    return None


def test_a_creeping_plateau_stops_patience_epochs_after_the_last_real_improvement():
    scores = _plateau()
    stopper = EarlyStopping(10, lambda: None, min_delta=1e-3)
    assert _stop_epoch(stopper, scores) == 4 + 10  # the fall ends at epoch 4
    assert stopper.improved_epoch == 4
    assert stopper.best_epoch == 14  # the state kept is still the lowest score's
    assert stopper.best == pytest.approx(scores[14])


def test_without_min_delta_the_creep_never_stops_the_training():
    # what every fit did before issue 22: each hair of improvement reset the patience
    assert _stop_epoch(EarlyStopping(10, lambda: None), _plateau()) is None


def test_a_real_improvement_resets_the_patience():
    scores = _plateau(n_flat=8) + [0.01] + [0.01] * 30  # a drop of 95 % after the plateau
    stopper = EarlyStopping(10, lambda: None, min_delta=1e-3)
    assert _stop_epoch(stopper, scores) == 13 + 10  # the drop is at epoch 5 + 8 = 13
    assert stopper.best_epoch == 13


def test_min_delta_is_a_share():
    with pytest.raises(ModelError, match="min_delta"):
        EarlyStopping(10, lambda: None, min_delta=1.5)


def test_a_network_on_a_law_it_starts_at_stops_early():
    # The RNN's skip starts at the least-squares linear law: on a linear robot with noise
    # its validation MAE is at the noise floor within a few epochs, and the plateau stops it.
    rng = np.random.default_rng(0)
    X = rng.uniform(-40, 40, (300, 2))
    Y = np.c_[X[:, 0] / 1.5, X[:, 1] / 1.732, -X[:, 1] / 1.732] + rng.normal(0, 0.05, (300, 3))
    kw = {"window": 1, "max_epochs": 400, "patience": 30, "random_state": 0}
    stopped = RNNRegressor(min_delta=0.01, **kw).fit(X, Y)
    assert len(stopped.history_["epoch"]) < 200
    full = RNNRegressor(**kw).fit(X, Y)
    # and it costs nothing on held-out rows of the same law
    Xt = rng.uniform(-40, 40, (200, 2))
    Yt = np.c_[Xt[:, 0] / 1.5, Xt[:, 1] / 1.732, -Xt[:, 1] / 1.732]
    err = [np.abs(m.predict(Xt) - Yt).mean() for m in (stopped, full)]
    assert err[0] < 0.05 and err[0] < 1.5 * err[1]
