"""Benchmark: learning curves of grid, Sobol' and adaptive collection, with and without a prior.

How few measured targets reach a given accuracy? Every arm collects on a
"reality" robot that differs from the prior (the nominal design) the way real
ones do: a 30 % stiffer backbone, 20 % more pretension, tendon friction
μ = 0.2 and a 1° tracker offset (the measured yaw and pitch rotated by 1° about
the backbone axis, applied to the measured angles here since the design has no
registration parameter on this branch). For each number of measured targets n:

- ``test_mse_ratio``: held-out test MSE of the tendon lengths divided by the
  noise floor of the test set (:func:`continuumlab.stats.noise_floor`). The test
  set is its own collection on the reality robot (uniform random targets,
  ``repeats`` each, a seed of its own): the sampler never sees or chooses it.
- ``closed_loop_rms_deg``: RMS tip-angle error when the fitted model drives the
  reality robot to fresh random targets inside the test set's reachable hull
  (:func:`continuumlab.experiments.closed_loop.closed_loop`, true angles, the
  tracker offset not applied: it is an error of the controller).

Arms: ``grid`` (a full grid of step 60, 45, 30, 20, 15, 10 deg: the grid's own
sizes), ``sobol`` (the first n of one scrambled Sobol' sequence), ``adaptive``
(:class:`~continuumlab.collection.designs.AdaptiveDesign`: a budget-n run is the
first n targets of a larger one, since every batch depends only on the rows
before it and a greedy batch's prefix is the smaller greedy batch); each also
``_prior``: the same data, the model learning the residual from the prior's
inverse solve (:class:`~continuumlab.models.residual.PriorResidual`). The curves
are means over seeds with 95 % t-intervals.

Usage::

    python benchmarks/sample_efficiency.py [--seeds 3] [--sizes 16 32 64 100 160]
        [--model GPR] [--json PATH] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

from typing import Any

import numpy as np

#: How the reality robot differs from the prior (the nominal design).
REALITY = {
    "bending_stiffness_scale": 1.3,
    "pretension_scale": 1.2,
    "tendon_friction_coefficient": 0.2,
    "tracker_offset_deg": 1.0,
}
GRID_STEPS = (60.0, 45.0, 30.0, 20.0, 15.0, 10.0)
TARGET_RATIO, TARGET_CL_DEG, AT = 1.5, 0.15, 100


def reality_of(prior: Any, friction: float | None = None) -> Any:
    """The reality robot: the prior's design changed as :data:`REALITY` says.

    ``friction`` replaces REALITY's tendon friction coefficient (``--friction``).
    """
    mu = REALITY["tendon_friction_coefficient"] if friction is None else friction
    return prior.replace(
        bending_stiffness_Nm2=prior.bending_stiffness_Nm2 * REALITY["bending_stiffness_scale"],
        pretension_N=prior.pretension_N * REALITY["pretension_scale"],
        tendon_friction_coefficient=mu,
    )


def tracked(frame: Any, offset_deg: float) -> Any:
    """Measured angles as a tracker rotated by ``offset_deg`` about the backbone reports them."""
    f = frame.copy()
    c, s = math.cos(math.radians(offset_deg)), math.sin(math.radians(offset_deg))
    a, b = f["alpha"].to_numpy(float), f["beta"].to_numpy(float)
    f["alpha"], f["beta"] = c * a - s * b, s * a + c * b
    return f


def _usable(frame: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ok = frame["reachable"].to_numpy(bool) & frame["converged"].to_numpy(bool)
    f = frame.loc[ok]
    return (
        f[["alpha", "beta"]].to_numpy(float),
        f[["L1", "L2", "L3"]].to_numpy(float),
        f["target_id"].to_numpy(),
    )


def _targets_of(frame: Any) -> np.ndarray:
    return frame.groupby("target_id")[["target_alpha", "target_beta"]].first().to_numpy(float)


def _prefix(frame: Any, n: int) -> Any:
    return frame.loc[frame["target_id"].to_numpy() < n]


def main(argv: list[str] | None = None) -> int:
    from rich.console import Console
    from rich.table import Table

    from continuumlab.collection.collect import collect
    from continuumlab.collection.designs import AdaptiveDesign, GridDesign, SobolDesign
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
    from continuumlab.stats import noise_floor

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=3)
    p.add_argument("--sizes", type=int, nargs="+", default=[16, 32, 48, 64, 100, 160, 256])
    p.add_argument("--segments", type=int, default=4)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--batch", type=int, default=16)
    p.add_argument("--model", default="GPR")
    p.add_argument("--test-targets", type=int, default=100)
    p.add_argument("--loop-targets", type=int, default=60)
    p.add_argument("--friction", type=float, default=REALITY["tendon_friction_coefficient"],
                   help="Tendon friction coefficient of the reality robot.")  # fmt: skip
    p.add_argument("--limit", type=float, default=90.0, help="Targets within +-LIMIT deg.")
    p.add_argument("--grid-steps", type=float, nargs="+", default=list(GRID_STEPS))
    p.add_argument("--quick", action="store_true", help="A small smoke run (CI).")
    p.add_argument("--json", default="")
    args = p.parse_args(argv)
    if args.quick:
        args.seeds, args.sizes, args.segments, args.repeats = 1, [8, 16], 1, 2
        args.test_targets, args.loop_targets, args.grid_steps = 16, 12, [10.0, 5.0]
        args.limit = 15.0
        args.batch = 4
    console = Console()
    load_start = os.getloadavg()
    t_start = time.perf_counter()
    prior_design = RobotDesign.preset("tensegrity-spine", segments=args.segments)
    real_design = reality_of(prior_design, args.friction)
    real = Simulator(real_design)
    noise = Noise()
    prior = PriorInverse(prior_design, name="tensegrity-spine")
    sizes = sorted(set(args.sizes))
    n_max = max(sizes)
    curves: dict[str, dict[int, list[tuple[float, float]]]] = {}
    floors: list[float] = []
    box = (-args.limit, args.limit)

    def write(doc: dict[str, Any]) -> None:
        tmp = f"{args.json}.tmp"
        with open(tmp, "w") as fh:
            json.dump(doc, fh, indent=1, sort_keys=True)
        os.replace(tmp, args.json)

    def measure(design: Any, seed: int) -> Any:
        ds = collect(real, design, repeats=args.repeats, noise=noise, seed=seed, progress=False)
        return tracked(ds.frame, REALITY["tracker_offset_deg"])

    for seed in range(args.seeds):
        # the held-out test set: its own targets and seed, never offered to any sampler
        test_design = SobolDesign(args.test_targets, box, box, seed=10_000 + seed)
        test = measure(test_design, 10_000 + seed)
        Xt, Yt, gt = _usable(test)
        floor = noise_floor(Xt, Yt, gt)
        if floor is None:
            raise SystemExit("the test set has no repeats: no noise floor")
        floors.append(floor.mse)
        reach = _targets_of(test)[test.groupby("target_id")["reachable"].all().to_numpy()]
        loop = unseen_targets(
            reach, None, n=args.loop_targets, draws=1, seed=20_000 + seed, limit_deg=args.limit
        )
        reference = reference_poses(real, loop.targets)
        # the prior alone, the reference every residual model starts from
        mse = float(np.mean((prior(Xt) - Yt) ** 2))
        res = closed_loop(real, {"prior": prior}, loop, reference=reference, timing=False)
        curves.setdefault("prior_only", {}).setdefault(0, []).append(
            (mse / floor.mse, float(res.score("prior").rms_error_deg))
        )
        test_targets = _targets_of(test)

        def arm_points(arm: str, seed: int = seed, test_targets: Any = test_targets) -> Any:
            """Each arm's datasets by number of targets, collected as they are needed."""
            if arm == "grid":
                for step in args.grid_steps:
                    frame = measure(GridDesign(step, box, box, seed), seed)
                    yield len(_targets_of(frame)), frame
                return
            if arm == "sobol":
                full = measure(SobolDesign(n_max, box, box, seed), seed)
            else:
                design = AdaptiveDesign(n_max, args.batch, min(sizes), box, box, 2048, seed)
                full = measure(design, seed)
            chosen = _targets_of(full)
            gap = np.abs(chosen[:, None, :] - test_targets[None, :, :]).max(axis=2).min()
            assert gap > 1e-6, "a test target was chosen by a sampler"
            for n in sizes:
                yield n, _prefix(full, n)

        for arm in ("adaptive", "sobol", "grid"):
            for n, frame in arm_points(arm):
                X, Y, _ = _usable(frame)
                if len(np.unique(frame["target_id"])) < 4 or len(X) < 4:
                    continue
                base = default_zoo(seed=seed, names=[args.model])[args.model]
                for name, model in ((arm, base), (f"{arm}_prior", PriorResidual(base, prior))):
                    model.fit(X, Y)
                    mse = float(np.mean((model.predict(Xt) - Yt) ** 2))
                    ctrl = {name: ModelController(model, name=name)}
                    res = closed_loop(real, ctrl, loop, reference=reference, timing=False)
                    rms = float(res.score(name).rms_error_deg)
                    curves.setdefault(name, {}).setdefault(n, []).append((mse / floor.mse, rms))
                console.print(
                    f"seed {seed} {arm:>8} n={n:<4} {curves[arm][n][-1][0]:8.2f}x "
                    f"{curves[f'{arm}_prior'][n][-1][0]:8.2f}x (prior)  closed loop "
                    f"{curves[arm][n][-1][1]:.3f} / {curves[f'{arm}_prior'][n][-1][1]:.3f} deg "
                    f"[{time.perf_counter() - t_start:.0f} s, load {os.getloadavg()[0]:.1f}]"
                )
            if args.json:  # every finished arm is kept: a long run can be stopped any time
                write(_document(curves, args, floors, real_design, prior, load_start, t_start))

    doc = _document(curves, args, floors, real_design, prior, load_start, t_start)
    table = Table(title=f"Learning curves ({args.model}, {args.seeds} seeds; x noise floor)")
    for col in ("arm", "targets to <= 1.5x floor", "ratio at 100", "closed loop at 100 [deg]"):
        table.add_column(col)
    for arm, a in doc["arms"].items():
        r100 = a.get("test_mse_ratio_at_100")
        table.add_row(arm, str(a["targets_to_1_5x_floor"]),
                      "-" if r100 is None else f"{r100:.2f}",
                      "-" if a["closed_loop_rms_deg_at_100"] is None
                      else f"{a['closed_loop_rms_deg_at_100']:.3f}")  # fmt: skip
    console.print(table)
    for line in doc["verdict"]:
        console.print(line)
    if args.json:
        write(doc)
        console.print(f"wrote {args.json}")
    return 0


