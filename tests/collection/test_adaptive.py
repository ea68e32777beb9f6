"""Adaptive collection: picks where the variance is largest, budget, rounds, resume, seeds."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF

from continuumlab.collection import adaptive
from continuumlab.collection.adaptive import choose_batch, collect_adaptive
from continuumlab.collection.collect import collect
from continuumlab.collection.designs import AdaptiveDesign, SobolDesign, design_from_dict
from continuumlab.collection.noise import Noise
from continuumlab.errors import ContinuumLabError
from doubles import AffineRobot

LINE = np.linspace(0.0, 1.0, 201)[:, None]


def _gp(X, length=0.15):
    X = np.asarray(X, dtype=float).reshape(len(X), -1)
    return GaussianProcessRegressor(RBF(length), optimizer=None).fit(X, np.zeros(len(X)))


@pytest.mark.parametrize("criterion", ["variance", "integrated"])
def test_next_point_lands_in_the_largest_gap_of_a_line(criterion):
    # data at 0, 0.1, 0.2 and 1: the gap (0.2, 1) is the largest; by symmetry of the two
    # nearest data its most uncertain (and most informative) point is near its middle, 0.6
    gp = _gp([[0.0], [0.1], [0.2], [1.0]])
    j = choose_batch(gp, LINE, 1, criterion=criterion)[0]
    assert abs(LINE[j, 0] - 0.6) < 0.05
    # the pick is the argmax of the GP's own predictive standard deviation
    if criterion == "variance":
        assert j == int(np.argmax(gp.predict(LINE, return_std=True)[1]))


def test_a_batch_spreads_out_by_the_conditional_update():
    gp = _gp([[0.0], [1.0]])
    picks = LINE[choose_batch(gp, LINE, 3, criterion="variance"), 0]
    # the first at the middle; conditioned on it, the next two in the middle of each half
    assert abs(picks[0] - 0.5) < 0.01
    assert sorted(np.round(picks[1:], 1).tolist()) == [0.2, 0.8] or sorted(
        np.round(picks[1:], 1).tolist()
    ) == [0.3, 0.7]
    assert np.min(np.abs(np.diff(np.sort(picks)))) > 0.2


def test_two_dimensional_pick_fills_the_hole_of_a_grid():
    g = np.linspace(-1, 1, 9)
    A, B = np.meshgrid(g, g, indexing="ij")
    pts = np.column_stack([A.ravel(), B.ravel()])
    hole = np.abs(pts - [0.5, -0.5]).max(axis=1) < 0.3  # 9 grid points removed around it
    gp = _gp(pts[~hole], length=0.3)
    cand = np.random.default_rng(0).uniform(-1, 1, (400, 2))
    j = choose_batch(gp, cand, 1, criterion="variance")[0]
    assert np.abs(cand[j] - [0.5, -0.5]).max() < 0.3


def test_design_rounds_and_validation():
    assert AdaptiveDesign(budget=30, batch=8, initial=10).rounds() == [10, 8, 8, 4]
    assert sum(AdaptiveDesign(budget=7, batch=3, initial=7).rounds()) == 7
    d = AdaptiveDesign(budget=20, batch=4, initial=8, seed=3)
    assert design_from_dict(d.to_dict()) == d
    with pytest.raises(ContinuumLabError, match="initial"):
        AdaptiveDesign(budget=5, initial=8)
    with pytest.raises(ContinuumLabError, match="batch"):
        AdaptiveDesign(batch=0)


def _robot():
    return AffineRobot(gain=[[0.9, 0.1], [-0.05, 0.95]], limit_deg=60.0)


DESIGN = AdaptiveDesign(budget=14, batch=4, initial=6, candidates=512, seed=2)


def test_budget_rounds_and_the_round_column():
    ds = collect(_robot(), DESIGN, repeats=2, progress=False)
    f = ds.frame
    assert f["target_id"].nunique() == DESIGN.budget  # every target of the budget, no more
    per_round = f.groupby("round")["target_id"].nunique().tolist()
    assert per_round == DESIGN.rounds() == [6, 4, 4]
    assert (f.groupby("target_id").size() == 2).all()
    # round 0 is the design's Sobol start; later targets are candidates, never repeated
    first = f.loc[f["round"] == 0].groupby("target_id")[["target_alpha", "target_beta"]].first()
    np.testing.assert_allclose(first.to_numpy(), DESIGN.initial_targets())
    t = f.groupby("target_id")[["target_alpha", "target_beta"]].first().to_numpy()
    assert len(np.unique(t, axis=0)) == len(t)
    assert ds.meta["doe"]["kind"] == "adaptive"
    assert [len(r) for r in ds.meta["adaptive"]["targets_per_round"]] == [6, 4, 4]


def test_same_seed_same_targets_other_seed_other_targets():
    a = collect(_robot(), DESIGN, repeats=2, progress=False).frame
    b = collect(_robot(), DESIGN, repeats=2, progress=False).frame
    pd.testing.assert_frame_equal(a, b)
    other = AdaptiveDesign(budget=14, batch=4, initial=6, candidates=512, seed=3)
    c = collect(_robot(), other, repeats=2, progress=False).frame
    assert not np.allclose(a["target_alpha"], c["target_alpha"])


def test_rounds_draw_different_noise():
    f = collect(_robot(), DESIGN, repeats=2, noise=Noise(0.1, 0.0), progress=False).frame
    err = (f["alpha"] - f.groupby("target_id")["alpha"].transform("mean")).to_numpy()
    by_round = [err[f["round"].to_numpy() == r] for r in range(3)]
    assert not np.allclose(np.abs(by_round[1]), np.abs(by_round[2][: len(by_round[1])]))


def test_resume_after_an_interruption_gives_the_same_rows(tmp_path, monkeypatch):
    whole = collect(_robot(), DESIGN, repeats=2, progress=False).frame
    real = adaptive._measure_round

    def stop_at_round_two(collect_fn, sim, targets, rnd, *rest):
        if rnd == 2:
            raise KeyboardInterrupt
        return real(collect_fn, sim, targets, rnd, *rest)

    monkeypatch.setattr(adaptive, "_measure_round", stop_at_round_two)
    ckpt = tmp_path / "ckpt"
    with pytest.raises(KeyboardInterrupt):
        collect(_robot(), DESIGN, repeats=2, checkpoint=ckpt, progress=False)
    assert len(list(ckpt.glob("round-*"))) == 2  # rounds 0 and 1 kept
    monkeypatch.setattr(adaptive, "_measure_round", real)
    robot = _robot()
    resumed = collect(robot, DESIGN, repeats=2, checkpoint=ckpt, progress=False).frame
    pd.testing.assert_frame_equal(resumed, whole)
    # only round 2 was measured again: 4 targets x (solve + 2 rows); the kept ones were not
    assert 0 < robot.settled < 4 * 30


def test_candidates_avoid_the_region_beyond_an_unreached_target():
    # a robot that reaches only 30 deg: after round 0 most picks stay near reached targets
    robot = AffineRobot(limit_deg=30.0)
    d = AdaptiveDesign(budget=40, batch=8, initial=16, candidates=1024, seed=0)
    f = collect(robot, d, repeats=1, progress=False).frame
    reached = f.groupby("round")["reachable"].mean()
    assert reached.iloc[1:].mean() > reached.iloc[0]


def test_held_out_targets_are_never_chosen():
    # the learning-curve benchmark's test set: a Sobol set of its own seed
    test = SobolDesign(64, seed=10_000).targets()
    f = collect_adaptive(_robot(), DESIGN, repeats=1, progress=False).frame
    chosen = f.groupby("target_id")[["target_alpha", "target_beta"]].first().to_numpy()
    gap = np.abs(chosen[:, None, :] - test[None, :, :]).max(axis=2)
    assert gap.min() > 1e-6


def test_cli_bad_adaptive_options_are_one_line(tmp_path, capsys):
    from continuumlab.cli.app import run_cli

    out = tmp_path / "d.parquet"
    args = ["collect", "--design", "adaptive", "--out", str(out), "--no-progress"]
    assert run_cli([*args, "--budget", "4", "--initial", "16"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: initial (16) must not exceed the budget (4)"]
    assert run_cli([*args, "--batch", "0"]) == 2
    assert "--batch" in capsys.readouterr().err
    assert not out.exists()


def test_job_size_of_an_adaptive_design_is_its_budget():
    from continuumlab.jobsize import design_targets

    assert design_targets("adaptive", step_deg=10, limit_deg=90, samples=256, budget=40) == 40


def test_adaptive_collection_on_a_four_tendon_robot(monkeypatch):
    # the length model learns every tendon of the routing, not three
    from continuumlab.robot.design import RobotDesign

    widths = []
    real_fit = adaptive.fit_length_model

    def fit(X, Y, scale):
        widths.append(np.shape(Y)[1])
        return real_fit(X, Y, scale)

    monkeypatch.setattr(adaptive, "fit_length_model", fit)
    from continuumlab.robot.simulator import Simulator

    base = RobotDesign.preset("ideal", segments=1).to_dict()
    four = [{"angle_deg": a, "end_segment": 1} for a in (0.0, 90.0, 180.0, 270.0)]
    sim = Simulator(RobotDesign.from_dict(base | {"tendons": four}))
    span = (-20.0, 20.0)
    d = AdaptiveDesign(8, 2, 6, span, span, candidates=128, seed=0)
    f = collect(sim, d, repeats=1, progress=False).frame
    assert {"L1", "L2", "L3", "L4"} <= set(f.columns)
    assert f.groupby("round")["target_id"].nunique().tolist() == [6, 2]
    assert widths == [4]  # one model of the four lengths, before round 1
    # bending toward 0 deg pulls tendon 1 and lets tendon 3 (opposite) out by as much
    assert np.corrcoef(f["L1"], -f["L3"])[0, 1] > 0.99
