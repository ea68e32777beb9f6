"""Benchmark: collecting the default dataset, serially and on 2 worker processes.

The default dataset is the paper's grid, 361 targets (yaw, pitch from -90 to 90
deg in steps of 10) x 5 repeats, on the default robot (tensegrity spine, N = 4).
Every target costs an inverse solve (a few settles); without tendon friction the
repeats reuse it and only add noise. The reference, measured in the same run, is
the simulator's own ``settle_many`` rate on the baseline commands of the same
targets: ``collection_cost_settles_per_target`` says how many plain settles the
whole collection is worth per target, whatever the machine's speed.

Target (issue 3): the default dataset in under 30 s on 2 cores. Timings are wall
time on this machine as it is (shared, noisy); rerun on a quiet one for final
numbers.

Usage::

    python benchmarks/collect.py [--segments 4] [--step 10] [--repeats 5] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import pandas as pd

TARGET_SECONDS = 30.0


def main(argv: list[str] | None = None) -> int:
    from rich.console import Console
    from rich.table import Table

    from continuumlab.collection.collect import BASELINE, collect
    from continuumlab.collection.designs import GridDesign
    from continuumlab.io import atomic_path
    from continuumlab.robot.design import RobotDesign
    from continuumlab.robot.simulator import Simulator

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, default=4)
    ap.add_argument("--step", type=float, default=10.0, help="grid step [deg]")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--json", help="write the figures of merit to this JSON file")
    args = ap.parse_args(argv)

    design = RobotDesign.preset("tensegrity-spine", segments=args.segments)
    sim = Simulator(design)
    doe = GridDesign(step_deg=args.step)
    targets = doe.targets()
    n_samples = len(targets) * args.repeats

    # Reference: plain settles of the baseline commands, the simulator's raw speed.
    sim.settle_many(targets[:4] @ BASELINE.T)  # warm up
    t0 = time.perf_counter()
    sim.settle_many(targets @ BASELINE.T)
    settle_rate = len(targets) / (time.perf_counter() - t0)

    runs = {}
    for workers in (1, 2):
        t0 = time.perf_counter()
        ds = collect(sim, doe, repeats=args.repeats, seed=0, workers=workers, progress=False)
        runs[workers] = (time.perf_counter() - t0, ds)
    (t1, ds1), (t2, ds2) = runs[1], runs[2]
    same = ds1.frame.equals(ds2.frame)
    pd.testing.assert_frame_equal(ds1.frame, ds2.frame, check_exact=True)
    summary = ds1.summary()
    results = {
        "segments": args.segments,
        "targets": len(targets),
        "repeats": args.repeats,
        "samples": n_samples,
        "serial_seconds": t1,
        "workers2_seconds": t2,
        "samples_per_s_serial": n_samples / t1,
        "samples_per_s_workers2": n_samples / t2,
        "workers2_speedup": t1 / t2,
        "settle_many_per_s_reference": settle_rate,
        "settles_per_target_inverse_solve": ds1.meta["solver"]["settles_per_target"],
        "collection_cost_settles_per_target": t1 * settle_rate / len(targets),
        "reachable_share": summary["reachable_share"],
        "parallel_equals_serial": bool(same),
        "target_seconds": TARGET_SECONDS,
        "meets_target": bool(min(t1, t2) < TARGET_SECONDS),
        "cpu_count": os.cpu_count(),
    }
    title = f"Collecting the default dataset (N = {args.segments}, {n_samples} samples)"
    table = Table(title=title)
    table.add_column("run")
    table.add_column("seconds", justify="right")
    table.add_column("samples/s", justify="right")
    table.add_row("serial (one process)", f"{t1:.1f}", f"{n_samples / t1:.0f}")
    table.add_row("2 worker processes", f"{t2:.1f}", f"{n_samples / t2:.0f}")
    table.add_row("reference: plain settle_many", "", f"{settle_rate:.0f} settles/s")
    Console().print(table)
    Console().print(
        f"inverse solve: {results['settles_per_target_inverse_solve']:.2f} settles per target; "
        f"whole collection worth {results['collection_cost_settles_per_target']:.2f} plain "
        f"settles per target; reachable {summary['reachable_share']:.1%}; "
        f"parallel == serial: {same}; target < {TARGET_SECONDS:g} s: "
        f"{'met' if results['meets_target'] else 'NOT met'}"
    )
    if args.json:
        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(results, indent=2, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