def _interval(values: list[float]) -> tuple[float, float, float]:
    """Mean and 95 % t-interval over seeds (the mean itself twice for one seed)."""
    from scipy import stats

    v = np.asarray(values, dtype=float)
    m = float(v.mean())
    if len(v) < 2:
        return m, m, m
    h = float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))
    return m, m - h, m + h


def _document(
    curves: dict[str, dict[int, list[tuple[float, float]]]],
    args: Any,
    floors: list[float],
    real_design: Any,
    prior: Any,
    load_start: tuple[float, float, float],
    t_start: float,
) -> dict[str, Any]:
    arms: dict[str, Any] = {}
    for name, by_n in curves.items():
        if name == "prior_only":
            continue
        rows = []
        for n in sorted(by_n):
            ratio = _interval([r for r, _ in by_n[n]])
            rms = _interval([c for _, c in by_n[n]])
            rows.append({
                "n_targets": n,
                "test_mse_ratio": ratio[0], "test_mse_ratio_low": ratio[1],
                "test_mse_ratio_high": ratio[2],
                "test_mse_mm2": ratio[0] * float(np.mean(floors)),
                "closed_loop_rms_deg": rms[0], "closed_loop_rms_deg_low": rms[1],
                "closed_loop_rms_deg_high": rms[2],
                "seeds": len(by_n[n]),
            })  # fmt: skip
        reached = [r["n_targets"] for r in rows if r["test_mse_ratio"] <= TARGET_RATIO]
        at = [r for r in rows if r["n_targets"] <= AT]
        last = at[-1] if at else None
        arms[name] = {
            "curve": rows,
            "targets_to_1_5x_floor": min(reached) if reached else None,
            "closed_loop_rms_deg_at_100": None if last is None else last["closed_loop_rms_deg"],
            "test_mse_ratio_at_100": None if last is None else last["test_mse_ratio"],
            "at_100_is_n": None if last is None else last["n_targets"],
        }
    prior_only = curves.get("prior_only", {}).get(0, [])
    doc: dict[str, Any] = {
        "benchmark": "sample_efficiency",
        "schema": 1,
        "model": args.model,
        "seeds": args.seeds,
        "seeds_done": max((len(v) for v in curves.get("prior_only", {}).values()), default=0),
        "repeats": args.repeats,
        "segments": args.segments,
        "limit_deg": args.limit,
        "batch": args.batch,
        "quick": bool(args.quick),
        "noise_floor_mse_mm2": float(np.mean(floors)),
        "reality": {
            **REALITY,
            "tendon_friction_coefficient": args.friction,
            "design": real_design.to_dict(),
        },
        "prior": prior.to_dict(),
        "prior_only": {
            "test_mse_ratio": _interval([r for r, _ in prior_only])[0] if prior_only else None,
            "closed_loop_rms_deg": _interval([c for _, c in prior_only])[0] if prior_only else None,
        },
        "arms": arms,
        "load_average": {"start": list(load_start), "end": list(os.getloadavg())},
        "wall_seconds": time.perf_counter() - t_start,
    }
    doc["verdict"] = _verdict(arms)
    return doc


