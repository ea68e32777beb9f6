"""Optuna search: seeded, CV on the training part only, never worse than the defaults."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.linear_model import Ridge
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import PolynomialFeatures

from continuumlab.data.dataset import Dataset
from continuumlab.errors import ModelError
from continuumlab.evaluate.benchmark import benchmark
from continuumlab.evaluate.splits import split_by_target
from continuumlab.evaluate.tuning import _defaults_in_space, tune_model


def data(seed=0):
    rng = np.random.default_rng(seed)
    X = np.repeat(rng.uniform(-90, 90, (40, 2)), 3, axis=0)
    Y = np.c_[X[:, 0] / 1.5 + 0.002 * X[:, 0] ** 2, X[:, 1] / 1.732, -X[:, 1] / 1.732]
    return X, Y + rng.normal(0, 0.1, Y.shape), np.repeat(np.arange(40), 3)


def model():
    # Defaults far from good: a huge ridge penalty flattens the quadratic term.
    return make_pipeline(PolynomialFeatures(2), Ridge(alpha=1e6))


def space(trial):
    return {"ridge__alpha": trial.suggest_float("ridge__alpha", 1e-6, 1e6, log=True)}


def test_tuning_is_seeded_and_beats_the_defaults():
    X, Y, g = data()
    split = split_by_target(g, folds=3, seed=0)
    a = tune_model(model(), X, Y, g, split, space, n_trials=8, seed=0)
    b = tune_model(model(), X, Y, g, split, space, n_trials=8, seed=0)
    c = tune_model(model(), X, Y, g, split, space, n_trials=8, seed=1)
    assert a.params == b.params and a.trial_mse == b.trial_mse
    assert a.trial_mse != c.trial_mse
    assert a.n_trials == 8
    # The first trial is the defaults; the best is at least as good and here far better.
    assert a.default_cv_mse == a.trial_mse[0]
    assert a.cv_mse == min(a.trial_mse) and a.cv_mse < 0.1 * a.default_cv_mse
    assert a.params["ridge__alpha"] < 1e3


def test_tuning_never_touches_the_test_rows():
    X, Y, g = data()
    split = split_by_target(g, folds=3, seed=0)
    Y_poisoned = Y.copy()
    Y_poisoned[split.test] = np.nan  # any use of a test row would fail the fit or the score
    result = tune_model(model(), X, Y_poisoned, g, split, space, n_trials=3, seed=0)
    assert np.isfinite(result.cv_mse)


def test_defaults_enter_only_when_they_fit_the_space():
    assert _defaults_in_space(space, {"ridge__alpha": 1e6}) == {"ridge__alpha": 1e6}
    assert _defaults_in_space(space, {"ridge__alpha": 1e9}) == {}
    assert _defaults_in_space(space, {}) == {}


def test_unknown_parameter_in_a_space_is_a_clear_error():
    X, Y, g = data()
    split = split_by_target(g, folds=3, seed=0)

    def bad(trial):
        return {"no_such_parameter": trial.suggest_int("no_such_parameter", 1, 3)}

    with pytest.raises(ModelError, match="no_such_parameter"):
        tune_model(model(), X, Y, g, split, bad, n_trials=1)


def test_benchmark_with_tuning_uses_the_tuned_parameters(monkeypatch):
    from continuumlab.evaluate import tuning

    X, Y, g = data()
    ds = Dataset.from_arrays(X, Y, target_id=g)
    monkeypatch.setitem(tuning.SEARCH_SPACES, "Quad", space)
    board = benchmark(ds, {"Quad": model()}, folds=3, tune=True, n_trials=6, progress=False)
    assert board.params["Quad"]["ridge__alpha"] < 1e3
    tuning_info = board.info["tuning"]["Quad"]
    assert tuning_info["cv_mse"] < tuning_info["default_cv_mse"] and tuning_info["n_trials"] == 6
    assert "tuned with Optuna" in board.notes[-1]
    assert board.to_frame().loc["Quad", "mse_ratio_to_noise_floor"] < 1.6


def test_every_zoo_model_has_a_space_of_its_own_parameters_holding_its_defaults():
    from continuumlab.evaluate.tuning import SEARCH_SPACES
    from continuumlab.models.zoo import MODEL_NAMES, default_zoo

    assert set(SEARCH_SPACES) == set(MODEL_NAMES)
    for name, model in default_zoo().items():
        params = model.get_params(deep=True)
        first = _defaults_in_space(SEARCH_SPACES[name], params)
        # Non-empty only if every searched name is a parameter and its default is inside.
        assert first, name
        model.set_params(**first)  # names that set_params accepts


def test_tuned_cv_is_reported_on_other_folds_than_the_search(monkeypatch):
    """The table's CV of a tuned model is its CV on the split's own folds, not the minimum
    the search found on its folds (that minimum is biased low)."""
    from continuumlab.evaluate import tuning
    from continuumlab.evaluate.splits import refold

    X, Y, g = data()
    ds = Dataset.from_arrays(X, Y, target_id=g)
    monkeypatch.setitem(tuning.SEARCH_SPACES, "Quad", space)
    board = benchmark(ds, {"Quad": model()}, folds=3, tune=True, n_trials=6, progress=False)
    params = board.info["tuning"]["Quad"]["params"]
    # The search ran on the training part folded with seed + 1.
    split = split_by_target(ds.groups, folds=3, seed=0)
    search = tune_model(model(), X, Y, g, refold(split, g, 1), space, n_trials=6, seed=0)
    assert search.params == params
    assert search.cv_mse == pytest.approx(board.info["tuning"]["Quad"]["cv_mse"], rel=1e-12)
    # The same configuration, untuned, on the same split: identical CV figures.
    again = benchmark(ds, {"Quad": model().set_params(**params)}, folds=3, progress=False)
    cv = board.to_frame().loc["Quad", "cv_mse"]
    assert cv == pytest.approx(again.to_frame().loc["Quad", "cv_mse"], rel=1e-9)
    # ... which is not what the search reported for its own folds.
    assert cv != pytest.approx(board.info["tuning"]["Quad"]["cv_mse"], rel=1e-6)
    assert "not the search's own optimistic minimum" in board.notes[-1]


def test_tuning_on_worker_processes_equals_tuning_in_process():
    """tune_zoo maps its studies through continuumlab.parallel: the same studies either way."""
    from continuumlab.evaluate.tuning import tune_zoo
    from continuumlab.models.zoo import default_zoo

    X, Y, g = data()
    split = split_by_target(g, folds=3, seed=0)
    models = default_zoo(seed=0, names=["Ridge", "Lasso"])
    features = {n: X for n in models}
    serial = tune_zoo(models, features, Y, g, split, n_trials=4, seed=0, workers=1)
    parallel = tune_zoo(models, features, Y, g, split, n_trials=4, seed=0, workers=2)
    assert sorted(serial) == sorted(parallel) == ["Lasso", "Ridge"]
    for name in serial:
        assert serial[name].params == parallel[name].params
        assert serial[name].trial_mse == parallel[name].trial_mse
