"""An emulated robot per test, in its own process (as ``continuumlab emulate`` runs): the
bus on a pseudo-terminal, the tracker on 127.0.0.1; stopped after the test.

The emulator gets its own process so that the driver's busy-waiting for answers (the
SDK polls the port) does not share a GIL with the servos that must answer within the
SDK's 34 ms. Faults are injected through a pipe: ``mute``, ``corrupt``, ``pause``.
"""

from __future__ import annotations

import json
import multiprocessing as mp
from pathlib import Path
from typing import Any

import pytest

from continuumlab.hardware.config import HardwareConfig, Limits
from continuumlab.hardware.emulator import Emulator, emulated_tracker
from continuumlab.robot.design import RobotDesign

#: Fast limits for tests: the ramps and waits of a default file would take minutes.
FAST = Limits(stroke_mm=30.0, speed_mm_per_s=200.0, current_limit_mA=3000.0, still_deg=0.1)


def _serve(design: RobotDesign, log_path: str, kw: dict[str, Any], conn: Any) -> None:
    with open(log_path, "w") as log, Emulator(design, log=log, **kw) as em:
        conn.send((em.port_name, em.tracker_port, em.servo_configs))
        while True:
            op, arg = conn.recv()
            if op == "stop":
                break
            if op == "mute":
                em.bus.mute.add(arg)
            elif op == "corrupt":
                em.bus.corrupt.add(arg)
            elif op == "pause":
                em.tracker_paused.set()
            elif op == "resume":
                em.tracker_paused.clear()
            elif op == "hide":
                em.tip_hidden.set()
            elif op == "show":
                em.tip_hidden.clear()
            elif op == "pose":
                with em.sim_lock:
                    pose = em.robot.pose()
                conn.send((pose.alpha, pose.beta))
                continue
            conn.send("ok")


class EmulatorProcess:
    """An :class:`Emulator` in a forked process, with a pipe to inject faults."""

    def __init__(self, design: RobotDesign, log_path: Path, **kw: Any) -> None:
        self.design, self.log_path = design, log_path
        self.limits = kw.setdefault("limits", FAST)
        ctx = mp.get_context("fork")
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(design, str(log_path), kw, child))
        self.proc.start()
        if not self.conn.poll(60):
            self.proc.kill()
            raise RuntimeError("the emulator did not start")
        self.port_name, self.tracker_port, self._servos = self.conn.recv()
        self.tracker_kind = kw.get("tracker_kind", "udp-json")

    def config(self, path: Path, **limits: Any) -> HardwareConfig:
        """The hardware file pointing at the emulator, written to ``path``."""
        from dataclasses import replace

        from continuumlab.hardware.config import BusConfig

        cfg = HardwareConfig(
            path=path,
            design=self.design,
            bus=BusConfig(port=self.port_name, latency_timer_ms=100.0),
            servos=self._servos,
            tracker=emulated_tracker(self.tracker_kind, self.tracker_port, max_age_s=1.0),
            limits=replace(self.limits, **limits),
        )
        path.write_text(cfg.to_toml())
        return HardwareConfig.load(path)

    def send(self, op: str, arg: Any = None) -> Any:
        self.conn.send((op, arg))
        return self.conn.recv()

    def events(self) -> list[dict]:
        """The bus log so far: one dict per instruction received."""
        return [json.loads(line) for line in self.log_path.read_text().splitlines()]

    def close(self) -> None:
        if self.proc.is_alive():
            try:
                self.send("stop")
            except (BrokenPipeError, EOFError):
                pass
            self.proc.join(10)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()


@pytest.fixture
def design() -> RobotDesign:
    return RobotDesign.preset("ideal", segments=1)


@pytest.fixture
def emulator(tmp_path: Path, design: RobotDesign):
    em = EmulatorProcess(design, tmp_path / "events.jsonl", seed=1)
    try:
        yield em
    finally:
        em.close()


@pytest.fixture
def natnet_emulator(tmp_path: Path, design: RobotDesign):
    """The emulator with an OptiTrack tracker: NatNet frames of data, Motive's y-up frame."""
    em = EmulatorProcess(design, tmp_path / "events.jsonl", seed=1, tracker_kind="natnet")
    try:
        yield em
    finally:
        em.close()
