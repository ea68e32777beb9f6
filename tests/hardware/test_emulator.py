"""ROBOTIS' SDK, unchanged, against the emulated bus on a pseudo-terminal."""

from __future__ import annotations

import time

from dynamixel_sdk import (
    COMM_RX_CORRUPT,
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    GroupSyncRead,
    GroupSyncWrite,
    PacketHandler,
    PortHandler,
)

from continuumlab.hardware.control_table import MODEL_XL430
from continuumlab.hardware.emulator import SERVOS
from continuumlab.robot.simulator import Simulator


def _open(em):
    port = PortHandler(em.port_name)
    assert port.openPort() and port.setBaudRate(57600)
    return port, PacketHandler(2.0)


def _retry(call, tries=3):
    """A loaded test machine can starve the emulator past the SDK's 34 ms timeout once."""
    for _ in range(tries):
        out = call()
        result = out[1] if isinstance(out, tuple) and len(out) == 3 else out[0]
        if result != COMM_RX_TIMEOUT:
            return out
    return out


def test_sdk_pings_reads_writes_and_syncs(emulator, design):
    port, ph = _open(emulator)
    try:
        model, result, error = _retry(lambda: ph.ping(port, 2))
        assert (model, result, error) == (MODEL_XL430, COMM_SUCCESS, 0)
        # operating mode is locked while the torque is on (an XL430's EEPROM rule)
        assert _retry(lambda: ph.write1ByteTxRx(port, 1, 64, 1)) == (COMM_SUCCESS, 0)
        result, error = _retry(lambda: ph.write1ByteTxRx(port, 1, 11, 4))
        assert result == COMM_SUCCESS and error != 0
        for dxl_id in (2, 3):
            assert _retry(lambda i=dxl_id: ph.write1ByteTxRx(port, i, 64, 1)) == (COMM_SUCCESS, 0)
        # sync write of three goals: 10 mm pulled on tendon 1 through its spool, sign, zero
        cfgs = SERVOS
        goals = [s.ticks(v) for s, v in zip(cfgs, [-10.0, 5.0, 5.0], strict=True)]
        write = GroupSyncWrite(port, ph, 116, 4)
        for s, g in zip(cfgs, goals, strict=True):
            write.addParam(s.id, list(int(g).to_bytes(4, "little", signed=True)))
        assert write.txPacket() == COMM_SUCCESS
        time.sleep(1.5)
        read = GroupSyncRead(port, ph, 132, 4)
        for s in cfgs:
            read.addParam(s.id)
        assert _retry(lambda: (read.txRxPacket(),)) == (COMM_SUCCESS,)
        got = [read.getData(s.id, 132, 4) for s in cfgs]
        assert got == goals
    finally:
        port.closePort()
    # the pose behind the bus is the simulator's rest pose for those lengths
    rest = Simulator(design).settle([-10.0, 5.0, 5.0])
    assert abs(emulator.send("pose")[0] - rest.alpha) < 0.05
    log = emulator.events()
    writes = [e for e in log if e["instruction"] == "sync_write"]
    assert [(e["id"], e["address"], e["value"]) for e in writes] == [
        (s.id, 116, g) for s, g in zip(cfgs, goals, strict=True)
    ]
    assert {"time", "device", "instruction", "id", "address", "value"} <= set(log[0])


def test_a_missing_id_and_a_corrupt_answer(emulator):
    port, ph = _open(emulator)
    try:
        assert ph.ping(port, 7)[1] == COMM_RX_TIMEOUT  # nobody with id 7 on the bus
        emulator.send("corrupt", 1)
        assert ph.ping(port, 1)[1] == COMM_RX_CORRUPT
    finally:
        port.closePort()


def test_the_hardware_robot_passes_the_contract_check(emulator, tmp_path):
    from continuumlab.hardware.robot import HardwareRobot
    from continuumlab.robot.interface import check_robot

    with HardwareRobot(emulator.config(tmp_path / "hw.toml")) as robot:
        check_robot(robot)
