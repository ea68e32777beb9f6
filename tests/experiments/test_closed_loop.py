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
    by_set = res.by_set().set_index(["controller", "set"])["rms_error_deg"]
    assert set(by_set.loc["offset"].index) == {"yaw sweep", "pitch sweep"}
    assert by_set.loc[("offset", "yaw sweep")] == pytest.approx(np.sqrt(5.0), abs=0.06)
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
    # scored on the 20 random targets only; the sweeps are on-grid figures
    assert base.rms_error_deg < 0.15 and base.n_reachable == base.n_targets == 20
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


def test_rms_is_over_the_reachable_targets_on_the_default_robot():
    """The default (non-ideal) robot, N = 1, reaches 10° but not 80°: the RMS is the
    reachable targets' own, computed here by hand, not the one over every target."""
    sim = Simulator(RobotDesign.preset("tensegrity-spine", segments=1))
    T = np.array([[5.0, 0.0], [-8.0, 4.0], [0.0, 10.0], [80.0, 0.0], [0.0, -80.0]])
    res = closed_loop(sim, {"baseline": DecoupledTransferFunction()}, T, timing=False)
    reach = res.reference.reachable
    assert reach[:3].all() and not reach[3:].any()
    err = res.per_target["error_deg"].to_numpy(float)
    score = res.score("baseline")
    assert score.rms_error_deg == pytest.approx(np.sqrt(np.mean(err[reach] ** 2)), rel=1e-12)
    assert score.max_error_deg == pytest.approx(err[reach].max(), rel=1e-12)
    # the unreachable targets miss by far more: over all targets the RMS would be larger
    assert np.sqrt(np.mean(err**2)) > 2 * score.rms_error_deg
    assert score.n_reachable == 3 and score.n_targets == 5


def _affine_reference(tracker, T):
    B = DecoupledTransferFunction()(np.eye(2)).T
    bend = np.linalg.solve(tracker.gain, (T - tracker.bias).T).T
    return Reference(
        L=bend @ B.T,
        reached_deg=T.copy(),
        tip_mm=np.column_stack([T, np.zeros(len(T))]),
        reachable=np.ones(len(T), bool),
        error_deg=np.zeros(len(T)),
    )


def test_scores_are_the_mean_of_the_unseen_draws_with_a_t_interval():
    """Three draws of unseen targets and the on-grid sweeps: the RMS is the mean of the
    draws' RMS (the sweeps apart), its interval Student's t over the three."""
    from scipy import stats

    from continuumlab.experiments.closed_loop import unseen_targets

    tracker = AffineTracker()
    grid = paper_targets(limit_deg=40, step_deg=20)
    tset = grid + unseen_targets(None, grid.targets, n=15, draws=3, seed=2, limit_deg=40)
    T = tset.targets
    res = closed_loop(None, {"baseline": DecoupledTransferFunction()}, tset,
                      measure=tracker, reference=_affine_reference(tracker, T),
                      stroke_mm=500.0, timing=False)  # fmt: skip
    miss = np.hypot(*(tracker.angles(DecoupledTransferFunction()(T)) - T).T)
    per_draw = [np.sqrt(np.mean(miss[tset.sets == f"unseen {k}"] ** 2)) for k in (1, 2, 3)]
    half = stats.t.ppf(0.975, 2) * np.std(per_draw, ddof=1) / np.sqrt(3)
    s = res.score("baseline")
    assert s.rms_error_deg == pytest.approx(np.mean(per_draw), rel=1e-12)
    assert s.rms_ci95_low_deg == pytest.approx(np.mean(per_draw) - half, rel=1e-9)
    assert s.rms_ci95_high_deg == pytest.approx(np.mean(per_draw) + half, rel=1e-9)
    on_grid = np.isin(tset.sets, ["yaw sweep", "pitch sweep"])
    assert s.on_grid_rms_error_deg == pytest.approx(np.sqrt(np.mean(miss[on_grid] ** 2)))
    assert s.n_targets == 45 and s.n_draws == 3
    bend = res.by_bend()
    assert bend["n_reachable"].sum() == 45  # every unseen target in one bin, no sweep


