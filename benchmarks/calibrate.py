"""Benchmark: calibrating five design parameters on 300 measured poses of a two-segment robot.

The "measurements": 100 random commands (±10 mm per tendon) settled on a two-segment
default robot whose bending stiffness, pretension, tendon radius, cable stiffness
and vertebra mass differ from the start design's (+30 %, +20 %, −5 %, −30 %,
+25 %), each measured 3 times with 0.02° of tracker noise. ``calibrate`` fits the
five from the start design (4 Latin-hypercube points, 2 refinements), holding
20 % of the targets out, on ``--workers`` local processes.

Reported: simulator calls (single-pose settles) per second, time per residual
evaluation (all fitted rows on one design) and per least-squares iteration (a
Jacobian: 1 + p evaluations), the total time, and the load average at the start
and the end. The reference, measured in the same process: the same evaluation's
settles run serially in this process; ``speedup_vs_serial`` is the calibration's
calls/s over the serial reference's (the machine is shared: wall times vary,
the ratio less).

Target (issue 19): under 5 minutes on 2 cores.

Usage::

    python benchmarks/calibrate.py [--workers 2] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import numpy as np

TARGET_SECONDS = 300.0
PARAMS = [
    "bending_stiffness_Nm2",
    "pretension_N",
    "tendon_radius_mm",
    "cable_stiffness_N_per_m",
    "vertebra_mass_g",
]
CHANGES = {
    "bending_stiffness_Nm2": 1.3,
    "pretension_N": 1.2,
    "tendon_radius_mm": 0.95,
    "cable_stiffness_N_per_m": 0.7,
    "vertebra_mass_g": 1.25,
}


def main(argv: list[str] | None = None) -> int:
    from rich.console import Console
    from rich.table import Table

    from continuumlab.calibration import calibrate
    from continuumlab.data.dataset import Dataset
    from continuumlab.io import atomic_path
    from continuumlab.robot.design import RobotDesign
    from continuumlab.robot.simulator import Simulator

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--targets", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", help="write the figures of merit to this JSON file")
    args = ap.parse_args(argv)
    load_start = os.getloadavg()

    start = RobotDesign.preset("tensegrity-spine", segments=2)
    true = start.replace(**{k: f * start.to_dict()[k] for k, f in CHANGES.items()})
    rng = np.random.default_rng(0)
    L = rng.uniform(-10.0, 10.0, (args.targets, 3))
    poses = Simulator(true).settle_many(L)
    X = np.repeat(np.column_stack([poses.alpha, poses.beta]), args.repeats, axis=0)
    X += rng.normal(0.0, 0.02, X.shape)
    Y = np.repeat(L, args.repeats, axis=0)
    data = Dataset.from_arrays(X, Y, target_id=np.repeat(np.arange(args.targets), args.repeats))

    # serial reference in this process: one evaluation's settles (the fitted rows)
    n_fit = round(0.8 * len(Y))
    sim = Simulator(start)
    t0 = time.perf_counter()
    sim.settle_many(Y[:n_fit])
    serial_s = time.perf_counter() - t0
    serial_rate = n_fit / serial_s

    t0 = time.perf_counter()
    cal = calibrate(data, start, PARAMS, starts=4, refine=2, workers=args.workers, seed=0)
    total_s = time.perf_counter() - t0
    res = cal.result
    rate = res.simulator_calls / total_s
    per_eval = total_s / res.evaluations
    load_end = os.getloadavg()
    truth = true.to_dict()
    figures = {
        "rows": len(Y),
        "segments": 2,
        "parameters": len(PARAMS),
        "workers": args.workers,
        "total_s": round(total_s, 2),
        "under_target": total_s < TARGET_SECONDS,
        "target_s": TARGET_SECONDS,
        "simulator_calls": res.simulator_calls,
        "calls_per_s": round(rate, 1),
        "serial_reference_calls_per_s": round(serial_rate, 1),
        "speedup_vs_serial": round(rate / serial_rate, 2),
        "evaluations": res.evaluations,
        "s_per_evaluation": round(per_eval, 3),
        "s_per_iteration": round(per_eval * (1 + len(PARAMS)), 3),
        "heldout_rms_deg_before": [r.heldout_before for r in res.residuals],
        "heldout_rms_deg_after": [r.heldout_after for r in res.residuals],
        "noise_sd_deg": [r.noise_sd for r in res.residuals],
        "estimates": {
            p.name: {
                "true": truth[p.name],
                "estimate": p.estimate,
                "standard_error": p.standard_error,
                "identifiable": p.identifiable,
            }
            for p in res.parameters
        },
        "load_average_start": [round(x, 2) for x in load_start],
        "load_average_end": [round(x, 2) for x in load_end],
        "cpu_count": os.cpu_count(),
    }

    table = Table(title=f"calibrate: {len(PARAMS)} parameters, {len(Y)} poses, N = 2")
    table.add_column("figure")
    table.add_column("value", justify="right")
    for key in (
        "total_s",
        "calls_per_s",
        "serial_reference_calls_per_s",
        "speedup_vs_serial",
        "evaluations",
        "s_per_evaluation",
        "s_per_iteration",
    ):
        table.add_row(key, str(figures[key]))
    table.add_row("load average start / end", f"{load_start[0]:.2f} / {load_end[0]:.2f}")
    for name, e in figures["estimates"].items():
        se = e["standard_error"]
        shown = (
            f"{e['estimate']:.5g} ± {se:.2g}" if se is not None else f"{e['estimate']:.5g} (fixed)"
        )
        table.add_row(name, f"{shown} (true {e['true']:.5g})")
    Console().print(table)
    if args.json:
        with atomic_path(args.json) as tmp:
            tmp.write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
