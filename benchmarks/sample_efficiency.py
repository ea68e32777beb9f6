"""Benchmark: learning curves of grid, Sobol' and adaptive collection, with and without a prior.

How few measured targets reach a given accuracy? Every arm collects on a
"reality" robot that differs from the prior (the nominal design) the way real
ones do: a 30 % stiffer backbone, 20 % more pretension, tendon friction
μ = 0.2 and a tracker turned by 1° about the backbone axis (the design's
``tracker_rotation_deg`` = (1, 0, 0): the simulator reports every pose as that
tracker measures it). A lab sees its robot only through its tracker, so the
offset is one more way reality differs from the prior, for the residual (or the
calibration) to learn, and every figure here is in the tracker's frame, the lab's.
For each number of measured targets n:

- ``test_mse_ratio``: held-out test MSE of the tendon lengths divided by the
  noise floor of the test set (:func:`continuumlab.stats.noise_floor`). The test
  set is its own collection on the reality robot (uniform random targets,
  ``repeats`` each, a seed of its own): the sampler never sees or chooses it.
  On a robot with friction every repeat after the first visits the targets in a
  shuffled order (:func:`~continuumlab.collection.designs.visiting_order`), so the
  floor holds the hysteresis of approaching a target from different predecessors.
- ``closed_loop_rms_deg``: RMS tip-angle error, as the tracker measures it, when
  the fitted model drives the reality robot to fresh random targets inside the
  test set's reachable hull (:func:`continuumlab.experiments.closed_loop.closed_loop`).

Arms: ``grid`` (full grids of the ``--grid-steps``: the grid's own sizes),
``sobol`` (the first n of one scrambled Sobol' sequence), ``adaptive``
(:class:`~continuumlab.collection.designs.AdaptiveDesign`: a budget-n run is the
first n targets of a larger one, since every batch depends only on the rows
before it and a greedy batch's prefix is the smaller greedy batch; on a friction
robot the prefix's shuffled repeats also pass targets after n, which a budget-n
run would not: the same hysteresis, other predecessors); each also ``_prior``:
the same data, the model learning the residual from a *calibrated* prior's
inverse solve (:class:`~continuumlab.models.residual.PriorResidual`). The prior
is calibrated (:func:`continuumlab.calibration.calibrate`: bending stiffness,
pretension, friction and the tracker's turn about the backbone, from the nominal
design) once per seed and arm on that arm's own first measurements (the first 16
Sobol' or adaptive targets, which n counts; the grid's coarsest grid, which the
finer grids do not contain, so the grid's n leaves them out). ``sobol_nominal_prior``
is the Sobol' data on the nominal (uncalibrated) prior, to measure what the
calibration buys. References, one figure per seed: ``prior_only`` (the nominal
prior's own inverse), ``calibrated_only`` (the Sobol' arm's calibrated prior) and
``oracle``: the reality robot's own exact inverse solve from rest, the best any
history-free open-loop map can do on a robot with friction.
The curves are means over seeds with 95 % t-intervals.

Usage::

    python benchmarks/sample_efficiency.py [--seeds 3] [--first-seed 0]
        [--sizes 16 32 64 100 160] [--model GPR] [--friction MU] [--json PATH]
        [--png PATH] [--quick]
    python benchmarks/sample_efficiency.py --merge RUN.json ... --json PATH [--png PATH]

Runs of other seeds (``--first-seed``, one process each) are combined by ``--merge``:
every seed's figures are kept in the JSON (``points``).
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
    "tracker_rotation_deg": (1.0, 0.0, 0.0),
}
#: The parameters the calibrated prior fits (from the nominal design).
CALIBRATED = (
    "bending_stiffness_Nm2",
    "pretension_N",
    "tendon_friction_coefficient",
    "tracker_rotation_deg.1",
)
CALIBRATION_TARGETS = 16
GRID_STEPS = (60.0, 45.0, 30.0, 20.0, 15.0, 10.0)
TARGET_RATIO, TARGET_CL_DEG, AT = 1.5, 0.15, 100


def reality_of(prior: Any, friction: float | None = None) -> Any:
    """The reality robot: the prior's design changed as :data:`REALITY` says.

    ``friction`` replaces REALITY's tendon friction coefficient (``--friction``). The
    tracker offset is the design's ``tracker_rotation_deg``: the simulator reports
    every pose in that tracker's frame.
    """
    mu = REALITY["tendon_friction_coefficient"] if friction is None else friction
    return prior.replace(
        bending_stiffness_Nm2=prior.bending_stiffness_Nm2 * REALITY["bending_stiffness_scale"],
        pretension_N=prior.pretension_N * REALITY["pretension_scale"],
        tendon_friction_coefficient=mu,
        tracker_rotation_deg=REALITY["tracker_rotation_deg"],
    )


def calibrated_prior(data: Any, nominal: Any, name: str, seed: int) -> tuple[Any, dict[str, float]]:
    """A prior calibrated on ``data`` (a Dataset) from the ``nominal`` design.

    Returns the :class:`~continuumlab.collection.prior.PriorInverse` of the
    calibrated design and the fitted values by parameter path.
    """
    from continuumlab.calibration import calibrate
    from continuumlab.collection.prior import PriorInverse
    from continuumlab.data.dataset import Dataset

    # a length measured at the stroke's end may read past it by its noise: the
    # command sent was at most the stroke
    frame = data.frame.copy()
    stroke = float(nominal.max_stroke_mm)
    frame[list(data.outputs)] = frame[list(data.outputs)].clip(-stroke, stroke)
    data = Dataset(frame, dict(data.meta), inputs=data.inputs, outputs=data.outputs)
    cal = calibrate(data, nominal, list(CALIBRATED), holdout_fraction=0.0, starts=2,
                    refine=1, seed=seed)  # fmt: skip
    values = {p.name: float(p.estimate) for p in cal.result.parameters}
    return PriorInverse(cal.design, name=name), values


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
    from continuumlab.collection.designs import (
        AdaptiveDesign,
        GridDesign,
        SobolDesign,
        TargetList,
    )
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
    p.add_argument("--first-seed", type=int, default=0, help="Seeds FIRST .. FIRST+SEEDS-1.")
    p.add_argument("--merge", nargs="+", default=[], metavar="JSON",
                   help="Combine the seeds of runs of one configuration into --json.")  # fmt: skip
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
    p.add_argument("--png", default="", help="Also draw the curves of --json into this PNG.")
    args = p.parse_args(argv)
    if args.merge:
        _merge(args.merge, args.json)
        return _picture(args.json, args.png)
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
    calibrations: dict[str, list[dict[str, float]]] = {}
    box = (-args.limit, args.limit)

    def write(doc: dict[str, Any]) -> None:
        _save(doc, args.json)

    def measure(design: Any, seed: int) -> Any:
        return collect(real, design, repeats=args.repeats, noise=noise, seed=seed, progress=False)

    def reference_point(name: str, ctrl: Any, Xt: Any, Yt: Any, floor: float, loop: Any,
                        reference: Any) -> None:  # fmt: skip
        """One seed's figure of a fixed controller (no data): test MSE ratio, closed loop."""
        mse = float(np.mean((ctrl(Xt) - Yt) ** 2))
        res = closed_loop(real, {name: ctrl}, loop, reference=reference, timing=False)
        point = (mse / floor, float(res.score(name).rms_error_deg))
        curves.setdefault(name, {}).setdefault(0, []).append(point)
        seed = args.first_seed + len(floors) - 1
        console.print(f"seed {seed} {name:>16} {point[0]:8.2f}x  closed loop {point[1]:.3f} "
                      f"deg [{time.perf_counter() - t_start:.0f} s]")  # fmt: skip

    for seed in range(args.first_seed, args.first_seed + args.seeds):
        # the held-out test set: its own targets and seed, never offered to any sampler
        test_design = SobolDesign(args.test_targets, box, box, seed=10_000 + seed)
        test = measure(test_design, 10_000 + seed).frame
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
        # references: the nominal prior alone, and reality's own inverse (the oracle)
        reference_point("prior_only", prior, Xt, Yt, floor.mse, loop, reference)
        oracle = PriorInverse(real_design, name="reality")
        reference_point("oracle", oracle, Xt, Yt, floor.mse, loop, reference)
        test_targets = _targets_of(test)

        def arm_points(arm: str, seed: int = seed, test_targets: Any = test_targets) -> Any:
            """Each arm's calibration data, then its frames by number of targets."""
            if arm == "grid":
                steps = sorted(args.grid_steps, reverse=True)  # the coarsest first
                grids = [measure(GridDesign(step, box, box, seed), seed) for step in steps]
                yield 0, grids[0]  # the coarsest grid calibrates the grid's prior
                for ds in grids[1:] if len(grids) > 1 else grids:
                    yield len(_targets_of(ds.frame)), ds.frame
                return
            if arm == "sobol":
                ds = measure(SobolDesign(n_max, box, box, seed), seed)
                # the first targets of the sequence (a Sobol' prefix), measured first
                first = SobolDesign(CALIBRATION_TARGETS, box, box, seed)
            else:
                design = AdaptiveDesign(n_max, args.batch, min(sizes), box, box, 2048, seed)
                ds = measure(design, seed)
                first = TargetList.of(design.initial_targets()[:CALIBRATION_TARGETS])
            full = ds.frame
            chosen = _targets_of(full)
            gap = np.abs(chosen[:, None, :] - test_targets[None, :, :]).max(axis=2).min()
            assert gap > 1e-6, "a test target was chosen by a sampler"
            # the calibration's pass over the arm's first targets, in an order of its own
            yield 0, measure(first, seed + 30_000)
            for n in sizes:
                yield n, _prefix(full, n)

        for arm in ("adaptive", "sobol", "grid"):
            points = arm_points(arm)
            _, cal_ds = next(points)
            cal_prior, values = calibrated_prior(cal_ds, prior_design, f"{arm}-calibrated", seed)
            calibrations.setdefault(arm, []).append(values)
            console.print(f"seed {seed} {arm:>8} calibrated prior {values} "
                          f"[{time.perf_counter() - t_start:.0f} s]")  # fmt: skip
            if arm == "sobol":
                reference_point("calibrated_only", cal_prior, Xt, Yt, floor.mse, loop, reference)
            for n, frame in points:
                X, Y, _ = _usable(frame)
                if len(np.unique(frame["target_id"])) < 4 or len(X) < 4:
                    continue
                base = default_zoo(seed=seed, names=[args.model])[args.model]
                fits = [(arm, base), (f"{arm}_prior", PriorResidual(base, cal_prior))]
                if arm == "sobol":
                    fits.append(("sobol_nominal_prior", PriorResidual(base, prior)))
                for name, model in fits:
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
                if args.json:  # every finished point is kept: a long run can stop any time
                    write(_document(curves, calibrations, args, floors, real_design, prior,
                                    load_start, t_start))  # fmt: skip

    doc = _document(curves, calibrations, args, floors, real_design, prior, load_start, t_start)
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
    return _picture(args.json, args.png)


