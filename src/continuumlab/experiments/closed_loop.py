"""The closed loop: drive the robot with each controller and measure where the tip points.

The paper's final experiment, for every controller at once: the baseline
(:class:`~continuumlab.controllers.DecoupledTransferFunction`), every identified
polynomial, the compact controller and every raw model
(:class:`~continuumlab.controllers.ModelController`). Each commands tendon lengths
for every target; the robot settles; the pose source measures the tip.

Errors
    Tip-angle error: the distance in the (α, β) plane between target and reached
    angles (deg), the quantity the collection's inverse solve drives to zero. RMS
    and max are over the *reachable* targets only (an unreachable target has no
    right answer). Tip-position error (mm): the distance from the tip position
    reached with the *exact* command, found for each target by the data
    collection's inverse solver (:func:`continuumlab.data.solve_targets`, to
    0.01°): the same robot, the same target, the right tendon lengths; so the
    position error is what the angle error costs at the tip, with no modelling
    assumption in between.
Commands
    Tendon commands beyond the actuator stroke are clipped to it (a real motor
    saturates); how many were clipped is reported.
Refinement (``refine=K``)
    Command ``f(t + d(t))`` (d = 0 at first), measure the remaining error
    e = t − reached, correct the command (ask for d(t) + e: more where the tip
    fell short), refit the smooth target correction d (a polynomial of degree
    ``refine_degree``, deg -> deg) through those, repeat. Any controller keeps its
    own form; the result is a :class:`CorrectedController`. The pose comes from a
    pluggable :class:`PoseSource`: the simulator here, a tracker on a real robot.
    The refined functions are fitted on the very targets they are scored on (as
    a calibration on the task's targets is); they are reported apart and never
    chosen as "best".
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from continuumlab.controllers.polynomial import PolynomialTransferFunction
from continuumlab.errors import ContinuumLabError
from continuumlab.experiments.pose_source import (
    Measurement,
    PoseSource,
    Reference,
    SimulatorPoseSource,
    reference_poses,
    tip_errors,
)
from continuumlab.experiments.refinement import CorrectedController, refine_controller
from continuumlab.experiments.targets import (
    ClosedLoopTargets,
    paper_targets,
    random_targets,
    tip_axis,
    workspace_targets,
)
from continuumlab.io import atomic_path
from continuumlab.parallel import current_client, pmap
from continuumlab.robot.protocols import SimulatedRobot

__all__ = [
    "ClosedLoopResult",
    "ClosedLoopTargets",
    "ControllerScore",
    "CorrectedController",
    "Measurement",
    "PoseSource",
    "Reference",
    "SimulatorPoseSource",
    "closed_loop",
    "paper_targets",
    "random_targets",
    "reference_poses",
    "standard_controllers",
    "tip_axis",
    "workspace_targets",
]

FloatArray = NDArray[np.float64]


# ---------------------------------------------------------------------------
# results
# ---------------------------------------------------------------------------
@dataclass(frozen=True)
class ControllerScore:
    """One row of ``closed_loop.json``: a controller's closed-loop figures.

    Attributes
    ----------
    name : str
    rms_error_deg, max_error_deg : float
        Tip-angle error over the reachable targets (deg).
    rms_position_error_mm : float
        Tip-position error against the exact solve's tip over the reachable targets (mm).
    us_per_command : float
        Median time of one command (one target at a time, µs, this machine).
    n_targets, n_reachable, n_saturated, n_bad : int
        Targets, reachable ones, commands clipped to the stroke, untrustworthy poses.
    rms_error_deg_by_set : dict of str to float
        RMS tip-angle error over the reachable targets of each target set
        (``"yaw sweep"``, ``"pitch sweep"``, ``"random"``).
    """

    name: str
    rms_error_deg: float
    max_error_deg: float
    rms_position_error_mm: float
    us_per_command: float
    n_targets: int
    n_reachable: int
    n_saturated: int
    n_bad: int
    rms_error_deg_by_set: dict[str, float] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class ClosedLoopResult:
    """Result of :func:`closed_loop`.

    Attributes
    ----------
    scores : list of ControllerScore
        One per controller, in the order given.
    per_target : DataFrame
        One row per controller and target: set, target, reachable, reached
        angles, angle error (deg), tip position and its error (mm), commands (mm).
    targets : ClosedLoopTargets
    reference : Reference
    refinement : dict of str to list of dict
        Per refined controller, each round's ``rms_error_deg`` and ``max_error_deg``.
    refined : dict of str to PolynomialTransferFunction
        The target correction after the last refinement round, by controller
        name: the refined controller is ``CorrectedController(controller, it)``.
    backbones : dict of str to ndarray of shape (n, n_vertebrae + 1, 3)
        Backbone shapes (mm) of the baseline and the best controller, per target.
    info : dict
    """

    scores: list[ControllerScore]
    per_target: pd.DataFrame
    targets: ClosedLoopTargets
    reference: Reference
    refinement: dict[str, list[dict[str, float]]] = field(default_factory=dict)
    refined: dict[str, PolynomialTransferFunction] = field(default_factory=dict)
    backbones: dict[str, FloatArray] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def best(self) -> str:
        """Controller with the lowest RMS tip-angle error over the reachable targets."""
        finite = [s for s in self.scores if math.isfinite(s.rms_error_deg)]
        return min(finite or self.scores, key=lambda s: (s.rms_error_deg, s.name)).name

    def score(self, name: str) -> ControllerScore:
        for s in self.scores:
            if s.name == name:
                return s
        raise KeyError(name)

    def to_frame(self) -> pd.DataFrame:
        """The scores, one row per controller (index ``name``)."""
        return pd.DataFrame([s.to_dict() for s in self.scores]).set_index("name")

    def to_json_dict(self) -> dict[str, Any]:
        """The content of ``closed_loop.json``."""
        return _clean(
            {
                "controllers": [s.to_dict() for s in self.scores],
                "best": self.best,
                "refinement": self.refinement,
                "refined": {k: tf.to_dict() for k, tf in self.refined.items()},
                **self.info,
            }
        )

    def save(self, out_dir: str | os.PathLike[str]) -> list[Path]:
        """Write ``closed_loop.json``, ``per_target.csv``, ``reference.csv`` and
        ``backbones.npz`` into ``out_dir``, each atomically."""
        out = Path(out_dir)
        written = []
        with atomic_path(out / "closed_loop.json") as tmp:
            tmp.write_text(json.dumps(self.to_json_dict(), indent=2) + "\n", encoding="utf-8")
        written.append(out / "closed_loop.json")
        with atomic_path(out / "per_target.csv") as tmp:
            self.per_target.to_csv(tmp, index=False, float_format="%.9g")
        written.append(out / "per_target.csv")
        ref = self.reference
        frame = pd.DataFrame(
            {
                "set": self.targets.sets,
                "target_alpha": self.targets.targets[:, 0],
                "target_beta": self.targets.targets[:, 1],
                "reachable": ref.reachable,
                "solve_error_deg": ref.error_deg,
                **{f"L{k + 1}": ref.L[:, k] for k in range(ref.L.shape[1])},
                **{f"reached_{c}": ref.reached_deg[:, j] for j, c in enumerate(("alpha", "beta"))},
                **{f"tip_{c}_mm": ref.tip_mm[:, j] for j, c in enumerate("xyz")},
            }
        )
        with atomic_path(out / "reference.csv") as tmp:
            frame.to_csv(tmp, index=False, float_format="%.9g")
        written.append(out / "reference.csv")
        if self.backbones:
            with atomic_path(out / "backbones.npz") as tmp:
                with open(tmp, "wb") as fh:
                    arrays: dict[str, Any] = dict(self.backbones)
                    np.savez_compressed(fh, **arrays)
            written.append(out / "backbones.npz")
        return written

    @classmethod
    def load(cls, out_dir: str | os.PathLike[str]) -> ClosedLoopResult:
        """Read a folder written by :meth:`save`.

        Raises
        ------
        ContinuumLabError
            Missing or malformed ``closed_loop.json``.
        """
        out = Path(out_dir)
        try:
            doc = json.loads((out / "closed_loop.json").read_text(encoding="utf-8"))
            rows: list[dict[str, Any]] = [
                {k: (math.nan if v is None else v) for k, v in s.items()}
                for s in doc["controllers"]
            ]
            scores = [ControllerScore(**row) for row in rows]
            per_target = pd.read_csv(out / "per_target.csv")
            ref_frame = pd.read_csv(out / "reference.csv")
        except FileNotFoundError as exc:
            raise ContinuumLabError(f"{out}: not a closed-loop folder ({exc.filename})") from None
        except (json.JSONDecodeError, KeyError, TypeError) as exc:
            raise ContinuumLabError(f"{out}/closed_loop.json: malformed ({exc})") from None
        targets = ClosedLoopTargets(
            ref_frame[["target_alpha", "target_beta"]].to_numpy(float),
            ref_frame["set"].to_numpy(str),
        )
        reference = Reference(
            L=ref_frame[[c for c in ref_frame.columns.astype(str) if c.startswith("L")]].to_numpy(
                float
            ),
            reached_deg=ref_frame[["reached_alpha", "reached_beta"]].to_numpy(float),
            tip_mm=ref_frame[["tip_x_mm", "tip_y_mm", "tip_z_mm"]].to_numpy(float),
            reachable=ref_frame["reachable"].to_numpy(bool),
            error_deg=ref_frame["solve_error_deg"].to_numpy(float),
        )
        backbones: dict[str, FloatArray] = {}
        if (out / "backbones.npz").exists():
            with np.load(out / "backbones.npz") as npz:
                backbones = {k: npz[k] for k in npz.files}
        refined = {
            k: PolynomialTransferFunction.from_dict(v) for k, v in doc.get("refined", {}).items()
        }
        known = {"controllers", "best", "refinement", "refined"}
        return cls(
            scores=scores,
            per_target=per_target,
            targets=targets,
            reference=reference,
            refinement=doc.get("refinement", {}),
            refined=refined,
            backbones=backbones,
            info={k: v for k, v in doc.items() if k not in known},
        )


def _clean(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, Mapping):
        return {str(k): _clean(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_clean(x) for x in v]
    if isinstance(v, np.generic):
        return _clean(v.item())
    return v


# ---------------------------------------------------------------------------
# the experiment
# ---------------------------------------------------------------------------
def standard_controllers(
    functions: Mapping[str, PolynomialTransferFunction] | None = None,
    models: Mapping[str, Any] | None = None,
) -> dict[str, Callable[[FloatArray], Any]]:
    """The controllers the paper's comparison needs, by their closed-loop names.

    ``"baseline"`` (the decoupled transfer function), then every identified
    function under its own name (``poly2:GPR``, ``compact:GPR``, ...; e.g.
    ``Identification.functions`` or :func:`~continuumlab.identify.load_transfer_functions`),
    then every fitted model as a :class:`~continuumlab.controllers.ModelController`
    named as in the leaderboard.

    Raises
    ------
    ContinuumLabError
        A function that does not map (alpha, beta) to three tendon lengths.
    """
    from continuumlab.controllers.decoupled import DecoupledTransferFunction
    from continuumlab.controllers.model import ModelController

    out: dict[str, Callable[[FloatArray], Any]] = {"baseline": DecoupledTransferFunction()}
    for key, fn in (functions or {}).items():
        if len(fn.inputs) != 2 or len(fn.outputs) != 3:
            raise ContinuumLabError(
                f"transfer function {key!r} maps {fn.inputs} -> {fn.outputs}; the robot "
                "needs (alpha, beta) -> (L1, L2, L3)"
            )
        out[fn.name] = fn
    for name, model in (models or {}).items():
        out[name] = ModelController(model, name=name)
    return out


def us_per_command(
    controller: Callable[[FloatArray], Any], targets: FloatArray, budget_s: float = 0.3
) -> float:
    """Median time of one command, one target at a time (µs); at least 20 calls."""
    times = []
    end = time.perf_counter() + budget_s
    for i in range(200):
        row = targets[i % len(targets)][None, :]
        start = time.perf_counter()
        controller(row)
        times.append(time.perf_counter() - start)
        if i >= 19 and time.perf_counter() > end:
            break
    return float(np.median(times) * 1e6)


#: Targets per task when the closed loop's settles are spread over workers.
CHUNK = 64


class MappedPoseSource:
    """The simulator as the pose source, its settles spread in chunks over workers or Dask.

    The same :class:`Measurement` as :class:`SimulatorPoseSource`, bit for bit
    (every command settles on its own), for ``workers`` local processes or the
    current Dask cluster. Workers rebuild the simulator from its design once.
    """

    def __init__(self, sim: SimulatedRobot, workers: int = 1) -> None:
        from continuumlab.collection.tasks import SimSpec

        self.spec, self.workers = SimSpec.of(sim), workers

    def __call__(self, L: FloatArray) -> Measurement:
        L = np.asarray(L, dtype=float).reshape(-1, 3)
        parts = [(self.spec, L[i : i + CHUNK]) for i in range(0, len(L), CHUNK)]
        if not parts:
            return SimulatorPoseSource(_resolve(self.spec))(L)
        got = pmap(_measure_chunk, parts, workers=self.workers)
        backbones = [m.backbone_mm for m in got if m.backbone_mm is not None]
        return Measurement(
            angles_deg=np.concatenate([m.angles_deg for m in got]),
            tip_mm=np.concatenate([m.tip_mm for m in got]),
            ok=np.concatenate([m.ok for m in got]),
            backbone_mm=np.concatenate(backbones) if len(backbones) == len(got) else None,
        )


def mapped_reference(sim: SimulatedRobot, targets: ArrayLike, workers: int = 1) -> Reference:
    """:func:`reference_poses` in chunks over workers or Dask: the same answers, bit for bit."""
    from continuumlab.collection.tasks import SimSpec

    T = np.asarray(targets, dtype=float).reshape(-1, 2)
    spec = SimSpec.of(sim)
    parts = [(spec, T[i : i + CHUNK]) for i in range(0, len(T), CHUNK)]
    if len(parts) <= 1:
        return reference_poses(sim, T)
    got = pmap(_reference_chunk, parts, workers=workers)
    return Reference(**{f: np.concatenate([getattr(r, f) for r in got]) for f in _REF_FIELDS})


_REF_FIELDS = ("L", "reached_deg", "tip_mm", "reachable", "error_deg")


def _resolve(spec: Any) -> Any:
    from continuumlab.collection.tasks import SimSpec

    return SimSpec.resolve(spec)


def _measure_chunk(part: tuple[Any, FloatArray]) -> Measurement:
    """One chunk of commands settled in a worker (module level: pickled by name)."""
    spec, L = part
    # a fresh copy: an unpickled array may be unaligned, and numpy's small matrix
    # products then round differently (see continuumlab.collection.tasks.run_task)
    return SimulatorPoseSource(_resolve(spec))(np.array(L, copy=True))


def _reference_chunk(part: tuple[Any, FloatArray]) -> Reference:
    spec, T = part
    return reference_poses(_resolve(spec), np.array(T, copy=True))


def closed_loop(
    sim: SimulatedRobot | None,
    controllers: Mapping[str, Callable[[FloatArray], Any]],
    targets: ClosedLoopTargets | ArrayLike,
    *,
    refine: int = 0,
    refine_names: Sequence[str] | None = None,
    refine_degree: int = 3,
    measure: PoseSource | None = None,
    reference: Reference | None = None,
    stroke_mm: float | None = None,
    timing: bool = True,
    workers: int = 1,
) -> ClosedLoopResult:
    """Drive the robot with every controller to every target and measure the tip.

    Parameters
    ----------
    sim : Simulator or None
        The robot: the default pose source, the exact reference solve and the
        stroke limit. May be None when ``measure``, ``reference`` and
        ``stroke_mm`` are all given (a real robot).
    controllers : mapping of str to callable
        Name -> controller (targets (n, 2) deg -> tendon lengths (n, 3) mm). Name
        them as in the leaderboard (``"GPR"``) and the identification
        (``"poly2:GPR"``, ``"compact:GPR"``); ``"baseline"`` for the paper's.
    targets : ClosedLoopTargets or array_like of shape (n, 2)
        Targets (deg), e.g. :func:`workspace_targets`.
    refine : int
        Refinement rounds K (0: none). See the module docstring.
    refine_names : sequence of str, optional
        Controllers to refine; default the baseline (if given) and the best.
    refine_degree : int
        Degree of the refitted target correction (deg -> deg).
    measure : PoseSource, optional
        Applies commands and measures the tip; default the simulator.
    reference : Reference, optional
        The exact answers; default :func:`reference_poses` on ``sim``.
    stroke_mm : float, optional
        Commands are clipped to ±this (default the design's ``max_stroke_mm``).
    timing : bool
        Time one command per controller (``us_per_command``; NaN when False).
    workers : int
        Local processes for the settles and the reference solve (1: this
        process); inside :func:`continuumlab.parallel.backend` with a scheduler
        they run on the Dask cluster instead. The results do not depend on it
        (every target is settled and solved on its own).

    Returns
    -------
    ClosedLoopResult
    """
    if not controllers:
        raise ContinuumLabError("closed_loop: no controllers to validate")
    if isinstance(targets, ClosedLoopTargets):
        tset = targets
    else:
        arr = np.asarray(targets, dtype=float).reshape(-1, 2)
        tset = ClosedLoopTargets(arr, np.array(["target"] * len(arr)))
    T = tset.targets
    if sim is None and (measure is None or reference is None or stroke_mm is None):
        raise ContinuumLabError("closed_loop: without a simulator give measure, reference, stroke")
    spread = sim is not None and (workers > 1 or current_client() is not None)
    robot = cast(SimulatedRobot, sim)  # used below only where sim was given
    source: PoseSource
    if measure is not None:
        source = measure
    else:
        source = MappedPoseSource(robot, workers) if spread else SimulatorPoseSource(robot)
    if reference is not None:
        ref = reference
    else:
        ref = mapped_reference(robot, T, workers) if spread else reference_poses(robot, T)
    stroke = float(stroke_mm if stroke_mm is not None else robot.design.max_stroke_mm)

    def command(ctrl: Callable[[FloatArray], Any], at: FloatArray) -> tuple[FloatArray, int]:
        L = np.asarray(ctrl(at), dtype=float).reshape(len(at), -1)
        # A command the motors cannot give saturates; NaN (a broken model) holds still.
        L = np.where(np.isfinite(L), L, 0.0)
        clipped = int(np.sum(np.any(np.abs(L) > stroke, axis=1)))
        return np.clip(L, -stroke, stroke), clipped

    scores: list[ControllerScore] = []
    frames = []
    measured: dict[str, Measurement] = {}
    for name, ctrl in controllers.items():
        L, clipped = command(ctrl, T)
        m = source(L)
        measured[name] = m
        err, pos, rms, mx, rms_pos = tip_errors(T, m, ref)
        us = us_per_command(ctrl, T) if timing else math.nan
        scores.append(
            ControllerScore(
                name,
                rms,
                mx,
                rms_pos,
                us,
                len(T),
                int(ref.reachable.sum()),
                clipped,
                int((~m.ok).sum()),
                {
                    str(st): float(np.sqrt(np.mean(err[sel] ** 2))) if sel.any() else math.nan
                    for st in dict.fromkeys(tset.sets.tolist())
                    for sel in [(tset.sets == st) & ref.reachable]
                },
            )
        )
        frames.append(
            pd.DataFrame(
                {
                    "controller": name,
                    "set": tset.sets,
                    "target_alpha": T[:, 0],
                    "target_beta": T[:, 1],
                    "reachable": ref.reachable,
                    "reached_alpha": m.angles_deg[:, 0],
                    "reached_beta": m.angles_deg[:, 1],
                    "error_deg": err,
                    "tip_x_mm": m.tip_mm[:, 0],
                    "tip_y_mm": m.tip_mm[:, 1],
                    "tip_z_mm": m.tip_mm[:, 2],
                    "position_error_mm": pos,
                    **{f"L{k + 1}": L[:, k] for k in range(L.shape[1])},
                    "ok": m.ok,
                }
            )
        )
    result = ClosedLoopResult(
        scores=scores,
        per_target=pd.concat(frames, ignore_index=True),
        targets=tset,
        reference=ref,
        info={
            "position_reference": (
                "tip position reached with the exact command of each target "
                "(continuumlab.data.solve_targets, tolerance 0.01 deg)"
            ),
            "error_over": "reachable targets",
            "stroke_mm": stroke,
            "n_targets": len(T),
            "n_reachable": int(ref.reachable.sum()),
            "sets": {s: int(np.sum(tset.sets == s)) for s in dict.fromkeys(tset.sets.tolist())},
        },
    )
    best = result.best
    keep = [n for n in dict.fromkeys(("baseline", best)) if n in measured]
    for n in keep:
        shape = measured[n].backbone_mm
        if shape is not None:
            result.backbones[n] = shape
    result.info["backbones_of"] = {"baseline": "baseline", "best": best}
    if refine > 0:
        names = list(refine_names) if refine_names is not None else keep
        for name in names:
            if name not in controllers:
                raise ContinuumLabError(
                    f"refine: no controller {name!r} (have {', '.join(controllers)})"
                )
            rounds, fn = refine_controller(
                controllers[name],
                T,
                ref,
                source,
                command,
                refine,
                refine_degree,
                name,
                first=measured[name],
            )
            result.refinement[name] = rounds
            result.refined[name] = fn
        result.info["refinement_rule"] = (
            "command f(t + d(t)) (d = 0 at first); measure e = t - reached; refit the "
            f"target correction d (polynomial of degree {refine_degree}) through d(t) + e on "
            "the reachable targets; repeat"
        )
    return result
