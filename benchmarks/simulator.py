"""Equilibrium solves per second: ``Simulator.settle_many`` vs naive time stepping.

For N = 1..4 segments of the default robot, commands from the paper's baseline at
random targets in ±90° are solved

* with ``settle_many`` (quasi-Newton static solve warm-started from the
  constant-curvature prediction, one thread: the solve is GIL-bound), and
* naively: the realistic model (design damping, its small step, MuJoCo's bend
  cones), one command at a time from the straight state, stepped until every joint
  is slower than the same velocity tolerance (a subset of the commands; the rate
  is per solve).

Accuracy: the largest tip-angle difference of ``settle_many`` from a tightly
converged solve (step tolerance 1e-13 rad) of the same commands, and, for the
record, of the naive solves from the same reference (they differ by the stiff
but not rigid MuJoCo cones' penetration, by their 24-gon shape and by residual
motion).

Against today's method: for each N the same commands are also solved by the solver
of an earlier commit (``--against``, default the commit before issue 22's changes),
alternating with this checkout's in fresh subprocesses (benchmarks/solver_ab.py),
and the ratio of the two rates (wall and CPU time) and the largest change of any
tip angle are reported; ``--against ''`` skips it.

Usage: ``python benchmarks/simulator.py [--json PATH] [--segments 1 2 3 4] [--n 200]``
Timings on a shared machine are noisy; the speed-up is a ratio measured in one run,
with the load average at start and end.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
from rich.console import Console
from rich.table import Table

from continuumlab.controllers import DecoupledTransferFunction
from continuumlab.robot import RobotDesign, Simulator


def naive_solves(
    sim: Simulator, L: np.ndarray, tol: float, max_s: float = 20.0
) -> tuple[float, np.ndarray, int]:
    """Solves per second, tip angles (n, 2) and the number of solves that ran into
    the ``max_s`` cap without coming to rest, of plain realistic time stepping.

    A cable pressing a segment onto its bend cone at its full tension leaves the
    vertebrae vibrating (MuJoCo's stiff cones), so those solves stop at the cap:
    the rate counts them at the cap, and the cap count says how many they were."""
    m = sim.model
    d = mujoco.MjData(m)
    angles = []
    capped = 0
    t0 = time.perf_counter()
    for row in L:
        mujoco.mj_resetData(m, d)
        d.ctrl[:] = row * 1e-3
        steps = 0
        while steps * m.opt.timestep < max_s:
            mujoco.mj_step(m, d, nstep=10)
            steps += 10
            if np.abs(d.qvel).max() < tol:
                break
        else:
            capped += 1
        mujoco.mj_forward(m, d)
        q = sim.jmap.bends(d.qpos.copy())
        angles.append(sim.reader.pose(d, q, -d.actuator_force[:3], row, True, steps).angles)
    return len(L) / (time.perf_counter() - t0), np.array(angles), capped


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", help="write the results to this JSON file")
    ap.add_argument("--segments", type=int, nargs="+", default=[1, 2, 3, 4])
    ap.add_argument("--n", type=int, default=200, help="commands per N")
    ap.add_argument("--against", help="commit of the solver to compare with ('' skips)")
    ap.add_argument("--rounds", type=int, default=3, help="alternations of the comparison")
    args = ap.parse_args()
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from solver_ab import BASE_COMMIT, compare

    against = BASE_COMMIT if args.against is None else args.against
    load_start = os.getloadavg()
    rng = np.random.default_rng(0)
    ctrl = DecoupledTransferFunction()
    results: dict[str, object] = {}
    table = Table(title="Equilibrium solves per second (default robot)")
    columns = ("N", "vertebrae", "settle_many /s", "naive /s", "speed-up", "max error °")
    for col in (*columns, "naive diff °", "naive at cap", "iterations"):
        table.add_column(col, justify="right")
    for N in args.segments:
        sim = Simulator(RobotDesign.preset(segments=N), threads=1)
        L = ctrl(rng.uniform(-90, 90, (args.n, 2)))
        sim.settle_many(L[:4])  # warm up threads and caches
        t0 = time.perf_counter()
        poses = sim.settle_many(L)
        rate = len(L) / (time.perf_counter() - t0)
        n_ref = min(len(L), 20)
        ref = Simulator(sim.design, threads=1, tol_rad=1e-13).settle_many(L[:n_ref])
        err = float(np.abs(poses.angles[:n_ref] - ref.angles).max())
        n_naive = max(3, min(10, len(L) // 20))
        naive, naive_angles, capped = naive_solves(sim, L[:n_naive], sim.tol_rad_per_s)
        naive_err = float(np.abs(naive_angles - ref.angles[:n_naive]).max())
        results |= {
            f"N{N}_solves_per_s": rate,
            f"N{N}_naive_solves_per_s": naive,
            f"N{N}_speedup_vs_naive": rate / naive,
            f"N{N}_max_error_deg": err,
            f"N{N}_naive_max_diff_deg": naive_err,
            f"N{N}_converged_fraction": float(poses.converged.mean()),
            f"N{N}_naive_capped": capped,
            f"N{N}_naive_solves": n_naive,
        }
        table.add_row(
            str(N),
            str(sim.design.n_vertebrae),
            f"{rate:.0f}",
            f"{naive:.1f}",
            f"{rate / naive:.0f}×",
            f"{err:.1e}",
            f"{naive_err:.3f}",
            f"{capped}/{n_naive}",
            f"{poses.steps.mean():.1f}",
        )
    Console().print(table)
    if against:
        for N in args.segments:
            ab = compare(N, args.n, against, args.rounds)
            results |= {
                f"N{N}_ratio_vs_{against}": ab["ratio"],
                f"N{N}_cpu_ratio_vs_{against}": ab["cpu_ratio"],
                f"N{N}_solves_per_s_{against}": ab["against_solves_per_s"],
                f"N{N}_max_angle_change_deg_vs_{against}": ab["max_angle_change_deg"],
            }
            Console().print(
                f"N = {N}: {ab['ratio']:.2f}× the solves per second of {against} (wall; "
                f"{ab['cpu_ratio']:.2f}× per CPU second), largest angle change "
                f"{ab['max_angle_change_deg']:.1e}°"
            )
    results |= {"load_start": list(load_start), "load_end": list(os.getloadavg())}
    Console().print(f"load average at start {load_start}, at end {os.getloadavg()}")
    if args.json:
        from continuumlab.io import atomic_path

        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
