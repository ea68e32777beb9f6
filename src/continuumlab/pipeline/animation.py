"""The stage ``animation``: the validation sweep under the baseline and under the best
controller, side by side (``DIR/animation/``)."""

from __future__ import annotations

import math
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from continuumlab.pipeline.config import RunConfig
from continuumlab.pipeline.stage import (
    StageContext,
    StageOutput,
    fitted_models,
    write_csv,
)
from continuumlab.report.run_files import AnimationSummary

if TYPE_CHECKING:  # the robot package loads MuJoCo: not at import (cli --help stays light)
    from continuumlab.robot.design import RobotDesign

# ---------------------------------------------------------------------------
# 4. animation: the sweep under the baseline and under the best model
# ---------------------------------------------------------------------------


def best_controller(out: Path, design: RobotDesign | None = None) -> tuple[str, Any]:
    """The closed loop's best controller when that stage ran, else the benchmark's best
    model (by CV MSE), loaded from ``DIR/benchmark/models``."""
    loop = out / "closed_loop" / "closed_loop.json"
    if loop.is_file():
        from continuumlab.experiments.closed_loop import standard_controllers
        from continuumlab.experiments.loop_result import ClosedLoopResult
        from continuumlab.identify.export import load_transfer_functions

        best = ClosedLoopResult.load(loop.parent).best  # through its schema-checked loader
        functions, _ = load_transfer_functions(out / "identify")
        controllers = standard_controllers(functions, fitted_models(out)[1], design)
        if best in controllers and best != "baseline":
            return best, controllers[best]
    from continuumlab.evaluate.leaderboard import Leaderboard
    from continuumlab.report.surfaces import FittedModelCommand

    name = Leaderboard.load(out / "benchmark").best
    return name, FittedModelCommand(fitted_models(out)[1][name], name)  # with any prior


def animation_targets(config: RunConfig) -> tuple[float, float]:
    """Limit and step (deg) of the animated sweep: within the collected targets, so that
    the model is asked only where it learned; about the validation sweep's step.

    Examples
    --------
    >>> from continuumlab.pipeline.config import resolve
    >>> animation_targets(resolve())
    (90.0, 10.0)
    >>> animation_targets(resolve(quick=True))
    (40.0, 20.0)
    """
    limit = min(config.get("sweep", "limit_deg"), config.get("collect", "limit_deg"))
    steps = max(2, round(limit / config.get("sweep", "step_deg")))
    return float(limit), float(limit / steps)


@dataclass
class SavedSweepRun:
    """A run of the validation sweep read back from ``DIR/sweep`` (what the GIF draws)."""

    segments: int
    targets: np.ndarray
    trajectory: Any


def _saved_baseline(ctx: StageContext, n: int, limit: float, step: float) -> Any:
    """The validation sweep's baseline run of N = ``n`` when it swept exactly these targets."""
    import pandas as pd

    from continuumlab.experiments.sweep_files import SweepRecordings

    sweep_cfg = ctx.config["sweep"]
    same = sweep_cfg["limit_deg"] == limit and math.isclose(sweep_cfg["step_deg"], step)
    path, csv = ctx.out / "sweep" / "trajectories.npz", ctx.out / "sweep" / "sweep.csv"
    if not (sweep_cfg["enabled"] and same and path.is_file() and csv.is_file()):
        return None
    # the sweep's robot is the collected one with N replaced, so its run of N = n is the same
    rec = SweepRecordings.load(path).runs.get(n)
    if rec is None:
        return None
    run = SavedSweepRun(n, rec.targets, rec)
    frame = pd.read_csv(csv)
    return frame[frame["segments"] == n].reset_index(drop=True), run


def run_animation(ctx: StageContext) -> StageOutput:
    """Sweep the collected robot under the best model; GIF beside the baseline."""
    from continuumlab.experiments.sweep import sweep as sweep_robot
    from continuumlab.report.animation import write_sweep_animation

    cfg = ctx.config["sweep"]
    design = ctx.design()
    name, controller = best_controller(ctx.out, ctx.design())
    limit, step = animation_targets(ctx.config)
    folder = ctx.out / "animation"
    import pandas as pd

    # (frame of reached angles, the run) per controller
    results: dict[str, tuple[Any, Any]] = {}
    saved = _saved_baseline(ctx, design.segments, limit, step)
    if saved is not None:  # the validation sweep already ran this robot through these targets
        results["baseline"] = saved
    todo = [(label, ctrl) for label, ctrl in (("baseline", None), (name, controller))]
    todo = [(label, ctrl) for label, ctrl in todo if label not in results]

    def one(ctrl: Any) -> tuple[Any, Any]:
        result = sweep_robot(
            design,
            segments=[design.segments],
            controller=ctrl,
            limit_deg=limit,
            step_deg=step,
            hold_s=cfg["hold_s"],
        )
        return result.frame, result.runs[0]

    ctx.progress(0, 3, "sweep under " + " and ".join(label for label, _ in todo))
    # the two controllers' runs are independent robots: each steps in MuJoCo's C
    # rollout with the GIL released, so on two threads they share the cores (same bytes)
    threads = max(1, min(len(todo), int(ctx.config.get("run", "workers"))))
    with ThreadPoolExecutor(threads) as pool:
        for (label, _), got in zip(todo, pool.map(one, [c for _, c in todo]), strict=True):
            results[label] = got
    ctx.progress(2, 3, "GIF")
    table = pd.concat(
        [frame.assign(controller=label) for label, (frame, _) in results.items()],
        ignore_index=True,
    )
    files = [write_csv(table, folder / "sweep_comparison.csv")]
    rms = {
        label: float(np.sqrt(np.mean(frame["deviation_deg"].to_numpy() ** 2)))
        for label, (frame, _) in results.items()
    }
    # NaN (a sweep that reached nothing) is written as null, read back as None
    summary = AnimationSummary(
        best=name, rms_deviation_deg={k: v if math.isfinite(v) else None for k, v in rms.items()}
    )
    files.append(summary.save(folder / AnimationSummary.FILE))
    files.append(
        write_sweep_animation(
            results["baseline"][1],
            results[name][1],
            folder / "sweep.gif",
            labels=("baseline (paper)", f"best model: {name}"),
        )
    )
    return StageOutput(
        files,
        {"sweep RMS deviation": f"baseline {rms['baseline']:.2f}°, {name} {rms[name]:.2f}°"},
    )
