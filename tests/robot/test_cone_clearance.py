"""The bend-cone projection's shortcut: bends clear of the cone are returned untouched.

``project_onto_cone`` skips its cosines when every vertebra's |a| + |b| is below the
limit by ``CONE_CLEARANCE_RAD``: the tilt is at most |a| + |b|. Checked here against
the tilt computed independently from the hinge rotations (yaw half, pitch, yaw half),
and against the full computation (the cosines) on the same bends.
"""

from __future__ import annotations

import math

import numpy as np

from continuumlab.robot.kinematics import CONE_CLEARANCE_RAD, cos_tilt, project_onto_cone


def _rot(axis: int, angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    R = np.eye(3)
    i, j = [k for k in range(3) if k != axis]
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def _tilt(a: float, b: float) -> float:
    """Angle of the vertebra's axis from its parent's, from the rotations themselves."""
    R = _rot(1, a / 2) @ _rot(0, b) @ _rot(1, a / 2)
    return math.acos(min(1.0, max(-1.0, float(R[2, 2]))))


def test_tilt_is_at_most_the_sum_of_the_bends() -> None:
    rng = np.random.default_rng(3)
    for a, b in rng.uniform(-0.6, 0.6, (500, 2)):
        assert _tilt(a, b) <= abs(a) + abs(b) + 1e-15
        assert math.isclose(math.cos(_tilt(a, b)), float(cos_tilt(a, b)), abs_tol=1e-12)


def test_bends_clear_of_the_cone_come_back_as_given() -> None:
    rng = np.random.default_rng(4)
    limit = math.radians(4.8)
    for _ in range(200):
        q = rng.uniform(-1.0, 1.0, 10)
        qq = q.reshape(-1, 2)
        # the most bent vertebra just inside the shortcut's bound
        scale = (limit - 1.0001 * CONE_CLEARANCE_RAD) / np.abs(qq).sum(axis=1).max()
        q = q * scale * rng.uniform(0.5, 1.0) ** rng.integers(0, 2)
        out, on = project_onto_cone(q, limit)
        assert np.array_equal(out, q) and not on.any()
        # what the cosines say: every vertebra strictly inside, by more than the margin
        c = cos_tilt(q[0::2], q[1::2])
        assert np.all(c > math.cos(limit) + 1e-12)


def test_bends_at_the_cone_are_still_projected() -> None:
    """Just past the bound the full computation runs: a vertebra past the cone moves onto it."""
    limit = math.radians(4.8)
    q = np.array([0.0, 0.0, limit * 1.2, 0.0])  # a planar bend past its cone
    out, on = project_onto_cone(q, limit)
    assert on.tolist() == [False, True]
    assert math.isclose(out[2], limit, rel_tol=1e-12) and out[3] == 0.0
