"""The whole job: ``run`` (the pipeline), ``config`` (its settings) and ``report`` (the page)."""

from __future__ import annotations

from pathlib import Path

import typer

from continuumlab.cli.app import (
    ROBOT_HELP,
    SCHEDULER_HELP,
    SEGMENTS_HELP,
    app,
    check_shared_options,
    column_list,
    fail,
    robot_design,
)
from continuumlab.cli.options import list_option, option
from continuumlab.io import check_output_folder
from continuumlab.jobsize import MAX_ROWS_HELP
from continuumlab.settings import LeakAction, Preset


@app.command("run")
def run_command(
    out: Path = typer.Option(Path("results"), "--out", "-o", help="Output folder."),
    config: Path | None = typer.Option(
        None, "--config", "-c", help="TOML file of settings ('continuumlab config --default')."
    ),
    quick: bool = typer.Option(
        False, "--quick", help="A small robot and dataset for a first look (under a minute)."
    ),
    force: bool = typer.Option(False, "--force", help="Recompute every stage."),
    preset: Preset | None = option("robot", "preset", default=None),
    robot: str | None = typer.Option(None, "--robot", help=ROBOT_HELP),
    segments: int | None = typer.Option(None, "--segments", "-n", help=SEGMENTS_HELP),
    repeats: int | None = option("collect", "repeats", default=None),
    seed: int | None = option("run", "seed", default=None),
    workers: int | None = option("run", "workers", default=None),
    scheduler: str | None = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
    data: Path | None = typer.Option(
        None, "--data", "-d", help="Your own measurements (CSV): skip the simulator stages."
    ),
    inputs: list[str] | None = option("data", "inputs", default=None, extra="With --data."),
    outputs: list[str] | None = option("data", "outputs", default=None, extra="With --data."),
    drop_invalid: bool | None = typer.Option(
        None, "--drop-invalid", help="--data: drop bad CSV rows (and say how many), don't fail."
    ),
    groups: str | None = typer.Option(
        None, "--groups", help="--data: column whose equal values mark repeats of one target."
    ),
    order: str | None = typer.Option(
        None, "--order", help="--data: recording-order columns, e.g. trajectory,step."
    ),
    input_units: str | None = typer.Option(
        None, "--input-units", help="--data: units of the inputs (one, or one per column)."
    ),
    output_units: str | None = typer.Option(
        None, "--output-units", help="--data: units of the outputs (one, or one per column)."
    ),
    on_leak: LeakAction | None = option("benchmark", "on_leak", "--on-leak", default=None),
    models: list[str] | None = option("benchmark", "models", default=None),
    folds: int | None = option("benchmark", "folds", default=None),
    test_size: float | None = option("benchmark", "test_size", default=None),
    tune: bool | None = option("benchmark", "tune", "--tune", default=None),
    trials: int | None = option("benchmark", "trials", default=None),
    prior: str | None = option("benchmark", "prior", "--prior", default=None),
    vary: list[str] | None = typer.Option(
        None,
        "--vary",
        help="Also sweep robot designs: NAME=V1,V2,... (repeatable, as for 'collect --vary'); "
        "every combination is collected and benchmarked into OUT/variants/.",
    ),
    calibrate: bool | None = option(
        "calibrate", "enabled", "--calibrate", default=None, extra="Set with --data."
    ),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show the progress."),
    max_rows: int | None = typer.Option(None, "--max-rows", help=MAX_ROWS_HELP),
    hardware: Path | None = typer.Option(
        None,
        "--hardware",
        help="Collect on the robot of this hardware file (docs/real-robot.md)"
        " into OUT/hardware/, learn from its data, then close the loop on the robot.",
    ),
    confirm_hardware: bool = typer.Option(
        False, "--confirm-hardware", help="Allow motion on a real serial port (--hardware)."
    ),
) -> None:
    """The whole workflow, in the paper's order, into one folder with a report.

    \b
    1. OUT/sweep/: the paper's validation sweep of the baseline for N = 1..4.
    2. OUT/data.parquet and OUT/data/: the dataset (or your --data CSV).
    3. OUT/benchmark/: the eight models on held-out targets, with figures.
    4. OUT/identify/: polynomial transfer functions of every model.
    5. OUT/closed_loop/: every controller on the robot, before and after.
    6. OUT/animation/: the sweep under the baseline and the best controller (GIF).
    7. OUT/report.html: everything on one self-contained page.
    With --data and --calibrate (or [calibrate] enabled): OUT/calibrate/, the design fitted
    to your data first; the sweep and the closed loop then run on that calibrated robot.
    With --vary (or [variants] vary): OUT/variants/, a dataset and a benchmark per
    robot variant and their summary.

    Settings: defaults < --quick < --config FILE < options. Finished stages are
    reused when their settings and inputs are unchanged; an interrupted run
    continues where it stopped; --force recomputes.
    """
    from rich.console import Console

    from continuumlab.pipeline import print_summary, resolve, run_pipeline

    overrides: dict[str, dict[str, object]] = {
        "run": {"seed": seed, "workers": workers, "scheduler": scheduler},
        "robot": {"preset": preset, "design_file": robot, "segments": segments},
        "collect": {"repeats": repeats},
        "data": {
            "path": None if data is None else str(data),
            "inputs": list_option("--inputs", inputs, example="yaw,pitch", what="a column"),
            "outputs": list_option("--outputs", outputs, example="L1,L2,L3", what="a column"),
            "drop_invalid": drop_invalid,
            "groups": groups,
            "order": None if order is None else ",".join(column_list("--order", order, "a,b")),
            "input_units": input_units,
            "output_units": output_units,
        },
        "benchmark": {
            "on_leak": on_leak,
            "models": list_option("--models", models, example="GB,GPR", what="a model"),
            "folds": folds,
            "test_size": test_size,
            "tune": tune,
            "trials": trials,
            "prior": prior,
        },
        "variants": {"vary": vary or None},
        "calibrate": {"enabled": calibrate},
    }
    check_output_folder(out, create=False)
    cfg = resolve(quick=quick, file=config, overrides=overrides)
    if hardware is not None:
        overrides = _collect_on_hardware(hardware, cfg, out, overrides, confirm_hardware,
                                         progress)  # fmt: skip
        cfg = resolve(quick=quick, file=config, overrides=overrides)
    preflight(cfg, scheduler=scheduler, max_rows=max_rows)
    console = Console()
    from continuumlab.cli.robot import warnings_as_lines
    from continuumlab.parallel import backend

    # every stage maps its work through continuumlab.parallel: on Dask inside this block
    # (Ctrl-C: main() says "interrupted; rerun to resume", the finished stages are kept);
    # a stage's warnings (a sweep's holds flagged not converged) come as one line each
    with (
        warnings_as_lines(),
        backend(cfg.get("run", "scheduler") or None, cfg.get("run", "workers")),
    ):
        summary = run_pipeline(cfg, out, force=force, console=console, show_progress=progress)
    print_summary(summary, console)
    if hardware is not None:
        from continuumlab.cli.hardware import validate_on_hardware

        loop = cfg["closed_loop"]
        typer.echo("closed loop on the robot (the baseline and identify's best):")
        validate_on_hardware(str(hardware), out / "identify",
                             targets=max(1, loop["random_targets"]),
                             seed=cfg.get("run", "seed"), clamp=True, refine=loop["refine"],
                             rows_csv=out / "hardware" / "closed_loop.csv",
                             refined_csv=out / "hardware" / "refinement.csv",
                             confirm_hardware=confirm_hardware)  # fmt: skip


