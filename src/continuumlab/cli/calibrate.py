"""``continuumlab calibrate``: fit a robot design to a lab's measurements."""

from __future__ import annotations

from pathlib import Path

import typer

from continuumlab.cli.app import (
    GROUPS_HELP,
    ORDER_HELP,
    SCHEDULER_HELP,
    UNITS_HELP,
    app,
    check_shared_options,
    column_list,
    fail,
    user_errors,
)
from continuumlab.cli.data import columns_for, load_dataset
from continuumlab.cli.options import option
from continuumlab.errors import ContinuumLabError
from continuumlab.result_folder import check_result_folder, staged_folder


@app.command("calibrate")
def calibrate_command(
    data: Path = typer.Option(
        ...,
        "--data",
        "-d",
        help="CSV of your measurements, or Parquet from 'continuumlab collect'.",
    ),
    robot: Path = typer.Option(
        ...,
        "--robot",
        help="Start design: a JSON file of design parameters ('continuumlab design'), a rough "
        "description of your robot.",
    ),
    out: Path = typer.Option(
        ...,
        "--out",
        "-o",
        help="Output folder: design.json, calibration.json, predictions.csv, figures/.",
    ),
    inputs: list[str] | None = typer.Option(
        None,
        metavar="NAME[,NAME...]",
        help="The measured pose columns, repeated or comma-separated (default alpha,beta): "
        "alpha/yaw, "
        "beta/pitch, twist, tip_x, tip_y, tip_z, by name; angles in deg or rad, positions in mm.",
    ),
    outputs: list[str] | None = typer.Option(
        None,
        metavar="NAME[,NAME...]",
        help="The measured command columns, one per tendon of the design, repeated or "
        "comma-separated "
        "(default L1,L2,L3), in the units the design's drive takes.",
    ),
    params: list[str] | None = option(
        "calibrate",
        "params",
        default=None,
        extra="Repeat the option or separate by commas.",
    ),
    holdout_fraction: float = option("calibrate", "holdout_fraction"),
    starts: int = option("calibrate", "starts"),
    refine: int = option("calibrate", "refine"),
    seed: int = option("run", "seed"),
    groups: str = typer.Option("", "--groups", help=GROUPS_HELP),
    order: str = typer.Option(
        "", "--order", help=ORDER_HELP + " Calibration replays each recording along it (friction)."
    ),
    input_units: str = typer.Option("", "--input-units", help="Units of the inputs: " + UNITS_HELP),
    output_units: str = typer.Option(
        "", "--output-units", help="Units of the outputs: " + UNITS_HELP
    ),
    workers: int = typer.Option(
        1, help="Processes for the simulations (results do not depend on it)."
    ),
    scheduler: str | None = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
    figures: bool = typer.Option(True, help="Write the figures into OUT/figures."),
    drop_invalid: bool = typer.Option(
        False, "--drop-invalid", help="CSV only: drop bad rows (and say how many), don't fail."
    ),
) -> None:
    """Fit design parameters so that the simulator, given each measured command, reaches the
    measured pose.

    Writes OUT/design.json (the calibrated design, for --robot of every command),
    OUT/calibration.json (each parameter's start, estimate, bounds, standard error and
    whether the data identify it; residual RMS before and after, on the fitted rows and on
    held-out targets), OUT/predictions.csv and OUT/figures/; prints one line.
    """
    from continuumlab.calibration import calibrate
    from continuumlab.parallel import backend
    from continuumlab.pipeline.config import check_option
    from continuumlab.report.figures.calibration import write_calibration
    from continuumlab.robot.design import RobotDesign

    with user_errors():
        check_shared_options(seed=seed, workers=workers, scheduler=scheduler)
        check_option("calibrate", "holdout_fraction", holdout_fraction, "--holdout-fraction")
        check_option("calibrate", "starts", starts, "--starts")
        check_option("calibrate", "refine", refine, "--refine")
    in_cols, out_cols = columns_for("inverse", inputs, outputs)
    names = column_list("--params", ",".join(params), "bending_stiffness_Nm2") if params else None
    check_result_folder(out, inputs=[data, robot])
    try:
        start = RobotDesign.load(robot)
        ds = load_dataset(
            data,
            in_cols,
            out_cols,
            drop_invalid=drop_invalid,
            groups=groups,
            order=order,
            input_units=input_units,
            output_units=output_units,
            direction="inverse",
        )
        with (
            staged_folder(out, inputs=[data, robot]) as stage,
            backend(scheduler or None, workers) as where,
        ):
            cal = calibrate(
                ds,
                start,
                names,
                holdout_fraction=holdout_fraction,
                seed=seed,
                starts=starts,
                refine=refine,
                workers=where.workers,
            )
            written = write_calibration(cal, stage, figures=figures)
    except ContinuumLabError as exc:
        raise fail(str(exc)) from None
    typer.echo(f"{cal.result.summary_line()}; wrote {len(written)} files in {out}")
