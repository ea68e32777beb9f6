"""Closed loop: errors against targets known independently, and refinement."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from continuumlab.collection import GridDesign, Noise, collect
from continuumlab.controllers import DecoupledTransferFunction, PolynomialTransferFunction
from continuumlab.experiments.closed_loop import (
    ClosedLoopResult,
    Measurement,
    Reference,
    closed_loop,
    paper_targets,
    random_targets,
    tip_axis,
    workspace_targets,
)
from continuumlab.identify import fit_polynomial
from continuumlab.robot import RobotDesign, Simulator
from continuumlab.robot.constant_curvature import discrete_tendon_lengths


@pytest.fixture(scope="module")
def ideal():
    return Simulator(RobotDesign.preset("ideal", segments=2))


def exact_controller(design, offset=(0.0, 0.0)):
    """The ideal disk chain's exact lengths for target + offset (an independent oracle)."""

    def ctrl(targets):
        t = np.atleast_2d(np.asarray(targets, float)) + np.asarray(offset)
        return discrete_tendon_lengths(t, design.n_vertebrae, design.vertebra_spacing_mm)

    return ctrl


def test_errors_match_a_known_commanded_offset(ideal):
    """Commanding target + (2°, −1°) exactly: the tip misses by √5 degrees.

    The disk chain's exact lengths reach a target to within the ideal robot's small
    cable stretch (a few hundredths of a degree at 40°), so that is the tolerance.
    """
    d = ideal.design
    targets = paper_targets(limit_deg=40, step_deg=20)
    res = closed_loop(
        ideal,
        {"exact": exact_controller(d), "offset": exact_controller(d, (2.0, -1.0))},
        targets,
        timing=False,
    )
    assert res.score("exact").rms_error_deg < 0.05
    frame = res.per_target[res.per_target["controller"] == "offset"]
    np.testing.assert_allclose(frame["error_deg"], np.sqrt(5.0), atol=0.06)
    np.testing.assert_allclose(frame["reached_alpha"] - frame["target_alpha"], 2.0, atol=0.06)
    np.testing.assert_allclose(frame["reached_beta"] - frame["target_beta"], -1.0, atol=0.06)
    assert res.best == "exact"
    by_set = res.score("offset").rms_error_deg_by_set
    assert set(by_set) == {"yaw sweep", "pitch sweep"}
    assert by_set["yaw sweep"] == pytest.approx(np.sqrt(5.0), abs=0.06)
    # the tip position error of the exact command against the reference is ~0
    assert res.score("exact").rms_position_error_mm < 0.2
    assert res.score("offset").rms_position_error_mm > 1.0


def test_ideal_robot_baseline_near_exact_and_learning_does_not_hurt(ideal):
    """On the ideal robot (±30°, where constant curvature holds) the baseline is near
    exact, and no polynomial identified from its noisy measurements does worse."""
    box = (-30.0, 30.0)
    data = collect(ideal, GridDesign(7.5, box, box), repeats=2, noise=Noise(), progress=False)
    learned = {
        f"poly{d}:direct": fit_polynomial(data.X, data.Y, degree=d, name=f"poly{d}:direct")
        for d in (1, 2, 3, 4)
    }
    targets = workspace_targets(data.X, n_random=20, seed=3, step_deg=10, limit_deg=30)
    res = closed_loop(
        ideal, {"baseline": DecoupledTransferFunction(), **learned}, targets, timing=False
    )
    base = res.score("baseline")
    assert base.rms_error_deg < 0.15 and base.n_reachable == len(targets)
    for name in learned:
        assert res.score(name).rms_error_deg <= base.rms_error_deg + 0.01, name
        assert res.score(name).max_error_deg <= base.max_error_deg + 0.02, name


