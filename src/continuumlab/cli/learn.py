"""Learning: ``benchmark``, ``identify`` (transfer functions), ``validate`` (closed loop)."""

from __future__ import annotations

from pathlib import Path

import typer

from continuumlab.cli.app import (
    DIRECTION_HELP,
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
    fail,
    robot_design,
    user_errors,
)
from continuumlab.cli.data import columns_for, load_dataset
from continuumlab.cli.options import list_option, option
from continuumlab.cli.prior import PRIOR_HELP, prior_zoo, residual_models, with_recorded_prior
from continuumlab.errors import ContinuumLabError
from continuumlab.io import check_output_folder
from continuumlab.jobsize import DEFAULT_MAX_ROWS, MAX_ROWS_VAR
from continuumlab.report.console import (
    print_leaderboard,
)
from continuumlab.result_folder import check_result_folder, staged_folder
from continuumlab.settings import Direction, LeakAction, Preset


@app.command("benchmark")
def benchmark_command(
    data: Path = typer.Option(
        ...,
        "--data",
        "-d",
        help="Parquet from 'continuumlab collect', or a CSV of your own measurements.",
    ),
    out: Path = typer.Option(
        ..., "--out", "-o", help="Output folder: leaderboard.*, models/, figures/."
    ),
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
    on_leak: LeakAction = option("benchmark", "on_leak", "--on-leak", extra="Refuse exits 2."),
    models: list[str] | None = option("benchmark", "models", default=None),
    folds: int = option("benchmark", "folds"),
    test_size: float = option("benchmark", "test_size"),
    seed: int = option("run", "seed"),
    tune: bool = option("benchmark", "tune", "--tune"),
    trials: int = option("benchmark", "trials", extra="With --tune."),
    workers: int = option("run", "workers"),
    scheduler: str | None = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
    figures: bool = typer.Option(True, help="Write the figures into OUT/figures."),
    drop_invalid: bool = typer.Option(
        False, "--drop-invalid", help="CSV only: drop bad rows (and say how many), don't fail."
    ),
    max_rows: int | None = typer.Option(
        None,
        "--max-rows",
        help="Refuse a data file of more rows than this, before reading it "
        f"(default {DEFAULT_MAX_ROWS:,}, or ${MAX_ROWS_VAR}).",
    ),
    prior: str = option("benchmark", "prior", "--prior"),
) -> None:
    """Compare the learning models on held-out targets, against the noise floor.

    Writes OUT/leaderboard.{csv,md,tex,json}, OUT/test_predictions.csv,
    OUT/histories.json, the fitted models in OUT/models/ and the figures in
    OUT/figures/; prints the leaderboard. DATA may be a variant set from
    'collect --vary' (its folder or variants.json): each variant is benchmarked into
    OUT/<variant>/.
    """
    from continuumlab.evaluate.benchmark import benchmark as run_benchmark
    from continuumlab.models.zoo import MODEL_NAMES, available_models, default_zoo
    from continuumlab.report.tables import save_leaderboard

    with user_errors():
        check_shared_options(seed=seed, workers=workers, scheduler=scheduler)
    if max_rows is not None and max_rows < 1:
        raise fail(f"--max-rows must be a whole number of rows >= 1, got {max_rows}")
    in_cols, out_cols = columns_for(direction, inputs, outputs)
    names = list_option("--models", models, example="GB,GPR", what="a model") or list(MODEL_NAMES)
    # Resolved through the zoo's registry (case-insensitive), so that models added with
    # register_model are known here too.
    known = available_models()
    canonical = {n.lower(): n for n in known}
    unknown = [n for n in names if n.lower() not in canonical]
    names = [canonical.get(n.lower(), n) for n in names]
    if unknown:
        raise fail(f"--models: unknown model(s) {', '.join(unknown)}; known: {', '.join(known)}")
    from continuumlab.pipeline.config import check_option

    with user_errors():  # the same rules as run --config's [benchmark] section
        check_option("benchmark", "test_size", test_size, "--test-size")
        check_option("benchmark", "folds", folds, "--folds")
        check_option("benchmark", "trials", trials, "--trials")
    check_result_folder(out, inputs=[data])
    from continuumlab.collection.variants import is_variant_set, load_variant_set
    from continuumlab.parallel import backend

    try:
        jobs = [(data, out)]
        if is_variant_set(data):
            jobs = [(path, out / slug) for _, slug, path, _ in load_variant_set(data)]
        with (
            staged_folder(out, inputs=[data]) as stage,
            backend(scheduler or None, workers) as where,
        ):
            for data_path, folder in jobs:
                ds = load_dataset(
                    data_path,
                    in_cols,
                    out_cols,
                    drop_invalid=drop_invalid,
                    groups=groups,
                    order=order,
                    input_units=input_units,
                    output_units=output_units,
                    direction=direction,
                    max_rows=max_rows,
                )
                zoo = default_zoo(seed=seed, names=names)
                if prior:  # every model learns the residual from the prior's inverse
                    if tune:
                        raise fail("--prior: not with --tune (the search spaces are the models')")
                    zoo, the_prior = prior_zoo(zoo, prior, where.workers)
                board = run_benchmark(
                    ds,
                    zoo,
                    folds=folds,
                    test_size=test_size,
                    seed=seed,
                    tune=tune,
                    n_trials=trials,
                    workers=where.workers,
                    progress=True,
                    on_leak=on_leak,
                )
                # Nothing is written before the whole benchmark has run, every file atomically.
                staged = stage / folder.relative_to(out)
                if prior:
                    residual_models(board, the_prior)
                written = save_leaderboard(board, staged)
                if prior:
                    written.append(the_prior.record().save(staged))
                if figures:
                    from continuumlab.report.figures.models import write_benchmark_figures

                    written += write_benchmark_figures(board, staged / "figures")
                print_leaderboard(board)
                typer.echo(
                    f"lowest CV MSE: {board.best} (the best controller is chosen in closed loop "
                    f"on unseen targets: continuumlab validate); wrote {len(written)} files in "
                    f"{folder}"
                )
    except ContinuumLabError as exc:
        raise fail(str(exc)) from None