def _collect_on_hardware(hardware, cfg, out, overrides, confirm_hardware, progress):
    """``run --hardware``: the dataset measured on the robot (``OUT/hardware/data.parquet``,
    resumed from its checkpoint, reused when complete); the overrides that make the run
    learn from it, with the hardware file's design as the run's robot."""
    from continuumlab.cli.hardware import _load, collect_on_hardware
    from continuumlab.pipeline.stage import target_design

    for flag, given in (("--data", overrides["data"]["path"]),
                        ("--vary", overrides["variants"]["vary"])):  # fmt: skip
        if given:
            raise fail(f"{flag}: not with --hardware (the robot's own data is collected)")
    hw = _load(str(hardware))
    folder = out / "hardware"
    data = folder / "data.parquet"
    if data.is_file():
        typer.echo(f"reusing {data} (measured on the robot; delete it to measure again)")
    else:
        folder.mkdir(parents=True, exist_ok=True)
        collect_on_hardware(str(hardware), target_design(cfg), data,
                            repeats=cfg["collect"]["repeats"], seed=cfg.get("run", "seed"),
                            confirm_hardware=confirm_hardware, progress=progress,
                            force=False)  # fmt: skip
    design = hw.design.save(folder / "design.json")
    return {
        **overrides,
        "data": {
            **overrides["data"],
            "path": str(data),
            "inputs": ["alpha", "beta"],
            "outputs": [f"L{k + 1}" for k in range(len(hw.servos))],
        },
        "robot": {
            **overrides["robot"],
            "design_file": str(design),
            "preset": None,
            "segments": None,
        },
    }