class ExactModel:
    """A 'model' that predicts the affine tracker's exact lengths, storing many numbers."""

    def __init__(self, tracker, size=1000):
        self.tracker = tracker
        self.weights_ = np.zeros(size)

    def predict(self, X):
        return _affine_reference(self.tracker, np.asarray(X, float)).L


def test_best_is_the_lowest_error_within_the_operation_budget():
    """An exact model that costs 2000 operations loses to the baseline under a budget
    of 1000 and wins without one; a refined controller is never a candidate."""
    from continuumlab.controllers import ModelController

    tracker = AffineTracker()
    T = random_targets(None, 30, seed=1, limit_deg=40)
    controllers = {
        "baseline": DecoupledTransferFunction(),
        "exact": ModelController(ExactModel(tracker), name="exact"),
    }
    kw = dict(measure=tracker, reference=_affine_reference(tracker, T.targets), stroke_mm=500.0,
              timing=False)  # fmt: skip
    free = closed_loop(None, controllers, T, **kw)
    assert free.score("exact").operations_per_command == 2000
    assert free.best == "exact" and free.best_model == "exact"
    tight = closed_loop(None, controllers, T, operation_budget=1000, refine=2, **kw)
    assert not tight.score("exact").within_budget
    assert tight.score("exact").rms_error_deg < 1e-9 < tight.score("baseline").rms_error_deg
    assert tight.best == "baseline" and tight.best_model is None
    assert tight.to_json_dict()["best"] == "baseline"


def test_loading_a_damaged_result_is_one_line(ideal, tmp_path):
    import json

    from continuumlab.errors import ContinuumLabError

    res = closed_loop(ideal, {"baseline": DecoupledTransferFunction()},
                      paper_targets(limit_deg=30, step_deg=30), timing=False)  # fmt: skip
    res.save(tmp_path)
    path = tmp_path / "closed_loop.json"
    doc = json.loads(path.read_text())
    for damage, words in (
        (lambda d: d.update(schema_version=1), "schema_version 1"),
        (lambda d: d["controllers"][0].update(rms_error_deg="0.1"), "rms_error_deg must be"),
        (lambda d: d["controllers"][0].pop("kind"), "exactly the fields"),
    ):
        bad = json.loads(json.dumps(doc))
        damage(bad)
        path.write_text(json.dumps(bad))
        with pytest.raises(ContinuumLabError, match=words) as info:
            ClosedLoopResult.load(tmp_path)
        assert "\n" not in str(info.value)
    path.write_text("{not json")
    with pytest.raises(ContinuumLabError, match="malformed"):
        ClosedLoopResult.load(tmp_path)


def test_a_model_that_loses_to_its_polynomial_is_explained():
    """A model exact on the 10° grid and √6 mm off between: its degree-1 polynomial (exact
    everywhere) wins, and the note gives both controllers' command errors on and off the grid."""
    from continuumlab.controllers import ModelController

    tracker = AffineTracker()

    class GridOnly(ExactModel):
        def predict(self, X):
            X = np.asarray(X, float)
            on = np.all(np.isclose(X % 10.0, 0.0) | np.isclose(X % 10.0, 10.0), axis=1)
            # off the grid: 2 mm more on tendon 1, 1 mm less on 2 and 3 (a bend)
            return super().predict(X) + np.where(on, 0.0, 1.0)[:, None] * [2.0, -1.0, -1.0]

    grid = paper_targets(limit_deg=40, step_deg=10)
    tset = grid + random_targets(None, 20, seed=5, limit_deg=40)
    T = tset.targets
    ref = _affine_reference(tracker, T)
    exact_poly = fit_polynomial(T, ref.L, degree=1, name="poly1:M")
    controllers = {"M": ModelController(GridOnly(tracker), name="M"), "poly1:M": exact_poly}
    res = closed_loop(None, controllers, tset, measure=tracker, reference=ref, stroke_mm=500.0,
                      timing=False)  # fmt: skip
    (note,) = res.info["notes"]
    assert note.startswith("M loses to its own polynomial poly1:M")
    assert "M 0 on the grid (training targets), 2.45 off it" in note  # √6 mm
    import re

    on, off = re.search(r"poly1:M (\S+) and (\S+)\. ", note).groups()
    assert float(on) < 1e-9 and float(off) < 1e-9
    assert "strays between them" in note
