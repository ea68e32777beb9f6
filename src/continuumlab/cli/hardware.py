"""Commands for the physical robot: ``emulate`` and ``hardware check | move | collect``.

The same commands run on the emulator and on real servos; only the hardware file
differs. Motion on a real serial port needs ``--confirm-hardware``; a command
beyond a limit is refused (exit 2) before anything is sent.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import typer

from continuumlab.cli.app import ROBOT_HELP, SEGMENTS_HELP, app, fail, refuse_existing, robot_design
from continuumlab.cli.options import option
from continuumlab.settings import DesignName, PathOrder

hardware_app = typer.Typer(
    name="hardware",
    help="Drive the physical robot (or the emulator) through its hardware file.",
    no_args_is_help=True,
    add_completion=False,
    rich_markup_mode=None,
)
app.add_typer(hardware_app, name="hardware")

HARDWARE_HELP = "The hardware file (TOML): servos, tracker, limits (see docs/real-robot.md)."
CONFIRM_HELP = "Allow motion on a real serial port (not needed for the emulator's)."


def _load(hardware: str):
    from continuumlab.hardware.config import HardwareConfig

    return HardwareConfig.load(hardware)


@app.command("emulate")
def emulate_command(
    robot: str = typer.Option("", "--robot", help=ROBOT_HELP),
    preset: str = typer.Option("tensegrity-spine", help="Robot preset: tensegrity-spine or ideal."),
    segments: int | None = typer.Option(None, "--segments", "-n", help=SEGMENTS_HELP),
    hardware_out: str = typer.Option(
        "hw.toml", "--hardware-out", help="Write the hardware file pointing at the emulator here."
    ),
    log: str = typer.Option(
        "", "--log", help="JSON-lines log of every instruction the emulated bus receives."
    ),
    tracker: str = typer.Option(
        "natnet", "--tracker", help="Tracker protocol: natnet (OptiTrack Motive) or udp-json."
    ),
    angle_noise: float = typer.Option(0.1, help="Tracker noise on yaw and pitch, std [deg]."),
    seed: int = typer.Option(0, help="Seed of the tracker noise."),
    force: bool = typer.Option(False, "--force", help="Overwrite --hardware-out if it exists."),
) -> None:
    """Emulate the robot: a Dynamixel bus on a pseudo-terminal and a tracker (OptiTrack NatNet
    frames, or the UDP JSON-lines stream) on 127.0.0.1, backed by
    the simulator with real dynamics. Runs until Ctrl-C (or SIGTERM)."""
    import contextlib

    from continuumlab.hardware.emulator import Emulator
    from continuumlab.hardware.envelope import signals_interrupt
    from continuumlab.io import atomic_path

    out = Path(hardware_out)
    refuse_existing(out, force, "--hardware-out")
    if not 0.0 <= angle_noise <= 10.0:
        raise fail(
            f"--angle-noise must be a standard deviation in [0, 10] deg, got {angle_noise:g}"
        )
    if tracker not in ("natnet", "udp-json"):
        raise fail(f"--tracker must be natnet or udp-json, got {tracker!r}")
    design = robot_design(preset, robot, segments)
    with contextlib.ExitStack() as stack:
        log_file = stack.enter_context(open(log, "w", encoding="utf-8")) if log else None
        em = stack.enter_context(Emulator(design, log=log_file, angle_noise_deg=angle_noise,
                                          seed=seed, tracker_kind=tracker))  # fmt: skip
        with atomic_path(out) as tmp:
            tmp.write_text(em.config(out).to_toml(), encoding="utf-8")
        typer.echo(
            f"emulating {design.segments}-segment robot: servo bus {em.port_name}, tracker "
            f"{'natnet' if tracker == 'natnet' else 'udp'}://127.0.0.1:{em.tracker_port}; "
            f"wrote {out}; Ctrl-C to stop"
        )
        try:
            with signals_interrupt():
                while True:
                    time.sleep(0.2)
        except KeyboardInterrupt:
            pass
    typer.echo("emulator stopped")


@hardware_app.command("check")
def check_command(
    hardware: str = typer.Option(..., "--hardware", help=HARDWARE_HELP),
) -> None:
    """Ping every servo, read every sensor, print the limits. Moves nothing."""
    from continuumlab.hardware.dynamixel import DynamixelBus
    from continuumlab.hardware.tracker import open_tracker

    cfg = _load(hardware)
    bus = DynamixelBus(cfg.bus, cfg.servos)
    bus.open()
    try:
        models = bus.ping()
        reading = bus.read_sensors()
        mode = [bus.read(k, "operating_mode") for k in range(len(cfg.servos))]
    finally:
        bus.close()
    for k, s in enumerate(cfg.servos):
        L = s.length_mm(int(reading.position_ticks[k]))
        typer.echo(
            f"tendon {k + 1}: servo id {s.id}, model {models[k]}, mode {mode[k]}, position "
            f"{reading.position_ticks[k]} ticks (L = {L:+.2f} mm), current "
            f"{reading.current_mA[k]:.0f} mA"
        )
    t = cfg.tracker
    tracker = open_tracker(t)
    try:
        sample = tracker.wait(2.0)
    finally:
        tracker.close()
    typer.echo(
        f"tracker {tracker.url}: alpha {sample.alpha:+.2f} deg, beta "
        f"{sample.beta:+.2f} deg, tip ({', '.join(f'{v:.1f}' for v in sample.tip_mm)}) mm"
    )
    lim = cfg.limits
    typer.echo(
        f"limits: stroke ±{lim.stroke_mm:g} mm, speed {lim.speed_mm_per_s:g} mm/s, current "
        f"{lim.current_limit_mA:g} mA, tracker max age {t.max_age_s:g} s"
    )


def _lengths(text: str, tendons: int) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != tendons:
        raise fail(
            f"--lengths takes {tendons} numbers L1..L{tendons} in mm (one per [[servo]] of the "
            f"hardware file), e.g. {','.join(['-5'] + ['2.5'] * (tendons - 1))}; got {text!r}"
        )
    return values


@hardware_app.command("move")
def move_command(
    hardware: str = typer.Option(..., "--hardware", help=HARDWARE_HELP),
    lengths: str = typer.Option(..., "--lengths", help="L1,L2,L3 [mm] (negative = pulled in)."),
    hold: float = typer.Option(0.0, "--hold", help="Stay there this long before homing [s]."),
    confirm_hardware: bool = typer.Option(False, "--confirm-hardware", help=CONFIRM_HELP),
) -> None:
    """Move to one command through the safety envelope, measure, return home, torque off."""
    from continuumlab.hardware.envelope import SafetyEnvelope, signals_interrupt
    from continuumlab.hardware.robot import HardwareRobot

    cfg = _load(hardware)
    n = len(cfg.servos)
    L = SafetyEnvelope(cfg.limits, n).check_command(_lengths(lengths, n))  # before any byte
    with signals_interrupt(), HardwareRobot(cfg, confirm_hardware=confirm_hardware) as robot:
        robot.command(L)
        still = robot.wait_still()
        m = robot.measure()
        typer.echo(
            f"at L = ({', '.join(f'{v:+.2f}' for v in m.L_mm)}) mm: alpha {m.alpha:+.2f} deg, "
            f"beta {m.beta:+.2f} deg{'' if still else ' (still moving at the timeout)'}"
        )
        if hold > 0:
            time.sleep(hold)
    typer.echo("home, torque off")


@hardware_app.command("collect")
def collect_command(
    hardware: str = typer.Option(..., "--hardware", help=HARDWARE_HELP),
    design: DesignName = option("collect", "design"),
    step: float = typer.Option(10.0, help="Grid step in yaw and pitch [deg] (grid, trajectory)."),
    limit: float = typer.Option(30.0, help="Targets from -LIMIT to +LIMIT in yaw and pitch [deg]."),
    samples: int = typer.Option(64, "--samples", help="Number of targets (sobol, lhs)."),
    order: PathOrder = option("collect", "order"),
    repeats: int = typer.Option(3, help="Measurements per target (>= 2 gives the noise floor)."),
    seed: int = typer.Option(0, help="Seed of the design."),
    tol: float = typer.Option(
        0.3, "--tol", help="A target counts as reached within this angle [deg] (above the noise)."
    ),
    out: str = typer.Option("data.parquet", "--out", "-o", help="Output Parquet file."),
    confirm_hardware: bool = typer.Option(False, "--confirm-hardware", help=CONFIRM_HELP),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Show a progress bar."),
    force: bool = typer.Option(False, "--force", help="Overwrite OUT if it exists."),
) -> None:
    """Collect a dataset on the robot: the designs and repeats of 'collect', one pose at a
    time. Every measured row is kept in OUT.partial/; a rerun continues after it."""
    from continuumlab.collection.designs import target_design

    doe = target_design(
        design, step_deg=step, limit_deg=limit, samples=samples, order=order, seed=seed
    )
    collect_on_hardware(hardware, doe, Path(out), repeats=repeats, seed=seed,
                        confirm_hardware=confirm_hardware, progress=progress, force=force,
                        tol_deg=tol)  # fmt: skip


def collect_on_hardware(
    hardware: str,
    doe: Any,
    out_path: Path,
    *,
    repeats: int,
    seed: int,
    confirm_hardware: bool,
    progress: bool,
    force: bool,
    tol_deg: float = 0.3,
) -> None:
    """``hardware collect`` and ``collect --hardware``: the dataset measured on the robot."""
    from continuumlab.collection.adaptive import collect_adaptive
    from continuumlab.collection.collect import remove_checkpoint
    from continuumlab.collection.designs import AdaptiveDesign
    from continuumlab.collection.on_robot import collect_on_robot
    from continuumlab.errors import HardwareError
    from continuumlab.hardware.envelope import signals_interrupt
    from continuumlab.hardware.robot import HardwareRobot
    from continuumlab.report.console import print_dataset_summary

    out = str(out_path)
    if out_path.suffix.lower() not in (".parquet", ".pq"):
        raise fail(f"--out {out}: the dataset is written as Parquet; use a .parquet name")
    refuse_existing(out_path, force, "--out")
    cfg = _load(hardware)
    checkpoint = out_path.with_name(out_path.name + ".partial")
    with signals_interrupt(), HardwareRobot(cfg, confirm_hardware=confirm_hardware) as robot:
        try:
            if isinstance(doe, AdaptiveDesign):  # each round chosen from the rows before it
                ds = collect_adaptive(
                    robot, doe, repeats=repeats, seed=seed, checkpoint=checkpoint,
                    progress=progress, tol_deg=tol_deg, max_iter=6,
                )  # fmt: skip
            else:
                ds = collect_on_robot(
                    robot, doe, repeats=repeats, seed=seed, checkpoint=checkpoint,
                    progress=progress, tol_deg=tol_deg,
                )  # fmt: skip
        except HardwareError as exc:
            raise HardwareError(f"{exc} (rows measured so far are kept in {checkpoint}; "
                                "rerun the same command to continue)") from None  # fmt: skip
    ds.meta["hardware_file"] = str(cfg.path)
    ds.meta["hardware"] = cfg.describe()
    ds.save(out_path)
    remove_checkpoint(checkpoint)
    print_dataset_summary(f"Collected {out} on the robot", ds.summary(), ds)
    typer.echo(f"wrote {out}")


@hardware_app.command("validate")
def validate_command(
    hardware: str = typer.Option(..., "--hardware", help=HARDWARE_HELP),
    tf: Path = typer.Option(
        ..., "--tf", help="transfer_functions.json (or its folder) of identify."
    ),
    functions: str = typer.Option(
        "best", "--functions", help="Keys of --tf to validate, comma-separated ('best': its best)."
    ),
    targets: int = typer.Option(8, "--targets", help="Unseen random targets in the valid region."),
    seed: int = typer.Option(1, help="Seed of the targets."),
    clamp: bool = typer.Option(
        False, "--clamp/--refuse", help="Outside the valid region: clamp onto its edge or refuse."
    ),
    refine: int = typer.Option(
        0, "--refine", help="Then refine each function on the robot: K rounds per target."
    ),
    out: str = typer.Option("", "--out", "-o", help="Also write every row as CSV here."),
    confirm_hardware: bool = typer.Option(False, "--confirm-hardware", help=CONFIRM_HELP),
    force: bool = typer.Option(False, "--force", help="Overwrite OUT if it exists."),
) -> None:
    """Closed loop on the robot: the baseline and the chosen transfer functions, sent to
    unseen targets through the valid region stored with the functions and the envelope.
    The same as ``validate --hardware``."""
    if out:
        refuse_existing(Path(out), force, "--out")
    validate_on_hardware(hardware, tf, functions=functions, targets=targets, seed=seed,
                         clamp=clamp, refine=refine, rows_csv=Path(out) if out else None,
                         confirm_hardware=confirm_hardware)  # fmt: skip


def validate_on_hardware(
    hardware: str,
    tf: Path,
    *,
    functions: str = "best",
    targets: int = 8,
    seed: int = 1,
    clamp: bool = False,
    refine: int = 0,
    rows_csv: Path | None = None,
    refined_csv: Path | None = None,
    confirm_hardware: bool = False,
) -> None:
    """``hardware validate`` and ``validate --hardware``: the closed loop on the robot.

    Prints the summary per controller (and the refinement's RMS by round); writes
    every row to ``rows_csv`` and the refinement's rows to ``refined_csv`` when given.
    """
    import pandas as pd

    from continuumlab.controllers.decoupled import baseline_controller
    from continuumlab.errors import ContinuumLabError
    from continuumlab.experiments.on_robot import (
        closed_loop_on_robot,
        refine_on_robot,
        summarise,
    )
    from continuumlab.experiments.targets import random_targets
    from continuumlab.hardware.envelope import ValidRegion, signals_interrupt
    from continuumlab.hardware.robot import HardwareRobot
    from continuumlab.identify.identification import Identification
    from continuumlab.io import atomic_path

    if not 0 <= refine <= 20:
        raise fail(f"--refine must be a number of rounds in 0..20, got {refine}")
    if not 1 <= targets <= 10_000:
        raise fail(f"the number of targets must be in 1..10000, got {targets}")
    ident = Identification.load(tf)
    hull = ident.info.get("reachable_hull_deg")
    if hull is None:
        raise fail(f"--tf {tf}: stores no valid region (reachable_hull_deg); rerun identify")
    try:
        region = ValidRegion(hull)
    except ContinuumLabError as exc:
        raise fail(f"--tf {tf}: reachable_hull_deg: {exc}") from None
    keys = [ident.best if k.strip() == "best" else k.strip() for k in functions.split(",")]
    unknown = [k for k in keys if k not in ident.functions]
    if unknown:
        raise fail(
            f"--functions: {unknown[0]!r} is not in {tf}; known: {', '.join(ident.functions)}"
        )
    cfg = _load(hardware)
    controllers: dict[str, Any] = {"baseline": baseline_controller(cfg.design)}
    controllers |= {ident.functions[k].name: ident.functions[k] for k in keys}
    # unseen targets, drawn over the region grown by 30 % so that its rule shows
    goals = random_targets(region.vertices * 1.3, targets, seed=seed).targets
    with signals_interrupt(), HardwareRobot(cfg, confirm_hardware=confirm_hardware) as robot:
        rows = closed_loop_on_robot(
            robot, controllers, goals, region=region, region_mode="clamp" if clamp else "refuse"
        )
        refined = {
            name: refine_on_robot(
                robot, ctrl, goals[region_inside(region, goals)], refine, region=region
            )
            for name, ctrl in controllers.items()
            if refine and name != "baseline"
        }
    for note in rows.loc[rows["note"] != "", "note"].unique()[:5]:
        typer.echo(f"note: {note}", err=True)
    typer.echo(f"measured on the robot: {cfg.describe()}")
    typer.echo(summarise(rows).to_string(float_format=lambda v: f"{v:.3f}"))
    for name, table in refined.items():
        rms = table.groupby("round")["error_deg"].apply(lambda e: float((e**2).mean() ** 0.5))
        typer.echo(f"{name} refined on the robot, RMS error by round [deg]: "
                   + ", ".join(f"{v:.3f}" for v in rms))  # fmt: skip
    tables = [(rows_csv, rows)]
    if refined:
        tables.append(
            (refined_csv, pd.concat([t.assign(controller=n) for n, t in refined.items()]))
        )
    for path, table in tables:
        if path is None:
            continue
        with atomic_path(path) as tmp:
            table.to_csv(tmp, index=False)
        typer.echo(f"wrote {path}")


def region_inside(region: Any, targets: Any) -> Any:
    """A mask of the targets (n, 2) inside the valid region."""
    import numpy as np

    return np.array([region.contains(t) for t in targets], dtype=bool)
