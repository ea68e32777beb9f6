"""Learning the residual from a physics prior: a perfect prior leaves none, an offset is found."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.ensemble import GradientBoostingRegressor
from sklearn.linear_model import LinearRegression, Ridge
from sklearn.multioutput import MultiOutputRegressor

from continuumlab.collection.collect import collect
from continuumlab.collection.designs import SobolDesign
from continuumlab.collection.noise import Noise
from continuumlab.collection.prior import PriorInverse
from continuumlab.models.residual import PriorResidual
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.simulator import Simulator

DESIGN = RobotDesign.preset("ideal", segments=1)


@pytest.fixture(scope="module")
def perfect():
    """Noise-free data of the prior robot itself, and its prior."""
    ds = collect(
        Simulator(DESIGN), SobolDesign(24, (-20, 20), (-20, 20), seed=1), repeats=1,
        noise=Noise(0, 0), tol_deg=1e-4, max_iter=30, progress=False,
    )  # fmt: skip
    clean = ds.usable()
    return np.asarray(clean.X), np.asarray(clean.Y), PriorInverse(DESIGN, tol_deg=1e-4)


def test_perfect_prior_leaves_a_zero_residual_and_every_model_predicts_the_prior(perfect):
    X, Y, prior = perfect
    # reality == prior, no noise: what the robot needed is what the prior's solve needs
    residual = Y - prior(X)
    assert np.abs(residual).max() < 2e-3  # mm: the two solves' tolerance, nothing else
    queries = np.random.default_rng(0).uniform(-15, 15, (10, 2))
    expected = prior(queries)
    for model in (Ridge(alpha=1e-6), MultiOutputRegressor(GradientBoostingRegressor())):
        fitted = PriorResidual(model, prior).fit(X, Y)
        np.testing.assert_allclose(fitted.predict(queries), expected, atol=5e-3)
    np.testing.assert_array_equal(PriorResidual(None, prior).fit(X, Y).predict(queries), expected)


def test_a_known_additive_offset_is_recovered(perfect):
    X, Y, prior = perfect
    offset = np.array([0.4, -0.15, -0.25])  # mm, e.g. a zero error of the spools
    model = PriorResidual(LinearRegression(), prior).fit(X, Y + offset)
    np.testing.assert_allclose(model.estimator_.intercept_, offset, atol=2e-3)
    np.testing.assert_allclose(model.estimator_.coef_, 0, atol=2e-4)
    q = np.array([[5.0, -3.0]])
    np.testing.assert_allclose(model.predict(q), prior(q) + offset, atol=3e-3)
