"""Calibration of the tendon drive and the tracker's registration, on 3, 4 and 9 tendons."""

from __future__ import annotations

import numpy as np
import pandas as pd
from typer.testing import CliRunner

from continuumlab.calibration import CalibrationResult, calibrate
from continuumlab.cli import app
from continuumlab.data.dataset import Dataset
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.simulator import Simulator
from simulated_lab import measured, small_design


def _within_three_se(cal, truth: dict[str, float]) -> None:
    for p in cal.result.parameters:
        assert p.identifiable, f"{p.name}: {p.note}"
        z = abs(p.estimate - truth[p.name]) / p.standard_error
        assert z < 3.0, f"{p.name}: {p.estimate:.5g} vs true {truth[p.name]:.5g} ({z:.1f} SE)"


def test_recovers_length_offset_slack_and_spool_scale():
    start = small_design()
    layout = [t.to_dict() for t in start.tendon_layout]
    layout[0]["length_offset_mm"] = 1.5
    layout[1]["slack_mm"] = 1.0
    layout[2]["spool_scale_mm_per_unit"] = 1.15
    true = start.replace(tendons=layout)
    truth = {
        "tendons.1.length_offset_mm": 1.5,
        "tendons.2.slack_mm": 1.0,
        "tendons.3.spool_scale_mm_per_unit": 1.15,
    }
    ds = measured(true, targets=24, repeats=2, stroke_mm=8.0)
    cal = calibrate(ds, start, list(truth), starts=2, refine=1)
    _within_three_se(cal, truth)
    for r in cal.result.residuals:
        assert r.heldout_after < 1.5 * r.noise_sd, r


def _four_cable_lab(tmp_path, *, targets=20, repeats=2, seed=1):
    """A lab's CSV of a one-segment robot with four cables at 0/90/180/270 deg driven by
    encoders (counts), its tip angles from an EM tracker mounted a few degrees off the
    base frame; and the lab's start design: the catalogue's spool (a 4096-count encoder
    on a 10 mm spool: 7.67e-3 mm per count) and a tracker assumed aligned."""
    per_count = np.pi * 10.0 / 4096
    cables = [
        {"angle_deg": a, "radius_mm": 30.0, "end_segment": 1, "spool_scale_mm_per_unit": per_count}
        for a in (0.0, 90.0, 180.0, 270.0)
    ]
    start = small_design(tendons=cables)
    # the real robot: its cable wound on a larger effective spool, its tracker rotated
    real_cables = [{**c, "spool_scale_mm_per_unit": 1.12 * per_count} for c in cables]
    true = start.replace(tendons=real_cables, tracker_rotation_deg=(4.0, -3.0, 2.0))
    rng = np.random.default_rng(seed)
    counts = np.round(rng.uniform(-900, 900, (targets, 4)))
    poses = Simulator(true).settle_many(counts)
    angles = np.repeat(np.column_stack([poses.alpha, poses.beta]), repeats, axis=0)
    angles += rng.normal(0.0, 0.1, angles.shape)  # EM tracker noise, deg
    enc = np.repeat(counts, repeats, axis=0).astype(int)
    frame = pd.DataFrame(
        {
            "target": np.repeat(np.arange(targets), repeats),
            "yaw_deg": angles[:, 0],
            "pitch_deg": angles[:, 1],
        }
    )
    for k in range(4):
        frame[f"enc_{k + 1}"] = enc[:, k]
    frame.to_csv(tmp_path / "em_lab.csv", index=False)
    start.save(tmp_path / "start.json")
    return true


def test_four_cable_lab_csv_calibrated_without_editing(tmp_path):
    true = _four_cable_lab(tmp_path)
    params = ["tracker_rotation_deg.1", "tracker_rotation_deg.2", "tracker_rotation_deg.3"]
    params += [f"tendons.{k}.spool_scale_mm_per_unit" for k in (1, 2, 3, 4)]
    out = tmp_path / "cal"
    args = ["calibrate", "--data", tmp_path / "em_lab.csv", "--inputs", "yaw_deg,pitch_deg"]
    args += ["--outputs", "enc_1,enc_2,enc_3,enc_4", "--groups", "target", "--robot"]
    args += [tmp_path / "start.json", "--params", ",".join(params), "--starts", "1"]
    args += ["--refine", "1", "--out", out]
    r = CliRunner().invoke(app, [str(a) for a in args])
    assert r.exit_code == 0, r.output
    result = CalibrationResult.load(out)
    for res in result.residuals:
        # several times better than the uncalibrated start on held-out targets, at the noise
        assert res.heldout_after < res.heldout_before / 4, res
        assert res.heldout_after < 2.0 * res.noise_sd, res
    truth = true.to_dict()
    got = {p.name: p for p in result.parameters}
    for k in (1, 2, 3):
        p = got[f"tracker_rotation_deg.{k}"]
        assert abs(p.estimate - truth["tracker_rotation_deg"][k - 1]) < 3 * p.standard_error, p
    # the calibrated design is the whole model: counts in, the tracker's angles out
    design = RobotDesign.load(out / "design.json")
    data = pd.read_csv(tmp_path / "em_lab.csv")
    sim = Simulator(design).settle_many(data[[f"enc_{k}" for k in (1, 2, 3, 4)]].to_numpy(float))
    err = np.hypot(sim.alpha - data["yaw_deg"], sim.beta - data["pitch_deg"])
    assert np.sqrt(np.mean(err**2)) < 3 * 0.1


def test_nine_tendons_three_segments():
    # three tendons ending on each segment, each set turned 40 deg from the one below
    tendons = [
        {"angle_deg": a + 40.0 * s, "radius_mm": 30.0, "end_segment": s + 1}
        for s in range(3)
        for a in (0.0, 120.0, 240.0)
    ]
    start = RobotDesign.preset(
        "tensegrity-spine", segments=3, vertebrae_per_segment=2, tendons=tendons
    )
    true = start.replace(
        bending_stiffness_Nm2=1.3 * start.bending_stiffness_Nm2, tracker_rotation_deg=(3.0, 0, 0)
    )
    rng = np.random.default_rng(2)
    L = rng.uniform(-3.0, 3.0, (14, 9))
    poses = Simulator(true).settle_many(L)
    X = np.repeat(np.column_stack([poses.alpha, poses.beta]), 2, axis=0)
    X += rng.normal(0.0, 0.02, X.shape)
    names = [f"L{k}" for k in range(1, 10)]
    ds = Dataset.from_arrays(
        X, np.repeat(L, 2, axis=0), target_id=np.repeat(np.arange(14), 2), outputs=names
    )
    params = ["bending_stiffness_Nm2", "tracker_rotation_deg.1"]
    cal = calibrate(ds, start, params, starts=0, refine=1, holdout_fraction=0.25)
    _within_three_se(
        cal, {"bending_stiffness_Nm2": true.bending_stiffness_Nm2, "tracker_rotation_deg.1": 3.0}
    )
    assert cal.design.n_tendons == 9
