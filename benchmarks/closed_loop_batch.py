"""Closed-loop settles: one batch for every controller against one map per controller.

The closed loop of ``run`` drives some two dozen controllers (the baseline, the
models, their polynomials and compact forms) to the same ~100 targets. Before
this change every controller's commands were a map of their own over the
workers (a 98-target map is one chunk of 64 and one of 34: one worker idles half
the time, and every map pays the pool's round trip); now all the commands are
one map. Both are timed here in one process, alternating, on the run's robot
and targets (``--quick``: N = 2, the quick run's 98 targets; 26 controllers,
the baseline scaled and offset), with the tables checked identical byte for
byte and the load average at start and end. The old method is selected by
passing the simulator as a user-given pose source (``measure``), which
:func:`~continuumlab.experiments.closed_loop.closed_loop` calls per controller,
as it did every time before.

Usage: ``python benchmarks/closed_loop_batch.py [--segments 2] [--workers 2]
[--controllers 26] [--rounds 2] [--json PATH]``
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

from continuumlab.controllers import DecoupledTransferFunction
from continuumlab.experiments.closed_loop import MappedPoseSource, closed_loop
from continuumlab.experiments.targets import validation_targets
from continuumlab.robot import RobotDesign, Simulator


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--segments", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--controllers", type=int, default=26)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--json")
    args = ap.parse_args()
    load_start = os.getloadavg()
    sim = Simulator(RobotDesign.preset(segments=args.segments))
    base = DecoupledTransferFunction()
    controllers = {
        f"c{k}": (lambda s, o: lambda t: s * np.asarray(base(np.asarray(t) + o)))(
            1.0 + 0.01 * k, np.array([0.2 * k, -0.1 * k])
        )
        for k in range(args.controllers)
    }
    targets = validation_targets(None, None, n=20, draws=3, limit_deg=90.0, step_deg=10.0)
    ref = closed_loop(sim, {"c0": controllers["c0"]}, targets, timing=False).reference
    common = dict(timing=False, reference=ref, workers=args.workers)
    closed_loop(sim, controllers, targets, **common)  # the pool started and warm
    old_s, new_s = [], []
    for _ in range(args.rounds):
        t0 = time.perf_counter()
        per = closed_loop(
            sim,
            controllers,
            targets,
            measure=MappedPoseSource(sim, args.workers),
            stroke_mm=sim.design.max_stroke_mm,
            **common,
        )
        old_s.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        joined = closed_loop(sim, controllers, targets, **common)
        new_s.append(time.perf_counter() - t0)
        pd.testing.assert_frame_equal(joined.per_target, per.per_target, check_exact=True)
    out = {
        "segments": args.segments,
        "workers": args.workers,
        "controllers": args.controllers,
        "targets": len(targets.targets),
        "settles": args.controllers * len(targets.targets),
        "per_controller_seconds": old_s,
        "batched_seconds": new_s,
        "ratio": min(old_s) / min(new_s),
        "same_table": True,
        "load_start": list(load_start),
        "load_end": list(os.getloadavg()),
    }
    print(json.dumps(out, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