def _model_files(folder: Path) -> dict[str, Path]:
    """Saved models of a benchmark's models/ folder by name: NAME.skops or NAME.json + .pt."""
    if not folder.is_dir():
        raise fail(f"--models {folder}: no such folder (the benchmark's OUT/models)")
    stems = {p.stem: p for p in sorted(folder.iterdir()) if p.suffix in (".skops", ".json")}
    if not stems:
        raise fail(f"--models {folder}: no saved models (NAME.skops or NAME.json + NAME.pt)")
    return stems


def _load_models(folder: Path, order: list[str], prior: str = "") -> dict:
    """Fitted models by leaderboard name, in the leaderboard's order where known.

    Residual models (the benchmark's ``--prior``, recorded in prior.json) come with
    their prior added back; ``prior`` names one for models that have none recorded.
    """
    from continuumlab.models.zoo import load_model

    files = _model_files(folder)
    names = [n for n in order if n in files] + sorted(n for n in files if n not in order)
    return with_recorded_prior(folder, {name: load_model(files[name]) for name in names}, prior)


def _leaderboard_beside(models: Path):
    """The benchmark's Leaderboard in the folder above models/, or None."""
    from continuumlab.evaluate.benchmark import Leaderboard

    folder = models.parent
    return Leaderboard.load(folder) if (folder / "leaderboard.json").is_file() else None


