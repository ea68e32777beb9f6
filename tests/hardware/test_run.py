"""``run --hardware``: the robot's data collected through the emulator's bytes, the
learning stages on it, the report saying where it was measured, the closed loop on
the robot."""

from __future__ import annotations

import pandas as pd
import pytest

from continuumlab.cli.app import run_cli

SMALL = """
[run]
workers = 1
[sweep]
enabled = false
[collect]
step_deg = 15.0
limit_deg = 15.0
repeats = 2
[benchmark]
models = ["Ridge"]
folds = 2
[identify]
grid_step_deg = 5.0
[closed_loop]
random_targets = 4
draws = 1
refine = 0
[report]
animation = false
surface_points = 5
svg = false
"""


@pytest.mark.slow
def test_run_on_the_emulated_robot_says_it_was_measured(natnet_emulator, tmp_path, capsys):
    hw = natnet_emulator.config(tmp_path / "hw.toml")
    (tmp_path / "small.toml").write_text(SMALL)
    out = tmp_path / "results"
    code = run_cli(["run", "--hardware", str(hw.path), "--config", str(tmp_path / "small.toml"),
                    "--out", str(out), "--no-progress"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    measured = pd.read_parquet(out / "hardware" / "data.parquet")
    assert len(measured) == 2 * 9 and (out / "data.parquet").is_file()
    # the report says which robot measured it: servos, port, tracker, hardware file
    html = (out / "report.html").read_text()
    assert "Measured on hardware: 3 Dynamixel servos (ids 1, 2, 3) on /dev/pts/" in html
    assert f"natnet://127.0.0.1:{natnet_emulator.tracker_port}" in html
    # and the closed loop ran on the robot: the baseline and identify's best, 4 targets each
    rows = pd.read_csv(out / "hardware" / "closed_loop.csv", keep_default_na=False)
    assert len(rows) == 8 and "baseline" in set(rows["controller"])
    assert "closed loop on the robot" in captured.out
    # measured data: the run's simulator stages are skipped, not run on a stand-in
    assert not (out / "closed_loop").exists()
