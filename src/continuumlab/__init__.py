"""continuumlab: model-free control of tendon-driven continuum robots.

Simulate the robot in MuJoCo, validate the paper's decoupled transfer function,
collect (yaw, pitch) -> tendon-length data and compare learning models on
held-out targets against the noise floor. The layers, lowest first, are in the
README's map.

The workflow is one namespace, in its order (``import continuumlab as cl``):

- the robot: :class:`RobotDesign`, :class:`Simulator`, :func:`sweep` (the paper's
  validation), :class:`DecoupledTransferFunction` (its baseline);
- the data: :func:`collect` on a design (:class:`GridDesign`, :class:`SobolDesign`,
  :class:`LatinHypercubeDesign`, :class:`TrajectoryDesign`; :class:`Noise`), or
  :class:`Dataset` for your own measurements;
- calibration: :func:`calibrate` a design to your measurements (a :class:`Calibration`:
  the fitted design, standard errors, what the data cannot identify);
- learning: :func:`benchmark` of :func:`default_zoo`'s models (a
  :class:`Leaderboard`), :func:`identify` transfer functions (an
  :class:`Identification`);
- validation: :func:`closed_loop` of :func:`standard_controllers` on
  :func:`unseen_targets` (none near a training target; :func:`validation_targets`
  adds the paper's on-grid sweeps for its figure), a :class:`ClosedLoopResult`;
- the page: :func:`report`; every setting's default: :data:`DEFAULTS`.

The names load on first use, so ``import continuumlab`` stays fast (no NumPy,
MuJoCo or scikit-learn until a name is used).
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import TYPE_CHECKING, Any

from continuumlab.errors import ContinuumLabError

if TYPE_CHECKING:
    from continuumlab.calibration.fit import Calibration, calibrate
    from continuumlab.collection.collect import collect, collect_forward
    from continuumlab.collection.designs import (
        ForwardDesign,
        GridDesign,
        LatinHypercubeDesign,
        SobolDesign,
        TrajectoryDesign,
    )
    from continuumlab.collection.noise import Noise
    from continuumlab.controllers.decoupled import DecoupledTransferFunction
    from continuumlab.data.dataset import Dataset
    from continuumlab.evaluate.benchmark import benchmark
    from continuumlab.evaluate.leaderboard import Leaderboard
    from continuumlab.experiments.closed_loop import (
        ClosedLoopResult,
        closed_loop,
        standard_controllers,
    )
    from continuumlab.experiments.sweep import sweep
    from continuumlab.experiments.targets import (
        unseen_targets,
        validation_targets,
        workspace_targets,
    )
    from continuumlab.identify.identification import Identification, identify
    from continuumlab.models.zoo import default_zoo
    from continuumlab.report.html import write_report
    from continuumlab.report.notebook import report
    from continuumlab.robot.design import RobotDesign
    from continuumlab.robot.simulator import Simulator
    from continuumlab.settings import DEFAULTS, RunSettings

__version__ = "0.1.0"

#: Where each name of the front door lives (module under continuumlab).
_WHERE = {
    "RobotDesign": "robot.design",
    "Simulator": "robot.simulator",
    "DecoupledTransferFunction": "controllers.decoupled",
    "sweep": "experiments.sweep",
    "GridDesign": "collection.designs",
    "SobolDesign": "collection.designs",
    "LatinHypercubeDesign": "collection.designs",
    "TrajectoryDesign": "collection.designs",
    "ForwardDesign": "collection.designs",
    "Noise": "collection.noise",
    "collect": "collection.collect",
    "collect_forward": "collection.collect",
    "Dataset": "data.dataset",
    "calibrate": "calibration.fit",
    "Calibration": "calibration.fit",
    "default_zoo": "models.zoo",
    "benchmark": "evaluate.benchmark",
    "Leaderboard": "evaluate.leaderboard",
    "identify": "identify.identification",
    "Identification": "identify.identification",
    "closed_loop": "experiments.closed_loop",
    "standard_controllers": "experiments.closed_loop",
    "unseen_targets": "experiments.targets",
    "validation_targets": "experiments.targets",
    "workspace_targets": "experiments.targets",
    "ClosedLoopResult": "experiments.closed_loop",
    "report": "report.notebook",
    "write_report": "report.html",
    "DEFAULTS": "settings",
    "RunSettings": "settings",
}

__all__ = [
    "DEFAULTS",
    "Calibration",
    "ClosedLoopResult",
    "ContinuumLabError",
    "Dataset",
    "DecoupledTransferFunction",
    "ForwardDesign",
    "GridDesign",
    "Identification",
    "LatinHypercubeDesign",
    "Leaderboard",
    "Noise",
    "RobotDesign",
    "RunSettings",
    "Simulator",
    "SobolDesign",
    "TrajectoryDesign",
    "__version__",
    "benchmark",
    "calibrate",
    "closed_loop",
    "collect",
    "collect_forward",
    "default_zoo",
    "identify",
    "report",
    "standard_controllers",
    "sweep",
    "unseen_targets",
    "validation_targets",
    "workspace_targets",
    "write_report",
]


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module 'continuumlab' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"continuumlab.{_WHERE[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_WHERE])


class _Package(types.ModuleType):
    """This package, keeping ``cl.identify`` and ``cl.report`` the workflow's functions.

    Importing the subpackage ``continuumlab.identify`` (or ``continuumlab.report``)
    makes Python set this package's attribute of that name to the subpackage; the
    front door's function of the same name is kept instead. The subpackages are
    imported as always (``from continuumlab.identify import fit_polynomial``).
    """

    def __setattr__(self, name: str, value: Any) -> None:
        ours = isinstance(value, types.ModuleType) and value.__name__ == f"{__name__}.{name}"
        if not (ours and name in _WHERE):
            super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
