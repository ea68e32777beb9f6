"""Collecting measurements on a robot: target designs, the inverse solve, repeats with noise.

Collection is an experiment on a robot; the table it fills is
:class:`continuumlab.data.Dataset`.

>>> from continuumlab.collection import GridDesign, Noise, collect

The names are imported on first use: a worker process that unpickles one
collection task (:mod:`continuumlab.collection.tasks`) then loads NumPy and the robot,
not pandas and scipy.stats, which would double its start-up.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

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
    if name not in _WHERE:
        raise AttributeError(f"module 'continuumlab.collection' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"continuumlab.collection.{_WHERE[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_WHERE])


class _Package(types.ModuleType):
    """This package, keeping ``collect`` the function when its submodule is imported.

    Importing ``continuumlab.collection.collect`` makes Python set the package's
    attribute ``collect`` to that submodule; an eager ``from .collect import
    collect`` used to rebind it to the function, and this keeps it so, whenever
    the submodule is first imported.
    """

    def __setattr__(self, name: str, value: Any) -> None:
        if isinstance(value, types.ModuleType) and _WHERE.get(name) == name:
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
