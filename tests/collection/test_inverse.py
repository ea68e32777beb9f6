"""The inverse solve with more tendons than task dimensions (4 and 9 tendons).

The rule for the free directions (collection/inverse.py): the lengths are the
routing's uniform constant-curvature bend of the commanded angles, so a 4-tendon
robot bending toward tendon 1 pulls tendon 1 and lets tendon 3 out by the same
amount, and each segment's three tendons at 120° sum to zero.
"""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.collection.inverse import command_map, solve_targets
from continuumlab.robot.constant_curvature import uniform_influence
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.simulator import Simulator

FOUR = [{"angle_deg": a} for a in (0, 90, 180, 270)]
NINE = [
    {"angle_deg": 120.0 * k + 40.0 * s, "end_segment": s + 1, "radius_mm": 30.0}
    for s in range(3)
    for k in range(3)
]


def four(**changes) -> RobotDesign:
    params = {"segments": 1, "vertebrae_per_segment": 5, "tendon_radius_mm": 20.0, "tendons": FOUR}
    return RobotDesign.preset("ideal", **{**params, **changes})


def test_four_tendons_bend_toward_tendon_1_symmetrically():
    sim = Simulator(four())
    sol = solve_targets(sim, [[12.0, 0.0], [0.0, -12.0]], tol_deg=1e-3)
    assert sol.reachable.all()
    L = sol.L
    # toward +x (tendon 1 at 0°): tendon 1 in, tendon 3 out by as much, 2 and 4 alike
    assert L[0, 0] < 0 and L[0, 0] == pytest.approx(-L[0, 2], rel=1e-12)
    assert L[0, 1] == pytest.approx(-L[0, 3], abs=1e-12) and abs(L[0, 1]) < 1e-3 * abs(L[0, 0])
    # toward +y (β < 0; tendon 2 at 90°): the same pull, on tendons 2 and 4
    assert L[1, 1] == pytest.approx(L[0, 0], rel=1e-3) and L[1, 1] == pytest.approx(-L[1, 3])
    np.testing.assert_allclose(sim.settle_many(L).angles, sol.reached, atol=0)


def test_the_commands_are_in_the_drives_units():
    plain = solve_targets(Simulator(four()), [[10.0, 5.0]], tol_deg=1e-3)
    geared = [{**t, "spool_scale_mm_per_unit": 0.25, "length_offset_mm": 2.0, "slack_mm": 1.0}
              for t in FOUR]  # fmt: skip
    sim = Simulator(four(tendons=geared))
    sol = solve_targets(sim, [[10.0, 5.0]], tol_deg=1e-3)
    assert sol.reachable.all()
    np.testing.assert_allclose(sim.cable_lengths_mm(sol.L), plain.L, atol=1e-9)
    assert np.abs(sol.L - plain.L).max() > 1.0  # motor units, not mm


def test_nine_tendons_reach_the_tip_target_with_balanced_segments():
    d = RobotDesign.preset("ideal", segments=3, vertebrae_per_segment=3, tendons=NINE)
    sim = Simulator(d)
    cmap = command_map(sim)
    np.testing.assert_array_equal(cmap.matrix, uniform_influence(d.tendon_layout, 3))
    sol = solve_targets(sim, [[30.0, -20.0], [-15.0, 25.0]], tol_deg=0.01)
    assert sol.reachable.all()
    # each segment's three tendons at 120° change by amounts that sum to zero
    np.testing.assert_allclose(sol.L.reshape(2, 3, 3).sum(axis=2), 0.0, atol=1e-9)
    # a tendon ending on segment e changes by e/N of a full-length tendon at its angle
    full = uniform_influence(tuple(t.ending(3) for t in d.replace(tendons=[
        {**t, "end_segment": 3} for t in NINE]).tendon_layout), 3)  # fmt: skip
    np.testing.assert_allclose(cmap.matrix, full * np.repeat([1 / 3, 2 / 3, 1.0], 3)[:, None])


def test_the_default_robot_keeps_the_papers_baseline():
    from continuumlab.collection.inverse import BASELINE

    assert command_map(Simulator(RobotDesign.preset(segments=1))).matrix is BASELINE
