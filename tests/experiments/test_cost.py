"""Operation counts of one command, against counts done by hand."""

from __future__ import annotations

import numpy as np
from sklearn.ensemble import RandomForestRegressor
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVR

from continuumlab.controllers import DecoupledTransferFunction, ModelController
from continuumlab.experiments.cost import BEST_RULE, OPERATION_BUDGET, operation_count
from continuumlab.identify import fit_polynomial

rng = np.random.default_rng(0)
X = rng.uniform(-30, 30, (40, 2))
Y = np.column_stack([X[:, 0], X[:, 1], X[:, 0] * X[:, 1] / 30])


def test_polynomial_counts_monomials_then_multiply_adds():
    tf = fit_polynomial(X, Y, degree=2)  # 6 terms, 3 outputs
    assert operation_count(tf) == 6 + 2 * 6 * 3


def test_kernel_models_count_one_kernel_per_stored_point():
    gp = GaussianProcessRegressor().fit(X, Y)  # 40 points, 2 inputs, 3 outputs
    assert operation_count(ModelController(gp, name="GP")) == 40 * (3 * 2 + 20 + 2 * 3)
    svr = SVR().fit(X, Y[:, 0])
    n_sv = len(svr.support_vectors_)
    assert operation_count(svr) == n_sv * (3 * 2 + 20 + 2)


def test_trees_count_their_depth_and_pipelines_add_up():
    rf = RandomForestRegressor(n_estimators=7, max_depth=3, random_state=0).fit(X, Y)
    depths = [t.tree_.max_depth for t in rf.estimators_]
    assert operation_count(rf) == sum(2 * d + 3 for d in depths)
    pipe = Pipeline([("scale", StandardScaler()), ("rf", rf)]).fit(X, Y)
    # the scaler stores mean, scale and variance (2 numbers each): 2 * 2 * 3 operations
    assert operation_count(pipe) == operation_count(pipe[-1]) + 2 * 2 * 3


def test_the_baseline_is_cheap_and_the_rule_names_the_budget():
    assert operation_count(DecoupledTransferFunction()) == 10
    assert f"{OPERATION_BUDGET:,}" in BEST_RULE and "unseen targets" in BEST_RULE
