"""ModelController: any fitted estimator as a controller."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.linear_model import LinearRegression

from continuumlab.controllers import DecoupledTransferFunction, ModelController
from continuumlab.errors import CommandError


class WindowModel(RegressorMixin, BaseEstimator):
    """Reads ``window`` steps of (alpha, beta); predicts from the latest step only."""

    def __init__(self, window: int = 3) -> None:
        self.window = window

    def predict(self, X):
        X = np.asarray(X)
        assert X.shape[1] == 2 * self.window
        # the steady state: every step of the history is the same target
        assert np.allclose(X[:, :2], X[:, -2:])
        return DecoupledTransferFunction()(X[:, -2:])


def test_wraps_a_fitted_model_exactly():
    rng = np.random.default_rng(0)
    X = rng.uniform(-90, 90, (50, 2))
    Y = DecoupledTransferFunction()(X)
    ctrl = ModelController(LinearRegression().fit(X, Y), name="linear")
    T = rng.uniform(-90, 90, (7, 2))
    np.testing.assert_allclose(ctrl(T), DecoupledTransferFunction()(T), atol=1e-9)
    assert ctrl([10.0, 5.0]).shape == (3,)
    assert ctrl.name == "linear"


def test_history_models_see_the_target_held():
    ctrl = ModelController(WindowModel(window=4), name="RNN")
    assert ctrl.window == 4
    np.testing.assert_allclose(ctrl([[30.0, -20.0]]), DecoupledTransferFunction()([[30.0, -20.0]]))


def test_bad_input_is_a_command_error():
    with pytest.raises(CommandError, match="predict"):
        ModelController(object())
    ctrl = ModelController(WindowModel(1))
    with pytest.raises(CommandError, match="shape"):
        ctrl([[1.0, 2.0, 3.0]])


def test_misuse_is_a_command_or_model_error():
    from continuumlab.errors import ModelError

    X = np.array([[0.0, 0.0], [30.0, 0.0], [0.0, 30.0], [10.0, 10.0]])
    fitted = LinearRegression().fit(X, X @ np.ones((2, 3)))
    with pytest.raises(ModelError, match="not fitted"):
        ModelController(LinearRegression())
    with pytest.raises(CommandError, match="n_inputs must be a positive whole number"):
        ModelController(fitted, n_inputs="2")
    with pytest.raises(ModelError, match="reads 2 inputs, the controller gives 3"):
        ModelController(fitted, n_inputs=3)

    class Broken:
        n_features_in_ = 2

        def __init__(self, out):
            self.out = out

        def predict(self, X):
            return self.out

    with pytest.raises(ModelError, match="non-finite tendon length"):
        ModelController(Broken(np.full((1, 3), np.nan)))([1.0, 2.0])
    with pytest.raises(ModelError, match=r"predict gave shape \(2, 3\) for 1 target"):
        ModelController(Broken(np.zeros((2, 3))))([1.0, 2.0])
    with pytest.raises(ModelError, match="no array of numbers"):
        ModelController(Broken([["a", "b", "c"]]))([1.0, 2.0])
