"""The benchmark stage on one dataset: this checkout against an earlier commit's, in one run.

Runs the stage's work (:func:`continuumlab.evaluate.benchmark.benchmark` with the
default zoo, all eight models, 5-fold CV by target and the held-out test share,
then the folder: leaderboard, saved models, figures) in fresh subprocesses,
alternating: this checkout's ``src`` and the ``src`` of ``--against`` (unpacked
with ``git archive``), on the same data, split and seeds. The commit's own code
runs for it (its defaults, its fitting and timing, its serial folder), so every
change since is in the ratio. For each model it reports the seconds of its
fits (final fit plus the folds, each on one thread), the epochs the networks
trained, the held-out test MSE and the CV MSE with its spread across folds,
and whether the new test MSE is within that spread of the old one; for the
whole stage the wall seconds of each (fits; folder), their ratios, and the load
average at the start and the end (the machine is shared: the ratio is the
figure, not the seconds).

Hyperparameter tuning is off by default (``[benchmark] tune = false``), so its
search spaces cost nothing here.

Usage::

    python benchmarks/benchmark_stage.py --data RUN/data.parquet [--against 55fd042]
        [--workers 2] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

#: The commit compared with: main when this session's work on issue 22 began.
BASE_COMMIT = "55fd042"


def one_stage(data: str, workers: int, seed: int, out: Path) -> dict[str, Any]:
    """The stage's work with whatever ``continuumlab`` is on the path: its seconds and scores."""
    from continuumlab.data.dataset import Dataset
    from continuumlab.evaluate.benchmark import benchmark
    from continuumlab.models.zoo import default_zoo

    ds = Dataset.load(data)
    start = time.perf_counter()
    board = benchmark(ds, default_zoo(seed=seed), seed=seed, workers=workers, progress=False)
    fits = time.perf_counter() - start
    start = time.perf_counter()
    try:  # this checkout: models and figures as jobs on the workers
        from continuumlab.report.benchmark_files import write_benchmark_folder

        write_benchmark_folder(board, out, workers=workers)
    except ImportError:  # before issue 22's jobs: the stage's serial folder
        from continuumlab.report.figures.models import write_benchmark_figures
        from continuumlab.report.tables import save_leaderboard

        save_leaderboard(board, out)
        write_benchmark_figures(board, out / "figures")
    folder = time.perf_counter() - start
    folds = int(board.info["folds"])
    models = {}
    for row in board.rows:
        name = row["model"]
        models[name] = {
            "final_fit_s": float(row["fit_seconds"]),
            "fold_fit_s": float(row["cv_fit_seconds"]),
            "fits_s": float(row["fit_seconds"]) + folds * float(row["cv_fit_seconds"]),
            "epochs": len(board.histories.get(name, {}).get("epoch", [])),
            "test_mse": float(row["mse"]),
            "cv_mse": float(row["cv_mse"]),
            "cv_mse_std": float(row["cv_mse_std"]),
            "mse_ratio_to_noise_floor": float(row["mse_ratio_to_noise_floor"]),
            "predict_us_single": float(row["predict_us_single"]),
        }
    return {
        "wall_s": fits + folder,
        "benchmark_s": fits,
        "fit_phase_s": float(board.info["fit_phase_seconds"]),
        "folder_s": folder,
        "n_usable": int(board.info["n_usable"]),
        "n_train": int(board.info["n_train"]),
        "n_test": int(board.info["n_test"]),
        "folds": folds,
        "noise_floor_mse": float(board.noise_floor_mse),
        "models": models,
    }


def _in_subprocess(src: Path, args: argparse.Namespace, out: Path) -> dict[str, Any]:
    env = dict(os.environ, PYTHONPATH=str(src), OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    env["MPLBACKEND"] = "Agg"
    result = out / "result.json"
    cmd = [sys.executable, __file__, "--data", args.data, "--workers", str(args.workers)]
    cmd += ["--seed", str(args.seed), "--one", str(out)]
    subprocess.run(cmd, check=True, env=env, capture_output=True)
    return json.loads(result.read_text(encoding="utf-8"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="a dataset (e.g. a seeded run's data.parquet)")
    ap.add_argument("--against", default=BASE_COMMIT)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json")
    ap.add_argument("--one", help=argparse.SUPPRESS)  # internal: one stage into this folder
    args = ap.parse_args()
    if args.one:
        out = Path(args.one)
        doc = one_stage(args.data, args.workers, args.seed, out / "benchmark")
        (out / "result.json").write_text(json.dumps(doc), encoding="utf-8")
        return

    from solver_ab import unpack

    here = Path(__file__).resolve().parent.parent / "src"
    load_start = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        old_src = unpack(args.against, Path(tmp) / "base")
        (Path(tmp) / "now").mkdir()
        (Path(tmp) / "before").mkdir()
        now = _in_subprocess(here, args, Path(tmp) / "now")
        before = _in_subprocess(old_src, args, Path(tmp) / "before")
    load_end = os.getloadavg()

    per_model = {}
    for name, old in before["models"].items():
        new = now["models"][name]
        spread = old["cv_mse_std"]
        per_model[name] = {
            "fits_ratio": old["fits_s"] / new["fits_s"] if new["fits_s"] > 0 else math.nan,
            "epochs_before": old["epochs"],
            "epochs_now": new["epochs"],
            "test_mse_before": old["test_mse"],
            "test_mse_now": new["test_mse"],
            "test_mse_change": new["test_mse"] - old["test_mse"],
            "cv_mse_before": old["cv_mse"],
            "cv_mse_now": new["cv_mse"],
            "cv_mse_std_before": spread,
            "within_spread": bool(abs(new["test_mse"] - old["test_mse"]) <= spread),
        }
    results = {
        "data": str(args.data),
        "against": args.against,
        "n_usable": now["n_usable"],
        "n_train": now["n_train"],
        "n_test": now["n_test"],
        "folds": now["folds"],
        "workers": args.workers,
        "cores": os.cpu_count(),
        "before": before,
        "now": now,
        "wall_ratio": before["wall_s"] / now["wall_s"],
        "benchmark_ratio": before["benchmark_s"] / now["benchmark_s"],
        "folder_ratio": before["folder_s"] / now["folder_s"],
        "fits_ratio": sum(m["fits_s"] for m in before["models"].values())
        / sum(m["fits_s"] for m in now["models"].values()),
        "per_model": per_model,
        "noise_floor_mse": now["noise_floor_mse"],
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
        f"benchmark stage on {results['n_usable']} rows, {args.workers} workers: "
        f"{now['wall_s']:.1f} s now ({now['benchmark_s']:.1f} fits + {now['folder_s']:.1f} "
        f"folder) vs {before['wall_s']:.1f} s ({before['benchmark_s']:.1f} + "
        f"{before['folder_s']:.1f}) at {args.against}: {results['wall_ratio']:.2f}× faster; "
        f"load {load_start} -> {load_end}"
    )
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
