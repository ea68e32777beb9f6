"""The stages of ``continuumlab run``, in the paper's order.

Each stage is a :class:`Stage`: a name (also its folder in the results), the
configuration sections it reads, the earlier stages whose files it reads, and a
function ``run(ctx) -> StageOutput``. The runner (:mod:`continuumlab.pipeline.runner`)
keys each stage by a hash of those sections and of its inputs' keys, reuses a
finished stage whose key is unchanged and whose files are all there, and
otherwise clears the stage's outputs and runs it.

Adding a stage is a function, its settings (a :class:`~continuumlab.pipeline.config.Section`
in :data:`~continuumlab.pipeline.config.SCHEMA`) and one entry in :func:`default_stages`,
e.g. for the transfer functions, between ``benchmark`` and ``animation``::

    def run_identify(ctx):
        ds = Dataset.load(ctx.out / "data.parquet")
        board = Leaderboard.load(ctx.out / "benchmark")  # its schema, checked; its split
        models = {m: load_model(ctx.out / "benchmark" / "models" / m) for m in board.models}
        ident = identify(ds, models, split=board.split,
                         degree=ctx.config.get("identify", "degree"))
        return StageOutput(ident.save(ctx.out / "identify"))

    Stage("identify", "Transfer functions", sections=("identify",),
          needs=("data", "benchmark"), outputs=("identify",), run=run_identify)

The report reads ``DIR/identify/`` and ``DIR/closed_loop/`` whenever they exist.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from continuumlab.pipeline.animation import run_animation
from continuumlab.pipeline.config import RunConfig
from continuumlab.pipeline.stage import (
    Stage,
    StageContext,
    StageOutput,
    calibrated,
    collection_noise,
    target_design,
    write_csv,
)
from continuumlab.pipeline.variants import check_variants, run_variants, vary_enabled

if TYPE_CHECKING:
    from continuumlab.evaluate.leaderboard import Leaderboard
    from continuumlab.evaluate.splits import TargetSplit
    from continuumlab.experiments.sweep import SweepResult

__all__ = ["Stage", "StageContext", "StageOutput", "default_stages"]


# ---------------------------------------------------------------------------
# 0. calibration of the design to the measurements (--data with --calibrate)
# ---------------------------------------------------------------------------


def run_calibrate(ctx: StageContext) -> StageOutput:
    """The design fitted to the measured data: ``DIR/calibrate/`` (as ``continuumlab
    calibrate --out``), read by the simulated stages through ``ctx.design()``."""
    from continuumlab.calibration import calibrate
    from continuumlab.report.figures.calibration import write_calibration
    from continuumlab.robot.design import RobotDesign

    cfg = ctx.config["calibrate"]
    robot = ctx.config["robot"]
    start = (
        RobotDesign.load(robot["design_file"])
        if robot["design_file"]
        else RobotDesign.preset(robot["preset"])
    )
    ctx.progress(0, 1, "fitting")
    cal = calibrate(
        _measured_data(ctx.config),
        start,
        cfg.get("params"),
        holdout_fraction=cfg["holdout_fraction"],
        seed=ctx.config.get("run", "seed"),
        starts=cfg["starts"],
        refine=cfg["refine"],
        workers=ctx.config.get("run", "workers"),
    )
    files = write_calibration(cal, ctx.out / "calibrate")
    return StageOutput(files, {"calibration": cal.result.summary_line()})


def _calibrate_enabled(config: RunConfig) -> str:
    if not config.measured:
        return "no measured data ([data] path) to calibrate to"
    return "" if config.get("calibrate", "enabled") else "[calibrate] enabled = false"


def _calibrate_files(config: RunConfig) -> list[Path]:
    files = _data_files(config)
    design_file = config["robot"]["design_file"]
    return files + ([Path(design_file)] if design_file and config.measured else [])


# ---------------------------------------------------------------------------
# 1. validation sweep of the baseline
# ---------------------------------------------------------------------------


def run_sweep(ctx: StageContext) -> StageOutput:
    """The paper's validation sweep for every N: ``DIR/sweep/``."""
    from continuumlab.experiments.sweep import sweep as sweep_robot
    from continuumlab.report.figures.sweep import write_sweep_figures

    cfg = ctx.config["sweep"]
    folder = ctx.out / "sweep"
    design = ctx.design(collected=False)
    # a calibrated robot is swept as it is built, not at other numbers of segments
    counts = [design.segments] if calibrated(ctx.config) else list(cfg["segments"])
    ctx.progress(0, len(counts), "N = " + ", ".join(map(str, counts)))
    # the N's step at once, one thread each up to the run's workers (same bytes)
    result = sweep_robot(
        design,
        segments=counts,
        limit_deg=cfg["limit_deg"],
        step_deg=cfg["step_deg"],
        hold_s=cfg["hold_s"],
        threads=min(int(ctx.config.get("run", "workers")), 64),
        progress=ctx.progress,
    )
    ctx.progress(len(counts), len(counts), "figures")
    files = [result.save_csv(folder / "sweep.csv")]
    files += write_sweep_figures(result, folder)
    rms = result.rms_deviation()
    files.append(write_csv(rms, folder / "deviations.csv"))
    files.append(_save_trajectories(result, folder / "trajectories.npz"))
    n_max = int(rms["segments"].max())
    worst = rms[rms["segments"] == n_max]["rms_deg"].max()
    return StageOutput(files, {"baseline RMS deviation": f"{worst:.2f}° at N = {n_max}"})


