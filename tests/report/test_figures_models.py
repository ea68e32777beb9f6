"""Benchmark figures are written, non-empty, one per model (and per network)."""

from __future__ import annotations

import matplotlib.image as mpimg
import numpy as np
import pytest
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.linear_model import LinearRegression
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import PolynomialFeatures

from continuumlab.data.dataset import Dataset
from continuumlab.evaluate.benchmark import Leaderboard, benchmark
from continuumlab.report.figures.models import write_benchmark_figures


class Net(RegressorMixin, BaseEstimator):
    """Stand-in network: a quadratic fit with a made-up but plausible history."""

    def fit(self, X, Y, groups=None):
        self.pipe_ = make_pipeline(PolynomialFeatures(2), LinearRegression()).fit(X, Y)
        epochs = np.arange(1, 31)
        self.history_ = {
            "epoch": epochs.tolist(),
            "train_mae": (5 * np.exp(-epochs / 5) + 0.08).tolist(),
            "val_mae": (5 * np.exp(-epochs / 5) + 0.1 + 0.002 * epochs).tolist(),
        }
        return self

    def predict(self, X):
        return self.pipe_.predict(X)


@pytest.fixture(scope="module")
def board():
    rng = np.random.default_rng(0)
    X = np.repeat(rng.uniform(-90, 90, (40, 2)), 3, axis=0)
    Y = np.c_[X[:, 0] / 1.5, X[:, 1] / 1.732 - X[:, 0] / 3, -X[:, 1] / 1.732 - X[:, 0] / 3]
    Y = Y + 0.002 * X[:, :1] ** 2 + rng.normal(0, 0.1, Y.shape)
    ds = Dataset.from_arrays(X, Y, target_id=np.repeat(np.arange(40), 3))
    zoo = {"Ridge": LinearRegression(), "BNN": Net()}
    return benchmark(ds, zoo, folds=3, progress=False)


def _check_png(path, min_width=500):
    img = mpimg.imread(path)
    assert img.shape[1] >= min_width and img.shape[0] >= 300
    # Not blank: a real plot has many distinct grey levels.
    assert len(np.unique((img[..., :3].mean(axis=2) * 255).astype(np.uint8))) > 50


def test_all_figures_written(board, tmp_path):
    paths = write_benchmark_figures(board, tmp_path)
    names = sorted(p.name for p in paths)
    assert names == [
        "accuracy_vs_time.png",
        "epochs_BNN.png",
        "predictions_BNN.png",
        "predictions_Ridge.png",
    ]
    for p in paths:
        assert p.exists() and p.stat().st_size > 10_000
        _check_png(p)
    assert not list(tmp_path.glob(".*"))  # no temporary files left behind


def test_figures_from_a_saved_leaderboard(board, tmp_path):
    board.save(tmp_path / "run", models=False)
    loaded = Leaderboard.load(tmp_path / "run")
    paths = write_benchmark_figures(loaded, tmp_path / "figs")
    assert len(paths) == 4
    _check_png(tmp_path / "figs" / "predictions_Ridge.png")