class AffineTracker:
    """A fake robot + tracker: reached = G · bend(L) + b, known exactly (no simulator)."""

    gain = np.array([[0.9, 0.05], [-0.04, 0.85]])
    bias = np.array([1.5, -2.0])

    def __init__(self):
        self.calls = 0

    def angles(self, L):
        # the baseline is linear and invertible on its sum-zero plane
        B = DecoupledTransferFunction()(np.eye(2)).T
        bend = np.asarray(L) @ np.linalg.pinv(B).T
        return bend @ self.gain.T + self.bias

    def __call__(self, L):
        self.calls += 1
        a = self.angles(L)
        return Measurement(a, np.column_stack([a, np.zeros(len(a))]), np.ones(len(a), bool))


def test_refinement_with_a_pluggable_pose_source_removes_an_affine_error():
    tracker = AffineTracker()
    T = random_targets(None, 40, seed=0, limit_deg=60)
    # the exact answer, known in closed form: lengths with G·bend + b = t
    B = DecoupledTransferFunction()(np.eye(2)).T
    bend = np.linalg.solve(tracker.gain, (T.targets - tracker.bias).T).T
    ref = Reference(
        L=bend @ B.T,
        reached_deg=T.targets.copy(),
        tip_mm=np.column_stack([T.targets, np.zeros(len(T))]),
        reachable=np.ones(len(T), bool),
        error_deg=np.zeros(len(T)),
    )
    res = closed_loop(
        None,
        {"baseline": DecoupledTransferFunction()},
        T,
        measure=tracker,
        reference=ref,
        stroke_mm=500.0,
        refine=4,
        refine_degree=1,
        timing=False,
    )
    rounds = [r["rms_error_deg"] for r in res.refinement["baseline"]]
    # round 0 is the baseline's error, computed here by hand
    miss = np.hypot(*(tracker.angles(DecoupledTransferFunction()(T.targets)) - T.targets).T)
    assert rounds[0] == pytest.approx(np.sqrt(np.mean(miss**2)), rel=1e-9)
    assert rounds[-1] < 1e-3 * rounds[0]
    assert all(b <= a for a, b in itertools.pairwise(rounds))
    assert isinstance(res.refined["baseline"], PolynomialTransferFunction)
    assert tracker.calls == 1 + 4  # the controller as given (round 0), then rounds 1..4


def test_tip_axis_convention():
    # alpha toward +x, beta toward −y; small angles: axis ≈ (α, −β, 1) in radians
    np.testing.assert_allclose(tip_axis([[1e-3, 2e-3]])[0], [np.radians(1e-3),
                               -np.radians(2e-3), 1.0], atol=1e-12)  # fmt: skip
    assert np.allclose(np.linalg.norm(tip_axis(np.random.default_rng(0).uniform(-90, 90, (9, 2))),
                                      axis=1), 1.0)  # fmt: skip


def test_random_targets_are_seeded_and_inside_the_region():
    region = [[-30.0, -30.0], [30.0, -30.0], [0.0, 30.0]]
    a = random_targets(region, 50, seed=4)
    b = random_targets(region, 50, seed=4)
    assert np.array_equal(a.targets, b.targets)
    assert np.all(a.targets[:, 1] <= 30 - 2 * np.abs(a.targets[:, 0]) + 1e-9)
    sweeps = paper_targets()
    assert len(sweeps) == 38 and set(sweeps.sets) == {"yaw sweep", "pitch sweep"}


def test_result_saves_and_loads(ideal, tmp_path):
    d = ideal.design
    res = closed_loop(ideal, {"baseline": DecoupledTransferFunction(),
                              "exact": exact_controller(d)},
                      paper_targets(limit_deg=30, step_deg=30), refine=1)  # fmt: skip
    res.save(tmp_path)
    back = ClosedLoopResult.load(tmp_path)
    assert back.best == res.best == "exact"
    assert [s.name for s in back.scores] == ["baseline", "exact"]
    assert back.score("baseline").rms_error_deg == pytest.approx(
        res.score("baseline").rms_error_deg
    )
    assert set(back.backbones) == {"baseline", "exact"}
    assert back.refinement == res.refinement
    doc = back.to_json_dict()
    keys = {"name", "rms_error_deg", "max_error_deg", "rms_position_error_mm", "us_per_command"}
    assert keys <= set(doc["controllers"][0])
    assert res.score("exact").us_per_command > 0