def _save_trajectories(result: SweepResult, path: Path) -> Path:
    """The sweep's time histories (for the animation and the rotatable shapes)."""
    from continuumlab.experiments.sweep_files import SweepRecordings

    return SweepRecordings.from_result(result).save(path)


# ---------------------------------------------------------------------------
# 2. data: collected on the simulator, or the user's measurements
# ---------------------------------------------------------------------------


def run_data(ctx: StageContext) -> StageOutput:
    """The dataset: ``DIR/data.parquet``, its figures and summary in ``DIR/data/``."""
    from continuumlab.data.summary import DatasetSummary
    from continuumlab.report.figures.data import data_figures

    data_path = ctx.out / "data.parquet"
    if ctx.config.measured:
        ds = _measured_data(ctx.config)
        headline = {"data": f"{len(ds)} measured rows from {ctx.config['data']['path']}"}
    else:
        ds = _collect(ctx, data_path)
        headline = {"data": f"{len(ds)} simulated rows"}
    files = [ds.save(data_path)]
    ctx.progress(1, 1, "figures")
    if tuple(ds.inputs) == ("alpha", "beta"):
        files += data_figures(ds, ctx.out / "data")
    summary = DatasetSummary.of(ds)
    files.append(summary.save(ctx.out / "data" / "summary.json"))
    design = ds.meta.get("design")
    if isinstance(design, dict):
        from continuumlab.experiments.robot_pictures import picture_poses
        from continuumlab.robot.design import RobotDesign

        robot = RobotDesign.from_dict(design)
        files.append(robot.save(ctx.out / "robot.json"))
        # the poses the report draws: solved here, by the stage that owns the robot
        files.append(picture_poses(robot).save(ctx.out / "robot_poses.json"))
    if summary.noise_floor is not None:
        headline["noise floor"] = f"{summary.noise_floor.mean_mse:.3g} mm²"
    return StageOutput(files, headline)


def _collect(ctx: StageContext, data_path: Path) -> Any:
    from continuumlab.collection.collect import collect, remove_checkpoint
    from continuumlab.robot.simulator import Simulator

    checkpoint = data_path.with_name(data_path.name + ".partial")
    ds = collect(
        Simulator(ctx.design()),
        target_design(ctx.config),
        repeats=ctx.config["collect"]["repeats"],
        noise=collection_noise(ctx.config),
        seed=ctx.config.get("run", "seed"),
        workers=ctx.config.get("run", "workers"),
        checkpoint=checkpoint,
        progress=True,
    )
    remove_checkpoint(checkpoint)
    return ds


def _measured_data(config: RunConfig) -> Any:
    """The user's CSV (or Parquet) with the configured columns, groups, order and units."""
    from continuumlab.data.reading import read_measurements

    cfg = config["data"]
    return read_measurements(
        cfg["path"],
        cfg["inputs"],
        cfg["outputs"],
        drop_invalid=cfg["drop_invalid"],
        groups=cfg["groups"] or None,
        order=[c.strip() for c in str(cfg["order"]).split(",") if c.strip()] or None,
        input_units=cfg["input_units"] or None,
        output_units=cfg["output_units"] or None,
        where=f"[data] path {cfg['path']}",
    )


def _data_files(config: RunConfig) -> list[Path]:
    files = [Path(config["data"]["path"])] if config.measured else []
    design_file = config["robot"]["design_file"]
    if design_file and not config.measured:
        files.append(Path(design_file))
    return files


