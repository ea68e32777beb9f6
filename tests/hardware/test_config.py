"""The hardware file: round trip, units, and one clear line per mistake."""

from __future__ import annotations

import pytest

from continuumlab.errors import HardwareError
from continuumlab.hardware.config import HardwareConfig, ServoConfig

GOOD = """
[robot]
preset = "ideal"
segments = 1
[bus]
port = "/dev/ttyUSB0"
baud_rate = 57600
[[servo]]
id = 1
spool_radius_mm = 10.0
[[servo]]
id = 2
spool_radius_mm = 10.0
sign = -1
[[servo]]
id = 3
spool_radius_mm = 10.0
zero_offset_ticks = 2048
[tracker]
listen = "127.0.0.1:5005"
[limits]
stroke_mm = 20
"""


def test_a_good_file_parses_and_round_trips(tmp_path):
    path = tmp_path / "hw.toml"
    path.write_text(GOOD)
    cfg = HardwareConfig.load(path)
    assert [s.id for s in cfg.servos] == [1, 2, 3]
    assert cfg.limits.stroke_mm == 20.0 and cfg.tracker.port == 5005
    assert cfg.design.segments == 1
    again = tmp_path / "again.toml"
    again.write_text(cfg.to_toml())
    back = HardwareConfig.load(again)
    assert back.servos == cfg.servos and back.limits == cfg.limits and back.design == cfg.design


def test_spool_conversion():
    s = ServoConfig(id=1, spool_radius_mm=10.0, sign=-1, zero_offset_ticks=100)
    # one spool turn is 2π·10 mm of tendon: 4096 ticks
    assert s.ticks(-2 * 3.141592653589793 * 10.0) == 100 + 4096
    assert s.length_mm(100 - 2048) == pytest.approx(31.4159, abs=1e-3)


@pytest.mark.parametrize(
    "change, message",
    [
        (("baud_rate = 57600", "baud_rate = 12345"), r"\[bus\] baud_rate must be one of"),
        (
            (
                "spool_radius_mm = 10.0\n[[servo]]\nid = 2",
                "spool_radius_mm = -1\n[[servo]]\nid = 2",
            ),
            r"\[servo 1\] spool_radius_mm must be a number",
        ),
        (("id = 3", "id = 2"), r"ids must differ"),
        (("sign = -1", "sign = 0"), r"sign must be 1 or -1"),
        (("stroke_mm = 20", "stroke_mm = 20\nspeed = 3"), r"unknown key 'speed'"),
        (('listen = "127.0.0.1:5005"', 'listen = "nowhere"'), r"listen must be HOST:PORT"),
        (("[limits]", "[limitz]"), r"unknown section \[limitz\]"),
        (("baud_rate = 57600", "baud_rate = "), r"not valid TOML"),
    ],
)
def test_mistakes_are_one_line_naming_the_key(tmp_path, change, message):
    path = tmp_path / "hw.toml"
    old, new = change
    assert old in GOOD
    path.write_text(GOOD.replace(old, new, 1))
    with pytest.raises(HardwareError, match=message) as info:
        HardwareConfig.load(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_missing_file_and_missing_servo(tmp_path):
    with pytest.raises(HardwareError, match="not found"):
        HardwareConfig.load(tmp_path / "none.toml")
    path = tmp_path / "hw.toml"
    two = GOOD.replace("[[servo]]\nid = 3\nspool_radius_mm = 10.0\nzero_offset_ticks = 2048\n", "")
    assert two != GOOD
    path.write_text(two)
    with pytest.raises(
        HardwareError, match=r"needs exactly 3 \[\[servo\]\] tables .* one per tendon .*, got 2"
    ):
        HardwareConfig.load(path)
