"""Fitting, distillation and degree selection against known polynomials."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF
from sklearn.neighbors import KNeighborsRegressor

from continuumlab.controllers import PolynomialTransferFunction, TransferFunctionError
from continuumlab.identify import distill, fit_polynomial, reachable_grid, select_degree

RNG = np.random.default_rng(0)
#: A known cubic: exact coefficients per output (order of monomial_exponents(3)).
KNOWN = PolynomialTransferFunction.from_degree(
    3,
    [
        [1.0197, 0.1833, -0.07, 1e-3, -2e-3, 5e-4, 1e-5, 0.0, -2e-5, 3e-6],
        [0.0, -0.35, 0.59, 0.0, 4e-4, 0.0, 0.0, 7e-6, 0.0, 0.0],
        [-1.0, -0.35, -0.59, 2e-4, 0.0, -3e-4, -1e-6, 0.0, 0.0, 5e-6],
    ],
)


def test_exact_recovery_of_a_known_polynomial():
    X = RNG.uniform(-90, 90, (200, 2))
    tf = fit_polynomial(X, KNOWN(X), degree=3)
    assert tf.terms == KNOWN.terms
    np.testing.assert_allclose(tf.coefficients, KNOWN.coefficients, rtol=1e-8, atol=1e-12)


def test_paper_degree_two_recovers_a_quadratic_with_noise_to_its_standard_error():
    X = RNG.uniform(-90, 90, (4000, 2))
    true = np.array([[1.0, 0.5, -0.2, 1e-3, -2e-3, 5e-4]])
    law = PolynomialTransferFunction.from_degree(2, true, outputs=("L1",))
    Y = law(X) + RNG.normal(0, 0.05, (4000, 1))
    tf = fit_polynomial(X, Y, degree=2, outputs=("L1",))
    # standard error of the constant: 0.05 / sqrt(4000) * O(1)
    np.testing.assert_allclose(tf.coefficients, true, atol=5e-3)
    assert abs(tf.coefficients[0, 0] - 1.0) < 0.01


def test_sparse_fit_finds_the_true_terms_and_zeros_the_rest():
    X = RNG.uniform(-90, 90, (300, 2))
    truth = PolynomialTransferFunction.from_terms(
        ["1", "alpha", "alpha*beta^2"], [[2.0, 0.5, 1e-4]], outputs=("L1",)
    )
    tf = fit_polynomial(X, truth(X), degree=4, sparse=True, outputs=("L1",))
    kept = dict(zip(tf.terms, tf.coefficients[0], strict=True))
    assert set(kept) == {"1", "alpha", "alpha*beta^2"}
    np.testing.assert_allclose([kept["1"], kept["alpha"], kept["alpha*beta^2"]], [2, 0.5, 1e-4])


def test_degree_by_grouped_cross_validation_finds_the_true_degree():
    targets = RNG.uniform(-90, 90, (120, 2))
    X = np.repeat(targets, 3, axis=0) + RNG.normal(0, 0.05, (360, 2))
    groups = np.repeat(np.arange(120), 3)
    Y = KNOWN(X) + RNG.normal(0, 0.05, (360, 3))
    sel = select_degree(X, Y, groups, degrees=(1, 2, 3, 4, 5), folds=4)
    assert sel.degree == 3
    assert sel.cv_mse[2] > 10 * sel.cv_mse[3]


def test_reachable_grid_stays_inside_the_hull_of_the_data():
    # a triangle of reachable targets: no grid point outside it
    X = np.array([[-90.0, -90.0], [90.0, -90.0], [0.0, 90.0]])
    G = reachable_grid(X, step_deg=10)
    assert len(G) > 50
    # inside the triangle: beta <= 90 - 2 |alpha| (its two slanted edges)
    assert np.all(G[:, 1] <= 90 - 2 * np.abs(G[:, 0]) + 1e-9)
    assert [0.0, 90.0] in G.tolist() and [-90.0, 90.0] not in G.tolist()
    with pytest.raises(TransferFunctionError, match="step"):
        reachable_grid(X, step_deg=0)


def smooth_target(X):
    a, b = np.radians(X[:, 0]), np.radians(X[:, 1])
    return np.column_stack([38.2 * np.sin(a) * np.cos(b / 2), 30 * b + 2 * a * b, -30 * b])


def test_two_models_give_different_distilled_coefficients():
    X = RNG.uniform(-90, 90, (150, 2))
    Y = smooth_target(X) + RNG.normal(0, 0.3, (150, 3))
    knn = KNeighborsRegressor(n_neighbors=15).fit(X, Y)
    gpr = GaussianProcessRegressor(RBF(60.0), alpha=0.1, normalize_y=True).fit(X, Y)
    grid = reachable_grid(X, step_deg=5)
    a = distill(knn, grid, name="poly2:KNN").function
    b = distill(gpr, grid, name="poly2:GPR").function
    assert not np.allclose(a.coefficients, b.coefficients, rtol=1e-3, atol=1e-4)
    # ... and each is the least-squares polynomial of its own model's predictions
    np.testing.assert_allclose(
        a.coefficients, fit_polynomial(grid, knn.predict(grid)).coefficients, rtol=1e-10
    )


def test_fidelity_is_near_one_for_a_smooth_model_and_exact_for_a_polynomial_one():
    X = RNG.uniform(-90, 90, (150, 2))
    gpr = GaussianProcessRegressor(RBF(60.0), alpha=0.01, normalize_y=True).fit(X, smooth_target(X))
    grid = reachable_grid(X, step_deg=5)
    d = distill(gpr, grid, degree=4)
    assert d.fidelity_r2 > 0.999
    exact = distill(KNOWN, grid, degree=3)  # a cubic distilled into a cubic
    assert exact.fidelity_r2 == pytest.approx(1.0, abs=1e-12)
    assert exact.fidelity_mse < 1e-18


def test_fidelity_r2_is_that_of_the_model_explained_by_the_polynomial():
    # A straight line distilled from 0, 0, 0, 4 at x = 0..3, by hand: the line is
    # -0.8 + 1.2 x (fit -0.8, 0.4, 1.6, 2.8), residual sum 4.8, the model's spread
    # about its mean 12, the line's 7.2. R² of the model's values is 1 - 4.8 / 12
    # = 0.6; with the arguments swapped it would be 1 - 4.8 / 7.2 = 1/3.
    grid = np.array([[0.0], [1.0], [2.0], [3.0]])
    d = distill(
        None,
        grid,
        degree=1,
        inputs=("x",),
        outputs=("y",),
        predictions=[[0.0], [0.0], [0.0], [4.0]],
    )
    np.testing.assert_allclose(d.function.coefficients, [[-0.8, 1.2]], atol=1e-12)
    assert d.fidelity_r2 == pytest.approx(0.6, abs=1e-12)
    assert d.fidelity_mse == pytest.approx(4.8 / 4, abs=1e-12)
