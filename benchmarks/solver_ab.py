"""Static solves per second of this checkout's solver against an earlier commit's, in one run.

The machine is shared, so absolute rates move by 2× between runs; this script
times both solvers in the same run, alternating them (``--rounds`` times each,
the median counted), each in a fresh subprocess on the same commands: this
checkout's ``src`` and the ``src`` of ``--against`` (a commit, unpacked with
``git archive`` into a temporary folder). It reports the ratio, the largest
change of any tip angle between the two, and the load average at start and end.

``--profile`` adds, for this checkout's solver, what one solve costs: Newton
iterations, kinematics passes (``mj_kinematics`` + ``mj_tendon``), line-search
trials, active-set solves and the share of the time in each piece (cProfile),
and a warm start along a 1° path against the cold starts (:func:`warm_start`).

Usage: ``python benchmarks/solver_ab.py [--against b74963b] [--segments 4] [--n 200]
[--profile] [--json PATH]`` (also used by benchmarks/simulator.py).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path

#: The commit before issue 22's solver changes: "today's method".
BASE_COMMIT = "b74963b"

#: Run in the subprocess: settle the commands, print the rate and the angles.
_SNIPPET = r"""
import json, sys, time
import numpy as np
from continuumlab.controllers import DecoupledTransferFunction
from continuumlab.robot import RobotDesign, Simulator
N, n = int(sys.argv[1]), int(sys.argv[2])
L = DecoupledTransferFunction()(np.random.default_rng(0).uniform(-90, 90, (n, 2)))
sim = Simulator(RobotDesign.preset(segments=N), threads=1)
sim.settle_many(L[:4])
t0, c0 = time.perf_counter(), time.process_time()
poses = sim.settle_many(L)
rate = n / (time.perf_counter() - t0)
cpu_rate = n / (time.process_time() - c0)
print(json.dumps({"rate": rate, "cpu_rate": cpu_rate, "angles": poses.angles.tolist(),
                  "converged": poses.converged.tolist(), "iterations": float(poses.steps.mean())}))
"""


def unpack(commit: str, into: Path) -> Path:
    """``src`` of ``commit`` unpacked into ``into``; returns the folder to put on PYTHONPATH."""
    root = Path(__file__).resolve().parent.parent
    blob = subprocess.run(
        ["git", "-C", str(root), "archive", "--format=tar", commit, "src"],
        check=True,
        capture_output=True,
    ).stdout
    with tarfile.open(fileobj=BytesIO(blob)) as tar:
        tar.extractall(into, filter="data")
    return into / "src"


def run_snippet(src: Path, snippet: str, *args: object) -> dict:
    """Run ``snippet`` in a fresh interpreter on the package at ``src`` (one thread per
    library); the JSON object its last line prints."""
    env = dict(os.environ, PYTHONPATH=str(src), OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    out = subprocess.run(
        [sys.executable, "-c", snippet, *map(str, args)],
        check=True,
        capture_output=True,
        text=True,
        env=env,
    ).stdout
    return json.loads(out.strip().splitlines()[-1])


def _time(src: Path, segments: int, n: int) -> dict:
    return run_snippet(src, _SNIPPET, segments, n)


def compare(segments: int, n: int, against: str = BASE_COMMIT, rounds: int = 3) -> dict:
    """Rates (median of ``rounds``) of both solvers, their ratio and the angle change."""
    here = Path(__file__).resolve().parent.parent / "src"
    load_start = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        old_src = unpack(against, Path(tmp))
        new, old = [], []
        for _ in range(rounds):
            old.append(_time(old_src, segments, n))
            new.append(_time(here, segments, n))
    import numpy as np

    diff = float(np.abs(np.array(new[0]["angles"]) - np.array(old[0]["angles"])).max())
    r_new = statistics.median(r["rate"] for r in new)
    r_old = statistics.median(r["rate"] for r in old)
    c_new = statistics.median(r["cpu_rate"] for r in new)
    c_old = statistics.median(r["cpu_rate"] for r in old)
    return {
        "segments": segments,
        "n": n,
        "against": against,
        "solves_per_s": r_new,
        "against_solves_per_s": r_old,
        "ratio": r_new / r_old,
        "ratios_per_round": [a["rate"] / b["rate"] for a, b in zip(new, old, strict=True)],
        # CPU time is less sensitive than wall time to other jobs on the machine
        "solves_per_cpu_s": c_new,
        "against_solves_per_cpu_s": c_old,
        "cpu_ratio": c_new / c_old,
        "max_angle_change_deg": diff,
        "same_converged": new[0]["converged"] == old[0]["converged"],
        "iterations": new[0]["iterations"],
        "against_iterations": old[0]["iterations"],
        "load_start": load_start,
        "load_end": os.getloadavg(),
    }


def profile(segments: int, n: int) -> dict:
    """Calls per solve and time shares of this checkout's static solve (cProfile)."""
    import cProfile
    import pstats

    import numpy as np

    from continuumlab.controllers import DecoupledTransferFunction
    from continuumlab.robot import RobotDesign, Simulator

    L = DecoupledTransferFunction()(np.random.default_rng(0).uniform(-90, 90, (n, 2)))
    sim = Simulator(RobotDesign.preset(segments=segments), threads=1)
    sim.settle_many(L[:4])
    prof = cProfile.Profile()
    poses = prof.runcall(sim.settle_many, L)
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    total = sum(v[2] for v in stats.values())
    calls: dict[str, float] = {}
    share: dict[str, float] = {}
    for (file, _, name), (_, ncalls, tottime, _, _) in stats.items():
        key = name if "continuumlab" not in file else f"{Path(file).stem}.{name}"
        calls[key] = calls.get(key, 0) + ncalls / n
        share[key] = share.get(key, 0.0) + tottime / total
    top = dict(sorted(share.items(), key=lambda kv: -kv[1])[:12])
    keys = ("statics.forces", "statics._set", "statics.energy", "statics.basis")
    return {
        "segments": segments,
        "n": n,
        "newton_iterations_per_solve": float(poses.steps.mean()),
        "calls_per_solve": {k: calls.get(k, 0.0) for k in keys}
        | {
            "<built-in method mujoco._functions.mj_tendon>": calls.get(
                "<built-in method mujoco._functions.mj_tendon>", 0.0
            )
        },
        "time_share": top,
    }


