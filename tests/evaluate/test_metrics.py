"""Metrics against hand-computed values; calibration against Gaussian closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import norm

from continuumlab.evaluate.metrics import calibration, noise_floor, output_errors


def test_output_errors_match_hand_computed_values():
    Y = np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [4.0, 0.0]])
    P = np.array([[1.5, 1.0], [2.0, -1.0], [2.0, 1.0], [4.0, -3.0]])
    e = output_errors(Y, P)
    # column 0: errors 0.5, 0, -1, 0 ; column 1: 1, -1, 1, -3
    np.testing.assert_allclose(e["mse"], [1.25 / 4, 12 / 4])
    np.testing.assert_allclose(e["mae"], [1.5 / 4, 6 / 4])
    np.testing.assert_allclose(e["rmse"], np.sqrt([1.25 / 4, 3.0]))
    np.testing.assert_allclose(e["max_error"], [1.0, 3.0])
    # R² = 1 - SS_res / SS_tot; column 0 has SS_tot = 5, column 1 is constant and missed: 0.
    np.testing.assert_allclose(e["r2"], [1 - 1.25 / 5, 0.0])


def test_output_errors_perfect_prediction_and_shape_check():
    Y = np.array([[1.0, 2.0], [3.0, 4.0]])
    e = output_errors(Y, Y)
    np.testing.assert_array_equal(e["mse"], [0, 0])
    np.testing.assert_array_equal(e["r2"], [1, 1])
    with pytest.raises(ValueError, match="shapes differ"):
        output_errors(Y, Y[:, :1])


def test_calibration_of_a_correct_gaussian():
    rng = np.random.default_rng(1)
    n = 40_000
    mean = rng.uniform(-50, 50, (n, 3))
    std = rng.uniform(0.05, 0.5, (n, 3))
    Y = mean + std * rng.standard_normal((n, 3))
    cal = calibration(Y, mean, std)
    # Binomial standard error of the coverage is sqrt(0.95 * 0.05 / n) = 0.0011.
    np.testing.assert_allclose(cal.coverage, 0.95, atol=0.006)
    # E[NLL] of the true Gaussian: E[½ log(2π σ²)] + ½.
    expected = np.mean(0.5 * np.log(2 * np.pi * std**2), axis=0) + 0.5
    np.testing.assert_allclose(cal.nll, expected, atol=0.02)


def test_calibration_of_an_overconfident_model():
    rng = np.random.default_rng(2)
    Y = rng.standard_normal((40_000, 1))
    cal = calibration(Y, np.zeros_like(Y), np.full_like(Y, 0.5))
    # |y| <= 1.96 * 0.5 for a standard normal y: 2 Φ(0.98) − 1.
    np.testing.assert_allclose(cal.coverage, 2 * norm.cdf(0.98) - 1, atol=0.006)
    # NLL: ½ log(2π · 0.25) + E[y²] / (2 · 0.25) = ½ log(π/2) + 2.
    np.testing.assert_allclose(cal.nll, 0.5 * np.log(np.pi / 2) + 2.0, atol=0.05)


def test_calibration_exact_on_hand_values():
    cal = calibration([[1.0], [0.0]], [[0.0], [0.0]], [[2.0], [1.0]], level=0.5)
    # z(0.5) = 0.6745: |1| > 0.6745 * 2 is false -> inside; |0| inside.
    np.testing.assert_array_equal(cal.coverage, [1.0])
    nll = (0.5 * np.log(2 * np.pi * 4) + 1 / 8 + 0.5 * np.log(2 * np.pi)) / 2
    np.testing.assert_allclose(cal.nll, [nll])
    with pytest.raises(ValueError, match="positive"):
        calibration([[1.0]], [[0.0]], [[0.0]])


def test_noise_floor_adds_input_noise_through_the_slope():
    """Errors in variables: y = 2 x + e_y with x measured with noise σ_x."""
    rng = np.random.default_rng(3)
    targets = np.repeat(rng.uniform(-90, 90, (300, 1)), 5, axis=0)
    groups = np.repeat(np.arange(300), 5)
    sx, sy = 0.2, 0.3
    X = targets + rng.normal(0, sx, targets.shape)
    Y = 2.0 * targets + rng.normal(0, sy, targets.shape)
    nf = noise_floor(X, Y, groups)
    assert nf.n_targets == 300 and nf.dof == 1200
    np.testing.assert_allclose(nf.output_part, sy**2, rtol=0.12)
    np.testing.assert_allclose(nf.per_output_mse, sy**2 + 4 * sx**2, rtol=0.12)


def test_noise_floor_needs_repeats():
    X = np.arange(10.0)[:, None]
    assert noise_floor(X, X, np.arange(10)) is None


@pytest.mark.parametrize("kinked", [False, True])
def test_noise_floor_with_noisy_inputs_matches_the_oracle_error(kinked):
    # Noisy angles *and* lengths on a map with (or without) a crease, like a bend
    # limit. The floor must match the error of the exact map evaluated at the
    # measured inputs: the best a model can do (independently computed here).
    # At a crease the local slopes average the two sides, so the estimate may err
    # low (a stricter target for the models), but it must never flatter them: a
    # global polynomial slope put it 10 % above the oracle on this map.
    rng = np.random.default_rng(11)
    grid = np.stack(np.meshgrid(np.arange(-90, 91, 10.0), np.arange(-90, 91, 10.0)), -1)
    targets = grid.reshape(-1, 2)
    reps = 5

    def f(x):
        crease = 2.0 * np.abs(x[:, 0] - 5) if kinked else 0.004 * x[:, 0] ** 2
        return np.column_stack([x[:, 0] / 1.5 + crease, x[:, 1] / 1.732 - x[:, 0] / 3])

    x_true = np.repeat(targets, reps, axis=0)
    groups = np.repeat(np.arange(len(targets)), reps)
    x_meas = x_true + rng.normal(0, 0.3, x_true.shape)
    y_meas = f(x_true) + rng.normal(0, 0.05, (len(x_true), 2))
    oracle = np.mean((y_meas - f(x_meas)) ** 2)
    floor = noise_floor(x_meas, y_meas, groups).mse
    if kinked:
        assert 0.85 * oracle < floor < 1.05 * oracle
    else:
        assert floor == pytest.approx(oracle, rel=0.05)
