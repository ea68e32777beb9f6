"""The validation sweep's real dynamics: C rollout on threads vs Python stepping in turn.

Sweeps the default robot for N = 1..4 (``--segments``) through the paper's targets
(±``--limit`` in steps of ``--step``, ``--hold`` s each) twice in one process:

* *before*: every N in turn, each hold stepped with ``mj_step`` per recording
  interval (``Simulator._stepped``, the path before the rollout), and
* *now*: :func:`continuumlab.experiments.sweep.sweep` as it runs by default: each N
  stepped in MuJoCo's C rollout, the N's on one thread per core.

It checks the two give the same table bit for bit and reports the wall-time ratio
with the load average at start and end (the machine is shared: the ratio is the
figure, not the seconds).

Usage: ``python benchmarks/dynamics.py [--json PATH] [--step 30] [--hold 1.5]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
import warnings

import pandas as pd
from rich.console import Console
from rich.table import Table

from continuumlab.experiments.sweep import sweep
from continuumlab.robot import RobotDesign, Simulator


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the results to this JSON file")
    ap.add_argument("--segments", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--limit", type=float, default=90.0)
    ap.add_argument("--step", type=float, default=30.0)
    ap.add_argument("--hold", type=float, default=1.5)
    ap.add_argument("--rounds", type=int, default=1, help="alternations of the two")
    args = ap.parse_args()
    load_start = os.getloadavg()
    design = RobotDesign.preset()
    kw = dict(segments=args.segments, limit_deg=args.limit, step_deg=args.step, hold_s=args.hold)
    times: dict[str, list[tuple[float, float]]] = {"before": [], "now": []}
    frames = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the sweep's flagged holds
        for _ in range(args.rounds):  # alternating, so that a load change hits both
            for label, stepped, threads in (("before", True, 1), ("now", False, None)):
                Simulator._stepped = stepped
                t0, c0 = time.perf_counter(), time.process_time()
                result = sweep(design, threads=threads, **kw)  # type: ignore[arg-type]
                times[label].append((time.perf_counter() - t0, time.process_time() - c0))
                frames[label] = result.frame
    Simulator._stepped = False
    same = True
    try:
        pd.testing.assert_frame_equal(frames["before"], frames["now"], check_exact=True)
    except AssertionError:
        same = False
    load_end = os.getloadavg()
    t_before = statistics.median(w for w, _ in times["before"])
    t_now = statistics.median(w for w, _ in times["now"])
    cpu_before = statistics.median(c for _, c in times["before"])
    cpu_now = statistics.median(c for _, c in times["now"])
    results = {
        "segments": args.segments,
        "holds_per_N": int(len(frames["now"]) / len(args.segments)),
        "hold_s": args.hold,
        "rounds": args.rounds,
        "cpu_count": os.cpu_count(),
        "stepped_serial_s": t_before,
        "rollout_threads_s": t_now,
        "speedup": t_before / t_now,
        "stepped_serial_cpu_s": cpu_before,
        "rollout_threads_cpu_s": cpu_now,
        "cpu_ratio": cpu_before / cpu_now,
        "same_bytes": same,
        "load_start": load_start,
        "load_end": load_end,
    }
    table = Table(title="Validation sweep's dynamics (default robot)")
    columns = ("N", "holds", "stepped in turn s", "threads s", "speed-up", "CPU s", "same")
    for col in columns:
        table.add_column(col, justify="right")
    table.add_row(
        " ".join(map(str, args.segments)),
        str(results["holds_per_N"]),
        f"{t_before:.1f}",
        f"{t_now:.1f}",
        f"{t_before / t_now:.2f}×",
        f"{cpu_before:.1f} / {cpu_now:.1f}",
        str(same),
    )
    Console().print(table)
    Console().print(f"load average at start {load_start}, at end {load_end}")
    if args.json:
        from continuumlab.io import atomic_path

        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
