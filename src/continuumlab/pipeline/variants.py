"""The stage ``variants``: a design sweep inside ``continuumlab run`` (``DIR/variants/``).

``[variants] vary = ["segments=2,3,4", "tendon_radius_mm=30,38.2"]`` (the same
syntax as ``continuumlab collect --vary``) collects stage 2's design of
experiment on every combination of the given design parameters, one dataset per
variant, fanned out over the run's backend (local processes or its Dask
cluster), and benchmarks ``[variants] models`` on each one with the run's
benchmark protocol. The summary table then says, per robot, how much of the
workspace it reaches, how far the paper's decoupled transfer function is from it,
its noise floor and how close the best model gets to that floor: which design to
build and how well it can be learned.

Files::

    DIR/variants/variants.json, <slug>.parquet   the variant set (as collect --vary)
    DIR/variants/summary.csv                      one row per variant (below)
    DIR/variants/<slug>/benchmark/                each variant's leaderboard and models
    DIR/variants/figures/variants.{png,svg}       the summary as a figure

Summary columns: those of :func:`continuumlab.collection.variants.collect_variants`,
then ``best_model``, ``best_mse_mm2`` (its test MSE, mm²) and
``best_over_floor`` (that MSE over the test targets' noise floor).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from continuumlab.pipeline.config import RunConfig
from continuumlab.pipeline.stage import (
    StageContext,
    StageOutput,
    collection_noise,
    target_design,
)

#: Folder of the stage in DIR.
FOLDER = "variants"


def vary_enabled(config: RunConfig) -> str:
    """Empty when ``[variants] vary`` lists parameters, else why the stage is skipped."""
    return "" if config.get("variants", "vary") else "[variants] vary not set"


def check_variants(config: RunConfig) -> None:
    """Every variant is a valid robot: fail before the first stage, not after the sweep.

    Raises
    ------
    DesignError
        A malformed ``vary`` entry, an unknown or repeated parameter, or a
        combination the design rejects (the message names it).
    """
    from continuumlab.collection.variants import parse_vary

    parse_vary(_specs(config), StageContext(config=config, out=Path(".")).design())


def run_variants(ctx: StageContext) -> StageOutput:
    """Collect and benchmark every variant: ``DIR/variants/``."""
    from continuumlab.collection.variant_files import VariantSummary
    from continuumlab.collection.variants import SUMMARY, collect_variants, parse_vary
    from continuumlab.evaluate.benchmark import benchmark
    from continuumlab.models.zoo import default_zoo
    from continuumlab.report.figures.variants import variants_figure
    from continuumlab.report.tables import save_leaderboard

    config, seed = ctx.config, ctx.config.get("run", "seed")
    bench, models = config["benchmark"], config.get("variants", "models")
    variants = parse_vary(_specs(config), ctx.design())
    folder = ctx.out / FOLDER
    files: list[Path] = []
    best: dict[str, dict[str, Any]] = {}

    def fit(variant: Any, ds: Any) -> None:
        ctx.progress(len(best) + 0.5, len(variants), f"{variant.name}: models")
        board = benchmark(
            ds,
            default_zoo(seed=seed, names=models),
            folds=bench["folds"],
            test_size=bench["test_size"],
            seed=seed,
            on_leak=bench["on_leak"],
            workers=config.get("run", "workers"),
            progress=False,
        )
        files.extend(save_leaderboard(board, folder / variant.slug / "benchmark"))
        row = board.rows[0]
        ratio = row["mse_ratio_to_noise_floor"]
        best[variant.name] = {
            "best_model": board.best,
            "best_mse_mm2": float(row["mse"]),
            "best_over_floor": float(ratio) if _finite(ratio) else math.nan,
        }
        ctx.progress(len(best), len(variants), f"{variant.name}: done")

    ctx.progress(0, len(variants), f"{len(variants)} variants")
    table = collect_variants(
        variants,
        target_design(config),
        folder,
        repeats=config["collect"]["repeats"],
        noise=collection_noise(config),
        seed=seed,
        workers=config.get("run", "workers"),
        progress=True,
        on_variant=fit,
    )
    for key in ("best_model", "best_mse_mm2", "best_over_floor"):
        table[key] = [best[name][key] for name in table["variant"]]
    files.append(VariantSummary(table, where=str(folder / SUMMARY)).save(folder / SUMMARY))
    files += [folder / "variants.json", *(folder / f for f in table["file"])]
    files += variants_figure(table, folder / "figures" / "variants.png")
    top = table.sort_values("best_over_floor", na_position="last").iloc[0]
    return StageOutput(
        files,
        {
            "variants": f"{len(table)} robots",
            "closest to its floor": f"{top['variant']} ({top['best_model']} at "
            f"{top['best_over_floor']:.2f}× its noise floor)",
        },
    )


def _specs(config: RunConfig) -> list[str]:
    return list(config.get("variants", "vary") or [])


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and math.isfinite(value)
