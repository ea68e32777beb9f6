"""The report's surfaces of a benchmark run with a prior are whole maps, never residuals."""

from __future__ import annotations

import numpy as np
from sklearn.linear_model import LinearRegression

from continuumlab.collection.prior import PriorInverse
from continuumlab.models.zoo import save_model
from continuumlab.report.surfaces import load_commands
from continuumlab.robot.design import RobotDesign

OFFSET = np.array([0.5, -0.25, -0.25])  # mm: the residual the saved model learned


def _benchmark_folder(tmp_path, with_prior: bool):
    folder = tmp_path / ("with" if with_prior else "without") / "benchmark"
    X = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0], [-5.0, 3.0]])
    residual = LinearRegression().fit(X, np.tile(OFFSET, (len(X), 1)))
    save_model(residual, folder / "models" / "Ridge")
    prior = PriorInverse(RobotDesign.preset("ideal", segments=1), name="ideal")
    if with_prior:
        prior.record().save(folder)
    return folder, prior


def test_a_residual_model_is_drawn_with_its_prior_added_back(tmp_path):
    folder, prior = _benchmark_folder(tmp_path, with_prior=True)
    commands = load_commands(folder, ["Ridge", "prior:ideal"])
    q = np.array([[3.0, -2.0], [-4.0, 1.0]])
    np.testing.assert_allclose(commands["Ridge"](q), prior(q) + OFFSET, atol=1e-9)
    np.testing.assert_allclose(commands["prior:ideal"](q), prior(q), atol=1e-12)


def test_without_a_prior_the_saved_model_is_the_whole_map(tmp_path):
    folder, _ = _benchmark_folder(tmp_path, with_prior=False)
    commands = load_commands(folder, ["Ridge", "prior:ideal"])
    assert list(commands) == ["Ridge"]  # no prior: no prior's own surface, no error
    np.testing.assert_allclose(commands["Ridge"]([[3.0, -2.0]]), [OFFSET], atol=1e-9)
