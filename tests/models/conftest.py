"""Synthetic tendon maps with a known answer, shaped like the default dataset."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest


@dataclass
class SyntheticMap:
    """Rows of a target grid with repeats: X (n, 2) deg, Y noisy (n, 3) mm, truth F (n, 3) mm."""

    X: np.ndarray
    Y: np.ndarray
    F: np.ndarray
    target_id: np.ndarray
    sigma: float

    def split(self, test_share: float = 0.2, seed: int = 1):
        """Boolean masks (train, test) splitting by target, never by row."""
        targets = np.unique(self.target_id)
        rng = np.random.default_rng(seed)
        test_targets = rng.choice(targets, size=int(test_share * targets.size), replace=False)
        test = np.isin(self.target_id, test_targets)
        return ~test, test


def tendon_truth(X: np.ndarray) -> np.ndarray:
    """The paper's decoupled law with a gentle saturation and small quadratic/cubic terms (mm)."""
    a, b = X[:, 0], X[:, 1]
    u, v = a / 90, b / 90
    base = np.column_stack([a / 1.5, b / 1.732 - a / 3, -b / 1.732 - a / 3])
    saturated = 150 * np.tanh(base / 150)
    quadratic = np.column_stack([2.0 * (u**2 + v**2), 1.5 * u * v, -1.0 * v**2])
    cubic = np.column_stack([0.8 * u**3, -0.6 * u * v**2, 0.5 * v**3])
    return saturated + quadratic + cubic


def make_map(step: float = 10, repeats: int = 5, sigma: float = 0.1, seed: int = 0) -> SyntheticMap:
    grid = np.arange(-90, 90 + 1e-9, step, dtype=float)
    A, B = np.meshgrid(grid, grid, indexing="ij")
    targets = np.column_stack([A.ravel(), B.ravel()])
    X = np.repeat(targets, repeats, axis=0)
    F = tendon_truth(X)
    rng = np.random.default_rng(seed)
    Y = F + rng.normal(0.0, sigma, F.shape)
    return SyntheticMap(X, Y, F, np.repeat(np.arange(len(targets)), repeats), sigma)


@pytest.fixture
def synthetic_map():
    """Factory: ``synthetic_map(step=10, repeats=5, sigma=0.1, seed=0) -> SyntheticMap``."""
    return make_map
