"""Benchmark: collection cost as the work grows, on local processes and on Dask.

Measures, on the default robot (tensegrity spine, N = 4, no tendon friction):

- throughput (targets/s) of the 5° grid (1,369 targets x 5 repeats) at 1 and 2
  workers, local processes (1 = this process) against a Dask ``LocalCluster``
  of the same size on this machine, both already started and warm (their
  start-up is reported apart), interleaved for ``ROUNDS`` rounds and the fastest
  of each kept; ``dask_overhead_ratio`` = Dask time / local-process time at 2
  workers;
- ``grid1_seconds``: the 1° grid (32,761 targets x 5 repeats) on 2 local
  processes (target: under 60 s on 2 cores);
- how the time grows with targets (grid steps 10, 5, 2.5, 1°), segments
  (N = 2, 3, 4 on the 5° grid) and repeats (1, 5, 10 on the 5° grid), on 2
  local processes, with the settles per target (the machine-independent cost).

Every run is checked to give the same dataset on both backends. Timings are wall
time on this machine as it is (shared, noisy): the ratios are the figures to
quote; rerun on a quiet machine for absolute numbers.

Usage::

    python benchmarks/scale.py [--quick] [--json PATH]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

GRID1_TARGET_S = 60.0
#: Interleaved rounds of the throughput runs (the fastest of each is kept).
ROUNDS = 3


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def _grid1_only(run, settle_rate, sim, json_path, load_start) -> int:  # type: ignore[no-untyped-def]
    """The 1° grid on 2 local processes, between two timings of plain settles (its cost
    in settles on one core is the figure a load change moves least)."""
    from continuumlab.collection.designs import GridDesign
    from continuumlab.io import atomic_path

    ref_targets = GridDesign(step_deg=10.0).targets()
    before = settle_rate(sim, ref_targets)
    t1, ds1 = run(GridDesign(step_deg=1.0), 2)
    after = settle_rate(sim, ref_targets)
    results = {
        "robot": "tensegrity-spine N=4",
        "grid1_seconds": t1,
        "grid1_targets": len(ds1) // 5,
        "grid1_settles_per_target": ds1.meta["solver"]["settles_per_target"],
        "grid1_target_seconds": GRID1_TARGET_S,
        "reference_settles_per_s": before,
        "reference_settles_per_s_after": after,
        "grid1_cost_in_settles": t1 * (before + after) / 2,
        "load_start": load_start,
        "load_end": os.getloadavg()[0],
    }
    print(json.dumps(results, indent=2))
    if json_path:
        with atomic_path(json_path) as tmp:
            tmp.write_text(json.dumps(results, indent=2))
    return 0


def main(argv: list[str] | None = None) -> int:
    import pandas as pd
    from rich.console import Console
    from rich.table import Table

    from continuumlab.collection.collect import collect
    from continuumlab.collection.designs import GridDesign
    from continuumlab.io import atomic_path
    from continuumlab.parallel import backend
    from continuumlab.robot.design import RobotDesign
    from continuumlab.robot.simulator import Simulator

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller designs (a smoke run)")
    ap.add_argument("--json", help="write the figures to this JSON file")
    ap.add_argument(
        "--grid1-only", action="store_true", help="only the 1° grid and its cost in settles"
    )
    args = ap.parse_args(argv)
    step = 10.0 if args.quick else 5.0
    fine = 2.5 if args.quick else 1.0

    sims = {n: Simulator(RobotDesign.preset("tensegrity-spine", segments=n)) for n in (2, 3, 4)}
    sim = sims[4]
    warm = GridDesign(step_deg=15.0)  # several chunks: every worker builds its robot

    def run(design, workers=1, repeats=5, robot=sim, client=None):
        return _timed(
            lambda: collect(
                robot, design, repeats=repeats, workers=workers, client=client, progress=False
            )
        )

    from continuumlab.collection.collect import BASELINE

    def settle_rate(robot, targets):
        """The reference: plain settles of the baseline commands, settles/s on this core."""
        robot.settle_many(targets[:4] @ BASELINE.T)
        t, _ = _timed(lambda: robot.settle_many(targets @ BASELINE.T))
        return len(targets) / t

    load_start = os.getloadavg()[0]
    if args.grid1_only:
        return _grid1_only(run, settle_rate, sim, args.json, load_start)
    doe = GridDesign(step_deg=step)
    n_targets = len(doe.targets())
    results: dict = {"robot": "tensegrity-spine N=4", "design": f"grid {step:g} deg x 5 repeats"}
    timings: dict[str, float] = {}
    data = {}
    # Both backends started and warm, then the runs interleaved, ROUNDS times, keeping
    # each one's fastest: the load of a shared machine changes within a minute, and
    # interleaving spreads it over both alike.
    timings["local_1"], data["local_1"] = run(doe, 1)
    results["loky_start_seconds"], _ = run(warm, 2)  # start the 2-worker pool (timed)
    with contextlib.ExitStack() as stack:
        clients = {}
        for n in (1, 2):
            t0 = time.perf_counter()
            where = stack.enter_context(backend("local", n))
            run(warm, client=where.client)  # workers import the package and build the robot
            results[f"dask_{n}_start_seconds"] = time.perf_counter() - t0
            clients[n] = where.client
        plan = {
            "local_1": dict(workers=1),
            "local_2": dict(workers=2),
            "dask_1": dict(client=clients[1]),
            "dask_2": dict(client=clients[2]),
        }
        rounds: dict[str, list[float]] = {k: [] for k in plan}
        for _ in range(ROUNDS):
            for key, how in plan.items():
                t, data[key] = run(doe, **how)
                rounds[key].append(t)
    timings = {k: min(v) for k, v in rounds.items()}
    results["rounds_seconds"] = rounds
    for key, ds in data.items():
        pd.testing.assert_frame_equal(ds.frame, data["local_1"].frame, check_exact=True)
        assert ds.meta == data["local_1"].meta, key
    results["throughput_targets_per_s"] = {k: n_targets / t for k, t in timings.items()}
    results["seconds"] = timings
    results["dask_overhead_ratio"] = timings["dask_2"] / timings["local_2"]
    results["dask_overhead_ratio_1_worker"] = timings["dask_1"] / timings["local_1"]
    results["same_dataset_on_every_backend"] = True

    # growth: targets, segments, repeats (2 local processes, pool warm)
    ref_targets = GridDesign(step_deg=10.0).targets()
    results["reference_settles_per_s"] = {n: settle_rate(r, ref_targets) for n, r in sims.items()}
    growth = []
    for s in (10.0, 5.0, 2.5) if not args.quick else (20.0, 10.0):
        t, ds = (
            (timings["local_2"], data["local_2"]) if s == step else run(GridDesign(step_deg=s), 2)
        )
        growth.append(("targets", len(ds) // 5, 4, 5, t, ds))
    for n in (2, 3):
        t, ds = run(doe, 2, robot=sims[n])
        growth.append(("segments", n_targets, n, 5, t, ds))
    growth.append(("segments", n_targets, 4, 5, timings["local_2"], data["local_2"]))
    for r in (1, 10):
        t, ds = run(doe, 2, repeats=r)
        growth.append(("repeats", n_targets, 4, r, t, ds))
    growth.append(("repeats", n_targets, 4, 5, timings["local_2"], data["local_2"]))

    t1, ds1 = run(GridDesign(step_deg=fine), 2)
    results["reference_settles_per_s_after"] = settle_rate(sim, ref_targets)
    # the 1 deg grid's cost in plain settles on one core: machine-independent, so
    # grid1_seconds on a quiet machine is about this over (2 x its settle rate)
    results["grid1_cost_in_settles"] = t1 * results["reference_settles_per_s"][4]
    growth.append(("targets", len(ds1) // 5, 4, 5, t1, ds1))
    results["grid1_seconds" if not args.quick else "grid_fine_seconds"] = t1
    results["grid1_targets"] = len(ds1) // 5
    results["grid1_settles_per_target"] = ds1.meta["solver"]["settles_per_target"]
    results["grid1_target_seconds"] = GRID1_TARGET_S
    results["growth"] = [
        {
            "vary": v,
            "targets": nt,
            "segments": n,
            "repeats": r,
            "seconds": t,
            "targets_per_s": nt / t,
            "settles_per_target": ds.meta["solver"]["settles_per_target"],
            "seconds_in_reference_settles": t * results["reference_settles_per_s"][n],
        }
        for v, nt, n, r, t, ds in growth
    ]
    results["load_average_1min"] = [load_start, os.getloadavg()[0]]
    results["cores"] = os.cpu_count()

    console = Console()
    table = Table(title=f"Collection throughput, {results['design']} (targets/s)")
    for col in ("backend", "1 worker", "2 workers", "start-up 2 workers [s]"):
        table.add_column(col, justify="right")
    tp = results["throughput_targets_per_s"]
    table.add_row(
        "local processes",
        f"{tp['local_1']:.0f}",
        f"{tp['local_2']:.0f}",
        f"{results['loky_start_seconds']:.1f}",
    )
    table.add_row(
        "Dask LocalCluster",
        f"{tp['dask_1']:.0f}",
        f"{tp['dask_2']:.0f}",
        f"{results['dask_2_start_seconds']:.1f}",
    )
    console.print(table)
    g = Table(title="Growth (2 local processes)")
    cols = ("vary", "targets", "N", "repeats", "seconds", "targets/s", "settles/target")
    for col in (*cols, "in ref. settles"):
        g.add_column(col, justify="right")
    for row in results["growth"]:
        g.add_row(
            row["vary"],
            str(row["targets"]),
            str(row["segments"]),
            str(row["repeats"]),
            f"{row['seconds']:.2f}",
            f"{row['targets_per_s']:.0f}",
            f"{row['settles_per_target']:.2f}",
            f"{row['seconds_in_reference_settles']:.0f}",
        )
    console.print(g)
    console.print(
        f"dask_overhead_ratio {results['dask_overhead_ratio']:.3f}; "
        f"grid {fine:g} deg: {t1:.1f} s for {results['grid1_targets']} targets x 5 "
        f"(target {GRID1_TARGET_S:.0f} s); load {load_start:.1f} -> {os.getloadavg()[0]:.1f}"
    )
    if args.json:
        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
