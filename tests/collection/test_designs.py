"""Designs of experiment cover what they claim."""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.collection.designs import (
    ForwardDesign,
    GridDesign,
    LatinHypercubeDesign,
    SobolDesign,
    TrajectoryDesign,
    design_from_dict,
)
from continuumlab.errors import ContinuumLabError


def test_default_grid_is_the_papers_19_by_19():
    t = GridDesign().targets()
    assert t.shape == (361, 2)
    expected = np.arange(-90.0, 91.0, 10.0)
    assert np.array_equal(np.unique(t[:, 0]), expected)
    assert np.array_equal(np.unique(t[:, 1]), expected)
    assert len(np.unique(t, axis=0)) == 361  # every combination exactly once


def test_grid_with_custom_box_and_step():
    t = GridDesign(step_deg=5, alpha_range_deg=(-20, 20), beta_range_deg=(0, 10)).targets()
    assert t.shape == (9 * 3, 2)
    assert t[:, 0].min() == -20 and t[:, 0].max() == 20 and set(t[:, 1]) == {0.0, 5.0, 10.0}


def test_sobol_balance_every_dyadic_cell_holds_one_point():
    # 256 points of a 2-D Sobol' net (t = 0): each of the 16 x 16 cells holds exactly one,
    # and so does each of the 2 x 128 and 128 x 2 slabs.
    t = SobolDesign(n=256, seed=7).targets()
    u = (t + 90) / 180
    assert ((u >= 0) & (u < 1)).all()
    for na, nb in [(16, 16), (2, 128), (128, 2), (256, 1)]:
        cells = np.floor(u[:, 0] * na).astype(int) * nb + np.floor(u[:, 1] * nb).astype(int)
        assert np.array_equal(np.bincount(cells, minlength=na * nb), np.ones(na * nb)), (na, nb)


def test_sobol_seed_changes_the_points_and_is_reproducible():
    a = SobolDesign(n=64, seed=1).targets()
    assert np.array_equal(a, SobolDesign(n=64, seed=1).targets())
    assert not np.array_equal(a, SobolDesign(n=64, seed=2).targets())


def test_latin_hypercube_one_point_per_stratum():
    n = 50
    t = LatinHypercubeDesign(
        n=n, alpha_range_deg=(-40, 40), beta_range_deg=(10, 60), seed=3
    ).targets()
    sa = np.floor((t[:, 0] + 40) / 80 * n).astype(int)
    sb = np.floor((t[:, 1] - 10) / 50 * n).astype(int)
    assert sorted(sa) == list(range(n)) and sorted(sb) == list(range(n))


def test_serpentine_moves_one_step_at_a_time_and_alternates_direction():
    d = TrajectoryDesign(step_deg=10, order="serpentine")
    t = d.targets()
    p0, p1, p2 = d.paths(3)
    for p in (p0, p1):
        assert sorted(p) == list(range(len(t)))  # every target once per repeat
        jumps = np.abs(np.diff(t[p], axis=0)).sum(axis=1)
        assert np.all(jumps == 10.0)  # neighbours follow each other
    assert np.array_equal(p1, p0[::-1]) and np.array_equal(p2, p0)


def test_random_paths_differ_per_repeat_and_are_seeded():
    d = TrajectoryDesign(step_deg=30, order="random", seed=4)
    p = d.paths(3)
    assert all(sorted(x) == list(range(49)) for x in p)
    assert not np.array_equal(p[0], p[1])
    assert all(np.array_equal(a, b) for a, b in zip(p, d.paths(3), strict=True))


def test_forward_design_on_the_sum_zero_plane_within_stroke():
    L = ForwardDesign(n=400, max_mm=30, seed=2).commands()
    assert L.shape == (400, 3)
    np.testing.assert_allclose(L.sum(axis=1), 0, atol=1e-12)
    assert np.abs(L).max() <= 30 * 4 / 3  # projection of a ±30 cube onto the plane
    raw = ForwardDesign(n=400, max_mm=30, sum_zero=False, seed=2).commands()
    assert np.abs(raw).max() <= 30 and np.abs(raw.sum(axis=1)).max() > 1


@pytest.mark.parametrize(
    "design",
    [
        GridDesign(step_deg=15),
        SobolDesign(n=32, seed=5),
        LatinHypercubeDesign(n=20, seed=6),
        TrajectoryDesign(step_deg=45, order="random", seed=1),
        ForwardDesign(n=9, max_mm=12.5, seed=3),
    ],
)
def test_to_dict_round_trip(design):
    again = design_from_dict(design.to_dict())
    assert again == design


@pytest.mark.parametrize(
    "make",
    [
        lambda: GridDesign(step_deg=0),
        lambda: GridDesign(alpha_range_deg=(10, -10)),
        lambda: SobolDesign(n=1),
        lambda: LatinHypercubeDesign(beta_range_deg=(0, 400)),
        lambda: TrajectoryDesign(order="spiral"),
        lambda: ForwardDesign(max_mm=-1),
    ],
)
def test_bad_parameters_raise_clear_errors(make):
    with pytest.raises(ContinuumLabError):
        make()
