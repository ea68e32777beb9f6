"""Data collection and the Dataset: targets, repeated measurements, users' own files.

>>> from continuumlab.data import Dataset, GridDesign, Noise, collect
"""

from continuumlab.data.collect import InverseSolution, collect, collect_forward, solve_targets
from continuumlab.data.dataset import Dataset
from continuumlab.data.designs import (
    ForwardDesign,
    GridDesign,
    LatinHypercubeDesign,
    SobolDesign,
    TrajectoryDesign,
    design_from_dict,
)
from continuumlab.data.noise import Noise

__all__ = [
    "Dataset",
    "ForwardDesign",
    "GridDesign",
    "InverseSolution",
    "LatinHypercubeDesign",
    "Noise",
    "SobolDesign",
    "TrajectoryDesign",
    "collect",
    "collect_forward",
    "design_from_dict",
    "solve_targets",
]
