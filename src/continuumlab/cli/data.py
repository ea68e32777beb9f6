"""Commands for data: ``collect`` (one robot or a sweep of variants) and ``inspect``."""

from __future__ import annotations

from pathlib import Path

import typer

from continuumlab.cli.app import (
    DIRECTION_HELP,
    DIRECTIONS,
    GROUPS_HELP,
    INPUTS_DEFAULT,
    ORDER_HELP,
    OUTPUTS_DEFAULT,
    ROBOT_HELP,
    SCHEDULER_HELP,
    SEGMENTS_HELP,
    UNITS_HELP,
    app,
    check_shared_options,
    column_list,
    fail,
    refuse_existing,
    robot_design,
    user_errors,
)
from continuumlab.cli.options import list_option, option
from continuumlab.errors import ContinuumLabError
from continuumlab.io import (
    check_output_file,
    check_output_folder,
)
from continuumlab.jobsize import (
    FIX,
    MAX_ROWS_HELP,
    JobSize,
    check_job,
    check_table_file,
    design_targets,
    vary_count,
)
from continuumlab.report.console import (
    print_dataset_summary,
)
from continuumlab.result_folder import check_result_folder, staged_folder
from continuumlab.settings import DesignName, Direction, PathOrder, Preset


@app.command("collect")
def collect_command(
    segments: int | None = typer.Option(None, "--segments", "-n", help=SEGMENTS_HELP),
    preset: Preset = option("robot", "preset"),
    robot: str = typer.Option("", "--robot", help=ROBOT_HELP),
    design: DesignName = option("collect", "design", extra="lhs: Latin hypercube"),
    step: float = option("collect", "step_deg", "--step-deg", "--step"),
    limit: float = option("collect", "limit_deg", "--limit-deg", "--limit"),
    samples: int = option("collect", "samples"),
    budget: int = option("collect", "budget"),
    batch: int = option("collect", "batch"),
    initial: int = option("collect", "initial"),
    order: PathOrder = option("collect", "order"),
    repeats: int = option("collect", "repeats"),
    angle_noise: float = option("collect", "angle_noise_deg", "--angle-noise-deg", "--angle-noise"),
    length_noise: float = option(
        "collect", "length_noise_mm", "--length-noise-mm", "--length-noise"
    ),
    seed: int = option("run", "seed", extra="Of the design and the noise."),
    workers: int = typer.Option(
        1, help="Worker processes, or the size of --scheduler local (results do not depend on it)."
    ),
    scheduler: str | None = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
    vary: list[str] = typer.Option(
        [],
        "--vary",
        help="Sweep a design parameter, NAME=V1,V2,... (repeatable: every combination); "
        "--out is then a folder with one dataset per variant and summary.csv.",
    ),
    out: str = typer.Option("data.parquet", "--out", "-o", help="Output Parquet file."),
    figures: str = typer.Option(
        "", "--figures", help="Also write the data-collection figures into this folder."
    ),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show a progress bar."),
    force: bool = typer.Option(False, "--force", help="Overwrite OUT if it exists."),
    max_rows: int | None = typer.Option(None, "--max-rows", help=MAX_ROWS_HELP),
    hardware: str = typer.Option(
        "", "--hardware", help="Collect on the robot of this hardware file (docs/real-robot.md)."
    ),
    confirm_hardware: bool = typer.Option(
        False, "--confirm-hardware", help="Allow motion on a real serial port (--hardware)."
    ),
) -> None:
    """Collect a dataset: reach every target, measure it REPEATS times, save Parquet.

    Finished chunks are kept in OUT.partial/; an interrupted run, started again
    with the same arguments, continues where it stopped (on Dask too).
    """
    from continuumlab.collection.collect import collect, remove_checkpoint
    from continuumlab.collection.designs import target_design
    from continuumlab.collection.noise import Noise
    from continuumlab.pipeline.config import check_option
    from continuumlab.robot.simulator import Simulator

    check_shared_options(seed=seed, workers=workers, scheduler=scheduler)
    given = {"step_deg": (step, "--step"), "limit_deg": (limit, "--limit"),
             "samples": (samples, "--samples"), "repeats": (repeats, "--repeats"),
             "budget": (budget, "--budget"), "batch": (batch, "--batch"),
             "initial": (initial, "--initial"),
             "angle_noise_deg": (angle_noise, "--angle-noise"),
             "length_noise_mm": (length_noise, "--length-noise")}  # fmt: skip
    with user_errors():  # the same rules as run --config's [collect] section
        for key, (value, flag) in given.items():
            check_option("collect", key, value, flag)
    with user_errors():
        doe = target_design(
            design, step_deg=step, limit_deg=limit, samples=samples, order=order, seed=seed,
            budget=budget, batch=batch, initial=initial,
        )  # fmt: skip
    targets = design_targets(design, step_deg=step, limit_deg=limit, samples=samples, budget=budget)
    check_job(JobSize(targets, repeats, vary_count(vary)), "collect", max_rows=max_rows, fix=FIX)
    out_path = Path(out)
    if hardware:  # the robot's sensors bring their own noise; one robot, no workers
        from continuumlab.cli.hardware import collect_on_hardware

        if vary:
            raise fail("--vary: not with --hardware (there is one physical robot)")
        collect_on_hardware(
            hardware, doe, out_path, repeats=repeats, seed=seed,
            confirm_hardware=confirm_hardware, progress=progress, force=force,
        )  # fmt: skip
        return
    noise = Noise(angle_deg=angle_noise, length_mm=length_noise)
    if vary:
        if out_path.suffix.lower() in (".parquet", ".pq"):
            raise fail(f"--out {out}: --vary writes one dataset per variant; give a folder")
        check_result_folder(out_path)
        if figures:
            raise fail("--figures: not with --vary (one figure set per dataset: 'inspect' each)")
        _collect_variants(
            robot_design(preset, robot, segments), vary, doe, out_path,
            repeats=repeats, noise=noise, seed=seed, workers=workers, scheduler=scheduler,
            progress=progress,
        )  # fmt: skip
        return
    if out_path.suffix.lower() not in (".parquet", ".pq"):
        raise fail(f"--out {out}: the dataset is written as Parquet; use a .parquet name")
    refuse_existing(out_path, force, "--out")
    check_output_file(out_path, create=False)
    if figures:
        check_output_folder(figures, create=False)

    sim = Simulator(robot_design(preset, robot, segments))
    checkpoint = out_path.with_name(out_path.name + ".partial")
    from continuumlab.parallel import backend

    with backend(scheduler or None, workers) as where:
        ds = collect(
            sim,
            doe,
            repeats=repeats,
            noise=noise,
            seed=seed,
            workers=where.workers,
            checkpoint=checkpoint,
            progress=progress,
        )
    ds.save(out_path)
    remove_checkpoint(checkpoint)
    print_dataset_summary(f"Collected {out}", ds.summary(), ds)
    if figures:
        from continuumlab.report.figures.data import data_figures

        paths = data_figures(ds, figures)
        typer.echo(f"wrote {out} and {len(paths)} figures in {figures}")
    else:
        typer.echo(f"wrote {out}")


