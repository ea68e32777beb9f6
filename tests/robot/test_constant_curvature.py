"""The analytic constant-curvature model."""

from __future__ import annotations

import numpy as np

from continuumlab.robot.constant_curvature import (
    bend_from_lengths,
    discrete_tendon_lengths,
    tendon_lengths,
)


def test_paper_radius_gives_one_over_one_point_five():
    np.testing.assert_allclose(tendon_lengths([[1.0, 0.0]])[0, 0], 1 / 1.5, rtol=1e-3)


def test_direction_of_tendons():
    # yaw toward +x shortens the tendons on the +x side (2 and 3), lengthens tendon 1 (-x)
    L = tendon_lengths([10.0, 0.0])
    assert L[0] > 0 and L[1] < 0 and L[2] < 0
    # positive pitch bends toward -y: tendon 3 (at -60°, y < 0) shortens
    L = tendon_lengths([0.0, 10.0])
    assert L[2] < 0 < L[1] and abs(L[0]) < 1e-12


def test_inverse_round_trip():
    a = np.random.default_rng(0).uniform(-90, 90, (30, 2))
    np.testing.assert_allclose(bend_from_lengths(tendon_lengths(a)), a, atol=1e-9)


def test_discrete_chords_shorten_every_tendon():
    a = np.array([[60.0, 0.0]])
    cont, disc = tendon_lengths(a), discrete_tendon_lengths(a, 5, 30.0)
    # shorter by the same common-mode amount 2h(1 - cos(theta_j / 2)) per joint
    h, tj = 15.0, np.deg2rad(60.0) / 5
    common = 5 * 2 * h * (np.cos(tj / 2) - 1)
    np.testing.assert_allclose(disc.sum(), 3 * common, rtol=1e-9)
    assert (disc - cont < 0.05).all()
