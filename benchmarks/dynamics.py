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
import time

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
    args = ap.parse_args()
    load_start = os.getloadavg()
    design = RobotDesign.preset()
    kw = dict(segments=args.segments, limit_deg=args.limit, step_deg=args.step, hold_s=args.hold)
    Simulator._stepped = True
    t0 = time.perf_counter()
    before = sweep(design, threads=1, **kw)  # type: ignore[arg-type]
    t_before = time.perf_counter() - t0
    Simulator._stepped = False
    t0 = time.perf_counter()
    now = sweep(design, **kw)  # type: ignore[arg-type]
    t_now = time.perf_counter() - t0
    same = True
    try:
        pd.testing.assert_frame_equal(before.frame, now.frame, check_exact=True)
    except AssertionError:
        same = False
    load_end = os.getloadavg()
    results = {
        "segments": args.segments,
        "holds_per_N": int(len(now.frame) / len(args.segments)),
        "hold_s": args.hold,
        "cpu_count": os.cpu_count(),
        "stepped_serial_s": t_before,
        "rollout_threads_s": t_now,
        "speedup": t_before / t_now,
        "same_bytes": same,
        "load_start": load_start,
        "load_end": load_end,
    }
    table = Table(title="Validation sweep's dynamics (default robot)")
    for col in ("N", "holds", "stepped, in turn s", "rollout, threads s", "speed-up", "same"):
        table.add_column(col, justify="right")
    table.add_row(
        " ".join(map(str, args.segments)),
        str(results["holds_per_N"]),
        f"{t_before:.1f}",
        f"{t_now:.1f}",
        f"{t_before / t_now:.2f}×",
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
