"""What the command line prints: Rich tables of a sweep, a dataset and a leaderboard.

Every table carries units in its column heads; the numbers are those of the
objects' own summaries, formatted, never recomputed here.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # the CLI imports this module at start; pandas and friends come later
    from continuumlab.data.dataset import Dataset
    from continuumlab.evaluate.leaderboard import Leaderboard
    from continuumlab.experiments.sweep import SweepResult


def print_sweep_summary(result: SweepResult) -> None:
    """The validation sweep: RMS and largest deviation and cross-coupling per N and axis."""
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"Validation sweep: {result.controller_name} transfer function")
    # "\[" keeps the unit brackets from being read as Rich markup
    for col in (
        "N",
        "axis",
        "RMS deviation \\[deg]",
        "max |deviation| \\[deg]",
        "max cross-coupling \\[deg]",
        "max |twist| \\[deg]",
        "RMS tip error \\[mm]",
    ):
        table.add_column(col, justify="right")
    cross: dict[Any, float] = dict(
        result.frame.groupby(["segments", "axis"])["cross_deg"]
        .apply(lambda c: float(c.abs().max()))
        .items()
    )
    for row in result.rms_deviation().itertuples():
        table.add_row(
            str(row.segments),
            str(row.axis),
            f"{row.rms_deg:.2f}",
            f"{row.max_abs_deg:.2f}",
            f"{cross[(row.segments, row.axis)]:.2f}",
            f"{row.max_abs_twist_deg:.2f}",
            f"{row.rms_tip_error_mm:.1f}",
        )
    Console().print(table)


def print_dataset_summary(title: str, summary: dict[str, Any], ds: Dataset) -> None:
    """A dataset's :meth:`~continuumlab.data.dataset.Dataset.summary` as a table."""
    from rich.console import Console
    from rich.table import Table

    from continuumlab.data.units import common_unit

    table = Table(title=title, show_header=False)
    table.add_column("what")
    table.add_column("value", justify="right")
    table.add_row("rows", str(summary["rows"]))
    table.add_row("targets", str(summary["targets"]))
    table.add_row(
        "reachable targets",
        f"{summary['reachable_targets']} ({summary['reachable_share']:.1%})",
    )
    table.add_row("converged rows", f"{summary['converged_share']:.1%}")
    table.add_row("repeats found by", str(ds.meta.get("grouping", "target_id column")))
    tol = ds.meta.get("grouping_tolerance")
    if tol:
        units_tol = ds.units
        text = ", ".join(f"{c} {v:.3g} {units_tol.get(c, '')}".rstrip() for c, v in tol.items())
        table.add_row("repeat tolerance (estimated)", text)
    table.add_row(
        "collection order known",
        ("yes" if summary["has_order"] else "no")
        + (f" ({', '.join(ds.meta['order'])})" if ds.meta.get("order") else ""),
    )
    table.add_row("inputs -> outputs", f"{', '.join(ds.inputs)} -> {', '.join(ds.outputs)}")
    units = ds.units
    for col, rng in summary["ranges"].items():
        text = "n/a" if rng is None else f"{rng[0]:.4g} .. {rng[1]:.4g}"
        table.add_row(f"range {col} ({units[col] or 'units not given'})", text)
    nf = summary["noise_floor"]
    if nf is None:
        table.add_row("noise floor", "n/a (no repeated targets)")
    else:
        per = ", ".join(f"{k} {v:.3g}" for k, v in nf["per_output_mse"].items())
        squared = common_unit([units[c] for c in ds.outputs], power=2)
        table.add_row(f"noise floor MSE ({squared})", f"{nf['mean_mse']:.3g} ({per})")
    if ds.n_dropped:
        table.add_row("rows dropped (invalid)", str(ds.meta.get("dropped_invalid", 0)))
    if summary.get("integrity"):
        table.add_row("file integrity", str(summary["integrity"]))
    Console().print(table)
    bad = summary["unreachable_targets"]
    if bad:
        shown = ", ".join("(" + ", ".join(f"{v:g}" for v in t) + ")" for t in bad[:12])
        more = f" and {len(bad) - 12} more" if len(bad) > 12 else ""
        known = {"target_alpha", "target_beta"} <= set(ds.frame.columns)
        what = "(yaw, pitch) [deg]" if known else f"({', '.join(ds.inputs)})"
        print(f"unreachable targets {what}: {shown}{more}")
    if ds.meta.get("no_repeats"):
        print(
            "no repeats found: every row is its own target, so a split by target is a split by "
            "row; name the repeats with --groups COLUMN if the data have them"
        )


def print_leaderboard(board: Leaderboard) -> None:
    """The main columns as a Rich table (all columns are in OUT/leaderboard.csv)."""
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    def num(value: float, digits: int = 4) -> str:
        return f"{value:.{digits}g}" if math.isfinite(value) else "–"

    table = Table(
        title=f"Leaderboard: held-out targets, ranked by CV MSE (MSE in {board.mse_unit})"
    )
    columns = ("model", "test MSE", "× floor", "CV MSE", "fit [s]", "query [µs]", "cov95")
    for k, col in enumerate(columns):
        # Text, not markup: "[s]" would be read as a style tag.
        table.add_column(Text(col), justify="left" if k == 0 else "right", no_wrap=True)
    for name, r in board.to_frame().iterrows():
        table.add_row(
            str(name),
            num(r["mse"]),
            num(r["mse_ratio_to_noise_floor"], 3),
            f"{num(r['cv_mse'], 3)} ± {num(r['cv_mse_std'], 2)}",
            num(r["fit_seconds"], 3),
            num(r["predict_us_single"], 3),
            num(r["coverage_95"], 2),
        )
    console = Console()
    console.print(table)
    console.print(board.caption(), markup=False)
    for note in board.notes:
        console.print(f"note: {note}", markup=False)
