"""Benchmark: why a residual learned along paths hurts a closed loop from rest (friction).

The learning curves (``sample_efficiency.py``) at tendon friction μ = 0.2 measure
every target along a path (each repeat visits the targets in a shuffled order, so a
target is approached from other predecessors), while their closed loop commands
each unseen target from rest. This experiment takes one seed's Sobol' data from
that benchmark (the same reality robot, its first ``n`` targets, the prior
calibrated on the arm's first 16) and scores four controllers two ways:

- ``from_rest``: every command settled from the straight rest state (the
  benchmark's closed loop, :func:`continuumlab.experiments.closed_loop.closed_loop`);
- ``along_path``: the same targets visited in ``--paths`` shuffled orders, each
  command settled from where the previous one left the robot (as the data were).

Controllers: the calibrated prior alone, prior + GPR residual learned from the
path data (the benchmark's ``sobol_prior``), prior + GPR residual learned from the
same targets measured from rest (reality's inverse from rest, settled from rest,
with the collection's noise), and the oracle (reality's own inverse from rest).
It also reports the held-out (5-fold by target) MSE of the prior alone and of the
prior + path residual on the path data: what a selection on such data would see.

Usage::

    python benchmarks/residual_history.py [--seed 2] [--n 32] [--cache DIR] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from learning_curve_doc import CALIBRATION_TARGETS, GPR_RESTARTS
from sample_efficiency import _prefix, _targets_of, _usable, calibrated_prior, reality_of


def along_path(real: Any, ctrl: Any, targets: np.ndarray, order: np.ndarray) -> float:
    """RMS angle error (deg, tracker frame) visiting ``targets`` in ``order`` from rest."""
    stroke = float(real.design.max_stroke_mm)
    L = np.clip(np.asarray(ctrl(targets), dtype=float), -stroke, stroke)
    pose, err = None, []
    for i in order:
        pose = real.settle(L[i], start=pose)
        err.append(np.hypot(pose.alpha - targets[i, 0], pose.beta - targets[i, 1]))
    return float(np.sqrt(np.mean(np.square(err))))


def main(argv: list[str] | None = None) -> int:
    from sklearn.model_selection import GroupKFold

    from continuumlab.collection.collect import collect
    from continuumlab.collection.designs import SobolDesign
    from continuumlab.collection.noise import Noise
    from continuumlab.collection.prior import PriorInverse
    from continuumlab.controllers.model import ModelController
    from continuumlab.experiments.closed_loop import closed_loop
    from continuumlab.experiments.pose_source import reference_poses
    from continuumlab.experiments.targets import unseen_targets
    from continuumlab.models.residual import PriorResidual
    from continuumlab.models.zoo import default_zoo
    from continuumlab.robot.design import RobotDesign
    from continuumlab.robot.simulator import Simulator

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seed", type=int, default=2)
    p.add_argument("--n", type=int, default=32, help="Measured targets (a Sobol' prefix).")
    p.add_argument("--n-max", type=int, default=160, help="The benchmark run's Sobol' size.")
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--loop-targets", type=int, default=20)
    p.add_argument("--paths", type=int, default=3)
    p.add_argument("--limit", type=float, default=90.0)
    p.add_argument("--cache", default="", help="sample_efficiency.py's --cache (reused).")
    p.add_argument("--json", default="")
    args = p.parse_args(argv)
    load_start, t0 = os.getloadavg(), time.perf_counter()
    seed, box = args.seed, (-args.limit, args.limit)
    prior_design = RobotDesign.preset("tensegrity-spine", segments=4)
    real_design = reality_of(prior_design)
    real = Simulator(real_design)
    noise = Noise()

    def measure(design: Any, s: int, label: str) -> Any:
        ck = os.path.join(args.cache, f"{label}-seed{s}") if args.cache else None
        return collect(real, design, repeats=args.repeats, noise=noise, seed=s,
                       checkpoint=ck, progress=False)  # fmt: skip

    def log(msg: str) -> None:
        print(f"{msg} [{time.perf_counter() - t0:.0f} s, load {os.getloadavg()[0]:.1f}]")

    # the benchmark's own data, test set and closed-loop targets for this seed
    test = measure(SobolDesign(100, box, box, seed=10_000 + seed), 10_000 + seed, "test").frame
    reach = _targets_of(test)[test.groupby("target_id")["reachable"].all().to_numpy()]
    loop = unseen_targets(reach, None, n=args.loop_targets, draws=1, seed=20_000 + seed,
                          limit_deg=args.limit)  # fmt: skip
    reference = reference_poses(real, loop.targets)
    full = measure(SobolDesign(args.n_max, box, box, seed), seed, f"sobol{args.n_max}").frame
    first = measure(SobolDesign(CALIBRATION_TARGETS, box, box, seed), seed + 30_000, "sobol-first")
    cal, values = calibrated_prior(first, prior_design, "sobol-calibrated", seed)
    log(f"calibrated {values}")
    frame = _prefix(full, args.n)
    X, Y, groups = _usable(frame)
    oracle = PriorInverse(real_design, name="reality")
    # the same targets measured from rest: reality's inverse from rest, settled from rest
    targets = _targets_of(frame)
    L_rest = oracle(targets)
    rng = np.random.default_rng(40_000 + seed)
    poses = real.settle_many(L_rest)
    ok = np.isfinite(poses.alpha) & np.isfinite(L_rest).all(axis=1)
    Xr = np.vstack([poses.angles[ok] + rng.normal(0, noise.angle_deg, (ok.sum(), 2))
                    for _ in range(args.repeats)])  # fmt: skip
    Yr = np.vstack([L_rest[ok] + rng.normal(0, noise.length_mm, (ok.sum(), 3))
                    for _ in range(args.repeats)])  # fmt: skip
    base = default_zoo(seed=seed, names=["GPR"])["GPR"].set_params(
        n_restarts_optimizer=GPR_RESTARTS
    )
    path_res = PriorResidual(base, cal).fit(X, Y)
    rest_res = PriorResidual(base, cal).fit(Xr, Yr)
    log("fitted")
    ctrls = {
        "calibrated_prior": cal,
        "prior+residual(path data)": ModelController(path_res, name="path"),
        "prior+residual(rest data)": ModelController(rest_res, name="rest"),
        "oracle": oracle,
    }
    orders = [np.random.default_rng(50_000 + seed + k).permutation(len(loop.targets))
              for k in range(args.paths)]  # fmt: skip
    rows: dict[str, dict[str, float]] = {}
    for name, ctrl in ctrls.items():
        res = closed_loop(real, {name: ctrl}, loop, reference=reference, timing=False)
        rows[name] = {
            "from_rest_deg": float(res.score(name).rms_error_deg),
            "along_path_deg": float(
                np.mean([along_path(real, ctrl, loop.targets, o) for o in orders])
            ),
        }
        log(f"{name:>28}: from rest {rows[name]['from_rest_deg']:.3f} deg, along paths "
            f"{rows[name]['along_path_deg']:.3f} deg")  # fmt: skip
    # what a held-out selection on the path data would see (5 folds by target)
    cv = {"calibrated_prior": [], "prior+residual(path data)": []}
    for tr, te in GroupKFold(5).split(X, Y, groups):
        cv["calibrated_prior"].append(float(np.mean((cal(X[te]) - Y[te]) ** 2)))
        fold = PriorResidual(base, cal).fit(X[tr], Y[tr])
        cv["prior+residual(path data)"].append(float(np.mean((fold.predict(X[te]) - Y[te]) ** 2)))
    heldout = {k: float(np.mean(v)) for k, v in cv.items()}
    resid = {
        "path_data_mean_abs_mm": float(np.mean(np.abs(path_res.estimator_.predict(loop.targets)))),
        "rest_data_mean_abs_mm": float(np.mean(np.abs(rest_res.estimator_.predict(loop.targets)))),
    }
    log(f"held-out MSE on path data (mm^2): {heldout}; residual at the loop targets: {resid}")
    doc = {
        "benchmark": "residual_history", "seed": seed, "n_targets": args.n,
        "repeats": args.repeats, "loop_targets": args.loop_targets, "paths": args.paths,
        "friction": real_design.tendon_friction_coefficient, "calibrated": values,
        "closed_loop_rms_deg": rows, "heldout_mse_path_data_mm2": heldout,
        "residual_at_loop_targets": resid,
        "load_average": {"start": list(load_start), "end": list(os.getloadavg())},
        "wall_seconds": time.perf_counter() - t0,
    }  # fmt: skip
    if args.json:
        Path(args.json).write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
