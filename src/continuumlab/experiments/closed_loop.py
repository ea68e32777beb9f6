"""The closed loop: drive the robot with each controller and measure where the tip points.

The paper's final experiment, for every controller at once: the baseline
(:class:`~continuumlab.controllers.DecoupledTransferFunction`), every identified
polynomial, the compact controller and every raw model
(:class:`~continuumlab.controllers.ModelController`). Each commands tendon lengths
for every target; the robot settles; the pose source measures the tip.

Targets
    Scored on unseen targets only (:func:`~continuumlab.experiments.targets.unseen_targets`:
    independent draws, none near a training target); the paper's sweeps lie on
    the training grid and are reported apart as on-grid figures, never scored.
Errors
    Tip-angle error: the distance in the (α, β) plane between target and reached
    angles (deg), the quantity the collection's inverse solve drives to zero. RMS
    and max are over the *reachable* targets only (an unreachable target has no
    right answer). ``rms_error_deg`` is the mean over the draws of each draw's RMS,
    with a 95 % interval across the draws (Student's t). Tip-position error (mm):
    the distance from the tip position
    reached with the *exact* command, found for each target by the data
    collection's inverse solver (:func:`continuumlab.data.solve_targets`, to
    0.01°): the same robot, the same target, the right tendon lengths; so the
    position error is what the angle error costs at the tip, with no modelling
    assumption in between.
Commands
    Tendon commands beyond the actuator stroke are clipped to it (a real motor
    saturates); how many were clipped is reported. Each controller's cost is its
    operation count (:mod:`continuumlab.experiments.cost`), load-independent; the
    Python time per command is reported beside the machine's load average.
Best
    :data:`~continuumlab.experiments.cost.BEST_RULE`.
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

import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, cast

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from continuumlab.controllers.polynomial import PolynomialTransferFunction
from continuumlab.errors import ContinuumLabError
from continuumlab.evaluate.fitting import machine_state
from continuumlab.experiments.cost import OPERATION_BUDGET, operation_count
from continuumlab.experiments.loop_result import (
    BEND_BINS_DEG,
    SCHEMA_VERSION,
    ClosedLoopResult,
    ControllerScore,
    polynomial_notes,
)
from continuumlab.experiments.pose_source import (
    Measurement,
    PoseSource,
    Reference,
    SimulatorPoseSource,
    measure_chunk,
    reference_chunk,
    reference_poses,
    resolve_spec,
    tip_errors,
)
from continuumlab.experiments.refinement import CorrectedController, refine_controller
from continuumlab.experiments.targets import (
    ON_GRID_SETS,
    ClosedLoopTargets,
    paper_targets,
    random_targets,
    tip_axis,
    unseen_targets,
    validation_targets,
    workspace_targets,
)
from continuumlab.parallel import current_client, pmap
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.protocols import SimulatedRobot

__all__ = [
    "BEND_BINS_DEG",
    "SCHEMA_VERSION",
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
    "unseen_targets",
    "validation_targets",
    "workspace_targets",
]

FloatArray = NDArray[np.float64]


def _kind(controller: Any) -> str:
    from continuumlab.controllers.decoupled import DecoupledTransferFunction
    from continuumlab.controllers.model import ModelController

    if isinstance(controller, DecoupledTransferFunction):
        return "baseline"
    if isinstance(controller, PolynomialTransferFunction):
        return "polynomial"
    if isinstance(controller, ModelController):
        return "model"
    return "other"


def _draw_scores(
    err: FloatArray, pos: FloatArray, tset: ClosedLoopTargets, reachable: NDArray[np.bool_]
) -> tuple[float, float, float, float, float, float, int]:
    """Mean of the draws' RMS, its 95 % interval, max, position RMS, on-grid RMS, draws."""
    from scipy import stats

    scored = tset.scored & reachable
    per_draw = []
    for name in tset.draws:
        sel = scored & (tset.sets == name)
        if sel.any():
            per_draw.append(float(np.sqrt(np.mean(err[sel] ** 2))))
    on_grid = ~tset.scored & reachable
    grid_rms = float(np.sqrt(np.mean(err[on_grid] ** 2))) if on_grid.any() else math.nan
    if not per_draw:
        return (math.nan, math.nan, math.nan, math.nan, math.nan, grid_rms, 0)
    mean = float(np.mean(per_draw))
    low = high = math.nan
    if len(per_draw) > 1:
        half = float(stats.t.ppf(0.975, len(per_draw) - 1) * stats.sem(per_draw))
        low, high = mean - half, mean + half
    return (
        mean,
        low,
        high,
        float(np.max(err[scored])),
        float(np.sqrt(np.mean(pos[scored] ** 2))),
        grid_rms,
        len(per_draw),
    )


