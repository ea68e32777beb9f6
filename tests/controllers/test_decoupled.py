"""The paper's baseline: exact coefficients, shapes, errors."""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.controllers import Controller, DecoupledTransferFunction
from continuumlab.errors import CommandError
from continuumlab.robot.constant_curvature import tendon_lengths


def test_exact_coefficients_on_unit_targets():
    L = DecoupledTransferFunction()(np.array([[1.0, 0.0], [0.0, 1.0]]))
    np.testing.assert_array_equal(L[0], [1 / 1.5, -1 / 3, -1 / 3])
    np.testing.assert_array_equal(L[1], [0.0, 1 / 1.732, -1 / 1.732])


def test_linear_and_zero_sum():
    rng = np.random.default_rng(1)
    t = rng.uniform(-90, 90, (50, 2))
    ctrl = DecoupledTransferFunction()
    L = ctrl(t)
    assert L.shape == (50, 3)
    np.testing.assert_allclose(L.sum(axis=1), 0.0, atol=1e-12)
    np.testing.assert_allclose(ctrl(2 * t), 2 * L)


def test_is_constant_curvature_law_at_paper_radius():
    t = np.random.default_rng(2).uniform(-90, 90, (20, 2))
    # 1.732 vs sqrt(3) and 38.2 mm vs 1.5 mm/deg differ in the 4th digit only
    np.testing.assert_allclose(DecoupledTransferFunction()(t), tendon_lengths(t), atol=0.01)


def test_single_target_shape_and_protocol():
    ctrl = DecoupledTransferFunction()
    assert ctrl([30.0, 0.0]).shape == (3,)
    assert isinstance(ctrl, Controller)


@pytest.mark.parametrize(
    ("bad", "needle"),
    [
        (np.zeros((4, 3)), "shape"),
        (np.zeros(3), "shape"),
        (np.array([[1.0, np.nan]]), "row 0, column beta"),
        ([["a", 1.0]], "numbers"),
    ],
)
def test_bad_targets_raise_command_error(bad, needle):
    with pytest.raises(CommandError, match=needle):
        DecoupledTransferFunction()(bad)


def test_matrix_form_is_the_law_and_the_one_the_collector_solves_with():
    from continuumlab.collection.inverse import BASELINE
    from continuumlab.controllers.decoupled import COEFFICIENTS

    t = np.random.default_rng(3).uniform(-90, 90, (30, 2))
    np.testing.assert_allclose(t @ COEFFICIENTS.T, DecoupledTransferFunction()(t), atol=1e-12)
    assert BASELINE is COEFFICIENTS  # one copy of the law, not a second one to drift
    # Per degree of bend, the constant-curvature law at r = 38.2 mm (to 1e-4 mm/deg).
    np.testing.assert_allclose(COEFFICIENTS, tendon_lengths(np.eye(2)).T, atol=1e-4)
    assert DecoupledTransferFunction().equations() == [
        "L1 = α/1.5",
        "L2 = β/1.732 − α/3",
        "L3 = −β/1.732 − α/3",
    ]