# ---------------------------------------------------------------------------
# 3. benchmark of the learning models
# ---------------------------------------------------------------------------


def run_benchmark(ctx: StageContext) -> StageOutput:
    """Every model on held-out targets: ``DIR/benchmark/``."""
    from continuumlab.data.dataset import Dataset
    from continuumlab.evaluate.benchmark import benchmark
    from continuumlab.models.scaling import cap_epochs
    from continuumlab.models.zoo import default_zoo
    from continuumlab.report.benchmark_files import write_benchmark_folder

    cfg, seed = ctx.config["benchmark"], ctx.config.get("run", "seed")
    ds = Dataset.load(ctx.out / "data.parquet")
    zoo, notes, prior = default_zoo(seed=seed, names=cfg["models"]), [], None
    if cfg.get("max_epochs") is not None:  # the networks' epochs capped (a quick look)
        for name, model in zoo.items():
            zoo[name], note = cap_epochs(name, model, int(cfg["max_epochs"]))
            notes += [note] if note else []
    if cfg["prior"]:  # every model learns the residual from the prior's inverse solve
        from continuumlab.collection.prior import load_prior, residual_zoo

        prior = load_prior(cfg["prior"], workers=ctx.config.get("run", "workers"))
        zoo, left_out = residual_zoo(zoo, prior)
        notes += [f"{n} left out: it reads a history of inputs, which has no prior" for n in
                  left_out]  # fmt: skip
    board = benchmark(
        ds,
        zoo,
        folds=cfg["folds"],
        test_size=cfg["test_size"],
        seed=seed,
        tune=cfg["tune"],
        n_trials=cfg["trials"],
        on_leak=cfg["on_leak"],
        workers=ctx.config.get("run", "workers"),
        progress=True,
    )
    board.notes.extend(notes)
    folder = ctx.out / "benchmark"
    if prior is not None:  # models/ holds the residuals, prior.json the prior they need
        from continuumlab.collection.prior import keep_residuals

        keep_residuals(board, prior)
    ctx.progress(1, 1, "models and figures")
    # the fits' workers, still running, draw the figures; the models are saved here
    files = write_benchmark_folder(board, folder, workers=ctx.config.get("run", "workers"))
    if prior is not None:
        files.append(prior.record().save(folder))
    lead = board.rows[0]
    ratio = lead["mse_ratio_to_noise_floor"]
    text = f"{board.best}: test MSE {lead['mse']:.3g} mm²"
    if isinstance(ratio, float) and math.isfinite(ratio):
        text += f" ({ratio:.2f}× the noise floor)"
    # Not "best": that is decided in closed loop on unseen targets (BEST_RULE).
    return StageOutput(files, {"lowest CV MSE": text})


# ---------------------------------------------------------------------------
# 4. transfer functions; 5. closed loop
# ---------------------------------------------------------------------------


def run_identify(ctx: StageContext) -> StageOutput:
    """Transfer functions of every model on the benchmark's split: ``DIR/identify/``."""
    from continuumlab.data.dataset import Dataset
    from continuumlab.identify import identify
    from continuumlab.report.figures.identify import write_identify_figures

    cfg = ctx.config["identify"]
    board, fitted = _board_and_models(ctx.out)
    ident = identify(
        Dataset.load(ctx.out / "data.parquet"),
        fitted,
        split=_saved_split(board, ctx.out),
        degree=cfg["degree"],
        sparse=cfg["sparse"],
        grid_step_deg=cfg["grid_step_deg"],
        seed=ctx.config.get("run", "seed"),
    )
    folder = ctx.out / "identify"
    files = ident.save(folder)
    ctx.progress(1, 1, "figures")
    from continuumlab.controllers.decoupled import baseline_controller

    baseline = baseline_controller(ctx.design())
    files += write_identify_figures(
        ident, folder / "figures", baseline=baseline, workers=ctx.config.get("run", "workers")
    )
    return StageOutput(files, {"transfer functions": f"{len(ident.functions)} identified"})


def _board_and_models(out: Path) -> tuple[Leaderboard, dict[str, Any]]:
    """The benchmark's Leaderboard (through its own loader) and its saved final fits."""
    from continuumlab.collection.prior import add_prior, recorded_prior
    from continuumlab.evaluate.leaderboard import Leaderboard
    from continuumlab.models.zoo import load_model_once

    board = Leaderboard.load(out / "benchmark")
    # identify, closed_loop and the report read the same fits: loaded once per run
    folder = out / "benchmark" / "models"
    prior = recorded_prior(out / "benchmark")  # residual models need their prior back
    if prior is None:
        return board, {n: load_model_once(folder / n) for n in board.models}
    names = [n for n in board.models if n != f"prior:{prior.name}"]
    return board, add_prior({n: load_model_once(folder / n) for n in names}, prior)


