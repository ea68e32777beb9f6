"""``continuumlab emulate`` as a user runs it: its own process, until Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

from continuumlab.cli.app import run_cli
from terminal import from_a_terminal


def test_emulate_writes_a_hardware_file_that_check_reads_then_stops_on_ctrl_c(tmp_path, capsys):
    hw, log = tmp_path / "hw.toml", tmp_path / "events.jsonl"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    cmd = [sys.executable, "-m", "continuumlab.cli", "emulate", "--preset", "ideal",
           "--segments", "1", "--hardware-out", str(hw), "--log", str(log)]  # fmt: skip
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=from_a_terminal,
    )  # fmt: skip
    try:
        line = proc.stdout.readline()
        assert "servo bus /dev/pts/" in line and hw.is_file(), line + proc.stderr.read()
        assert run_cli(["hardware", "check", "--hardware", str(hw)]) == 0
        checked = capsys.readouterr().out
        # the default tracker is OptiTrack's NatNet stream, read through Motive's frame
        assert checked.count("model 1060") == 3 and "tracker natnet://127.0.0.1:" in checked
        pinged = [json.loads(x)["id"] for x in log.read_text().splitlines()]
        assert pinged[:3] == [1, 2, 3]
        time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, err
    assert "emulator stopped" in out
