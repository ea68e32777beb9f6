"""continuumlab.evaluate: the honest benchmark of the learning models.

Split by target (:mod:`~continuumlab.evaluate.splits`), error metrics, the noise
floor and calibration (:mod:`~continuumlab.evaluate.metrics`), the benchmark and
its :class:`Leaderboard` (:mod:`~continuumlab.evaluate.benchmark`), and the
optional Optuna search (:mod:`~continuumlab.evaluate.tuning`).
"""

from continuumlab.evaluate.benchmark import Leaderboard, benchmark
from continuumlab.evaluate.metrics import (
    Calibration,
    NoiseFloor,
    calibration,
    noise_floor,
    output_errors,
)
from continuumlab.evaluate.splits import TargetSplit, split_by_target

__all__ = [
    "Calibration",
    "Leaderboard",
    "NoiseFloor",
    "TargetSplit",
    "benchmark",
    "calibration",
    "noise_floor",
    "output_errors",
    "split_by_target",
]
