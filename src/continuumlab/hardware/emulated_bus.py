"""An emulated Dynamixel bus: X-series servos that answer Protocol 2.0 packets.

:class:`EmulatedBus` holds one :class:`EmulatedServo` per id (its control table as
bytes, the addresses of :mod:`~continuumlab.hardware.control_table`) and answers
every instruction packet exactly as a servo would: a status packet with the CRC,
an error byte for a bad address or an EEPROM write under torque, silence for a
broadcast write and for an id that is not on the bus. Every instruction it
receives is logged as one JSON line (time, device, instruction, id, address,
value), so tests read what really went over the wire.

Faults to test against: ``mute`` (ids that never answer) and ``corrupt`` (ids whose
answers carry a wrong CRC).
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from typing import IO, Any

from continuumlab.hardware import protocol2 as p2
from continuumlab.hardware.control_table import MODEL_XL430, TABLE, Field

__all__ = ["EmulatedBus", "EmulatedServo"]

_WRITABLE = {f.address: (name, f) for name, f in TABLE.items() if f.writable}
_EEPROM = {f.address for f in TABLE.values() if f.eeprom}
_TORQUE = TABLE["torque_enable"].address


class EmulatedServo:
    """One servo's control table (256 bytes, little-endian fields)."""

    def __init__(self, dxl_id: int, position_ticks: int = 0) -> None:
        self.id = dxl_id
        self.table = bytearray(256)
        self.set("model_number", MODEL_XL430)
        self.set("firmware_version", 46)
        self.set("id", dxl_id)
        self.set("baud_rate", 1)
        self.set("operating_mode", 3)
        self.set("current_limit", 1193)
        self.set("present_input_voltage", 120)
        self.set("present_temperature", 30)
        self.set("present_position", position_ticks)
        self.set("goal_position", position_ticks)

    def get(self, name: str) -> int:
        f = TABLE[name]
        return int.from_bytes(self.table[f.address : f.address + f.size], "little", signed=f.signed)

    def set(self, name: str, value: int) -> None:
        f = TABLE[name]
        self.table[f.address : f.address + f.size] = _encode(f, value)

    @property
    def torque(self) -> bool:
        return bool(self.table[_TORQUE])

    def write(self, address: int, data: bytes) -> int:
        """Write ``data`` at ``address``; the status error byte (0: done)."""
        if address not in _WRITABLE or _WRITABLE[address][1].size != len(data):
            return p2.ERR_ACCESS if address not in _WRITABLE else p2.ERR_DATA_LENGTH
        if address in _EEPROM and self.torque:
            return p2.ERR_ACCESS  # the EEPROM area is locked while the torque is on
        self.table[address : address + len(data)] = data
        return 0

    def read(self, address: int, length: int) -> bytes | None:
        if address + length > len(self.table) or length < 1:
            return None
        return bytes(self.table[address : address + length])


def _encode(f: Field, value: int) -> bytes:
    if f.signed:
        lo, hi = -(2 ** (8 * f.size - 1)), 2 ** (8 * f.size - 1) - 1
    else:
        lo, hi = 0, 2 ** (8 * f.size) - 1
    return int(min(max(value, lo), hi)).to_bytes(f.size, "little", signed=f.signed)


def _value(address: int, data: bytes) -> int | str:
    """A written value as the log shows it: the field's integer, else hex bytes."""
    entry = _WRITABLE.get(address)
    if entry is not None and entry[1].size == len(data):
        return int.from_bytes(data, "little", signed=entry[1].signed)
    return data.hex()


