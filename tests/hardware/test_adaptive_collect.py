"""`collect --hardware --design adaptive` on the emulated robot: rounds, budget, resume."""

from __future__ import annotations

import pandas as pd
import pytest

from continuumlab.cli.app import run_cli


@pytest.mark.slow
def test_adaptive_collection_on_the_emulated_robot(emulator, tmp_path, capsys):
    hw = emulator.config(tmp_path / "hw.toml")
    out = tmp_path / "adaptive.parquet"
    argv = ["collect", "--hardware", str(hw.path), "--design", "adaptive", "--budget", "6",
            "--initial", "4", "--batch", "1", "--limit", "10", "--repeats", "1",
            "--no-progress", "--out", str(out)]  # fmt: skip
    assert run_cli(argv) == 0, capsys.readouterr().err
    data = pd.read_parquet(out)
    assert data["target_id"].nunique() == 6 and len(data) == 6
    assert data.groupby("round")["target_id"].nunique().tolist() == [4, 1, 1]
    # inside the box, and measured by the robot's tracker (not copied from the targets)
    assert data[["target_alpha", "target_beta"]].abs().max().max() <= 10
    assert (data["alpha"] != data["target_alpha"]).all()
    assert not (tmp_path / "adaptive.parquet.partial").exists()