def _saved_split(board: Leaderboard, out: Path) -> TargetSplit:
    from continuumlab.errors import DatasetError

    if board.split is None:
        raise DatasetError(
            f"{out / 'benchmark'}: the leaderboard has no split (written by an older "
            "version); run the benchmark stage again"
        )
    return board.split


def run_closed_loop(ctx: StageContext) -> StageOutput:
    """Every controller driven on the robot to unseen targets: ``DIR/closed_loop/``.

    The targets: the paper's sweeps (on-grid, for its figure) and ``draws`` x
    ``random_targets`` random targets off the benchmark's training targets. The
    best controller, the best raw model and the compact controller (the best
    raw model's compact polynomial) follow :data:`continuumlab.experiments.cost.BEST_RULE`.
    """
    from continuumlab.experiments.closed_loop import (
        closed_loop,
        standard_controllers,
        validation_targets,
    )
    from continuumlab.experiments.targets import MIN_DISTANCE_DEG
    from continuumlab.identify.export import load_transfer_functions
    from continuumlab.report.figures.closed_loop import write_closed_loop_figures
    from continuumlab.robot.simulator import Simulator

    cfg = ctx.config["closed_loop"]
    functions, doc = load_transfer_functions(ctx.out / "identify")
    _, fitted = _board_and_models(ctx.out)
    targets = validation_targets(
        doc.get("reachable_hull_deg"),
        doc.get("training_targets_deg"),
        n=cfg["random_targets"],
        draws=cfg.get("draws", 5),
        seed=ctx.config.get("run", "seed"),
        min_distance_deg=max(MIN_DISTANCE_DEG, float(doc.get("grouping_tolerance_deg") or 0.0)),
    )
    result = closed_loop(
        Simulator(ctx.design()),
        standard_controllers(functions, fitted, ctx.design()),
        targets,
        refine=cfg["refine"],
        workers=ctx.config.get("run", "workers"),  # the run's workers: the same answers
    )
    folder = ctx.out / "closed_loop"
    files = result.save(folder)
    ctx.progress(1, 1, "figures")
    files += write_closed_loop_figures(
        result, folder / "figures", workers=ctx.config.get("run", "workers")
    )
    best = result.score(result.best)
    text = f"{result.best}: {best.rms_error_deg:.3g}° RMS on unseen targets"
    if math.isfinite(best.rms_ci95_low_deg):
        text += f" (95 % {best.rms_ci95_low_deg:.3g}–{best.rms_ci95_high_deg:.3g}°)"
    return StageOutput(files, {"best controller": text})


# ---------------------------------------------------------------------------
# 5. the report
# ---------------------------------------------------------------------------


def run_report(ctx: StageContext) -> StageOutput:
    """``DIR/report.html`` and its figures and tables, from the files of the stages."""
    from continuumlab.report.html import write_report

    files = write_report(
        ctx.out,
        surface_points=ctx.config.get("report", "surface_points"),
        progress=lambda done, total, text: ctx.progress(done, total, text),
    )
    return StageOutput(files, {"report": str(ctx.out / "report.html")})


# ---------------------------------------------------------------------------
# the list
# ---------------------------------------------------------------------------


def _sweep_estimate(config: RunConfig) -> float:
    cfg = config["sweep"]
    holds = 2 * (round(2 * cfg["limit_deg"] / cfg["step_deg"]) + 1)
    # measured: ~0.06 s of wall time per simulated second and segment (2 cores)
    return 2.0 + 0.06 * holds * cfg["hold_s"] * sum(cfg["segments"])


def _benchmark_estimate(config: RunConfig) -> float:
    cfg, col = config["benchmark"], config["collect"]
    side = 2 * col["limit_deg"] / col["step_deg"] + 1
    rows = (side * side if col["design"] not in ("sobol", "lhs") else col["samples"]) * col[
        "repeats"
    ]
    # measured on 2 cores: ~1 s of timing per model, and (folds + 1) fits of ~0.5 s
    # plus ~0.13 s per 1000 rows each (all eight models: 25 s quick, 40 s default)
    fits = cfg["folds"] + 1
    return len(cfg["models"]) * (1.0 + fits * (0.5 + rows / 8000)) * (1 + 4 * cfg["tune"])


