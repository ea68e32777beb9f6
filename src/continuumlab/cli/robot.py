"""Commands for the robot itself: ``design``, ``export-mjcf`` and the validation ``sweep``."""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TextIO

import typer

from continuumlab.cli.app import (
    ROBOT_HELP,
    SEGMENTS_HELP,
    app,
    fail,
    refuse_existing,
    robot_design,
)
from continuumlab.cli.options import option
from continuumlab.io import check_output_file
from continuumlab.report.console import (
    print_sweep_summary,
)
from continuumlab.result_folder import check_result_folder, staged_folder
from continuumlab.settings import Preset


@app.command("design")
def design_command(
    output: Path = typer.Option(..., "-o", "--output", help="JSON file to write."),
    preset: Preset = option("robot", "preset", extra="The one to start from."),
    segments: int | None = typer.Option(None, "--segments", "-n", help=SEGMENTS_HELP),
    force: bool = typer.Option(False, "--force", help="Overwrite OUTPUT if it exists."),
) -> None:
    """Write a robot's design parameters as JSON, to edit and pass back with --robot.

    Every parameter carries its unit in its name (mm, g, N, N/m, deg); a file may
    also hold only the parameters that differ from the default robot.
    """
    refuse_existing(output, force)
    design = robot_design(preset, "", segments)
    check_output_file(output, create=False)
    design.save(output)
    typer.echo(f"wrote {output}: {design.segments} segments; edit it, then use --robot {output}")


@app.command("export-mjcf")
def export_mjcf(
    output: str = typer.Option(
        ..., "-o", "--output", help="Path of the MJCF (.xml) file to write."
    ),
    segments: int | None = typer.Option(None, "--segments", help=SEGMENTS_HELP),
    preset: Preset = option("robot", "preset"),
    robot: str = typer.Option("", "--robot", help=ROBOT_HELP),
) -> None:
    """Write the robot's MuJoCo model, to open with `python -m mujoco.viewer --mjcf=FILE`."""
    from continuumlab.io import atomic_path
    from continuumlab.robot.mjcf import build_mjcf

    design = robot_design(preset, robot, segments)
    check_output_file(output, create=False)
    with atomic_path(output) as tmp:
        tmp.write_text(build_mjcf(design))
    typer.echo(f"wrote {output} ({design.n_vertebrae} vertebrae, sliders tendon1..tendon3 in m)")


@contextmanager
def warnings_as_lines() -> Iterator[None]:
    """Show the library's warnings as they come, one ``warning: ...`` line each on stderr
    (not Python's two-line ``file:line: RuntimeWarning`` form)."""

    def show(
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        file: TextIO | None = None,
        line: str | None = None,
    ) -> None:
        typer.echo(f"warning: {message}", err=True)

    with warnings.catch_warnings():
        warnings.simplefilter("always", RuntimeWarning)
        warnings.showwarning = show
        yield


def segment_counts(values: list[str], extra: list[str]) -> list[int]:
    """Parse ``--segments 1 2 3 4`` (or ``1,2,3,4``): Click gives the first value to
    the option and leaves the rest as extra arguments."""
    counts = []
    for token in [*values, *extra]:
        for part in str(token).replace(",", " ").split():
            if not part.isdigit():
                raise fail(f"--segments takes whole numbers of segments (1 to 8); got {part!r}")
            counts.append(int(part))
    return counts


@app.command(context_settings={"allow_extra_args": True})
def sweep(
    ctx: typer.Context,
    segments: list[str] = typer.Option(
        ["1", "2", "3", "4"], "--segments", "-n", help="Numbers of segments N: --segments 1 2 3 4."
    ),
    preset: Preset = option("robot", "preset"),
    robot: str = typer.Option("", "--robot", help=ROBOT_HELP),
    out: Path = typer.Option(Path("results/sweep"), "--out", "-o", help="Output folder."),
    step: float = option("sweep", "step_deg", "--step-deg", "--step"),
    limit: float = option("sweep", "limit_deg", "--limit-deg", "--limit"),
    hold: float = option("sweep", "hold_s", "--hold-s", "--hold"),
) -> None:
    """Validate the paper's baseline: sweep yaw then pitch from -90° to 90° for each N.

    Writes OUT/sweep.csv, OUT/motion_N<N>.png per N and OUT/deviations.png.
    """
    from continuumlab.experiments.sweep import sweep as run_sweep
    from continuumlab.report.figures.sweep import write_sweep_figures

    check_result_folder(out)
    design = robot_design(preset, robot)
    with warnings_as_lines():
        result = run_sweep(
            design,
            segments=segment_counts(segments, ctx.args),
            limit_deg=limit,
            step_deg=step,
            hold_s=hold,
        )
    with staged_folder(out) as stage:
        result.save_csv(stage / "sweep.csv")
        paths = write_sweep_figures(result, stage)
    print_sweep_summary(result)
    typer.echo(f"wrote {out / 'sweep.csv'} and {len(paths)} figures in {out}")
