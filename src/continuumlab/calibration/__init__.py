"""Calibration: fit a robot design to a lab's measurements.

:func:`calibrate` fits named design parameters (:mod:`.parameters`) so that the
simulator, driven by each measured command, reaches the measured pose
(:mod:`.fit`, :mod:`.simulate`); :mod:`.identifiability` says which parameters the
data can tell apart and how well; :class:`CalibrationResult` is ``calibration.json``.
"""

from continuumlab.calibration.fit import Calibration, calibrate
from continuumlab.calibration.parameters import default_names, fittable_names
from continuumlab.calibration.result import CalibrationResult

__all__ = ["Calibration", "CalibrationResult", "calibrate", "default_names", "fittable_names"]