#: Help texts shared by inspect and benchmark (issue 9: a real robot's own CSV).


def columns_for(
    direction: str, inputs: list[str] | None, outputs: list[str] | None
) -> tuple[list[str], list[str]]:
    """Input and output columns from --direction and any explicit --inputs/--outputs.

    The options as typer passes them (repeated, comma-separated or both:
    :func:`~continuumlab.cli.options.list_option`). None (the option not given)
    takes the direction's default; an explicit empty name (``--inputs ""``) is an
    error, not the default.
    """
    if direction not in DIRECTIONS:
        raise fail(f"--direction must be one of {', '.join(DIRECTIONS)}; got {direction!r}")
    default_in, default_out = DIRECTIONS[direction]
    ins = list_option("--inputs", inputs, example="alpha,beta", what="a column") or default_in
    outs = list_option("--outputs", outputs, example="L1,L2,L3", what="a column") or default_out
    from continuumlab.data.dataset import check_model_columns

    try:
        check_model_columns(ins, outs)
    except ContinuumLabError as exc:
        raise fail(f"--inputs {','.join(ins)} --outputs {','.join(outs)}: {exc}") from None
    return ins, outs


def load_dataset(
    path: Path,
    inputs: list[str],
    outputs: list[str],
    *,
    drop_invalid: bool,
    groups: str,
    order: str,
    input_units: str,
    output_units: str,
    direction: str,
    option: str = "--data",
    max_rows: int | None = None,
):
    """A Dataset from collect's Parquet or a user's CSV, grouped, ordered and with units.

    ``max_rows`` (``--max-rows``) raises or lowers the row limit of the file; without
    it the limit is $CONTINUUMLAB_MAX_ROWS or the default.
    """
    from continuumlab.data.reading import read_measurements

    where = f"{option} {path}".strip()
    if max_rows is None:
        check_table_file(path, where)
    else:
        check_table_file(path, where, max_rows=max_rows, option="--max-rows")
    order_cols = column_list("--order", order, "trajectory,step") if order.strip() else None
    ds = read_measurements(
        path,
        inputs,
        outputs,
        drop_invalid=drop_invalid,
        groups=groups.strip() or None,
        order=order_cols,
        input_units=input_units,
        output_units=output_units,
        any_parquet=not option,  # inspect reads any Parquet file
        where=f"{option} {path}".strip(),
    )
    if ds.meta.get("dropped_invalid"):
        typer.echo(f"dropped {ds.meta['dropped_invalid']} invalid row(s) of {path}", err=True)
    ds.meta["direction"] = direction
    return ds