class EmulatedBus:
    """Servos on one bus that answer Protocol 2.0 instruction packets.

    Parameters
    ----------
    servos : list of EmulatedServo
    log : text file, optional
        Every instruction received is written here as one JSON line.
    """

    def __init__(self, servos: list[EmulatedServo], log: IO[str] | None = None) -> None:
        self.servos = {s.id: s for s in servos}
        self.lock = threading.RLock()
        self.reader = p2.PacketReader()
        self.mute: set[int] = set()
        self.corrupt: set[int] = set()
        self._log = log
        self.clock: Callable[[], float] = time.time

    def log(self, **event: Any) -> None:
        if self._log is not None:
            self._log.write(json.dumps({"time": self.clock(), "device": "bus", **event}) + "\n")
            self._log.flush()

    def receive(self, data: bytes) -> bytes:
        """Bytes from the wire in; the bytes the servos answer out."""
        out = bytearray()
        before = self.reader.crc_errors
        packets = self.reader.feed(data)
        for _ in range(self.reader.crc_errors - before):
            self.log(instruction="crc_error", id=None, address=None, value=None)
        with self.lock:
            for packet in packets:
                out += self.handle(packet)
        return bytes(out)

    def _status(self, dxl_id: int, error: int, params: bytes = b"") -> bytes:
        if dxl_id in self.mute:
            return b""
        packet = bytearray(p2.status_packet(dxl_id, error, params))
        if dxl_id in self.corrupt:
            packet[-1] ^= 0xFF
        return bytes(packet)

    def handle(self, pk: p2.Packet) -> bytes:
        """The answer to one instruction packet (empty: none)."""
        name = p2.INST.get(pk.instruction, f"0x{pk.instruction:02x}")
        prm = pk.params
        if pk.instruction == 0x83:  # sync write: start, length, then (id, data) per servo
            address, size = prm[0] | prm[1] << 8, prm[2] | prm[3] << 8
            for k in range(4, len(prm) - size, size + 1):
                dxl_id, data = prm[k], prm[k + 1 : k + 1 + size]
                self.log(instruction=name, id=dxl_id, address=address, value=_value(address, data))
                if dxl_id in self.servos:
                    self.servos[dxl_id].write(address, data)
            return b""
        if pk.instruction == 0x82:  # sync read: start, length, ids; answers in id order
            address, size = prm[0] | prm[1] << 8, prm[2] | prm[3] << 8
            out = bytearray()
            for dxl_id in prm[4:]:
                self.log(instruction=name, id=dxl_id, address=address, value=None, length=size)
                servo = self.servos.get(dxl_id)
                block = None if servo is None else servo.read(address, size)
                if block is not None:
                    out += self._status(dxl_id, 0, block)
            return bytes(out)
        targets = list(self.servos) if pk.id == p2.BROADCAST_ID else [pk.id]
        if pk.instruction == 0x03:
            address, data = prm[0] | prm[1] << 8, prm[2:]
            self.log(instruction=name, id=pk.id, address=address, value=_value(address, data))
        elif pk.instruction == 0x02:
            address, size = prm[0] | prm[1] << 8, prm[2] | prm[3] << 8
            self.log(instruction=name, id=pk.id, address=address, value=None, length=size)
        else:
            self.log(instruction=name, id=pk.id, address=None, value=None)
        out = bytearray()
        for dxl_id in targets:
            servo = self.servos.get(dxl_id)
            if servo is None:
                continue  # nobody with this id on the bus: silence
            if pk.instruction == 0x01:
                reply = self._status(dxl_id, 0, prm_model(servo))
            elif pk.instruction == 0x02:
                block = servo.read(address, size)
                reply = self._status(dxl_id, p2.ERR_ACCESS if block is None else 0, block or b"")
            elif pk.instruction == 0x03:
                reply = self._status(dxl_id, servo.write(address, data))
            elif pk.instruction == 0x08:
                reply = self._status(dxl_id, 0)
            else:
                reply = self._status(dxl_id, p2.ERR_INSTRUCTION)
            if pk.id != p2.BROADCAST_ID or pk.instruction == 0x01:
                out += reply
        return bytes(out)


def prm_model(servo: EmulatedServo) -> bytes:
    """A ping's answer: model number (2 bytes) and firmware version."""
    return servo.get("model_number").to_bytes(2, "little") + bytes([servo.get("firmware_version")])