def _verdict(arms: dict[str, Any]) -> list[str]:
    """The issue's targets, each met or not, in one line each."""
    lines = []
    ap = arms.get("adaptive_prior")
    if ap:
        n = ap["targets_to_1_5x_floor"]
        ok = n is not None and n <= AT
        lines.append(f"prior+adaptive within {TARGET_RATIO}x floor with <= {AT} targets: "
                     f"{'met' if ok else 'not met'} (reached at {n})")  # fmt: skip
        cl = ap["closed_loop_rms_deg_at_100"]
        ok = cl is not None and cl < TARGET_CL_DEG
        lines.append(f"prior+adaptive closed loop < {TARGET_CL_DEG} deg at {AT}: "
                     f"{'met' if ok else 'not met'} ({cl})")  # fmt: skip
    grid, ada = arms.get("grid"), arms.get("adaptive")
    if grid and ada and grid["curve"]:
        final = grid["curve"][-1]
        hit = [
            r["n_targets"] for r in ada["curve"] if r["test_mse_ratio"] <= final["test_mse_ratio"]
        ]
        need = min(hit) if hit else None
        ok = need is not None and need <= final["n_targets"] / 2
        lines.append(
            f"adaptive reaches the grid's final {final['test_mse_ratio']:.2f}x "
            f"({final['n_targets']} targets) with <= half its targets: "
            f"{'met' if ok else 'not met'} (adaptive needs {need})"
        )
    return lines


if __name__ == "__main__":
    raise SystemExit(main())
