"""Benchmark: the whole eight-model comparison on the default dataset, timed.

The default dataset is the paper's grid: 361 targets (yaw, pitch from -90 to 90
deg in steps of 10) x 5 repeats on the default robot (tensegrity spine, N = 4).
Sources, in order of preference:

* ``--data FILE``: a dataset collected before (``continuumlab collect``), the
  honest input and the fastest.
* default: collect it now with :func:`continuumlab.collection.collect.collect` on the
  default robot (the collection time is reported apart, not in ``total_seconds``);
  ``--save-data FILE`` keeps it for the next run.
* ``--synthetic``: no simulator at all; the same grid and repeats with the
  constant-curvature law plus a gravity-like sag and segment coupling, and the
  collector's default noise model. For when MuJoCo is not at hand.

Targets (issue 4): the benchmark (5-fold CV + final fit + timing of all eight
models) in under 60 s on 2 cores, and the best model's test MSE within 1.2x the
noise floor. ``total_seconds`` is wall time on this machine as it is; rerun on a
quiet machine for final numbers.

Scaling (issue 9): ``--scaling 1000,5000[,30000]`` runs only the eight-model
benchmark on a synthetic recording of 3 inputs (tip x, y, z) at each size and
prints seconds per model; the 30,000-row run takes minutes, so it is opt-in
(target: under 15 minutes on 2 cores).

Usage::

    python benchmarks/models.py [--data FILE | --synthetic] [--workers 2] [--json PATH]
    python benchmarks/models.py --scaling 1000,5000,30000 --json scaling.json
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path

# One thread per process: the pool gives the parallelism, and fit times stay single-thread.
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np

TARGET_SECONDS = 60.0
TARGET_RATIO = 1.2


def synthetic_dataset(step: float = 10.0, repeats: int = 5, seed: int = 0):
    """The default grid measured on an analytic robot with the collector's default noise.

    Lengths are the constant-curvature law (the paper's baseline) bent by a
    gravity-like sag that grows with the bend and a weak coupling of yaw and
    pitch; measured angles carry 0.1 deg noise and lengths 0.02 mm, like
    :class:`continuumlab.collection.noise.Noise`'s defaults. Repeats follow serpentine
    paths through the grid (trajectory = repeat), so the RNN has an order to read.
    """
    from continuumlab.data.dataset import Dataset
    from continuumlab.robot.constant_curvature import tendon_lengths

    rng = np.random.default_rng(seed)
    axis = np.arange(-90.0, 90.0 + step / 2, step)
    A, B = np.meshgrid(axis, axis, indexing="ij")
    for i in range(1, len(axis), 2):  # serpentine: neighbours along the path are neighbours
        A[i], B[i] = A[i][::-1], B[i][::-1]
    targets = np.c_[A.ravel(), B.ravel()]
    n = len(targets)
    rows = []
    for r in range(repeats):
        order = np.arange(n) if r % 2 == 0 else np.arange(n)[::-1]
        rows.append((targets[order], order, np.full(n, r), np.arange(n)))
    T = np.concatenate([t for t, *_ in rows])
    tid = np.concatenate([o for _, o, *_ in rows])
    traj = np.concatenate([tr for *_, tr, _ in rows])
    stp = np.concatenate([s for *_, s in rows])
    a, b = np.radians(T[:, 0]), np.radians(T[:, 1])
    # What the robot needs beyond the baseline (mm): sag that grows with the bend, coupling.
    L = (
        tendon_lengths(T)
        + np.c_[
            4.0 * np.sin(a) ** 2 - 1.5 * np.sin(b) ** 2,
            -2.0 * np.sin(a) ** 2 + 2.5 * np.sin(a) * np.sin(b),
            -2.0 * np.sin(a) ** 2 - 2.5 * np.sin(a) * np.sin(b),
        ]
    )
    X = T + rng.normal(0.0, 0.1, T.shape)
    Y = L + rng.normal(0.0, 0.02, L.shape)
    repeat = np.empty(len(T), dtype=int)
    repeat[np.argsort(tid, kind="stable")] = np.tile(np.arange(repeats), n)
    meta = {
        "source": "synthetic (benchmarks/models.py)",
        "noise": {"angle_deg": 0.1, "length_mm": 0.02},
    }
    return Dataset.from_arrays(
        X, Y, target_id=tid, repeat=repeat, trajectory=traj, step=stp, meta=meta
    )


def scaling_dataset(n_rows: int, readings: int = 5, seed: int = 0):
    """A real robot's recording at any size: tip x, y, z (mm) -> 3 tendon lengths (mm).

    ``n_rows / readings`` poses on a smooth workspace cap, each read ``readings``
    times by a tracker with 0.05 mm noise (the repeats), lengths from a
    constant-curvature-like map with a sag term and 0.02 mm noise; every pass
    over the poses is one trajectory, so the RNN has an order to read. Three
    inputs, as in the issue's 30,250-row motion-capture dataset.
    """
    from continuumlab.data.dataset import Dataset

    rng = np.random.default_rng(seed)
    n_poses = max(n_rows // readings, 10)
    yaw, pitch = rng.uniform(-60, 60, (2, n_poses))
    a, b = np.radians(yaw), np.radians(pitch)
    length = 200.0
    tip = np.c_[length * np.sin(a) * 0.7, -length * np.sin(b) * 0.7, length * np.cos(a) * np.cos(b)]
    lengths = np.c_[
        yaw / 1.5 + 3 * np.sin(a) ** 2,
        pitch / 1.732 - yaw / 3 + 2 * np.sin(a) * np.sin(b),
        -pitch / 1.732 - yaw / 3 - 2 * np.sin(b) ** 2,
    ]
    X = np.tile(tip, (readings, 1)) + rng.normal(0, 0.05, (n_poses * readings, 3))
    Y = np.tile(lengths, (readings, 1)) + rng.normal(0, 0.02, (n_poses * readings, 3))
    pose = np.tile(np.arange(n_poses), readings)
    return Dataset.from_arrays(
        X[:n_rows],
        Y[:n_rows],
        target_id=pose[:n_rows],
        trajectory=np.repeat(np.arange(readings), n_poses)[:n_rows],
        step=np.tile(np.arange(n_poses), readings)[:n_rows],
        inputs=("x_mm", "y_mm", "z_mm"),
        meta={"source": f"synthetic scaling dataset, {n_rows} rows"},
    )


def scaling_table(rows: list[int], workers: int, seed: int, folds: int, console) -> dict:
    """Seconds per model (final fit + CV fits) and in all, for each dataset size."""
    from rich.table import Table

    from continuumlab.evaluate.benchmark import benchmark
    from continuumlab.models.zoo import MODEL_NAMES, default_zoo

    out: dict[str, dict] = {}
    table = Table(title=f"Scaling: 8 models, {folds}-fold CV + final fit, {workers} workers")
    table.add_column("rows", justify="right")
    for name in MODEL_NAMES:
        table.add_column(name, justify="right")
    table.add_column("total [s]", justify="right")
    for n in rows:
        ds = scaling_dataset(n, seed=seed)
        start = time.perf_counter()
        board = benchmark(ds, default_zoo(seed=seed), folds=folds, seed=seed, workers=workers)
        total = time.perf_counter() - start
        frame = board.to_frame()
        per = {
            m: float(frame.loc[m, "fit_seconds"] + folds * frame.loc[m, "cv_fit_seconds"])
            for m in frame.index
        }
        out[str(n)] = {
            "total_seconds": total,
            "model_seconds": per,
            "test_mse": {m: float(frame.loc[m, "mse"]) for m in frame.index},
            "skipped": board.skipped,
            "notes": board.notes,
            "load_average": os.getloadavg()[0],
        }
        table.add_row(
            str(n),
            *[f"{per[m]:.3g}" if m in per else "skipped" for m in MODEL_NAMES],
            f"{total:.1f}",
        )
        console.print(f"{n} rows done in {total:.1f} s; notes:", *board.notes, sep="\n  ")
    table.caption = "seconds of fitting per model (one thread each), summed over its 6 fits"
    console.print(table)
    return out


def collected_dataset(workers: int, seed: int = 0):
    """The default grid collected on the default robot (tensegrity spine, N = 4)."""
    from continuumlab.collection.collect import collect
    from continuumlab.collection.designs import GridDesign
    from continuumlab.robot.design import RobotDesign
    from continuumlab.robot.simulator import Simulator

    sim = Simulator(RobotDesign.preset("tensegrity-spine", segments=4))
    return collect(sim, GridDesign(step_deg=10), repeats=5, seed=seed, workers=workers)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    source = parser.add_mutually_exclusive_group()
    source.add_argument("--data", type=Path, help="dataset file (Parquet from collect, or CSV)")
    source.add_argument("--synthetic", action="store_true", help="analytic robot, no simulator")
    parser.add_argument("--save-data", type=Path, help="keep the collected dataset here")
    parser.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    parser.add_argument("--folds", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--models", default="", help="comma-separated subset (default all)")
    parser.add_argument("--out", type=Path, help="also write the leaderboard files and figures")
    parser.add_argument("--json", type=Path, help="write the figures of merit as JSON")
    parser.add_argument(
        "--reference",
        action="store_true",
        help="also run with 1 worker in this process and report the speed-up (doubles the time)",
    )
    parser.add_argument(
        "--scaling",
        default="",
        help="only the scaling table, at these row counts (e.g. 1000,5000 or 1000,5000,30000; "
        "30000 takes minutes)",
    )
    args = parser.parse_args(argv)

    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    from continuumlab.data.dataset import Dataset
    from continuumlab.evaluate.benchmark import benchmark
    from continuumlab.io import atomic_path
    from continuumlab.models.zoo import default_zoo

    console = Console(width=max(100, shutil.get_terminal_size().columns))
    if args.scaling:
        rows = [int(r) for r in args.scaling.split(",") if r.strip()]
        scaling = scaling_table(rows, args.workers, args.seed, args.folds, console)
        if args.json:
            with atomic_path(args.json) as tmp:
                tmp.write_text(json.dumps({"scaling": scaling}, indent=2) + "\n")
        return 0
    collect_seconds = None
    start = time.perf_counter()
    if args.data:
        ds = Dataset.load(args.data)
        source_name = str(args.data)
    elif args.synthetic:
        ds = synthetic_dataset(seed=args.seed)
        source_name = "synthetic"
    else:
        console.print("collecting the default dataset (361 targets x 5 repeats, N = 4) ...")
        ds = collected_dataset(args.workers, seed=args.seed)
        collect_seconds = time.perf_counter() - start
        source_name = "collected (tensegrity-spine, N = 4, grid step 10, 5 repeats)"
        if args.save_data:
            ds.save(args.save_data)

    names = [n.strip() for n in args.models.split(",") if n.strip()] or None
    zoo = default_zoo(seed=args.seed, names=names)
    start = time.perf_counter()
    load_before = os.getloadavg()[0]
    board = benchmark(ds, zoo, folds=args.folds, seed=args.seed, workers=args.workers)
    total = time.perf_counter() - start
    load_after = os.getloadavg()[0]
    serial_seconds = None
    if args.reference:
        start = time.perf_counter()
        benchmark(ds, zoo, folds=args.folds, seed=args.seed, workers=1, progress=False)
        serial_seconds = time.perf_counter() - start

    frame = board.to_frame()
    table = Table(title=f"{len(frame)} models, {args.folds}-fold CV, {len(ds)} rows: {source_name}")
    columns = ("model", "test MSE", "× floor", "CV MSE", "fit", "CV fit", "batch", "query")
    for col in columns:
        table.add_column(Text(col), justify="left" if col == "model" else "right", no_wrap=True)
    for name, r in frame.iterrows():
        table.add_row(
            name,
            f"{r['mse']:.4g}",
            f"{r['mse_ratio_to_noise_floor']:.3g}",
            f"{r['cv_mse']:.3g} ± {r['cv_mse_std']:.2g}",
            f"{r['fit_seconds']:.3g}",
            f"{r['cv_fit_seconds']:.3g}",
            f"{r['predict_us_per_sample']:.3g}",
            f"{r['predict_us_single']:.3g}",
        )
    table.caption = "MSE in mm²; fit times in s (one thread); batch: µs/sample; query: µs/call"
    console.print(table)
    best_ratio = float(frame.loc[board.best, "mse_ratio_to_noise_floor"])
    floor = board.noise_floor_mse
    floor_txt = "no noise floor (no repeats)" if floor is None else f"noise floor {floor:.4g} mm²"
    console.print(
        f"best (by CV): {board.best}, test MSE {frame.loc[board.best, 'mse']:.4g} mm² = "
        f"{best_ratio:.3f} x {floor_txt} (target <= {TARGET_RATIO}); "
        f"total {total:.1f} s with {args.workers} workers on {os.cpu_count()} CPUs "
        f"(target < {TARGET_SECONDS:.0f} s)"
    )
    if serial_seconds is not None:
        console.print(
            f"reference: {serial_seconds:.1f} s with 1 worker; speed-up "
            f"{serial_seconds / total:.2f}x with {args.workers}"
        )
    console.print(
        f"load average (1 min) {load_before:.1f} before, {load_after:.1f} after: "
        "above 0 means other work shared the CPUs; re-measure on a quiet machine"
    )
    for note in board.notes:
        console.print(f"note: {note}", markup=False)
    if args.out:
        from continuumlab.report.figures.models import write_benchmark_figures

        board.save(args.out)
        write_benchmark_figures(board, args.out / "figures")

    result = {
        "total_seconds": total,
        "reference_serial_seconds": serial_seconds,
        "speedup_vs_serial": None if serial_seconds is None else serial_seconds / total,
        "load_average_before": load_before,
        "load_average_after": load_after,
        "sum_final_fit_seconds": float(frame["fit_seconds"].sum()),
        "best": board.best,
        "best_ratio_to_noise_floor": best_ratio if np.isfinite(best_ratio) else None,
        "best_test_mse": float(frame.loc[board.best, "mse"]),
        "noise_floor_mse": floor,
        "target_seconds": TARGET_SECONDS,
        "target_ratio": TARGET_RATIO,
        "meets_time": total < TARGET_SECONDS,
        "meets_accuracy": bool(best_ratio <= TARGET_RATIO),
        "data": source_name,
        "collect_seconds": collect_seconds,
        "rows": len(ds),
        "usable_rows": board.info["n_usable"],
        "targets": board.info["n_targets"],
        "folds": args.folds,
        "workers": args.workers,
        "cpu_count": os.cpu_count(),
        "notes": board.notes,
        "models": {
            name: {
                "test_mse": float(r["mse"]),
                "mse_ratio_to_noise_floor": float(r["mse_ratio_to_noise_floor"]),
                "cv_mse": float(r["cv_mse"]),
                "fit_seconds": float(r["fit_seconds"]),
                "cv_fit_seconds": float(r["cv_fit_seconds"]),
                "predict_us_per_sample": float(r["predict_us_per_sample"]),
                "predict_us_single": float(r["predict_us_single"]),
            }
            for name, r in frame.iterrows()
        },
    }
    if args.json:
        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