def _picture(json_path: str, png: str) -> int:
    """Draw the learning curves of ``json_path`` into ``png`` (the report's own figure)."""
    if png and json_path:
        from continuumlab.report.figures.learning_curves import learning_curves_figure
        from continuumlab.results import LearningCurves

        print(f"wrote {learning_curves_figure(LearningCurves.load(json_path), png)}")
    return 0


def _merge(paths: list[str], out: str) -> int:
    """Write the document of the seeds of several runs of one configuration to ``out``."""
    from types import SimpleNamespace

    docs = [json.loads(open(p).read()) for p in paths]
    for d in docs:  # a run's own file, or one written before the schema's version key
        d.pop("schema", None)
        d.pop("schema_version", None)
    same = ("model", "repeats", "segments", "limit_deg", "batch", "loop_targets",
            "test_targets", "grid_steps", "quick", "reality")  # fmt: skip
    for d, p in zip(docs[1:], paths[1:], strict=True):
        bad = [k for k in same if d.get(k) != docs[0].get(k)]
        if bad:
            raise SystemExit(f"{p}: not the configuration of {paths[0]} ({', '.join(bad)} differ)")
    curves: dict[str, dict[int, list[tuple[float, float]]]] = {}
    calibrations: dict[str, list[dict[str, float]]] = {}
    floors: list[float] = []
    for d in docs:
        for name, by_n in d["points"].items():
            for n, pts in by_n.items():
                curves.setdefault(name, {}).setdefault(int(n), []).extend(map(tuple, pts))
        for arm, vals in d["calibrated"]["values"].items():
            calibrations.setdefault(arm, []).extend(vals)
        floors.extend(d["noise_floors_mse_mm2"])
    d0 = docs[0]
    args = SimpleNamespace(
        model=d0["model"], seeds=sum(d["seeds"] for d in docs), repeats=d0["repeats"],
        segments=d0["segments"], limit=d0["limit_deg"], batch=d0["batch"],
        loop_targets=d0["loop_targets"], test_targets=d0["test_targets"],
        grid_steps=d0["grid_steps"], quick=d0["quick"],
        friction=d0["reality"]["tendon_friction_coefficient"],
        first_seed=min(d["first_seed"] for d in docs),
    )  # fmt: skip
    from continuumlab.collection.prior import PriorRecord
    from continuumlab.robot.design import RobotDesign

    real = RobotDesign.from_dict(d0["reality"]["design"])
    prior = PriorRecord.model_validate(
        {k: v for k, v in d0["prior"].items() if k != "schema_version"}
    ).inverse()
    t0 = time.perf_counter() - sum(d["wall_seconds"] for d in docs)
    doc = _document(curves, calibrations, args, floors, real, prior,
                    tuple(d0["load_average"]["start"]), t0)  # fmt: skip
    doc["runs"] = [
        {
            "file": os.path.basename(p),
            "first_seed": d["first_seed"],
            "seeds_done": d["seeds_done"],
            "wall_seconds": d["wall_seconds"],
            "load_average": d["load_average"],
        }
        for p, d in zip(paths, docs, strict=True)
    ]
    _save(doc, out)
    for line in doc["verdict"]:
        print(line)
    return 0