def preflight(cfg, *, scheduler: str | None = None, max_rows: int | None = None) -> None:
    """Everything ``run`` refuses, checked before any work (``config --check`` too).

    Raises
    ------
    ContinuumLabError
        Shared options, the job's size, the data file or robot, and every check a
        stage that will run makes (e.g. ``[variants] vary``: an empty value, nan,
        a dunder key, a key given twice).
    """
    from continuumlab.jobsize import check_run
    from continuumlab.pipeline.config import ConfigError
    from continuumlab.pipeline.runner import check_stages

    run = cfg["run"]
    # --scheduler "" is refused; [run] scheduler = "" (the default) means none
    given = scheduler if scheduler is not None else (run["scheduler"] or None)
    check_shared_options(seed=run["seed"], workers=run["workers"], scheduler=given)
    check_run(cfg["collect"], cfg.get("variants", "vary"), measured=cfg.measured, max_rows=max_rows)
    if cfg.measured:
        if not Path(cfg.get("data", "path")).is_file():
            raise ConfigError(f"[data] path {cfg.get('data', 'path')}: no such file")
    else:
        rob = cfg["robot"]
        robot_design(rob["preset"], rob["design_file"], rob["segments"])
    bench = cfg["benchmark"]
    if bench["prior"]:
        from continuumlab.collection.prior import load_prior

        if bench["tune"]:
            raise ConfigError(
                "[benchmark] prior: not with tune (the search spaces are the models')"
            )
        load_prior(bench["prior"])  # a preset or a readable design file, else one line
    check_stages(cfg)


@app.command("config")
def config_command(
    default: bool = typer.Option(
        False, "--default", help="Print the default configuration, every key commented."
    ),
    check: Path | None = typer.Option(
        None, "--check", help="Check a TOML file and print it resolved."
    ),
    quick: bool = typer.Option(
        False, "--quick", help="With --check/--default: start from --quick."
    ),
) -> None:
    """Print a configuration file for 'continuumlab run --config FILE', or check one.

    `continuumlab config --default > run.toml`, edit it, then
    `continuumlab run --config run.toml`.
    """
    from continuumlab.pipeline.config import default_toml, resolve

    if check is not None:
        cfg = resolve(quick=quick, file=check)
        preflight(cfg)  # exactly what 'run' refuses before its first stage
        typer.echo(cfg.to_toml(), nl=False)
    elif default or quick:
        typer.echo(resolve(quick=True).to_toml() if quick else default_toml(), nl=False)
    else:
        raise fail("give --default (print the defaults) or --check FILE")


@app.command("report")
def report_command(
    folder: Path = typer.Argument(..., help="Results folder of 'continuumlab run'."),
    surface_points: int = typer.Option(31, help="Grid points per axis of the 3D surfaces."),
) -> None:
    """Rebuild FOLDER/report.html from the saved results (no stage is rerun)."""
    from continuumlab.report.html import write_report

    if not folder.is_dir():
        raise fail(f"{folder}: no such results folder")
    if not 5 <= surface_points <= 151:
        raise fail(f"--surface-points must be from 5 to 151; got {surface_points}")
    files = write_report(folder, surface_points=surface_points)
    typer.echo(f"wrote {files[-1]} ({len(files)} files)")
