"""An emulated robot per test: bus on a pseudo-terminal, tracker on 127.0.0.1, stopped after."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from continuumlab.hardware.emulator import Emulator
from continuumlab.robot.design import RobotDesign


@pytest.fixture
def design() -> RobotDesign:
    return RobotDesign.preset("ideal", segments=1)


@pytest.fixture
def emulator(tmp_path: Path, design: RobotDesign):
    log_path = tmp_path / "events.jsonl"
    with open(log_path, "w") as log, Emulator(design, log=log, seed=1) as em:
        em.log_path = log_path
        yield em


@pytest.fixture
def events(emulator):
    """The emulator's log so far: one dict per instruction the bus received."""

    def read() -> list[dict]:
        return [json.loads(line) for line in emulator.log_path.read_text().splitlines()]

    return read
