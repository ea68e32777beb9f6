"""The benchmark stage on one dataset: the zoo's settings before issue 22 and now, in one run.

Runs :func:`continuumlab.evaluate.benchmark.benchmark` (all eight models, 5-fold
CV by target, the held-out test share, the timings) twice on the same data and
split, in this process: once with the defaults of commit f8676d5 (``BEFORE``,
set as parameters on today's models, so nothing else differs) and once with
today's defaults. For each model it reports the seconds of its six fits (final
fit plus the folds, each on one thread), the held-out test MSE and the CV MSE
with its spread across folds, and whether the new test MSE is within that
spread of the old one; for the whole run the wall seconds of each, their
ratio, and the load average at the start and the end (the machine is shared:
the ratio is the figure, not the seconds). The stage's serial tail (saving the
leaderboard and models, drawing its figures) is timed once, for today's run.

Hyperparameter tuning is off by default (``[benchmark] tune = false``), so its
search spaces cost nothing here.

Usage::

    python benchmarks/benchmark_stage.py --data RUN/data.parquet [--workers 2] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from pathlib import Path
from typing import Any

# One thread per process: the pool gives the parallelism, and fit times stay single-thread.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

#: The zoo's defaults at f8676d5 that changed since, as ``make_model`` keywords.
BEFORE: dict[str, dict[str, Any]] = {
    "GPR": {"n_restarts_optimizer": 2},
}


def _zoo(seed: int, overrides: dict[str, dict[str, Any]]) -> dict[str, Any]:
    from continuumlab.models.zoo import MODEL_NAMES, make_model

    return {name: make_model(name, seed, **overrides.get(name, {})) for name in MODEL_NAMES}


def _run(data: Any, zoo: dict[str, Any], workers: int, seed: int) -> tuple[Any, dict[str, Any]]:
    from continuumlab.evaluate.benchmark import benchmark

    start = time.perf_counter()
    board = benchmark(data, zoo, seed=seed, workers=workers, progress=False)
    wall = time.perf_counter() - start
    folds = int(board.info["folds"])
    models = {}
    for row in board.rows:
        fits = float(row["fit_seconds"]) + folds * float(row["cv_fit_seconds"])
        models[row["model"]] = {
            "final_fit_s": float(row["fit_seconds"]),
            "fold_fit_s": float(row["cv_fit_seconds"]),
            "fits_s": fits,
            "test_mse": float(row["mse"]),
            "cv_mse": float(row["cv_mse"]),
            "cv_mse_std": float(row["cv_mse_std"]),
            "mse_ratio_to_noise_floor": float(row["mse_ratio_to_noise_floor"]),
        }
    return board, {"wall_s": wall, "fit_phase_s": float(board.info["fit_phase_seconds"])} | {
        "models": models
    }


def _tail_seconds(board: Any) -> dict[str, float]:
    """The stage's work after the fits: leaderboard and models saved, figures drawn."""
    from continuumlab.report.figures.models import write_benchmark_figures
    from continuumlab.report.tables import save_leaderboard

    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        save_leaderboard(board, Path(tmp))
        saved = time.perf_counter() - start
        write_benchmark_figures(board, Path(tmp) / "figures")
        figures = time.perf_counter() - start - saved
    return {"save_s": saved, "figures_s": figures}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="a dataset (e.g. a seeded run's data.parquet)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json")
    args = ap.parse_args()

    from continuumlab.data.dataset import Dataset

    data = Dataset.load(args.data)
    load_start = os.getloadavg()
    _, before = _run(data, _zoo(args.seed, BEFORE), args.workers, args.seed)
    board_now, now = _run(data, _zoo(args.seed, {}), args.workers, args.seed)
    now["tail"] = _tail_seconds(board_now)
    load_end = os.getloadavg()

    per_model = {}
    for name, old in before["models"].items():
        new = now["models"][name]
        spread = old["cv_mse_std"]
        per_model[name] = {
            "fits_ratio": old["fits_s"] / new["fits_s"] if new["fits_s"] > 0 else math.nan,
            "test_mse_before": old["test_mse"],
            "test_mse_now": new["test_mse"],
            "test_mse_change": new["test_mse"] - old["test_mse"],
            "cv_mse_std_before": spread,
            "within_spread": bool(abs(new["test_mse"] - old["test_mse"]) <= spread),
        }
    results = {
        "data": str(args.data),
        "n_usable": int(board_now.info["n_usable"]),
        "n_train": int(board_now.info["n_train"]),
        "n_test": int(board_now.info["n_test"]),
        "folds": int(board_now.info["folds"]),
        "workers": args.workers,
        "cores": os.cpu_count(),
        "before_settings": BEFORE,
        "before": before,
        "now": now,
        "wall_ratio": before["wall_s"] / now["wall_s"],
        "fits_ratio": sum(m["fits_s"] for m in before["models"].values())
        / sum(m["fits_s"] for m in now["models"].values()),
        "per_model": per_model,
        "noise_floor_mse": float(board_now.noise_floor_mse),
        "load_start": list(load_start),
        "load_end": list(load_end),
    }
    print(f"{'model':6} {'fits s before':>13} {'now':>7} {'ratio':>6}  test MSE before -> now")
    for name, row in per_model.items():
        old_s, new_s = before["models"][name]["fits_s"], now["models"][name]["fits_s"]
        print(
            f"{name:6} {old_s:13.2f} {new_s:7.2f} "
            f"{row['fits_ratio']:6.2f}  {row['test_mse_before']:.5f} -> {row['test_mse_now']:.5f} "
            f"({row['cv_mse_std_before']:.5f}){'' if row['within_spread'] else '  OUTSIDE'}"
        )
    print(
        f"benchmark of {results['n_usable']} rows on {args.workers} workers: "
        f"{now['wall_s']:.1f} s now vs {before['wall_s']:.1f} s before "
        f"({results['wall_ratio']:.2f}× faster; fits {results['fits_ratio']:.2f}×); stage tail "
        f"{now['tail']['save_s']:.1f} s saving + {now['tail']['figures_s']:.1f} s figures; "
        f"load {load_start} -> {load_end}"
    )
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