def _collect_variants(base, vary, doe, out: Path, *, scheduler: str | None, **kw) -> None:
    """``collect --vary``: every variant's dataset, the manifest and the summary table."""
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    from continuumlab.collection.variants import SUMMARY, collect_variants, parse_vary
    from continuumlab.parallel import backend

    variants = parse_vary(vary, base)
    workers = kw.pop("workers")
    with staged_folder(out, resume=True) as stage, backend(scheduler or None, workers) as where:
        typer.echo(f"{len(variants)} variants on {where.describe()}")
        table = collect_variants(variants, doe, stage, workers=where.workers, **kw)
    view = Table(title=f"Variants: {out / SUMMARY}")
    cols = {
        "variant": "variant",
        "reachable_share": "reached",
        "reach_deg": "reach [deg]",
        "baseline_rmse_mm": "baseline RMSE [mm]",
        "noise_floor_mse_mm2": "noise floor [mm²]",
        "seconds": "time [s]",
    }
    for k, col in enumerate(cols.values()):
        view.add_column(Text(col), justify="left" if k == 0 else "right")
    for _, row in table.iterrows():
        view.add_row(*(str(row[c]) if c == "variant" else f"{row[c]:.3g}" for c in cols))
    Console().print(view)
    typer.echo(f"wrote {len(table)} datasets, {out / SUMMARY} and {out / 'variants.json'}")


@app.command("inspect")
def inspect_command(
    file: str = typer.Argument(..., help="A .parquet from 'continuumlab collect' or a .csv."),
    inputs: list[str] | None = option("data", "inputs", default=None, default_text=INPUTS_DEFAULT),
    outputs: list[str] | None = option(
        "data", "outputs", default=None, default_text=OUTPUTS_DEFAULT
    ),
    direction: Direction = typer.Option("inverse", help=DIRECTION_HELP, case_sensitive=False),
    groups: str = typer.Option("", "--groups", help=GROUPS_HELP),
    order: str = typer.Option("", "--order", help=ORDER_HELP),
    input_units: str = typer.Option("", "--input-units", help="Units of the inputs: " + UNITS_HELP),
    output_units: str = typer.Option(
        "", "--output-units", help="Units of the outputs: " + UNITS_HELP
    ),
    drop_invalid: bool = typer.Option(
        False, "--drop-invalid", help="CSV only: drop bad rows (and say how many), don't fail."
    ),
    figures: str = typer.Option(
        "", "--figures", help="Also write the data-collection figures into this folder."
    ),
) -> None:
    """Check a dataset; print rows, targets and how repeats were found, ranges, noise floor."""
    ins, outs = columns_for(direction, inputs, outputs)
    if figures:
        check_output_folder(figures, create=False)
    try:
        ds = load_dataset(
            Path(file),
            ins,
            outs,
            drop_invalid=drop_invalid,
            groups=groups,
            order=order,
            input_units=input_units,
            output_units=output_units,
            direction=direction,
            option="",
        )
        print_dataset_summary(f"Dataset {file}", ds.summary(), ds)
        if figures:
            from continuumlab.report.figures.data import data_figures

            paths = data_figures(ds, figures)
            typer.echo(f"wrote {len(paths)} figures in {figures}")
    except ContinuumLabError as exc:
        raise fail(str(exc)) from None
