"""Protocol 2.0 framing, checked against ROBOTIS' own SDK (an independent implementation)."""

from __future__ import annotations

import numpy as np
from dynamixel_sdk import PacketHandler

from continuumlab.hardware import protocol2 as p2


def test_crc_matches_the_sdk_on_random_packets():
    sdk = PacketHandler(2.0)
    rng = np.random.default_rng(0)
    for n in (1, 7, 30, 200):
        data = rng.integers(0, 256, n).tolist()
        assert p2.crc16(bytes(data)) == sdk.updateCRC(0, data, n)


def test_stuffing_matches_the_sdk_and_round_trips():
    sdk = PacketHandler(2.0)
    # a write whose data holds the header FF FF FD twice
    params = bytes([0x74, 0x00, 0xFF, 0xFF, 0xFD, 0x01, 0xFF, 0xFF, 0xFD])
    ours = p2.instruction_packet(1, 0x03, params)
    txpacket = [0xFF, 0xFF, 0xFD, 0x00, 1, len(params) + 3, 0, 0x03, *params, 0, 0]
    stuffed = sdk.addStuffing(txpacket)
    length = stuffed[5] | stuffed[6] << 8
    assert ours[: 7 + length - 2] == bytes(stuffed[: 7 + length - 2])
    packet, used, crc_ok = p2.parse_one(b"\x00\x13" + ours + b"\xff")
    assert crc_ok and used == 2 + len(ours)
    assert packet == p2.Packet(1, 0x03, params)


def test_reader_splits_a_stream_and_drops_a_bad_crc():
    a = p2.instruction_packet(1, 0x01)
    b = bytearray(p2.instruction_packet(2, 0x01))
    b[-1] ^= 0x55
    c = p2.instruction_packet(3, 0x02, bytes([132, 0, 4, 0]))
    reader = p2.PacketReader()
    stream = a + bytes(b) + c
    got = []
    for i in range(0, len(stream), 5):  # arrives in pieces, as from a serial port
        got += reader.feed(stream[i : i + 5])
    assert [p.id for p in got] == [1, 3]
    assert reader.crc_errors == 1
