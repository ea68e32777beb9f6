"""The figures the docs quote from a whole run, read from its folder through the result schemas.

``docs/results.md`` shows the seeded ``continuumlab run`` on the default robot (about
7 minutes on 2 cores, too slow for the docs build). This script reads that run's
folder (every file through its own loader: ``Leaderboard.load``,
``ClosedLoopResult.load``, ``Identification.load``, ``DatasetSummary.load``, the
sweep's table) and writes the few figures the page quotes as one small JSON,
committed as ``benchmarks/results/run.json`` and rendered by ``docs/_render.py``.
Nothing is measured here: the figures are the run's own.

Usage::

    continuumlab run --out results            # or: make run
    python benchmarks/run_figures.py --run results --json benchmarks/results/run.json
"""

from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
from typing import Any


def sweep_rows(run: Path) -> list[dict[str, Any]]:
    """Per N: the tip reached at the sweep's ends and the RMS deviations, by axis (deg, mm)."""
    import pandas as pd

    frame = pd.read_csv(run / "sweep" / "sweep.csv")
    rows = []
    for n, one in frame.groupby("segments"):
        row: dict[str, Any] = {"segments": int(n)}
        for axis, angle in (("yaw", "alpha_deg"), ("pitch", "beta_deg")):
            part = one[one["axis"] == axis]
            lo, hi = part["target_deg"].min(), part["target_deg"].max()
            row[f"{axis}_target_low_deg"] = float(lo)
            row[f"{axis}_target_high_deg"] = float(hi)
            row[f"{axis}_reached_low_deg"] = float(
                part.loc[part["target_deg"] == lo, angle].iloc[0]
            )
            row[f"{axis}_reached_high_deg"] = float(
                part.loc[part["target_deg"] == hi, angle].iloc[0]
            )
            row[f"{axis}_rms_deviation_deg"] = float((part["deviation_deg"] ** 2).mean() ** 0.5)
            row[f"{axis}_max_twist_deg"] = float(part["twist_deg"].abs().max())
            row[f"{axis}_rms_tip_error_mm"] = float((part["tip_error_mm"] ** 2).mean() ** 0.5)
        rows.append(row)
    return rows


def _finite(v: Any) -> float | None:
    return None if v is None or not math.isfinite(float(v)) else float(v)


def benchmark_figures(run: Path) -> dict[str, Any]:
    """The leaderboard as the page shows it (benchmark order), and how it was split."""
    from continuumlab.evaluate.leaderboard import Leaderboard

    board = Leaderboard.load(run / "benchmark")
    doc = board.to_json_dict()
    keys = ("mse", "mse_ratio_to_noise_floor", "cv_mse", "cv_mse_std", "fit_seconds")
    models = [
        {"model": r["model"], **{k: _finite(r.get(k)) for k in keys},
         "predict_us_single": _finite(r.get("predict_us_single")),
         "load_average": _finite(r.get("load_average"))}
        for r in doc["models"]
    ]  # fmt: skip
    facts = ("n_rows", "n_usable", "n_test", "n_test_targets", "folds", "noise_floor_mse")
    return {"models": models, "ranked_by": doc["ranked_by"], **{k: doc[k] for k in facts}}


def closed_loop_figures(run: Path) -> dict[str, Any]:
    """Every controller on the unseen targets, best first; the best, its compact."""
    from continuumlab.experiments.loop_result import ClosedLoopResult

    result = ClosedLoopResult.load(run / "closed_loop")
    frame = result.to_frame().sort_values("rms_error_deg")
    cols = ("kind", "rms_error_deg", "rms_ci95_low_deg", "rms_ci95_high_deg", "max_error_deg",
            "on_grid_rms_error_deg", "rms_position_error_mm", "operations_per_command")  # fmt: skip
    rows = [{"name": str(name), **{c: row[c] for c in cols}} for name, row in frame.iterrows()]
    for row in rows:
        for c in cols[1:]:
            row[c] = _finite(row[c])
    first = result.scores[0]
    by_bend = result.by_bend().to_dict("records")
    refinement = result.refinement
    return {
        "controllers": rows,
        # RMS error (deg) by total bend sqrt(alpha^2 + beta^2), per controller and band
        "by_bend": [
            {
                "controller": b["controller"],
                "bend_from_deg": float(b["bend_from_deg"]),
                "bend_to_deg": float(b["bend_to_deg"]),
                "rms_error_deg": _finite(b["rms_error_deg"]),
            }
            for b in by_bend
            if b.get("controller") in (result.best, "baseline")
        ],
        "refinement_rms_deg": {
            name: [_finite(r["rms_error_deg"]) for r in rounds]
            for name, rounds in refinement.items()
        },
        "best": result.best,
        "best_model": result.best_model,
        "compact": result.compact,
        "n_draws": int(first.n_draws),
        "n_targets": int(first.n_targets),
        "operation_budget": result.info.get("operation_budget"),
    }


def identify_figures(run: Path, best_model: str | None) -> dict[str, Any]:
    """The best raw model's degree-2 function: its equations and fidelity."""
    from continuumlab.identify.identification import Identification

    ident = Identification.load(run / "identify")
    name = next((k for k in ident.functions if k.endswith(f":{best_model}")), ident.best)
    if name.startswith("compact:"):
        name = ident.best
    tf = ident.functions[name]
    compact = ident.compacts.get(best_model or "")
    return {
        "grouping_tolerance_deg": _finite(ident.info.get("grouping_tolerance_deg")),
        "function": name,
        "fidelity_r2": _finite(ident.reports[name].fidelity_r2),
        "equations": tf.equations(digits=4),
        "compact": compact,
        "compact_degree": None if compact is None else ident.functions[compact].degree,
    }


def data_figures(run: Path) -> dict[str, Any]:
    from continuumlab.data.summary import DatasetSummary

    s = DatasetSummary.load(run / "data")
    return {"rows": s.rows, "targets": s.targets, "reachable_targets": s.reachable_targets}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, required=True, help="folder of a finished run")
    ap.add_argument("--json", type=Path, required=True, help="write the figures here")
    args = ap.parse_args(argv)
    from continuumlab.io import atomic_path
    from continuumlab.report.run_files import RunRecord

    record = RunRecord.load(args.run)
    loop = closed_loop_figures(args.run)
    figures = {
        # what made the run: "defaults" alone is the seeded default run (make run)
        "config_sources": list(record.config_sources),
        "data": data_figures(args.run),
        "sweep": sweep_rows(args.run),
        "benchmark": benchmark_figures(args.run),
        "identify": identify_figures(args.run, loop["best_model"]),
        "closed_loop": loop,
        "stage_seconds": {s.name: s.seconds for s in record.stages if s.seconds is not None},
        "cores": os.cpu_count(),
    }
    with atomic_path(args.json) as tmp:
        tmp.write_text(json.dumps(figures, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
