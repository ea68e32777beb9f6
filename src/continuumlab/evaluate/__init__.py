"""continuumlab.evaluate: the honest benchmark of the learning models.

Split by target (:mod:`~continuumlab.evaluate.splits`), error metrics and
calibration (:mod:`~continuumlab.evaluate.metrics`; the noise floor itself is in
:mod:`continuumlab.stats`), the benchmark's protocol
(:mod:`~continuumlab.evaluate.benchmark`), its fitting and timing engine
(:mod:`~continuumlab.evaluate.fitting`), its results, the :class:`Leaderboard`
(:mod:`~continuumlab.evaluate.leaderboard`), and the optional Optuna search
(:mod:`~continuumlab.evaluate.tuning`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from continuumlab import lazy

if TYPE_CHECKING:
    from continuumlab.evaluate.benchmark import benchmark
    from continuumlab.evaluate.leaderboard import Leaderboard, ModelScore
    from continuumlab.evaluate.metrics import (
        Calibration,
        NoiseFloor,
        calibration,
        noise_floor,
        output_errors,
    )
    from continuumlab.evaluate.splits import TargetSplit, split_by_target

# name -> submodule: each is imported on first use (continuumlab.lazy), so a worker
# process importing one submodule does not load them all
_WHERE = {
    "Calibration": "metrics",
    "Leaderboard": "leaderboard",
    "ModelScore": "leaderboard",
    "NoiseFloor": "metrics",
    "TargetSplit": "splits",
    "benchmark": "benchmark",
    "calibration": "metrics",
    "noise_floor": "metrics",
    "output_errors": "metrics",
    "split_by_target": "splits",
}

__all__ = [
    "Calibration",
    "Leaderboard",
    "ModelScore",
    "NoiseFloor",
    "TargetSplit",
    "benchmark",
    "calibration",
    "noise_floor",
    "output_errors",
    "split_by_target",
]


def __getattr__(name: str) -> Any:
    return lazy.attribute(__name__, _WHERE, name)


def __dir__() -> list[str]:
    return lazy.names(__name__, _WHERE)


lazy.keep_functions(__name__, _WHERE)  # benchmark the function, not its module