def warm_start(segments: int, step_deg: float = 1.0) -> dict:
    """Cold starts against warm starts along a 1° path, in one process (not landed).

    The path: yaw from −60° to 60° at pitch 20° in ``step_deg`` steps (the grid's
    neighbours). Cold: every command from the constant-curvature prediction, as
    ``settle_many`` does; warm: each from the pose before it. Both are compared with
    a tightly converged solve (step tolerance 1e-15 rad): the solve stops once no
    bend moves more than 1e-8 rad, so an answer carries up to that much of its own
    path, and no other start can reproduce the cold answers to 1e-12.
    """
    import time

    import numpy as np

    from continuumlab.collection.collect import BASELINE
    from continuumlab.robot import RobotDesign, Simulator
    from continuumlab.robot.poses import Poses

    design = RobotDesign.preset(segments=segments)
    sim, tight = Simulator(design), Simulator(design, tol_rad=1e-15)
    yaw = np.arange(-60.0, 60.0 + step_deg / 2, step_deg)
    L = np.column_stack([yaw, np.full_like(yaw, 20.0)]) @ BASELINE.T
    sim.settle_many(L[:4])
    c0 = time.process_time()
    cold = sim.settle_many(L)
    cold_s = time.process_time() - c0
    c0 = time.process_time()
    pose = sim.settle(L[0])
    out = [pose]
    for row in L[1:]:
        pose = sim.settle(row, start=pose)
        out.append(pose)
    warm_s = time.process_time() - c0
    warm, exact = Poses.stack(out), tight.settle_many(L)
    return {
        "segments": segments,
        "path": f"yaw -60..60 deg at pitch 20 deg, {step_deg:g} deg steps ({len(L)} commands)",
        "cold_iterations": float(cold.steps.mean()),
        "warm_iterations": float(warm.steps.mean()),
        "cpu_ratio": cold_s / warm_s,
        "warm_minus_cold_max_angle_deg": float(np.abs(warm.angles - cold.angles).max()),
        "cold_minus_converged_max_angle_deg": float(np.abs(cold.angles - exact.angles).max()),
        "warm_minus_converged_max_angle_deg": float(np.abs(warm.angles - exact.angles).max()),
        "warm_minus_cold_max_qpos_rad": float(np.abs(warm.qpos - cold.qpos).max()),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", default=BASE_COMMIT)
    ap.add_argument("--segments", type=int, nargs="+", default=[4])
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json")
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    results = [compare(N, args.n, args.against, args.rounds) for N in args.segments]
    if args.profile:
        for r in results:
            r["profile"] = profile(r["segments"], args.n)
            r["warm_start"] = warm_start(r["segments"])
    for r in results:
        print(
            f"N = {r['segments']}: {r['solves_per_s']:.0f}/s vs {r['against_solves_per_s']:.0f}/s "
            f"at {r['against']}: {r['ratio']:.2f}× wall, {r['cpu_ratio']:.2f}× CPU "
            f"({r['solves_per_cpu_s']:.0f} vs {r['against_solves_per_cpu_s']:.0f} per CPU s), "
            f"largest angle change {r['max_angle_change_deg']:.2e}°, "
            f"load {r['load_start']} -> {r['load_end']}"
        )
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
