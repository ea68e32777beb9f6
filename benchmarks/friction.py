"""Benchmark: does a history-aware model (the RNN) win on data with tendon friction?

With capstan friction the lengths that hold a target depend on how the robot got
there (hysteresis), so a model that reads the path (the RNN) can, in principle,
beat the history-free ones (RF, GB, Lasso, Ridge, SVR, GPR, BNN). This script
collects the same trajectory dataset twice through the public API, on the
``tensegrity-spine-friction`` robot and on the frictionless default robot (the
reference run, same process, same targets, paths, noise and seed), runs the
existing eight-model benchmark on each, and reports every model's test MSE, its
ratio to the noise floor, and whether the RNN beats the best history-free model.

Usage::

    python benchmarks/friction.py [--segments 4] [--step 15] [--repeats 4]
                                  [--workers 2] [--json PATH]

Timings and collection times on a shared machine are pessimistic; the test MSEs
do not depend on the load.
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np
from rich.console import Console
from rich.table import Table

HISTORY_AWARE = ("RNN",)


def run(preset: str, args: argparse.Namespace) -> dict:
    """Collect the trajectory dataset on ``preset`` and benchmark the zoo on it."""
    from continuumlab.collection.collect import collect
    from continuumlab.collection.designs import TrajectoryDesign
    from continuumlab.evaluate.benchmark import benchmark
    from continuumlab.models.zoo import default_zoo
    from continuumlab.robot import RobotDesign, Simulator

    sim = Simulator(RobotDesign.preset(preset, segments=args.segments))
    design = TrajectoryDesign(step_deg=args.step, order="serpentine", seed=args.seed)
    t0 = time.perf_counter()
    data = collect(
        sim,
        design,
        repeats=args.repeats,
        seed=args.seed,
        workers=args.workers,
        progress=False,
        approach="path",  # each target approached from the previous one on its path
    )
    collect_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    board = benchmark(
        data, default_zoo(seed=args.seed), seed=args.seed, workers=args.workers, progress=False
    )
    bench_s = time.perf_counter() - t0
    frame = board.to_frame()
    models = {
        str(name): {
            "test_mse": float(r["mse"]),
            "mse_ratio_to_noise_floor": float(r["mse_ratio_to_noise_floor"]),
        }
        for name, r in frame.iterrows()
    }
    free = {k: v for k, v in models.items() if k not in HISTORY_AWARE}
    best_free = min(free, key=lambda k: free[k]["test_mse"])
    rnn = models.get("RNN", {}).get("test_mse", float("nan"))
    return {
        "preset": preset,
        "rows": len(data),
        "collect_seconds": collect_s,
        "benchmark_seconds": bench_s,
        "noise_floor_mse": board.noise_floor_mse,
        "models": models,
        "best_history_free": best_free,
        "best_history_free_mse": free[best_free]["test_mse"],
        "rnn_mse": rnn,
        "rnn_beats_history_free": bool(rnn < free[best_free]["test_mse"]),
        "notes": list(board.notes),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, default=4)
    ap.add_argument("--step", type=float, default=15.0, help="grid step of the targets, deg")
    ap.add_argument("--repeats", type=int, default=4)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", help="write the results to this JSON file")
    args = ap.parse_args()
    results = {p: run(p, args) for p in ("tensegrity-spine-friction", "tensegrity-spine")}
    table = Table(title=f"Test MSE [mm²], trajectory data, N = {args.segments}")
    table.add_column("model")
    for p in results:
        table.add_column(p, justify="right")
        table.add_column("× floor", justify="right")
    names = list(results["tensegrity-spine-friction"]["models"])
    for name in names:
        cells = []
        for p in results:
            m = results[p]["models"].get(name, {})
            cells += [
                f"{m.get('test_mse', float('nan')):.4g}",
                f"{m.get('mse_ratio_to_noise_floor', float('nan')):.3g}",
            ]
        table.add_row(name, *cells)
    console = Console()
    console.print(table)
    for p, r in results.items():
        floor = r["noise_floor_mse"]
        console.print(
            f"{p}: {r['rows']} rows (collected in {r['collect_seconds']:.0f} s), noise floor "
            f"{floor if floor is None else f'{floor:.4g}'} mm²; RNN {r['rnn_mse']:.4g} vs best "
            f"history-free {r['best_history_free']} {r['best_history_free_mse']:.4g}: RNN "
            f"{'beats' if r['rnn_beats_history_free'] else 'does not beat'} them"
        )
    if args.json:
        from continuumlab.io import atomic_path

        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(results, indent=2, default=float))


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
