"""Devices that fail: one clear line, exit code 2, and the rows collected so far kept."""

from __future__ import annotations

import io
import threading
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from continuumlab.cli.app import run_cli
from continuumlab.collection.checkpoint import MANIFEST
from continuumlab.hardware.config import HardwareConfig


def _one_line(capsys) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    return err


def test_check_reports_servos_tracker_and_limits(emulator, tmp_path, capsys):
    hw = emulator.config(tmp_path / "hw.toml")
    assert run_cli(["hardware", "check", "--hardware", str(hw.path)]) == 0
    out = capsys.readouterr().out
    assert out.count("model 1060") == 3 and "tracker udp://127.0.0.1" in out
    assert "limits: stroke ±30 mm" in out
    # check moves nothing: not a torque, not a goal
    assert not [e for e in emulator.events() if e["instruction"] in ("write", "sync_write")]


def test_a_servo_that_does_not_answer(emulator, tmp_path, capsys):
    emulator.send("mute", 2)
    hw = emulator.config(tmp_path / "hw.toml")
    assert run_cli(["hardware", "check", "--hardware", str(hw.path)]) == 2
    err = _one_line(capsys)
    assert "servo id 2 (tendon 2)" in err and "no answer to ping" in err


def test_a_wrong_id(emulator, tmp_path, capsys):
    hw = emulator.config(tmp_path / "hw.toml")
    wrong = replace(hw, servos=(*hw.servos[:2], replace(hw.servos[2], id=7)))
    hw.path.write_text(wrong.to_toml())
    assert run_cli(["hardware", "move", "--hardware", str(hw.path), "--lengths", "0,0,0"]) == 2
    err = _one_line(capsys)
    assert (
        "servo id 7 (tendon 3)" in err and "no answer to ping; check its power, wiring, id" in err
    )
    assert not [e for e in emulator.events() if e["instruction"] == "sync_write"]


def test_a_crc_error(emulator, tmp_path, capsys):
    emulator.send("corrupt", 1)
    hw = emulator.config(tmp_path / "hw.toml")
    assert run_cli(["hardware", "check", "--hardware", str(hw.path)]) == 2
    assert "servo id 1 (tendon 1)" in (err := _one_line(capsys)) and "corrupt answer" in err


def test_motion_on_a_real_port_needs_confirmation(tmp_path, emulator, capsys):
    hw = emulator.config(tmp_path / "hw.toml")
    real = replace(hw, bus=replace(hw.bus, port="/dev/ttyUSB0"))
    hw.path.write_text(real.to_toml())
    assert HardwareConfig.load(hw.path).bus.port == "/dev/ttyUSB0"
    assert run_cli(["hardware", "move", "--hardware", str(hw.path), "--lengths", "0,0,0"]) == 2
    assert "needs --confirm-hardware" in _one_line(capsys)


@pytest.mark.slow
def test_tracker_drop_out_mid_collection_keeps_rows_and_resumes(emulator, tmp_path, capsys):
    hw = emulator.config(tmp_path / "hw.toml")
    out = tmp_path / "data.parquet"
    argv = ["hardware", "collect", "--hardware", str(hw.path), "--step", "15", "--limit",
            "15", "--repeats", "1", "--no-progress", "--out", str(out)]  # fmt: skip
    partial = tmp_path / "data.parquet.partial"

    def drop_out() -> None:  # the marker is hidden once some rows are in
        for _ in range(600):
            if len(list(partial.glob("robot-*.npz"))) >= 2:
                break
            threading.Event().wait(0.05)
        emulator.send("pause")

    dropper = threading.Thread(target=drop_out)
    dropper.start()
    try:
        code = run_cli(argv)
    finally:
        dropper.join()
    assert code == 2
    err = _one_line(capsys)
    assert "tracker" in err and "rows measured so far are kept" in err
    kept = sorted(partial.glob("robot-*.npz"))
    assert 2 <= len(kept) < 9 and (partial / MANIFEST).is_file() and not out.exists()
    before = {p.name: p.read_bytes() for p in kept}
    emulator.send("resume")
    # `collect --hardware` is the same collection: it continues the same checkpoint
    again = ["collect", "--hardware", str(hw.path), "--step", "15", "--limit", "15",
             "--repeats", "1", "--no-progress", "--out", str(out)]  # fmt: skip
    assert run_cli(again) == 0, capsys.readouterr().err
    data = pd.read_parquet(out)
    assert len(data) == 9 and sorted(data["target_id"]) == list(range(9))
    assert not partial.exists()
    # the rerun continued after the kept rows: their measurements are in the dataset as kept
    for name, raw in before.items():
        i = int(name.split("-")[1].split(".")[0])
        with np.load(io.BytesIO(raw)) as chunk:
            assert data["alpha"].iloc[i] == chunk["alpha"][0]


def test_a_wrong_zero_offset_is_caught_before_the_torque_is_on(emulator, tmp_path, capsys):
    hw = emulator.config(tmp_path / "hw.toml")
    off = replace(hw, servos=(replace(hw.servos[0], zero_offset_ticks=2048 + 4096), *hw.servos[1:]))
    hw.path.write_text(off.to_toml())
    assert run_cli(["hardware", "move", "--hardware", str(hw.path), "--lengths", "0,0,0"]) == 2
    err = _one_line(capsys)
    assert "tendon 1 reads L = -62.8 mm at start" in err and "zero_offset_ticks and sign" in err
    writes = [e for e in emulator.events() if e["instruction"] in ("write", "sync_write")]
    assert not [e for e in writes if e["address"] in (64, 116) and e["value"] != 0]


def test_run_and_validate_on_hardware_refuse_what_has_no_meaning_there(tmp_path, capsys):
    hw = tmp_path / "hw.toml"
    (tmp_path / "my.csv").write_text("alpha,beta,L1,L2,L3\n")
    argv = ["run", "--hardware", str(hw), "--data", str(tmp_path / "my.csv"), "--out",
            str(tmp_path / "r")]  # fmt: skip
    assert run_cli(argv) == 2
    assert "--data: not with --hardware" in _one_line(capsys)
    argv = ["validate", "--hardware", str(hw), "--tf", str(tmp_path), "--models",
            str(tmp_path), "--out", str(tmp_path / "v")]  # fmt: skip
    assert run_cli(argv) == 2
    assert "--models: not with --hardware" in _one_line(capsys)
    assert not (tmp_path / "r").exists() and not (tmp_path / "v").exists()
