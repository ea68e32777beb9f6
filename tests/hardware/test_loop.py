"""collect -> benchmark -> identify -> validate on the emulated robot (the SDK over the
pty, OptiTrack's NatNet frames from Motive's y-up frame), compared with the
pure-simulation path on the same design: the commands a lab runs on hardware."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from continuumlab.cli.app import run_cli
from continuumlab.collection.collect import collect
from continuumlab.collection.designs import GridDesign
from continuumlab.collection.noise import Noise
from continuumlab.robot.simulator import Simulator

TOL_DEG = 0.3  # collect --hardware's tolerance (its default)
NOISE_DEG = 0.1  # the emulator's tracker noise (its default)


@pytest.mark.slow
def test_collect_then_benchmark_on_the_emulator_matches_simulation(
    natnet_emulator, design, tmp_path, capsys
):
    hw = natnet_emulator.config(tmp_path / "hw.toml")
    assert hw.tracker.kind == "natnet"
    out = tmp_path / "hw.parquet"
    code = run_cli(
        ["collect", "--hardware", str(hw.path), "--step", "15", "--limit", "15",
         "--repeats", "2", "--no-progress", "--out", str(out)]
    )  # fmt: skip
    assert code == 0, capsys.readouterr().err
    measured = pd.read_parquet(out)
    doe = GridDesign(15, (-15, 15), (-15, 15))
    assert len(measured) == 2 * len(doe.targets())
    simulated = collect(Simulator(design), doe, repeats=1, noise=Noise(0, 0), progress=False)
    sim_L = simulated.frame.set_index("target_id")[["L1", "L2", "L3"]]
    # the same targets reach the same angles, within the tolerance and the tracker's noise
    err = np.hypot(
        measured["alpha"] - measured["target_alpha"], measured["beta"] - measured["target_beta"]
    )
    assert (err <= TOL_DEG + 4 * NOISE_DEG).all()
    assert measured["reachable"].mean() >= 0.75
    # ... with the same tendon lengths (read back by the encoders through spool, sign and
    # zero offset): the noise-limited solve misses by at most ~(tol + noise) / 1.5 mm/deg
    dL = measured[["L1", "L2", "L3"]].to_numpy() - sim_L.loc[measured["target_id"]].to_numpy()
    assert np.abs(dL).max() < 0.6
    assert np.abs(dL).mean() < 0.25
    # the tip position comes from the tracker, through the base's registration
    sim_tip = simulated.frame.set_index("target_id")[["tip_x_mm", "tip_y_mm", "tip_z_mm"]]
    dtip = measured[["tip_x_mm", "tip_y_mm", "tip_z_mm"]].to_numpy()
    assert np.abs(dtip - sim_tip.loc[measured["target_id"]].to_numpy()).max() < 2.0
    assert not (tmp_path / "hw.parquet.partial").exists()
    # the learning stages read the robot's data like any other
    bench = tmp_path / "bench"
    code = run_cli(["benchmark", "--data", str(out), "--out", str(bench), "--models", "Ridge",
                    "--folds", "2", "--no-figures"])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    assert (bench / "leaderboard.csv").is_file()
    ident = tmp_path / "ident"
    code = run_cli(["identify", "--data", str(out), "--models", str(bench / "models"),
                    "--out", str(ident), "--grid-step", "5", "--no-figures"])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    capsys.readouterr()
    # the exported C headers carry the same valid region
    headers = list((ident / "c").glob("*.h"))
    assert headers and all("_CLAMPED_REGION" in h.read_text() and "_region(" in h.read_text()
                           for h in headers)  # fmt: skip
    # ... and the identified function goes back onto the robot, through its valid region
    code = run_cli(["validate", "--hardware", str(hw.path), "--tf", str(ident),
                    "--random", "6", "--refine", "1", "--out", str(tmp_path / "val")])  # fmt: skip
    rows_csv = tmp_path / "val" / "per_target.csv"
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "measured on the robot: 3 Dynamixel servos (ids 1, 2, 3) on /dev/pts/" in captured.out
    assert f"tracker natnet://127.0.0.1:{natnet_emulator.tracker_port} (natnet)" in captured.out
    assert (tmp_path / "val" / "refinement.csv").is_file()
    rounds = [ln for ln in captured.out.splitlines() if "refined on the robot" in ln]
    assert len(rounds) == 1 and rounds[0].split(": ")[-1].count(",") == 1  # rounds 0 and 1
    rows = pd.read_csv(rows_csv, keep_default_na=False, na_values=["nan"])
    assert set(rows["controller"]) >= {"baseline"} and len(rows) == 12
    fitted = rows[rows["controller"] != "baseline"]
    inside = fitted[~fitted["clamped"]]
    # a function learned on this robot's data reaches unseen targets inside its region
    # about as well as the data's own tolerance and noise allow
    assert len(inside) and (inside["error_deg"] < 1.5).all()
    clamped = fitted[fitted["clamped"]]
    assert len(clamped) and clamped["note"].str.contains("clamped to").all()
    # a clamped target is scored against where the robot was told to go, and was sent
    # to the region's edge instead
    assert (clamped["error_deg"] > 0.5).all()