@app.command("identify")
def identify_command(
    data: Path = typer.Option(
        ..., "--data", "-d", help="Parquet from 'continuumlab collect' (or a CSV) the models saw."
    ),
    models: Path = typer.Option(
        ..., "--models", "-m", help="Folder of fitted models: the benchmark's OUT/models."
    ),
    out: Path = typer.Option(..., "--out", "-o", help="Output folder."),
    degree: str = typer.Option(
        "2", help="Degree of the paper-form polynomials (2: 1, α, β, α², αβ, β²), or 'cv'."
    ),
    sparse: bool = option("identify", "sparse", "--sparse"),
    grid_step: float = option("identify", "grid_step_deg", "--grid-step"),
    seed: int = typer.Option(0, help="Seed of the term selection and the degree search."),
    figures: bool = typer.Option(True, help="Write the figures into OUT/figures."),
    prior: str = typer.Option("", "--prior", help=PRIOR_HELP),
) -> None:
    """Identify polynomial transfer functions: direct, one per model, and a compact one of each.

    Writes OUT/transfer_functions.json, OUT/equations.md, OUT/equations.tex,
    OUT/c/<name>.h and OUT/figures/. The training and held-out rows are exactly
    the benchmark's (its split.csv beside the models folder, after its leakage guard).
    """
    from continuumlab.data.dataset import Dataset
    from continuumlab.pipeline.config import check_option

    with user_errors():
        check_shared_options(seed=seed)
    if degree.strip().lower() == "cv":
        deg: int | str = "cv"
    elif degree.strip().isdecimal() and degree.strip().isascii() and len(degree.strip()) < 4:
        with user_errors():
            deg = check_option("identify", "degree", int(degree), "--degree")
    else:
        raise fail(f"--degree takes a whole number from 1 to 8 or 'cv'; got {degree[:40]!r}")
    with user_errors():
        check_option("identify", "grid_step_deg", grid_step, "--grid-step")
    if data.is_dir():
        raise fail(f"--data {data} is a folder; give a .parquet or .csv file")
    if not models.is_dir():
        raise fail(f"--models {models}: no such folder (the benchmark's OUT/models)")
    if not data.is_file():
        raise fail(f"--data {data}: no such file")
    check_result_folder(out, inputs=[data, models])
    try:
        from continuumlab.identify import identify

        ds = Dataset.from_csv(data) if data.suffix.lower() == ".csv" else Dataset.load(data)
        board = _leaderboard_beside(models)
        if board is None or board.split is None:
            raise fail(
                f"--models {models}: no leaderboard.json with its split.csv beside this folder; "
                "identify needs the benchmark's split (run 'continuumlab benchmark' again)"
            )
        fitted = _load_models(models, board.models, prior)
        ident = identify(
            ds,
            fitted,
            split=board.split,
            degree=deg,
            sparse=sparse,
            grid_step_deg=grid_step,
            seed=seed,
        )
        with staged_folder(out, inputs=[data, models]) as stage:
            written = ident.save(stage)
            if figures:
                from continuumlab.report.figures.identify import write_identify_figures

                written += write_identify_figures(ident, stage / "figures")
    except ContinuumLabError as exc:
        raise fail(str(exc)) from None
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    table = Table(title="Identified transfer functions on the held-out targets (MSE in mm²)")
    for k, col in enumerate(("function", "terms", "fidelity R²", "test MSE", "× floor")):
        table.add_column(Text(col), justify="left" if k < 1 else "right")
    for name, rep in ident.reports.items():
        table.add_row(
            name,
            str(len(ident.functions[name].terms)),
            "–" if rep.fidelity_r2 is None else f"{rep.fidelity_r2:.6f}",
            f"{rep.test_mse:.4g}",
            "–" if rep.mse_ratio_to_noise_floor is None else f"{rep.mse_ratio_to_noise_floor:.3g}",
        )
    Console().print(table)
    typer.echo(f"best paper-form function: {ident.best}; wrote {len(written)} files in {out}")