def _variants_estimate(config: RunConfig) -> float:
    from math import prod

    specs = config.get("variants", "vary") or []
    count = prod(len(str(spec).partition("=")[2].split(",")) for spec in specs)
    models = {**config.values["benchmark"], "models": config.get("variants", "models")}
    bench = RunConfig(values={**config.values, "benchmark": models}, sources=config.sources)
    return count * (3.0 + _benchmark_estimate(bench))


def default_stages() -> list[Stage]:
    """The stages of ``continuumlab run``, in order.

    The transfer-function stage (``identify``) and the closed-loop stage
    (``closed_loop``) go between ``benchmark`` and ``animation``; the design
    sweep (``variants``, only with ``[variants] vary``) after them.
    """

    def sweep_enabled(config: RunConfig) -> str:
        return "" if config.get("sweep", "enabled") else "[sweep] enabled = false"

    def animation_enabled(config: RunConfig) -> str:
        return "" if config.get("report", "animation") else "[report] animation = false"

    return [
        Stage(
            "calibrate",
            "Calibration of the design to the data",
            sections=("run", "robot", "data", "calibrate"),
            needs=(),
            outputs=("calibrate",),
            run=run_calibrate,
            enabled=_calibrate_enabled,
            # measured: ~2 ms per settle, 1 + p evaluations per iteration, ~30 iterations
            estimate_s=lambda config: 60.0,
            input_files=_calibrate_files,
        ),
        Stage(
            "sweep",
            "Validation sweep of the baseline",
            sections=("robot", "sweep"),
            needs=("calibrate",),
            outputs=("sweep",),
            run=run_sweep,
            simulated=True,
            on_calibrated=True,
            enabled=sweep_enabled,
            estimate_s=_sweep_estimate,
            input_files=_data_files,
        ),
        Stage(
            "data",
            "Data",
            sections=("run", "robot", "collect", "data"),
            needs=(),
            outputs=("data.parquet", "data", "robot.json", "robot_poses.json"),
            run=run_data,
            estimate_s=lambda config: 3.0,
            input_files=_data_files,
        ),
        Stage(
            "benchmark",
            "Benchmark of the models",
            sections=("run", "benchmark"),
            needs=("data",),
            outputs=("benchmark",),
            run=run_benchmark,
            estimate_s=_benchmark_estimate,
        ),
        Stage(
            "identify",
            "Transfer functions",
            sections=("run", "benchmark", "identify"),
            needs=("data", "benchmark"),
            outputs=("identify",),
            run=run_identify,
            estimate_s=lambda config: 3.0 + 2.0 * len(config["benchmark"]["models"]),
        ),
        Stage(
            "closed_loop",
            "Closed loop",
            sections=("run", "robot", "closed_loop"),
            needs=("data", "benchmark", "identify", "calibrate"),
            outputs=("closed_loop",),
            run=run_closed_loop,
            simulated=True,
            on_calibrated=True,
            estimate_s=lambda config: (
                5.0 + 0.1 * config["closed_loop"]["random_targets"] * config["closed_loop"]["draws"]
            ),
            input_files=_data_files,
        ),
        Stage(
            "variants",
            "Design sweep over robot variants",
            sections=("run", "robot", "collect", "benchmark", "variants"),
            needs=(),
            outputs=("variants",),
            run=run_variants,
            simulated=True,
            enabled=vary_enabled,
            estimate_s=_variants_estimate,
            input_files=_data_files,
            check=check_variants,
        ),
        Stage(
            "animation",
            "Sweep under the best model",
            sections=("robot", "sweep", "collect", "report"),
            needs=("sweep", "data", "benchmark", "closed_loop"),
            outputs=("animation",),
            run=run_animation,
            simulated=True,
            enabled=animation_enabled,
            estimate_s=lambda config: (
                2 * _sweep_estimate(config) / max(1, len(config["sweep"]["segments"])) + 8.0
            ),
            input_files=_data_files,
        ),
        Stage(
            "report",
            "Report",
            sections=("report",),
            needs=(
                "calibrate",
                "sweep",
                "data",
                "benchmark",
                "identify",
                "closed_loop",
                "animation",
            ),
            outputs=("report", "report.html", "tables"),
            run=run_report,
            estimate_s=lambda config: 5.0,
        ),
    ]
