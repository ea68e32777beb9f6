"""The servo bus: Dynamixel X-series servos through ROBOTIS' ``dynamixel-sdk``.

:class:`DynamixelBus` opens the port of the hardware file, pings every servo, sets
its operating mode (with the torque off: the EEPROM area is locked while it is
on), turns the torque on and off, writes the three goal positions in one sync
write and reads present current, velocity and position of all three in one sync
read (addresses 126..135). Every failure is one line naming the port, the servo
id, its tendon and what to check (:class:`~continuumlab.errors.HardwareError`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import serial
from dynamixel_sdk import (
    COMM_RX_CORRUPT,
    COMM_RX_TIMEOUT,
    COMM_SUCCESS,
    GroupSyncRead,
    GroupSyncWrite,
    PacketHandler,
    PortHandler,
)
from numpy.typing import NDArray

from continuumlab.errors import HardwareError
from continuumlab.hardware.config import BusConfig, ServoConfig
from continuumlab.hardware.control_table import (
    OPERATING_MODES,
    SENSOR_SIZE,
    SENSOR_START,
    TABLE,
    VELOCITY_UNIT_RPM,
)

__all__ = ["DynamixelBus", "SensorReading"]

#: Tries of one transaction before a servo counts as not answering: a status packet
#: can be lost to noise on the bus, or miss the SDK's 34 ms timeout on a busy host,
#: without the servo being gone. Between tries the driver waits BACKOFF_S times the try.
TRIES = 5
BACKOFF_S = 0.01
_RETRY = (COMM_RX_TIMEOUT, COMM_RX_CORRUPT)


def _again(attempt: int, result: int) -> bool:
    """Whether to try a transaction again after ``result`` (and wait before it)."""
    if result not in _RETRY or attempt == TRIES - 1:
        return False
    time.sleep(BACKOFF_S * (attempt + 1))
    return True


@dataclass(frozen=True)
class SensorReading:
    """What the servos read at one instant, one entry per tendon.

    Attributes
    ----------
    position_ticks : ndarray of shape (3,), int
    velocity_rpm : ndarray of shape (3,)
    current_mA : ndarray of shape (3,)
        Present current (XM430) or load (XL430) scaled by ``current_unit_mA``.
    """

    position_ticks: NDArray[np.int64]
    velocity_rpm: NDArray[np.float64]
    current_mA: NDArray[np.float64]


def _signed(value: int, size: int) -> int:
    bits = 8 * size
    return value - (1 << bits) if value >= 1 << (bits - 1) else value


class _Port(PortHandler):
    """The SDK's port with the hardware file's latency timer in its answer timeout.

    The SDK waits ``tx time + 2 × 16 ms + 2 ms`` for a status packet (16 ms: the
    default latency timer of a USB serial adapter); an adapter set otherwise, or a
    busy host, needs its own figure.
    """

    def __init__(self, port_name: str, latency_timer_ms: float) -> None:
        super().__init__(port_name)
        self.latency_timer_ms = float(latency_timer_ms)

    def setPacketTimeout(self, packet_length: int) -> None:  # the SDK names it so
        self.packet_start_time = self.getCurrentTime()
        self.packet_timeout = (
            self.tx_time_per_byte * packet_length + 2.0 * self.latency_timer_ms + 2.0
        )


class DynamixelBus:
    """Three servos (one per tendon) on one serial port.

    Parameters
    ----------
    bus : BusConfig
    servos : sequence of ServoConfig
        L1, L2, L3's servos in order.
    """

    def __init__(self, bus: BusConfig, servos: tuple[ServoConfig, ...]) -> None:
        self.config = bus
        self.servos = servos
        self.port = _Port(bus.port, bus.latency_timer_ms)
        self.ph = PacketHandler(2.0)
        self.is_open = False

    # ------------------------------------------------------------------ port
    def open(self) -> None:
        """Open the port at the baud rate (HardwareError when it cannot be opened)."""
        try:
            ok = self.port.openPort() and self.port.setBaudRate(self.config.baud_rate)
        except (serial.SerialException, OSError) as exc:
            raise HardwareError(
                f"servo bus {self.config.port}: cannot open the port ({exc}); is the "
                "U2D2 plugged in and the port name right?"
            ) from None
        if not ok:
            raise HardwareError(
                f"servo bus {self.config.port}: baud rate {self.config.baud_rate} not accepted"
            )
        self.is_open = True

    def close(self) -> None:
        """Close the port (nothing is written)."""
        if self.is_open:
            self.port.closePort()
            self.is_open = False

    # ------------------------------------------------------------------ checks
    def _where(self, k: int) -> str:
        return f"servo id {self.servos[k].id} (tendon {k + 1}) on {self.config.port}"

    def _check(self, k: int, what: str, result: int, error: int = 0) -> None:
        if result == COMM_RX_TIMEOUT:
            raise HardwareError(
                f"{self._where(k)}: no answer to {what}; check its power, wiring, id and "
                f"baud rate ({self.config.baud_rate})"
            )
        if result == COMM_RX_CORRUPT:
            raise HardwareError(
                f"{self._where(k)}: corrupt answer to {what} (CRC error or a cut packet); "
                "check the cable, its termination and the baud rate"
            )
        if result != COMM_SUCCESS:
            raise HardwareError(f"{self._where(k)}: {what} failed: {self.ph.getTxRxResult(result)}")
        if error:
            raise HardwareError(
                f"{self._where(k)}: {what} refused: {self.ph.getRxPacketError(error)}"
            )

    def ping(self) -> list[int]:
        """Ping every servo; their model numbers (HardwareError for the first missing)."""
        models = []
        for k, s in enumerate(self.servos):
            for attempt in range(TRIES):
                model, result, error = self.ph.ping(self.port, s.id)
                if not _again(attempt, result):
                    break
            self._check(k, "ping", result, error)
            models.append(int(model))
        return models

    def _write(self, k: int, name: str, value: int) -> None:
        f = TABLE[name]
        dxl_id = self.servos[k].id
        raw = value & ((1 << (8 * f.size)) - 1)
        writer = {1: self.ph.write1ByteTxRx, 2: self.ph.write2ByteTxRx}.get(
            f.size, self.ph.write4ByteTxRx
        )
        for attempt in range(TRIES):  # a write of an absolute value may be repeated
            result, error = writer(self.port, dxl_id, f.address, raw)
            if not _again(attempt, result):
                break
        self._check(k, f"writing {name} (address {f.address})", result, error)

    def read(self, k: int, name: str) -> int:
        """One control-table field of tendon k's servo."""
        f = TABLE[name]
        dxl_id = self.servos[k].id
        reader = {1: self.ph.read1ByteTxRx, 2: self.ph.read2ByteTxRx}.get(
            f.size, self.ph.read4ByteTxRx
        )
        for attempt in range(TRIES):
            value, result, error = reader(self.port, dxl_id, f.address)
            if not _again(attempt, result):
                break
        self._check(k, f"reading {name} (address {f.address})", result, error)
        return _signed(int(value), f.size) if f.signed else int(value)

    # ------------------------------------------------------------------ motion
    def setup(self) -> None:
        """Torque off, operating mode of the hardware file (read back to check)."""
        mode = OPERATING_MODES[self.config.operating_mode]
        for k in range(len(self.servos)):
            self._write(k, "torque_enable", 0)
            self._write(k, "operating_mode", mode)
            if self.read(k, "operating_mode") != mode:
                raise HardwareError(
                    f"{self._where(k)}: operating mode did not take ({self.config.operating_mode})"
                )

    def torque(self, on: bool) -> None:
        """Torque on or off on every servo.

        Turning it off tries every servo even when one does not answer (then the first
        failure is raised after the others are off).
        """
        failed: HardwareError | None = None
        for k in range(len(self.servos)):
            try:
                self._write(k, "torque_enable", int(on))
            except HardwareError as exc:
                if on:
                    raise
                failed = failed or exc
        if failed is not None:
            raise failed

    def write_goals(self, ticks: NDArray[np.int64]) -> None:
        """Goal positions of the three servos in one sync write (no answer expected)."""
        f = TABLE["goal_position"]
        group = GroupSyncWrite(self.port, self.ph, f.address, f.size)
        for s, t in zip(self.servos, ticks, strict=True):
            group.addParam(s.id, list((int(t) & 0xFFFFFFFF).to_bytes(4, "little")))
        result = group.txPacket()
        if result != COMM_SUCCESS:
            raise HardwareError(
                f"servo bus {self.config.port}: goal positions not sent: "
                f"{self.ph.getTxRxResult(result)}"
            )

    def read_sensors(self) -> SensorReading:
        """Present current, velocity and position of every servo (one sync read)."""
        group = GroupSyncRead(self.port, self.ph, SENSOR_START, SENSOR_SIZE)
        for s in self.servos:
            group.addParam(s.id)
        for attempt in range(TRIES):
            result = group.txRxPacket()
            if not _again(attempt, result):
                break
        if result != COMM_SUCCESS:
            # name the first servo whose data did not arrive
            missing = [k for k, s in enumerate(self.servos) if not group.data_dict.get(s.id)]
            self._check(missing[0] if missing else 0, "a sensor read", result)
        pos, vel, cur = [], [], []
        for s in self.servos:
            c = _signed(group.getData(s.id, 126, 2), 2)
            v = _signed(group.getData(s.id, 128, 4), 4)
            p = _signed(group.getData(s.id, 132, 4), 4)
            cur.append(c * self.config.current_unit_mA)
            vel.append(v * VELOCITY_UNIT_RPM)
            pos.append(p)
        return SensorReading(
            np.array(pos, dtype=np.int64), np.array(vel, dtype=float), np.array(cur, dtype=float)
        )
