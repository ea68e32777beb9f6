"""The Dynamixel X-series control table (Protocol 2.0) as far as the driver uses it.

Addresses and sizes of the XL430-W250 / XM430 (ROBOTIS e-Manual, "Control Table
of EEPROM Area" and "of RAM Area"). Address 126 is Present Current on the XM430
(2.69 mA per unit) and Present Load on the XL430 (0.1 % per unit); either is
read as a signed 16-bit tension proxy and scaled by the hardware file's
``current_unit_mA``.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MODEL_XL430", "OPERATING_MODES", "TABLE", "TICKS_PER_REV", "Field"]


@dataclass(frozen=True)
class Field:
    """One control-table entry: address, size in bytes, signed, writable."""

    address: int
    size: int
    signed: bool = False
    writable: bool = False
    eeprom: bool = False


TABLE = {
    "model_number": Field(0, 2),
    "firmware_version": Field(6, 1),
    "id": Field(7, 1, writable=True, eeprom=True),
    "baud_rate": Field(8, 1, writable=True, eeprom=True),
    "operating_mode": Field(11, 1, writable=True, eeprom=True),
    "current_limit": Field(38, 2, writable=True, eeprom=True),
    "torque_enable": Field(64, 1, writable=True),
    "led": Field(65, 1, writable=True),
    "hardware_error_status": Field(70, 1),
    "profile_velocity": Field(112, 4, writable=True),
    "goal_position": Field(116, 4, signed=True, writable=True),
    "moving": Field(122, 1),
    "present_current": Field(126, 2, signed=True),
    "present_velocity": Field(128, 4, signed=True),
    "present_position": Field(132, 4, signed=True),
    "present_input_voltage": Field(144, 2),
    "present_temperature": Field(146, 1),
}
#: Model number the XL430-W250 reports to a ping.
MODEL_XL430 = 1060
#: Encoder counts per spool revolution.
TICKS_PER_REV = 4096
#: Operating-mode names of the hardware file and their control-table values.
OPERATING_MODES = {"position": 3, "extended_position": 4, "current_based_position": 5}
#: Present current, position and velocity in one sync read: addresses 126..135.
SENSOR_START, SENSOR_SIZE = 126, 10
#: Velocity unit of the X series, rev/min per count.
VELOCITY_UNIT_RPM = 0.229
