"""The closed loop of ``run``: this checkout against an earlier commit, in fresh processes.

The closed loop drives some two dozen controllers (the baseline, the models, their
polynomials and compact forms) to the same ~100 targets on ``workers`` local
processes. Three changes are timed together here: every controller's commands
settle in one map over the workers (before: one short map per controller, a
98-target map being one chunk of 64 and one of 34); each distinct command settles
once; and the workers' side lives in a module that imports only the robot layer
(before: a worker starting up imported the closed loop's module, and with it torch
and scikit-learn, for a reference solve of 0.4 CPU s). Each round runs the same
closed loop (N = 2, the quick run's 98 targets, 26 controllers: the baseline
scaled and offset; ``--workers`` processes started fresh, as a stage of ``run``
starts them) once with this checkout's ``src`` and once with the ``src`` of
``--against`` (unpacked with ``git archive``), each in a fresh interpreter,
alternating; the tables must be the same bytes. Printed: the median of each, their
ratio, the load average at start and end.

Usage: ``python benchmarks/closed_loop_batch.py [--against 55fd042] [--rounds 3]
[--workers 2] [--json PATH]``
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from solver_ab import run_snippet, unpack

#: The commit before this session's closed-loop changes.
BASE_COMMIT = "55fd042"

#: Run in the subprocess: the closed loop from a cold start, timed; the table's hash.
_SNIPPET = r"""
import hashlib, json, sys, time
import numpy as np
from continuumlab.controllers import DecoupledTransferFunction
from continuumlab.experiments.closed_loop import closed_loop
from continuumlab.experiments.targets import validation_targets
from continuumlab.robot import RobotDesign, Simulator
workers, n_ctrl = int(sys.argv[1]), int(sys.argv[2])
sim = Simulator(RobotDesign.preset(segments=2))
base = DecoupledTransferFunction()
def make(s, o):
    return lambda t: s * np.asarray(base(np.asarray(t) + o))
ctrls = {f"c{k}": make(1.0 + 0.01 * k, np.array([0.2 * k, -0.1 * k])) for k in range(n_ctrl)}
targets = validation_targets(None, None, n=20, draws=3, limit_deg=90.0, step_deg=10.0)
t0 = time.perf_counter()
res = closed_loop(sim, ctrls, targets, timing=False, workers=workers)
seconds = time.perf_counter() - t0
digest = hashlib.sha256(res.per_target.to_csv().encode()).hexdigest()
print(json.dumps({"seconds": seconds, "sha256": digest, "targets": len(targets.targets)}))
"""


def _time(src: Path, workers: int, n_ctrl: int) -> dict:
    return run_snippet(src, _SNIPPET, workers, n_ctrl)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", default=BASE_COMMIT)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--controllers", type=int, default=26)
    ap.add_argument("--json")
    args = ap.parse_args()
    here = Path(__file__).resolve().parent.parent / "src"
    load_start = os.getloadavg()
    new, old = [], []
    with tempfile.TemporaryDirectory() as tmp:
        old_src = unpack(args.against, Path(tmp))
        for _ in range(args.rounds):
            old.append(_time(old_src, args.workers, args.controllers))
            new.append(_time(here, args.workers, args.controllers))
    same = {r["sha256"] for r in new + old}
    s_new = statistics.median(r["seconds"] for r in new)
    s_old = statistics.median(r["seconds"] for r in old)
    out = {
        "against": args.against,
        "segments": 2,
        "workers": args.workers,
        "controllers": args.controllers,
        "targets": new[0]["targets"],
        "settles": args.controllers * new[0]["targets"],
        "seconds": s_new,
        "against_seconds": s_old,
        "ratio": s_old / s_new,
        "seconds_per_round": [r["seconds"] for r in new],
        "against_seconds_per_round": [r["seconds"] for r in old],
        "same_table": len(same) == 1,
        "load_start": list(load_start),
        "load_end": list(os.getloadavg()),
    }
    print(json.dumps(out, indent=2))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
