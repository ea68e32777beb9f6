"""JointMap's bend stiffness by slices: the bytes of the dense product Pᵀ K P.

The static solve maps a (3n, 3n) hinge stiffness to bends every iteration; the
sliced form must round exactly as the two products with P do (weights 1 and ½,
zeros elsewhere), for either joint order, at magnitudes from 1e-8 to 1e3.
"""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.robot.kinematics import JointMap


@pytest.mark.parametrize("order", ["yaw-pitch", "pitch-yaw"])
@pytest.mark.parametrize("n", [1, 5, 20])
def test_sliced_matrix_equals_dense_product(order, n):
    rng = np.random.default_rng(n)
    jmap = JointMap(n, order)
    for _ in range(10):
        K = rng.normal(size=(3 * n, 3 * n)) * 10.0 ** rng.uniform(-8, 3, size=(3 * n, 3 * n))
        K = K + K.T
        assert np.array_equal(jmap.matrix(K), jmap.P.T @ K @ jmap.P)


def test_matrix_of_a_known_stiffness():
    # one vertebra, yaw split in halves: a unit spring on each hinge gives the bends
    # 2·(½)² = ½ in yaw (two half hinges) and 1 in pitch
    jmap = JointMap(1, "yaw-pitch")
    assert np.array_equal(jmap.matrix(np.eye(3)), np.diag([0.5, 1.0]))
