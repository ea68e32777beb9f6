"""Dynamixel Protocol 2.0 on the wire: packets, CRC-16 and byte stuffing.

The driver talks through ROBOTIS' ``dynamixel-sdk``; this module is the other
end, for the emulator (:mod:`continuumlab.hardware.emulator`): it parses the
instruction packets the SDK sends and builds the status packets it expects.

A packet is ``FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAMS | CRC_L CRC_H``:
LEN counts INST, PARAMS and the CRC; the CRC is CRC-16/BUYPASS (polynomial
0x8005, no reflection, initial value 0) over everything before it. Inside
INST + PARAMS the sequence ``FF FF FD`` is followed by an extra ``FD`` (byte
stuffing) so that a header never appears in the payload; LEN counts the stuffed
bytes.

Examples
--------
>>> crc16(bytes([0xFF, 0xFF, 0xFD, 0x00, 0x01, 0x03, 0x00, 0x01])) == 0x4E19
True
>>> p = status_packet(1, 0, bytes([0x2C, 0x04, 0x2E]))
>>> parse_one(p)[0]
Packet(id=1, instruction=85, params=b'\\x00,\\x04.')
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "BROADCAST_ID",
    "HEADER",
    "INST",
    "Packet",
    "PacketReader",
    "crc16",
    "instruction_packet",
    "parse_one",
    "status_packet",
    "stuff",
    "unstuff",
]

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
#: Instruction codes (Protocol 2.0) and their names in the emulator's log.
INST = {
    0x01: "ping",
    0x02: "read",
    0x03: "write",
    0x04: "reg_write",
    0x05: "action",
    0x06: "factory_reset",
    0x08: "reboot",
    0x55: "status",
    0x82: "sync_read",
    0x83: "sync_write",
    0x92: "bulk_read",
    0x93: "bulk_write",
}
STATUS = 0x55
#: Error codes of a status packet's error byte.
ERR_INSTRUCTION, ERR_CRC, ERR_DATA_RANGE, ERR_DATA_LENGTH, ERR_ACCESS = 0x02, 0x03, 0x04, 0x05, 0x07


def crc16(data: bytes) -> int:
    """CRC-16 of Protocol 2.0 (polynomial 0x8005, MSB first, initial value 0)."""
    crc = 0
    for byte in data:
        crc ^= byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x8005) if crc & 0x8000 else (crc << 1)
            crc &= 0xFFFF
    return crc


def stuff(payload: bytes) -> bytes:
    """Insert ``FD`` after every ``FF FF FD`` of ``payload`` (instruction and parameters)."""
    out = bytearray()
    for b in payload:
        out.append(b)
        if b == 0xFD and len(out) >= 3 and out[-3] == 0xFF and out[-2] == 0xFF:
            out.append(0xFD)
    return bytes(out)


def unstuff(payload: bytes) -> bytes:
    """Remove the ``FD`` inserted by :func:`stuff`."""
    out = bytearray()
    i = 0
    while i < len(payload):
        out.append(payload[i])
        if payload[i] == 0xFD and len(out) >= 3 and out[-3] == 0xFF and out[-2] == 0xFF:
            i += 1  # skip the stuffed FD
        i += 1
    return bytes(out)


def _frame(dxl_id: int, body: bytes) -> bytes:
    stuffed = stuff(body)
    length = len(stuffed) + 2
    head = HEADER + bytes([dxl_id, length & 0xFF, length >> 8]) + stuffed
    crc = crc16(head)
    return head + bytes([crc & 0xFF, crc >> 8])


def instruction_packet(dxl_id: int, instruction: int, params: bytes = b"") -> bytes:
    """An instruction packet (what the SDK sends), stuffed and with its CRC."""
    return _frame(dxl_id, bytes([instruction]) + params)


def status_packet(dxl_id: int, error: int, params: bytes = b"") -> bytes:
    """A status packet (what a servo answers): error byte, then the parameters."""
    return _frame(dxl_id, bytes([STATUS, error]) + params)


@dataclass(frozen=True)
class Packet:
    """One packet off the wire (unstuffed). ``params`` of a status packet start with
    its error byte."""

    id: int
    instruction: int
    params: bytes


def parse_one(buf: bytes) -> tuple[Packet | None, int, bool]:
    """The first whole packet in ``buf``.

    Returns
    -------
    packet : Packet or None
        None when no whole packet is there yet (or the one there was corrupt).
    used : int
        Bytes of ``buf`` consumed (garbage before a header, and the packet).
    crc_ok : bool
        False when a whole packet was there but its CRC was wrong (it is dropped,
        as a servo drops it).
    """
    start = buf.find(HEADER)
    if start < 0:
        # keep a possible partial header at the end
        return None, max(0, len(buf) - 3), True
    if len(buf) - start < 7:
        return None, start, True
    length = buf[start + 5] | (buf[start + 6] << 8)
    end = start + 7 + length
    if length < 3:
        return None, start + 4, True
    if len(buf) < end:
        return None, start, True
    crc = buf[end - 2] | (buf[end - 1] << 8)
    if crc16(buf[start : end - 2]) != crc:
        return None, end, False
    body = unstuff(buf[start + 7 : end - 2])
    return Packet(buf[start + 4], body[0], bytes(body[1:])), end, True


class PacketReader:
    """Accumulates bytes from a stream and yields whole packets.

    Attributes
    ----------
    crc_errors : int
        Whole packets dropped for a wrong CRC.
    """

    def __init__(self) -> None:
        self.buf = bytearray()
        self.crc_errors = 0

    def feed(self, data: bytes) -> list[Packet]:
        """Add ``data``; every whole packet now available, in order."""
        self.buf.extend(data)
        out: list[Packet] = []
        while True:
            packet, used, crc_ok = parse_one(bytes(self.buf))
            del self.buf[:used]
            if not crc_ok:
                self.crc_errors += 1
                continue
            if packet is None:
                return out
            out.append(packet)