@app.command("validate")
def validate_command(
    tf: Path = typer.Option(
        ..., "--tf", help="transfer_functions.json from 'continuumlab identify' (or its folder)."
    ),
    models: Path | None = typer.Option(
        None, "--models", "-m", help="Also drive the raw models of this folder (benchmark's)."
    ),
    out: Path = typer.Option(..., "--out", "-o", help="Output folder."),
    segments: int | None = typer.Option(None, "--segments", "-n", help=SEGMENTS_HELP),
    preset: Preset = option("robot", "preset"),
    robot: str = typer.Option("", "--robot", help=ROBOT_HELP),
    refine: int = option("closed_loop", "refine"),
    random_targets: int = option("closed_loop", "random_targets", "--random"),
    draws: int = option("closed_loop", "draws", "--draws"),
    targets_file: Path | None = typer.Option(
        None,
        "--data",
        help="Your validation targets (CSV or Parquet with columns alpha, beta in degrees, or "
        "target_alpha, target_beta): scored on these instead of random draws.",
    ),
    seed: int = typer.Option(1, help="Seed of the random targets."),
    threads: int = typer.Option(1, help="Simulator threads (results do not depend on it)."),
    workers: int = typer.Option(
        1, help="Worker processes for the settles, or the size of --scheduler local."
    ),
    scheduler: str | None = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
    variants: Path | None = typer.Option(
        None,
        "--variants",
        help="A variant set from 'collect --vary' (folder or variants.json): validate every "
        "variant's robot, with TF/<slug>/ and MODELS/<slug>/ where they exist.",
    ),
    figures: bool = typer.Option(True, help="Write the figures into OUT/figures."),
    hardware: str = typer.Option(
        "",
        "--hardware",
        help="Close the loop on the robot of this hardware file instead "
        "(docs/real-robot.md): the baseline and --tf's best, on --random unseen targets.",
    ),
    confirm_hardware: bool = typer.Option(
        False, "--confirm-hardware", help="Allow motion on a real serial port (--hardware)."
    ),
    prior: str = typer.Option("", "--prior", help=PRIOR_HELP),
) -> None:
    """Close the loop: drive the robot with every controller and measure the tip.

    Controllers: the baseline, every function of --tf, and every model of
    --models. Scored on DRAWS x RANDOM unseen targets (none near a target the
    benchmark trained on), or on the targets of --data; the paper's yaw and pitch
    sweeps (-90..90 step 10, on the training grid) are shown, not scored. Writes
    OUT/closed_loop.json, OUT/per_target.csv, OUT/reference.csv, OUT/backbones.npz
    and OUT/figures/ (with --variants:
    OUT/<slug>/ per variant and OUT/summary.csv).
    """
    from continuumlab.pipeline.config import check_option

    with user_errors():  # the same rules as run --config's [closed_loop] section
        check_shared_options(seed=seed, workers=workers, scheduler=scheduler)
        check_option("closed_loop", "refine", refine, "--refine")
        check_option("closed_loop", "random_targets", random_targets, "--random")
        check_option("closed_loop", "draws", draws, "--draws")
    if not 1 <= threads <= 256:
        raise fail(f"--threads must be from 1 to 256; got {threads}")
    if hardware:
        if prior:
            raise fail("--prior: not with --hardware (the robot runs --tf's functions as they are)")
        _validate_on_hardware(hardware, tf, out, models=models, variants=variants,
                              targets_file=targets_file, scheduler=scheduler,
                              random_targets=random_targets, seed=seed, refine=refine,
                              confirm_hardware=confirm_hardware)  # fmt: skip
        return
    if variants is None and not Path(tf).exists():
        raise fail(f"--tf {tf}: no such file or folder (identify's transfer_functions.json)")
    if variants is None and models is not None:
        _model_files(models)
    check_output_folder(out, create=False)
    if variants is None:
        check_result_folder(out, inputs=[tf, models])
    from continuumlab.parallel import backend

    try:
        if variants is not None:
            from continuumlab.collection.variants import load_variant_set

            todo = [
                (name, out / slug, _beside(tf, slug), models and _beside(models, slug), design)
                for name, slug, _, design in load_variant_set(variants)
            ]
        else:
            todo = [("", out, tf, models, robot_design(preset, robot, segments))]
        rows = []
        with backend(scheduler or None, workers) as where:
            for name, folder, tf_v, models_v, design in todo:
                if name:
                    typer.echo(f"variant {name}:")
                result = _validate_one(
                    tf_v, models_v, folder, design, threads, refine,
                    (random_targets, draws, seed, targets_file), figures, where.workers, prior,
                )  # fmt: skip
                rows.append({"variant": name, **_closed_loop_row(result)})
    except ContinuumLabError as exc:
        raise fail(str(exc)) from None
    if variants is not None:
        import pandas as pd

        from continuumlab.io import atomic_path

        with atomic_path(out / "summary.csv") as tmp:
            pd.DataFrame(rows).to_csv(tmp, index=False, float_format="%.6g")
        typer.echo(f"wrote {len(rows)} variants' closed loops and {out / 'summary.csv'}")


def _beside(folder: Path, slug: str) -> Path:
    """FOLDER/<slug> when a variant has its own (transfer functions, models), else FOLDER."""
    own = Path(folder) / slug
    return own if own.is_dir() else Path(folder)


def _closed_loop_row(result) -> dict:
    """One line of the variants' closed-loop summary: best controller, baseline and best RMS."""
    names = [s.name for s in result.scores]
    base = result.score("baseline") if "baseline" in names else None
    best = result.score(result.best)
    return {
        "best": result.best,
        "best_rms_deg": best.rms_error_deg,
        "best_rms_position_mm": best.rms_position_error_mm,
        "baseline_rms_deg": base.rms_error_deg if base else float("nan"),
        "best_ci95_low_deg": best.rms_ci95_low_deg,
        "best_ci95_high_deg": best.rms_ci95_high_deg,
        "n_reachable": best.n_reachable,
    }


