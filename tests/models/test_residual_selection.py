"""PriorResidual(select=True): the residual is kept only where held-out data show it helps.

Known answers: over an exact prior a residual can only fit the measurements' scatter, so
it is dropped and the prediction is the prior's, exactly; over a prior that misses a
real offset the residual is kept and recovers it. The folds hold out whole groups (the
repeats of one target): a scatter that is the same for every repeat of a target (as
hysteresis from the same start, or a crease) looks learnable when repeats are split
between training and held-out rows, and is not.
"""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.neighbors import KNeighborsRegressor

from continuumlab.errors import ModelError
from continuumlab.models.residual import PriorResidual


def truth(X):
    return np.column_stack([np.sin(X[:, 0]) + X[:, 1], X[:, 0] * X[:, 1]])


def _targets(seed=0, n=40, repeats=5, scatter=0.05, per_target=0.0):
    """``repeats`` noisy rows of ``n`` targets; ``per_target``: a shift all its rows share."""
    rng = np.random.default_rng(seed)
    T = rng.uniform(-1, 1, (n, 2))
    shift = rng.normal(0, per_target, (n, 2)) if per_target else np.zeros((n, 2))
    X = np.repeat(T, repeats, axis=0)
    groups = np.repeat(np.arange(n), repeats)
    Y = truth(X) + np.repeat(shift, repeats, axis=0) + rng.normal(0, scatter, X.shape)
    return X, Y, groups


def _rms(model, X):
    return float(np.sqrt(np.mean((model.predict(X) - truth(X)) ** 2)))


def test_over_an_exact_prior_the_residual_is_dropped():
    X, Y, groups = _targets()
    fresh = np.random.default_rng(9).uniform(-1, 1, (200, 2))
    plain = PriorResidual(KNeighborsRegressor(1), truth).fit(X, Y)
    chosen = PriorResidual(KNeighborsRegressor(1), truth, select=True).fit(X, Y, groups=groups)
    assert chosen.selection_["kept"] is False and chosen.estimator_ is None
    assert np.array_equal(chosen.predict(fresh), truth(fresh))
    assert _rms(plain, fresh) > 0.03  # a 1-NN residual adds one row's noise (0.05)
    sel = chosen.selection_
    assert sel["prior_residual_mse"] > sel["prior_mse"] and sel["groups"] == 40
    assert sel["prior_mse"] == pytest.approx(0.05**2, rel=0.25)  # the scatter itself


def test_a_real_offset_is_kept_and_recovered():
    X, Y, groups = _targets()
    offset = np.array([0.5, -0.25])

    def prior(X):  # misses a constant the data show
        return truth(X) - offset

    model = PriorResidual(KNeighborsRegressor(10), prior, select=True).fit(X, Y, groups=groups)
    assert model.selection_["kept"] is True
    assert model.selection_["prior_mse"] == pytest.approx(np.mean(offset**2) + 0.05**2, rel=0.2)
    fresh = np.random.default_rng(9).uniform(-0.8, 0.8, (50, 2))
    assert _rms(model, fresh) < 0.06


def test_the_folds_hold_out_whole_targets():
    # each target's rows share a shift: scatter between targets, nothing to learn
    X, Y, groups = _targets(n=60, scatter=0.01, per_target=0.05)
    by_target = PriorResidual(KNeighborsRegressor(1), truth, select=True).fit(X, Y, groups=groups)
    assert by_target.selection_["kept"] is False
    # split the repeats (every row its own group): the shift looks learnable, and is kept
    by_row = PriorResidual(KNeighborsRegressor(1), truth, select=True).fit(
        X, Y, groups=np.arange(len(X))
    )
    assert by_row.selection_["kept"] is True


def test_selection_needs_groups():
    X, Y, groups = _targets(n=4)
    with pytest.raises(ModelError, match="needs groups"):
        PriorResidual(KNeighborsRegressor(1), truth, select=True).fit(X, Y)
    with pytest.raises(ModelError, match="at least two groups"):
        PriorResidual(KNeighborsRegressor(1), truth, select=True).fit(X, Y, groups=groups * 0)
    with pytest.raises(ModelError, match="one entry per row"):
        PriorResidual(KNeighborsRegressor(1), truth, select=True).fit(X, Y, groups=groups[:-1])
    # without select the groups change nothing
    a = PriorResidual(KNeighborsRegressor(1), truth).fit(X, Y, groups=groups)
    assert a.estimator_ is not None and a.selection_ is None
