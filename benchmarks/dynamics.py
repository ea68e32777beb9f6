"""The validation sweep's real dynamics: the ways of stepping it, in one process.

Sweeps the default robot for N = 1..4 (``--segments``) through the paper's targets
(±``--limit`` in steps of ``--step``, ``--hold`` s each) in one process, as

* *stepped* (``--stepped``): every N in turn, each hold stepped with ``mj_step`` per
  recording interval (``Simulator._stepped``, the path before the rollout),
* *full holds*: each N in MuJoCo's C rollout, the N's on one thread per core, every
  hold stepped to its end (``settled_rad_per_s=None``: the sweep at f8676d5), and
* *now*: :func:`continuumlab.experiments.sweep.sweep` as it runs by default: as
  *full holds*, but a hold at rest (every joint slower than
  ``SETTLED_RAD_PER_S`` through a check) is recorded at that state to its end.

It checks that *stepped* and *full holds* give the same table bit for bit, reports
the largest change of any reached angle of *now* against *full holds* (the stated
tolerance), and the wall-time ratios with the load average at start and end (the
machine is shared: the ratio is the figure, not the seconds).

Usage: ``python benchmarks/dynamics.py [--json PATH] [--step 10] [--hold 1.5] [--stepped]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
import warnings

import numpy as np
import pandas as pd
from rich.console import Console
from rich.table import Table

from continuumlab.experiments.sweep import sweep
from continuumlab.robot import RobotDesign, Simulator


def _full_holds(run):  # type: ignore[no-untyped-def]
    """``Simulator.run`` that steps every hold to its end (the sweep before rest was recorded)."""

    def full(self, *args, **kw):  # type: ignore[no-untyped-def]
        kw.setdefault("settled_rad_per_s", None)
        return run(self, *args, **kw)

    return full


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the results to this JSON file")
    ap.add_argument("--segments", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--limit", type=float, default=90.0)
    ap.add_argument("--step", type=float, default=10.0)
    ap.add_argument("--hold", type=float, default=1.5)
    ap.add_argument("--rounds", type=int, default=1, help="alternations of the variants")
    ap.add_argument("--stepped", action="store_true", help="also time Python stepping in turn")
    args = ap.parse_args()
    load_start = os.getloadavg()
    design = RobotDesign.preset()
    kw = dict(segments=args.segments, limit_deg=args.limit, step_deg=args.step, hold_s=args.hold)
    variants = [("full holds", False, None, True), ("now", False, None, False)]
    if args.stepped:
        variants.insert(0, ("stepped", True, 1, True))
    times: dict[str, list[tuple[float, float]]] = {v[0]: [] for v in variants}
    frames = {}
    run = Simulator.run
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # the sweep's flagged holds
        for _ in range(args.rounds):  # alternating, so that a load change hits both
            for label, stepped, threads, full in variants:
                Simulator._stepped = stepped
                Simulator.run = _full_holds(run) if full else run  # type: ignore[method-assign]
                t0, c0 = time.perf_counter(), time.process_time()
                result = sweep(design, threads=threads, **kw)  # type: ignore[arg-type]
                times[label].append((time.perf_counter() - t0, time.process_time() - c0))
                frames[label] = result.frame
    Simulator._stepped = False
    Simulator.run = run  # type: ignore[method-assign]
    same = True
    if args.stepped:
        try:
            pd.testing.assert_frame_equal(frames["stepped"], frames["full holds"], check_exact=True)
        except AssertionError:
            same = False
    load_end = os.getloadavg()
    wall = {k: statistics.median(w for w, _ in v) for k, v in times.items()}
    cpu = {k: statistics.median(c for _, c in v) for k, v in times.items()}
    a, b = frames["now"], frames["full holds"]
    angles = [c for c in a.columns if c.endswith("_deg") and c != "target_deg"]
    change = float(np.nanmax(np.abs(a[angles].to_numpy() - b[angles].to_numpy())))
    # holds that come to rest move by what the rest left out; holds vibrating on the
    # cone (never at rest, converged False) end at another point of the same cycle
    rest = b["converged"].to_numpy(dtype=bool)
    by_rest = np.abs(a[angles].to_numpy() - b[angles].to_numpy()).max(axis=1)
    change_rest = float(np.nanmax(by_rest[rest], initial=0.0))
    change_vibrating = float(np.nanmax(by_rest[~rest], initial=0.0))
    tip_change = float(np.nanmax(np.abs(a["tip_error_mm"] - b["tip_error_mm"])))
    flags = ["converged", "at_bend_limit"]
    same_flags = bool((a[flags].to_numpy() == b[flags].to_numpy()).all())
    results = {
        "segments": args.segments,
        "holds_per_N": int(len(frames["now"]) / len(args.segments)),
        "step_deg": args.step,
        "hold_s": args.hold,
        "rounds": args.rounds,
        "cpu_count": os.cpu_count(),
        "full_holds_s": wall["full holds"],
        "rest_recorded_s": wall["now"],
        "speedup_vs_full_holds": wall["full holds"] / wall["now"],
        "full_holds_cpu_s": cpu["full holds"],
        "rest_recorded_cpu_s": cpu["now"],
        "cpu_ratio_vs_full_holds": cpu["full holds"] / cpu["now"],
        "max_angle_change_deg_vs_full_holds": change,
        "angle_columns_compared": angles,
        "holds_at_rest": int(rest.sum()),
        "holds_vibrating": int((~rest).sum()),
        "max_angle_change_deg_holds_at_rest": change_rest,
        "max_angle_change_deg_holds_vibrating": change_vibrating,
        "max_tip_error_change_mm_vs_full_holds": tip_change,
        "same_flags_as_full_holds": same_flags,
        "load_start": load_start,
        "load_end": load_end,
    }
    if args.stepped:
        results |= {
            "stepped_serial_s": wall["stepped"],
            "speedup_vs_stepped": wall["stepped"] / wall["now"],
            "stepped_equals_full_holds_bytes": same,
        }
    table = Table(title="Validation sweep's dynamics (default robot)")
    for col in ("N", "holds", *times, "speed-up", "CPU s", "largest change °"):
        table.add_column(col, justify="right")
    table.add_row(
        " ".join(map(str, args.segments)),
        str(results["holds_per_N"]),
        *(f"{wall[k]:.1f}" for k in times),
        f"{wall['full holds'] / wall['now']:.2f}×",
        f"{cpu['full holds']:.1f} / {cpu['now']:.1f}",
        f"{change:.1e}",
    )
    Console().print(table)
    Console().print(f"load average at start {load_start}, at end {load_end}")
    if args.json:
        from continuumlab.io import atomic_path

        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