# ---------------------------------------------------------------------------
# the experiment
# ---------------------------------------------------------------------------
def standard_controllers(
    functions: Mapping[str, PolynomialTransferFunction] | None = None,
    models: Mapping[str, Any] | None = None,
    design: RobotDesign | None = None,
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
        A function that does not map (alpha, beta) to one length per tendon.

    Notes
    -----
    ``design`` (default: the paper's robot) sets the baseline: the paper's law for
    its three tendons, the routing's constant-curvature law for any other
    (:func:`~continuumlab.controllers.decoupled.baseline_controller`), and the
    number of tendon commands every function must give.
    """
    from continuumlab.controllers.decoupled import baseline_controller
    from continuumlab.controllers.model import ModelController

    n_t = 3 if design is None else design.n_tendons
    out: dict[str, Callable[[FloatArray], Any]] = {"baseline": baseline_controller(design)}
    for key, fn in (functions or {}).items():
        if len(fn.inputs) != 2 or len(fn.outputs) != n_t:
            names = ", ".join(f"L{j + 1}" for j in range(n_t))
            raise ContinuumLabError(
                f"transfer function {key!r} maps {fn.inputs} -> {fn.outputs}; the robot "
                f"needs (alpha, beta) -> ({names})"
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
        L = np.asarray(L, dtype=float)
        L = L.reshape(-1, L.shape[-1] if L.ndim else 1)
        parts = [(self.spec, L[i : i + CHUNK]) for i in range(0, len(L), CHUNK)]
        if not parts:
            return SimulatorPoseSource(resolve_spec(self.spec))(L)
        got = pmap(measure_chunk, parts, workers=self.workers)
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
    got = pmap(reference_chunk, parts, workers=workers)
    return Reference(**{f: np.concatenate([getattr(r, f) for r in got]) for f in _REF_FIELDS})


_REF_FIELDS = ("L", "reached_deg", "tip_mm", "reachable", "error_deg")


def _settle_distinct(source: PoseSource, L: FloatArray) -> Measurement:
    """``source(L)`` settling each distinct command once (the simulator's answer to a
    command does not depend on the others): controllers that agree (commands
    clipped at the stroke, a polynomial and its compact form on easy targets) share
    their settles. Distinct means distinct bytes, so 0.0 and -0.0 stay apart."""
    L = np.ascontiguousarray(L, dtype=float)
    rows = L.view(np.dtype((np.void, L.dtype.itemsize * L.shape[1]))).ravel()
    _, first, inverse = np.unique(rows, return_index=True, return_inverse=True)
    if len(first) == len(L):
        return source(L)
    keep = np.sort(first)  # the distinct commands in the order given
    where = np.empty(len(L), dtype=np.int64)
    where[keep] = np.arange(len(keep))
    m = source(L[keep])
    at = where[first[inverse.ravel()]]
    return Measurement(
        angles_deg=m.angles_deg[at],
        tip_mm=m.tip_mm[at],
        ok=m.ok[at],
        backbone_mm=None if m.backbone_mm is None else m.backbone_mm[at],
    )


def _split(m: Measurement, n: int) -> list[Measurement]:
    """A measurement of k·n commands as k measurements of n, in order."""
    parts = range(0, len(m.angles_deg), n)
    return [
        Measurement(
            angles_deg=m.angles_deg[i : i + n],
            tip_mm=m.tip_mm[i : i + n],
            ok=m.ok[i : i + n],
            backbone_mm=None if m.backbone_mm is None else m.backbone_mm[i : i + n],
        )
        for i in parts
    ]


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
    operation_budget: int = OPERATION_BUDGET,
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
    operation_budget : int
        Operations one command may cost to be a candidate for "best"
        (default :data:`~continuumlab.experiments.cost.OPERATION_BUDGET`).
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
    commanded = {name: command(ctrl, T) for name, ctrl in controllers.items()}
    if measure is None and len(T):
        # the simulator settles every command on its own: all controllers' commands
        # in one call give the same bytes, and the workers get one balanced map of
        # chunks instead of one short map per controller (a real robot's source is
        # called per controller: its order of visits is its history)
        joined = _settle_distinct(source, np.concatenate([L for L, _ in commanded.values()]))
        measured = dict(zip(commanded, _split(joined, len(T)), strict=True))
    for name, ctrl in controllers.items():
        L, clipped = commanded[name]
        m = measured[name] if name in measured else source(L)
        measured[name] = m
        err, pos, *_ = tip_errors(T, m, ref)
        rms, low, high, mx, rms_pos, grid_rms, n_draws = _draw_scores(err, pos, tset, ref.reachable)
        us = us_per_command(ctrl, T) if timing else math.nan
        ops = operation_count(ctrl)
        scores.append(
            ControllerScore(
                name=name,
                kind=_kind(ctrl),
                rms_error_deg=rms,
                rms_ci95_low_deg=low,
                rms_ci95_high_deg=high,
                max_error_deg=mx,
                rms_position_error_mm=rms_pos,
                on_grid_rms_error_deg=grid_rms,
                operations_per_command=ops,
                within_budget=ops <= operation_budget,
                us_per_command=us,
                load_average=float(machine_state()["load_average"]),
                n_targets=int(tset.scored.sum()),
                n_reachable=int((tset.scored & ref.reachable).sum()),
                n_saturated=clipped,
                n_bad=int((~m.ok).sum()),
                n_draws=n_draws,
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
            "error_over": "reachable unseen targets (mean over the draws of each draw's RMS)",
            "on_grid_sets": [st for st in ON_GRID_SETS if st in set(tset.sets.tolist())],
            "cores": machine_state()["cores"],
            "operation_budget": operation_budget,
            "stroke_mm": stroke,
            "n_targets": len(T),
            "n_reachable": int(ref.reachable.sum()),
            "sets": {s: int(np.sum(tset.sets == s)) for s in dict.fromkeys(tset.sets.tolist())},
        },
    )
    result.info["notes"] = polynomial_notes(result)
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
