"""Every rule of the safety envelope, checked from the emulator's log of what the bus
received (not from the driver's own state)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from continuumlab.cli.app import run_cli
from continuumlab.errors import HardwareError
from continuumlab.hardware.emulator import SERVOS
from continuumlab.hardware.envelope import RAMP_HZ, SafetyEnvelope, ValidRegion
from continuumlab.hardware.robot import HardwareRobot
from terminal import from_a_terminal


def goal_writes(events, dxl_id):
    """(time s, tendon length mm) of every goal position the bus received for one servo."""
    servo = next(s for s in SERVOS if s.id == dxl_id)
    return [
        (e["time"], servo.length_mm(e["value"]))
        for e in events
        if e["instruction"] == "sync_write" and e["address"] == 116 and e["id"] == dxl_id
    ]


def assert_torque_off_last(events):
    """Every servo's last torque write is off, and no goal is sent after the first off
    (a status packet lost on a loaded host makes the driver repeat a write: allowed)."""
    torque = [(i, e) for i, e in enumerate(events) if e["address"] == 64]
    assert {e["id"]: e["value"] for _, e in torque} == {1: 0, 2: 0, 3: 0}
    last_on = max((i for i, e in torque if e["value"] == 1), default=-1)
    first_off = next(i for i, e in torque if e["value"] == 0 and i > last_on)
    assert not [e for e in events[first_off:] if e["instruction"] == "sync_write"]
    assert events[-1]["address"] == 64  # torque off is the last thing sent


def test_stroke_refused_before_anything_is_sent(emulator, tmp_path, capsys):
    hw = emulator.config(tmp_path / "hw.toml", stroke_mm=20.0)
    code = run_cli(["hardware", "move", "--hardware", str(hw.path), "--lengths", "-25,12.5,12.5"])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "L1 = -25 mm is beyond the stroke limit ±20 mm" in err
    assert emulator.events() == []  # not a ping, not a byte


def test_speed_limit_ramps_the_goals(emulator, tmp_path, capsys):
    speed = 25.0
    hw = emulator.config(tmp_path / "hw.toml", speed_mm_per_s=speed)
    assert run_cli(["hardware", "move", "--hardware", str(hw.path), "--lengths", "-10,5,5"]) == 0
    out = goal_writes(emulator.events(), 1)
    t = np.array([x[0] for x in out])
    L = np.array([x[1] for x in out])
    reach = int(np.argmin(L))  # the way out, before the way home
    assert L[reach] == pytest.approx(-10.0, abs=0.02)
    steps = np.abs(np.diff(L))
    one_tick = SERVOS[0].mm_per_tick
    assert steps.max() <= speed / RAMP_HZ + one_tick  # no goal jumps further than the ramp
    first = int(np.flatnonzero(L < -one_tick)[0])
    assert t[reach] - t[first] >= 0.9 * (10.0 / speed - 1 / RAMP_HZ)  # it took the time


def test_current_limit_stops_the_motion(emulator, tmp_path, capsys):
    # pulling all three tendons at once compresses the backbone: the tensions climb
    hw = emulator.config(tmp_path / "hw.toml", current_limit_mA=150.0, speed_mm_per_s=10.0)
    code = run_cli(["hardware", "move", "--hardware", str(hw.path), "--lengths", "-4,-4,-4"])
    assert code == 2
    err = capsys.readouterr().err
    assert "current" in err and "above the limit 150 mA" in err and err.count("\n") == 1
    events = emulator.events()
    L = np.array([x[1] for x in goal_writes(events, 1)])
    assert L.min() > -3.9  # stopped before the end of the ramp
    assert_torque_off_last(events)


def test_stale_tracker_stops_motion(emulator, tmp_path):
    hw = emulator.config(tmp_path / "hw.toml")
    with HardwareRobot(hw) as robot:
        robot.command([-2.0, 1.0, 1.0])
        emulator.send("pause")
        time.sleep(hw.tracker.max_age_s + 0.3)
        n_before = len(emulator.events())
        with pytest.raises(HardwareError, match=r"old .*motion stopped"):
            robot.command([-10.0, 5.0, 5.0])
    after = emulator.events()[n_before:]
    L = [x[1] for x in goal_writes(after, 1)]
    # no goal toward -10 mm went out: only the hold and the way home (without the tracker)
    assert min(L) > -2.1
    assert L[-1] == pytest.approx(0.0, abs=0.01)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupt_holds_returns_home_and_turns_torque_off(emulator, tmp_path, sig):
    hw = emulator.config(tmp_path / "hw.toml")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    cmd = [sys.executable, "-m", "continuumlab.cli", "hardware", "move", "--hardware",
           str(hw.path), "--lengths", "-10,5,5", "--hold", "60"]  # fmt: skip
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=from_a_terminal,
    )  # fmt: skip
    try:
        line = proc.stdout.readline()  # printed once it is there and still
        assert line.startswith("at L = (-10.00"), line + proc.stderr.read()
        n_before = len(emulator.events())
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, err
    after = emulator.events()[n_before:]
    L = [x[1] for x in goal_writes(after, 1)]
    assert L and L[-1] == pytest.approx(0.0, abs=0.01)  # home
    assert np.all(np.diff(L) >= -1e-9)  # straight back, no overshoot past the hold
    assert_torque_off_last(after)


def test_valid_region_refuses_or_clamps_and_says_so():
    region = ValidRegion.from_targets([[-30, -30], [30, -30], [30, 30], [-30, 30]])
    with pytest.raises(HardwareError, match="outside the controller's valid region"):
        region.apply([45.0, 0.0])
    q, said = region.apply([45.0, 10.0], mode="clamp")
    np.testing.assert_allclose(q, [30.0, 10.0])
    assert "clamped to (30, 10)" in said
    inside, said = region.apply([5.0, 5.0], mode="clamp")
    assert said == "" and list(inside) == [5.0, 5.0]


def test_ramp_is_exact():
    env = SafetyEnvelope(type("L", (), {"speed_mm_per_s": 10.0, "stroke_mm": 30.0})(), 3)
    ramp = env.ramp([0.0, 0.0, 0.0], [-1.0, 0.5, 0.5])
    assert len(ramp) == 5 and np.allclose(ramp[-1], [-1.0, 0.5, 0.5])
    assert np.abs(np.diff(np.vstack([[0, 0, 0], ramp]), axis=0)).max() <= 10.0 / RAMP_HZ + 1e-12


@pytest.mark.parametrize("mode", ["refuse", "clamp"])
def test_valid_region_on_the_bus(emulator, tmp_path, mode):
    # the region rule seen from what the servos received: a refused target sends no goal,
    # a clamped one no goal beyond the region's edge
    from continuumlab.controllers.decoupled import DecoupledTransferFunction
    from continuumlab.experiments.on_robot import closed_loop_on_robot

    hw = emulator.config(tmp_path / "hw.toml")
    region = ValidRegion([[-10, -10], [10, -10], [10, 10], [-10, 10]])
    baseline = DecoupledTransferFunction()  # L1 = alpha / 1.5: 20 deg would be 13.3 mm
    with HardwareRobot(hw) as robot:
        rows = closed_loop_on_robot(
            robot, {"baseline": baseline}, [[3.0, 0.0], [20.0, 0.0]], region=region,
            region_mode=mode,
        )  # fmt: skip
    assert list(rows["refused"]) == ([False, True] if mode == "refuse" else [False, False])
    L1 = np.array([x[1] for x in goal_writes(emulator.events(), 1)])
    edge = float(baseline(np.array([10.0, 0.0]))[0])  # the region's edge: 6.67 mm
    reach = float(baseline(np.array([3.0, 0.0]))[0])
    if mode == "refuse":
        assert np.abs(L1).max() == pytest.approx(abs(reach), abs=0.02)
    else:
        assert np.abs(L1).max() == pytest.approx(abs(edge), abs=0.02)