def _validation_targets(doc, how):
    """The closed loop's targets: the paper's sweeps, then unseen draws or the user's targets."""
    from continuumlab.experiments.targets import (
        MIN_DISTANCE_DEG,
        ClosedLoopTargets,
        paper_targets,
        validation_targets,
    )

    random_targets, draws, seed, targets_file = how
    if targets_file is None:
        return validation_targets(
            doc.get("reachable_hull_deg"),
            doc.get("training_targets_deg"),
            n=random_targets,
            draws=draws,
            seed=seed,
            min_distance_deg=max(MIN_DISTANCE_DEG, float(doc.get("grouping_tolerance_deg") or 0)),
        )
    import numpy as np
    import pandas as pd

    if not Path(targets_file).is_file():
        raise fail(f"--data {targets_file}: no such file")
    try:
        if Path(targets_file).suffix.lower() == ".parquet":
            table = pd.read_parquet(targets_file)
        else:
            table = pd.read_csv(targets_file)
    except (ValueError, OSError, pd.errors.ParserError) as exc:
        raise fail(f"--data {targets_file}: not a readable CSV or Parquet table ({exc})") from None
    for cols in (("target_alpha", "target_beta"), ("alpha", "beta")):
        if all(c in table.columns for c in cols):
            break
    else:
        raise fail(
            f"--data {targets_file}: needs columns alpha, beta (or target_alpha, target_beta) "
            f"in degrees; it has {', '.join(map(str, table.columns))[:200]}"
        )
    values = table[list(cols)].apply(pd.to_numeric, errors="coerce").to_numpy(float)
    if not len(values) or not np.all(np.isfinite(values)):
        raise fail(f"--data {targets_file}: columns {', '.join(cols)} must hold finite numbers")
    values = np.unique(values, axis=0)
    mine = ClosedLoopTargets(values, np.array(["your targets"] * len(values)))
    return paper_targets() + mine


def _validate_on_hardware(hardware, tf, out, *, models, variants, targets_file, scheduler,
                          random_targets, seed, refine, confirm_hardware):  # fmt: skip
    """``validate --hardware``: the closed loop on the robot, rows into OUT/."""
    from continuumlab.cli.hardware import validate_on_hardware

    for flag, value in (("--models", models), ("--variants", variants),
                        ("--data", targets_file), ("--scheduler", scheduler)):  # fmt: skip
        if value:
            raise fail(f"{flag}: not with --hardware (one physical robot, its own targets)")
    if not Path(tf).exists():
        raise fail(f"--tf {tf}: no such file or folder (identify's transfer_functions.json)")
    folder = check_output_folder(out, create=True)
    # targets outside the valid region are clamped onto its edge, and said
    validate_on_hardware(hardware, tf, targets=max(1, random_targets), seed=seed, clamp=True,
                         refine=refine, rows_csv=folder / "per_target.csv",
                         refined_csv=folder / "refinement.csv",
                         confirm_hardware=confirm_hardware)  # fmt: skip


def _validate_one(tf, models, out, design, threads, refine, how, figures, workers, prior=""):
    """The closed loop of one robot: run, save, print its table; the result."""
    from continuumlab.experiments.closed_loop import closed_loop, standard_controllers
    from continuumlab.identify.export import load_transfer_functions
    from continuumlab.robot.simulator import Simulator

    functions, doc = load_transfer_functions(tf)
    fitted = {}
    if models is not None:
        board = _leaderboard_beside(models)
        fitted = _load_models(models, board.models if board else [], prior)
    controllers = standard_controllers(functions, fitted, design)
    sim = Simulator(design, threads=threads)
    targets = _validation_targets(doc, how)
    result = closed_loop(sim, controllers, targets, refine=refine, workers=workers)
    with staged_folder(out, inputs=[tf, models]) as stage:
        written = result.save(stage)
        if figures:
            from continuumlab.report.figures.closed_loop import write_closed_loop_figures

            written += write_closed_loop_figures(result, stage / "figures")
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    first = result.scores[0]
    table = Table(
        title=f"Closed loop on unseen targets: {first.n_reachable} reachable of {first.n_targets} "
        f"({first.n_draws} draws), N = {design.segments}"
    )
    cols = ("controller", "RMS [deg]", "95 % [deg]", "max [deg]", "on-grid RMS", "operations")
    for k, col in enumerate(cols):
        table.add_column(Text(col), justify="left" if k == 0 else "right")
    for s in sorted(result.scores, key=lambda s: s.rms_error_deg):
        table.add_row(
            s.name,
            f"{s.rms_error_deg:.3g}",
            f"{s.rms_ci95_low_deg:.3g}–{s.rms_ci95_high_deg:.3g}",
            f"{s.max_error_deg:.3g}",
            f"{s.on_grid_rms_error_deg:.3g}",
            f"{s.operations_per_command:,}" + ("" if s.within_budget else " (over budget)"),
        )
    Console().print(table)
    for name, rounds in result.refinement.items():
        trail = " -> ".join(f"{r['rms_error_deg']:.3g}" for r in rounds)
        typer.echo(f"refinement of {name}: RMS {trail} deg")
    for note in result.info.get("notes", []):
        typer.echo(note)
    typer.echo(f"best: {result.best}; wrote {len(written)} files in {out}")
    return result
