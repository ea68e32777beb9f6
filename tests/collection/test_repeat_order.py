"""Repeat order: on a path-dependent robot the repeats after the first visit in a shuffle.

With tendon friction the lengths that reach a target depend on where the robot
came from. If every repeat visits the targets in the same order, the repeats of
a target come from the same predecessor and differ only by the tracker's noise:
the noise floor then holds none of the hysteresis that a new target, approached
from elsewhere, shows. Shuffled repeats put the hysteresis into the floor, so a
model's test MSE can approach it.
"""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.collection.collect import collect
from continuumlab.collection.designs import (
    GridDesign,
    LatinHypercubeDesign,
    SobolDesign,
    TargetList,
    TrajectoryDesign,
    visiting_order,
)
from continuumlab.collection.noise import Noise
from continuumlab.stats import noise_floor
from doubles import AffineRobot

GAIN = [[0.82, 0.12], [-0.07, 0.91]]
BOX = (-40.0, 40.0)


def _robot(friction_deg: float = 0.0) -> AffineRobot:
    return AffineRobot(gain=GAIN, offset_deg=[-4.0, 1.5], friction_deg=friction_deg)


@pytest.mark.parametrize(
    "design",
    [
        GridDesign(20, BOX, BOX),
        SobolDesign(12, BOX, BOX, seed=3),
        LatinHypercubeDesign(12, BOX, BOX, seed=3),
        TargetList.of(np.array([[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]])),
    ],
)
def test_without_path_dependence_the_order_is_the_designs_own(design):
    got = visiting_order(design, 4, path_dependent=False, seed=7)
    want = design.paths(4)
    assert len(got) == 4 and all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))


def test_path_dependent_repeats_are_seeded_permutations_of_the_first():
    design = SobolDesign(12, BOX, BOX, seed=3)
    a = visiting_order(design, 4, path_dependent=True, seed=7)
    assert np.array_equal(a[0], np.arange(12))
    assert all(sorted(p.tolist()) == list(range(12)) for p in a)
    assert len({tuple(p) for p in a}) == 4  # each repeat its own order
    b = visiting_order(design, 4, path_dependent=True, seed=7)
    assert all(np.array_equal(p, q) for p, q in zip(a, b, strict=True))  # seeded
    c = visiting_order(design, 4, path_dependent=True, seed=8)
    assert any(not np.array_equal(p, q) for p, q in zip(a[1:], c[1:], strict=True))


def test_a_trajectorys_order_is_kept_with_friction():
    design = TrajectoryDesign(step_deg=20, alpha_range_deg=BOX, beta_range_deg=BOX)
    got = visiting_order(design, 3, path_dependent=True, seed=1)
    assert all(np.array_equal(a, b) for a, b in zip(got, design.paths(3), strict=True))


def test_a_frictionless_collection_visits_in_the_designs_order():
    design = SobolDesign(10, BOX, BOX, seed=2)
    ds = collect(_robot(), design, repeats=3, noise=Noise(), seed=5, progress=False)
    f = ds.frame
    for r in range(3):
        rows = f[f["repeat"] == r].sort_values("step")
        assert rows["target_id"].tolist() == list(range(10))
    assert "repeat_order" not in ds.meta["solver"]  # the key of its checkpoint as before


def _floor_and_mean_model_mse(friction_deg: float) -> tuple[float, float]:
    """The floor of a shuffled-repeat collection and a per-target mean model's test MSE.

    The test set: the same targets collected again, listed in another order and
    with another seed, so every test row comes from other predecessors.
    """
    design = SobolDesign(24, BOX, BOX, seed=4)
    robot = _robot(friction_deg)
    noise = Noise(angle_deg=0.0, length_mm=0.0)  # the spread is the hysteresis alone
    train = collect(robot, design, repeats=4, noise=noise, seed=1, progress=False, tol_deg=1e-6)
    f = train.frame
    X, Y = f[["alpha", "beta"]].to_numpy(), f[["L1", "L2", "L3"]].to_numpy()
    floor = noise_floor(X, Y, f["target_id"].to_numpy())
    assert floor is not None
    order = np.random.default_rng(0).permutation(24)
    test = collect(robot, TargetList.of(design.targets()[order]), repeats=2, noise=noise,
                   seed=2, progress=False, tol_deg=1e-6)  # fmt: skip
    t = test.frame
    means = f.groupby("target_id")[["L1", "L2", "L3"]].mean().to_numpy()
    pred = means[order[t["target_id"].to_numpy()]]
    return floor.mse, float(np.mean((pred - t[["L1", "L2", "L3"]].to_numpy()) ** 2))


def test_shuffled_repeats_put_the_hysteresis_into_the_floor():
    small, mse_small = _floor_and_mean_model_mse(0.3)
    large, mse_large = _floor_and_mean_model_mse(1.2)
    frictionless, _ = _floor_and_mean_model_mse(0.0)
    # the spread of the repeats grows with the friction (4x the hysteresis: ~16x the variance)
    assert frictionless < 1e-9 * small
    assert large > 8 * small
    # the per-target mean, the best history-free map, is tested against what the floor
    # says: within a factor near 1 + 1/repeats, not orders of magnitude above it
    for floor, mse in ((small, mse_small), (large, mse_large)):
        assert 0.5 < mse / floor < 2.5