def _save(doc: dict[str, Any], path: str) -> None:
    """Write ``doc`` through its schema (:class:`continuumlab.results.LearningCurves`)."""
    from continuumlab.results import LearningCurves

    LearningCurves.from_document({"schema_version": LearningCurves.VERSION, **doc}).save(path)


def _interval(values: list[float]) -> tuple[float, float, float]:
    """Mean and 95 % t-interval over seeds (the mean itself twice for one seed)."""
    from scipy import stats

    v = np.asarray(values, dtype=float)
    m = float(v.mean())
    if len(v) < 2:
        return m, m, m
    h = float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))
    return m, m - h, m + h


#: Fixed controllers, one figure per seed (no data of their own).
REFERENCES = ("prior_only", "calibrated_only", "oracle")


def _document(
    curves: dict[str, dict[int, list[tuple[float, float]]]],
    calibrations: dict[str, list[dict[str, float]]],
    args: Any,
    floors: list[float],
    real_design: Any,
    prior: Any,
    load_start: tuple[float, float, float],
    t_start: float,
) -> dict[str, Any]:
    arms: dict[str, Any] = {}
    for name, by_n in curves.items():
        if name in REFERENCES:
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
    refs: dict[str, Any] = {}
    for name in REFERENCES:
        pts = curves.get(name, {}).get(0, [])
        if pts:
            ratio, rms = _interval([r for r, _ in pts]), _interval([c for _, c in pts])
            refs[name] = {
                "test_mse_ratio": ratio[0], "test_mse_ratio_low": ratio[1],
                "test_mse_ratio_high": ratio[2], "closed_loop_rms_deg": rms[0],
                "closed_loop_rms_deg_low": rms[1], "closed_loop_rms_deg_high": rms[2],
                "seeds": len(pts),
            }  # fmt: skip
    doc: dict[str, Any] = {
        "benchmark": "sample_efficiency",
        "model": args.model,
        "seeds": args.seeds,
        "seeds_done": len(curves.get("oracle", {}).get(0, [])),
        "repeats": args.repeats,
        "segments": args.segments,
        "limit_deg": args.limit,
        "batch": args.batch,
        "loop_targets": args.loop_targets,
        "test_targets": args.test_targets,
        "grid_steps": list(args.grid_steps),
        "quick": bool(args.quick),
        "frame": "tracker",
        "noise_floor_mse_mm2": float(np.mean(floors)),
        "noise_floors_mse_mm2": list(floors),
        "first_seed": args.first_seed,
        "reality": {
            **REALITY,
            "tracker_rotation_deg": list(REALITY["tracker_rotation_deg"]),
            "tendon_friction_coefficient": args.friction,
            "design": real_design.to_dict(),
        },
        "prior": prior.to_dict(),
        "calibrated": {
            "parameters": list(CALIBRATED),
            "targets": CALIBRATION_TARGETS,
            "values": calibrations,
        },
        "references": refs,
        "points": {
            name: {str(n): [list(p) for p in pts] for n, pts in by_n.items()}
            for name, by_n in curves.items()
        },
        "arms": arms,
        "load_average": {"start": list(load_start), "end": list(os.getloadavg())},
        "wall_seconds": time.perf_counter() - t_start,
    }
    doc["verdict"] = _verdict(arms, refs)
    return doc


def _verdict(arms: dict[str, Any], refs: dict[str, Any]) -> list[str]:
    """The issue's targets, each met or not, in one line each (and the oracle's bound)."""
    lines = []
    oracle = refs.get("oracle")
    if oracle:
        ok = oracle["closed_loop_rms_deg"] < TARGET_CL_DEG
        lines.append(
            f"oracle (reality's own inverse) closed loop {oracle['closed_loop_rms_deg']:.3f} deg, "
            f"{oracle['test_mse_ratio']:.2f}x floor: the {TARGET_CL_DEG} deg target is "
            f"{'within' if ok else 'out of'} reach of a history-free map"
        )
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
