"""The noise model's spread is what was asked."""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.collection.noise import Noise
from continuumlab.errors import ContinuumLabError


def test_sample_standard_deviation_matches_the_request():
    n = Noise(angle_deg=0.25, length_mm=0.04, seed=11)
    a0, L0 = np.full((100_000, 2), 30.0), np.full((100_000, 3), -7.0)
    a, L = n.apply(a0, L0)
    # sample std of 100 000 draws: relative standard error 1/sqrt(2n) = 0.22 %
    np.testing.assert_allclose((a - a0).std(axis=0, ddof=1), 0.25, rtol=0.01)
    np.testing.assert_allclose((L - L0).std(axis=0, ddof=1), 0.04, rtol=0.01)
    np.testing.assert_allclose((a - a0).mean(axis=0), 0, atol=0.25 * 5 / np.sqrt(1e5))
    # independent channels
    assert abs(np.corrcoef((a - a0)[:, 0], (a - a0)[:, 1])[0, 1]) < 0.02


def test_zero_noise_is_exact_and_seeds_reproduce():
    a, L = Noise(0.0, 0.0).apply(np.ones((5, 2)), np.ones((5, 3)))
    assert (a == 1).all() and (L == 1).all()
    x = Noise(0.1, 0.1, seed=3).apply(np.zeros((4, 2)), np.zeros((4, 3)))
    y = Noise(0.1, 0.1, seed=3).apply(np.zeros((4, 2)), np.zeros((4, 3)))
    z = Noise(0.1, 0.1, seed=4).apply(np.zeros((4, 2)), np.zeros((4, 3)))
    assert np.array_equal(x[0], y[0]) and not np.array_equal(x[0], z[0])


def test_round_trip_and_bad_values():
    n = Noise(0.2, 0.01, seed=None)
    assert Noise.from_dict(n.to_dict()) == n
    for bad in (dict(angle_deg=-1), dict(length_mm=float("nan")), dict(seed="x")):
        with pytest.raises(ContinuumLabError):
            Noise(**bad)


def test_a_chunk_stream_overrides_the_fixed_seed():
    n = Noise(0.1, 0.1, seed=3)
    a = n.apply(
        np.zeros((4, 2)), np.zeros((4, 3)), n.rng(np.random.SeedSequence(3, spawn_key=(0,)))
    )
    b = n.apply(
        np.zeros((4, 2)), np.zeros((4, 3)), n.rng(np.random.SeedSequence(3, spawn_key=(1,)))
    )
    assert not np.array_equal(a[0], b[0])
    c = n.apply(
        np.zeros((4, 2)), np.zeros((4, 3)), n.rng(np.random.SeedSequence(3, spawn_key=(1,)))
    )
    assert np.array_equal(b[0], c[0]) and np.array_equal(b[1], c[1])
    # without a stream the fixed seed is used
    assert np.array_equal(
        n.apply(np.zeros((4, 2)), np.zeros((4, 3)))[0],
        n.apply(np.zeros((4, 2)), np.zeros((4, 3)), np.random.default_rng(3))[0],
    )
