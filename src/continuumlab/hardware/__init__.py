"""The physical robot: Dynamixel servos, trackers, the safety envelope, an emulator.

- :mod:`~continuumlab.hardware.config`: the hardware file (TOML) with units in its keys.
- :mod:`~continuumlab.hardware.dynamixel`: the servo bus through ROBOTIS' ``dynamixel-sdk``.
- :mod:`~continuumlab.hardware.tracker`: tip trackers (UDP JSON lines) and their pose
  conventions, converted to the project's swing angles.
- :mod:`~continuumlab.hardware.envelope`: the safety envelope every command passes.
- :mod:`~continuumlab.hardware.robot`: :class:`HardwareRobot`, the
  :class:`~continuumlab.robot.interface.Robot` made of the three.
- :mod:`~continuumlab.hardware.emulator`: an emulated bus on a pseudo-terminal and an
  emulated tracker, speaking the real bytes, backed by the simulator.
"""
