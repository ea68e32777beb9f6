"""Collecting measurements on a robot: target designs, the inverse solve, repeats with noise.

Collection is an experiment on a robot; the table it fills is
:class:`continuumlab.data.Dataset`.

>>> from continuumlab.collection import GridDesign, Noise, collect

The names are imported on first use: a worker process that unpickles one
collection task (:mod:`continuumlab.collection.tasks`) then loads NumPy and the robot,
not pandas and scipy.stats, which would double its start-up.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from continuumlab import lazy

if TYPE_CHECKING:
    from continuumlab.collection.adaptive import collect_adaptive
    from continuumlab.collection.collect import (
        InverseSolution,
        collect,
        collect_forward,
        solve_targets,
    )
    from continuumlab.collection.designs import (
        AdaptiveDesign,
        ForwardDesign,
        GridDesign,
        LatinHypercubeDesign,
        SobolDesign,
        TrajectoryDesign,
        design_from_dict,
    )
    from continuumlab.collection.noise import Noise
    from continuumlab.collection.prior import PriorInverse

_WHERE = {
    "AdaptiveDesign": "designs",
    "ForwardDesign": "designs",
    "GridDesign": "designs",
    "InverseSolution": "collect",
    "LatinHypercubeDesign": "designs",
    "Noise": "noise",
    "PriorInverse": "prior",
    "SobolDesign": "designs",
    "TrajectoryDesign": "designs",
    "collect": "collect",
    "collect_adaptive": "adaptive",
    "collect_forward": "collect",
    "design_from_dict": "designs",
    "solve_targets": "collect",
}

__all__ = [
    "AdaptiveDesign",
    "ForwardDesign",
    "GridDesign",
    "InverseSolution",
    "LatinHypercubeDesign",
    "Noise",
    "PriorInverse",
    "SobolDesign",
    "TrajectoryDesign",
    "collect",
    "collect_adaptive",
    "collect_forward",
    "design_from_dict",
    "solve_targets",
]


def __getattr__(name: str) -> Any:
    return lazy.attribute(__name__, _WHERE, name)


def __dir__() -> list[str]:
    return lazy.names(__name__, _WHERE)


lazy.keep_functions(__name__, _WHERE)  # collect the function, not collection/collect.py
