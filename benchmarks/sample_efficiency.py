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
        [--arms references adaptive sobol grid] [--png PATH] [--quick]
    python benchmarks/sample_efficiency.py --merge RUN.json ... --json PATH [--png PATH]

Runs of other seeds (``--first-seed``, one process each) or other arms (``--arms``)
are combined by ``--merge`` per arm, number of targets and seed
(:mod:`learning_curve_doc`): every seed's figures are kept in the JSON (``points``,
with their seed), and a figure two runs both hold must agree.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from learning_curve_doc import (
    CALIBRATED,
    CALIBRATION_TARGETS,
    GPR_RESTARTS,
    REALITY,
    Calibrations,
    Curves,
    Selections,
    document,
    merge,
    model_params,
    save,
)

GRID_STEPS = (60.0, 45.0, 30.0, 20.0, 15.0, 10.0)
#: What a run can do: the fixed references, then the samplers (each with its _prior arms).
ARMS = ("references", "adaptive", "sobol", "grid")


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


def _ok(frame: Any) -> np.ndarray:
    return frame["reachable"].to_numpy(bool) & frame["converged"].to_numpy(bool)


def _usable(frame: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    f = frame.loc[_ok(frame)]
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
    p.add_argument("--gpr-restarts", type=int, default=GPR_RESTARTS,
                   help="GPR's optimiser restarts (zoo default: 0 since 580f0bb).")  # fmt: skip
    p.add_argument("--test-targets", type=int, default=100)
    p.add_argument("--loop-targets", type=int, default=60)
    p.add_argument("--friction", type=float, default=REALITY["tendon_friction_coefficient"],
                   help="Tendon friction coefficient of the reality robot.")  # fmt: skip
    p.add_argument("--limit", type=float, default=90.0, help="Targets within +-LIMIT deg.")
    p.add_argument("--grid-steps", type=float, nargs="+", default=list(GRID_STEPS))
    p.add_argument("--quick", action="store_true", help="A small smoke run (CI).")
    p.add_argument("--arms", nargs="+", choices=ARMS, default=list(ARMS),
                   help="Run only these (references: prior_only and oracle; each sampler also "
                   "its _prior arms); --merge combines runs per arm and seed.")  # fmt: skip
    p.add_argument("--cache", default="",
                   help="Keep every collection's checkpoint under this folder: a rerun (other "
                   "arms, a model variant) measures nothing twice.")  # fmt: skip
    p.add_argument("--variants", nargs="*", choices=["selected", "replay"], default=["selected"],
                   help="Extra _prior arms: selected (the residual kept only where held-out "
                   "data show it helps), replay (learned against the calibrated prior "
                   "replaying the collection's paths).")  # fmt: skip
    p.add_argument("--json", default="")
    p.add_argument("--png", default="", help="Also draw the curves of --json into this PNG.")
    args = p.parse_args(argv)
    if args.merge:
        merge(args.merge, args.json)
        return _picture(args.json, args.png)
    if args.quick:
        args.seeds, args.sizes, args.segments, args.repeats = 1, [8, 16], 1, 2
        args.test_targets, args.loop_targets, args.grid_steps = 16, 12, [10.0, 5.0]
        args.limit = 15.0
        args.batch = 4
    console = Console(width=200)
    sys.stdout.reconfigure(line_buffering=True)  # type: ignore[union-attr]  # a log to follow
    load_start = os.getloadavg()
    t_start = time.perf_counter()
    prior_design = RobotDesign.preset("tensegrity-spine", segments=args.segments)
    real_design = reality_of(prior_design, args.friction)
    real = Simulator(real_design)
    noise = Noise()
    prior = PriorInverse(prior_design, name="tensegrity-spine")
    sizes = sorted(set(args.sizes))
    n_max = max(sizes)
    curves: Curves = {}
    floors: dict[int, float] = {}
    calibrations: Calibrations = {}
    selections: Selections = {}
    box = (-args.limit, args.limit)

    def write(doc: dict[str, Any]) -> None:
        save(doc, args.json)

    def measure(design: Any, seed: int, label: str) -> Any:
        # the checkpoint's key holds the robot, design, repeats and seed: a stale one refuses
        ck = os.path.join(args.cache, f"{label}-seed{seed}") if args.cache else None
        return collect(real, design, repeats=args.repeats, noise=noise, seed=seed,
                       checkpoint=ck, progress=False)  # fmt: skip

    def reference_point(name: str, seed: int, ctrl: Any, Xt: Any, Yt: Any, floor: float,
                        loop: Any, reference: Any) -> None:  # fmt: skip
        """One seed's figure of a fixed controller (no data): test MSE ratio, closed loop."""
        mse = float(np.mean((ctrl(Xt) - Yt) ** 2))
        res = closed_loop(real, {name: ctrl}, loop, reference=reference, timing=False)
        point = (mse / floor, float(res.score(name).rms_error_deg))
        curves.setdefault(name, {}).setdefault(0, {})[seed] = point
        console.print(f"seed {seed} {name:>16} {point[0]:8.2f}x  closed loop {point[1]:.3f} "
                      f"deg [{time.perf_counter() - t_start:.0f} s]")  # fmt: skip

    for seed in range(args.first_seed, args.first_seed + args.seeds):
        # the held-out test set: its own targets and seed, never offered to any sampler
        test_design = SobolDesign(args.test_targets, box, box, seed=10_000 + seed)
        test = measure(test_design, 10_000 + seed, "test").frame
        Xt, Yt, gt = _usable(test)
        floor = noise_floor(Xt, Yt, gt)
        if floor is None:
            raise SystemExit("the test set has no repeats: no noise floor")
        floors[seed] = floor.mse
        reach = _targets_of(test)[test.groupby("target_id")["reachable"].all().to_numpy()]
        loop = unseen_targets(
            reach, None, n=args.loop_targets, draws=1, seed=20_000 + seed, limit_deg=args.limit
        )
        reference = reference_poses(real, loop.targets)
        # references: the nominal prior alone, and reality's own inverse (the oracle)
        if "references" in args.arms:
            reference_point("prior_only", seed, prior, Xt, Yt, floor.mse, loop, reference)
            oracle = PriorInverse(real_design, name="reality")
            reference_point("oracle", seed, oracle, Xt, Yt, floor.mse, loop, reference)
        test_targets = _targets_of(test)

        def arm_points(arm: str, seed: int = seed, test_targets: Any = test_targets) -> Any:
            """Each arm's calibration data, then its frames by number of targets."""
            if arm == "grid":
                steps = sorted(args.grid_steps, reverse=True)  # the coarsest first
                grids = [measure(GridDesign(step, box, box, seed), seed, f"grid{step:g}")
                         for step in steps]  # fmt: skip
                yield 0, grids[0]  # the coarsest grid calibrates the grid's prior
                for ds in grids[1:] if len(grids) > 1 else grids:
                    yield len(_targets_of(ds.frame)), ds.frame, ds.frame
                return
            if arm == "sobol":
                ds = measure(SobolDesign(n_max, box, box, seed), seed, f"sobol{n_max}")
                # the first targets of the sequence (a Sobol' prefix), measured first
                first = SobolDesign(CALIBRATION_TARGETS, box, box, seed)
            else:
                design = AdaptiveDesign(n_max, args.batch, min(sizes), box, box, 2048, seed)
                ds = measure(design, seed, f"adaptive{n_max}")
                first = TargetList.of(design.initial_targets()[:CALIBRATION_TARGETS])
            full = ds.frame
            chosen = _targets_of(full)
            gap = np.abs(chosen[:, None, :] - test_targets[None, :, :]).max(axis=2).min()
            assert gap > 1e-6, "a test target was chosen by a sampler"
            # the calibration's pass over the arm's first targets, in an order of its own
            yield 0, measure(first, seed + 30_000, f"{arm}-first")
            for n in sizes:
                yield n, _prefix(full, n), full

        for arm in [a for a in ARMS[1:] if a in args.arms]:
            points = arm_points(arm)
            _, cal_ds = next(points)
            cal_prior, values = calibrated_prior(cal_ds, prior_design, f"{arm}-calibrated", seed)
            calibrations.setdefault(arm, {})[seed] = values
            console.print(f"seed {seed} {arm:>8} calibrated prior {values} "
                          f"[{time.perf_counter() - t_start:.0f} s]")  # fmt: skip
            if arm == "sobol":
                reference_point("calibrated_only", seed, cal_prior, Xt, Yt, floor.mse, loop,
                                reference)  # fmt: skip
            replayed: dict[int, Any] = {}  # the calibrated prior along each frame's paths
            for n, frame, full in points:
                X, Y, gid = _usable(frame)
                if len(np.unique(frame["target_id"])) < 4 or len(X) < 4:
                    continue
                base = default_zoo(seed=seed, names=[args.model])[args.model]
                base.set_params(**model_params(args))
                fits = [(arm, base, None), (f"{arm}_prior", PriorResidual(base, cal_prior), None)]
                if arm == "sobol":
                    fits.append(("sobol_nominal_prior", PriorResidual(base, prior), None))
                if "replay" in args.variants:
                    if id(full) not in replayed:
                        replayed[id(full)] = cal_prior.along_paths(full)
                    rows = full.index.get_indexer(frame.index[_ok(frame)])
                    P = replayed[id(full)][rows]
                    fits.append((f"{arm}_prior_replay", PriorResidual(base, cal_prior), P))
                if "selected" in args.variants:
                    fits.append((f"{arm}_prior_selected",
                                 PriorResidual(base, cal_prior, select=True), None))  # fmt: skip
                for name, model, P in fits:
                    if name.endswith("_selected"):
                        model.fit(X, Y, groups=gid)
                        sel = model.selection_
                        selections.setdefault(name, {}).setdefault(n, {})[seed] = (
                            float(sel["kept"]), sel["prior_mse"], sel["prior_residual_mse"],
                            sel["difference_se"],
                        )  # fmt: skip
                    else:
                        model.fit(X, Y) if P is None else model.fit(X, Y, prior_outputs=P)
                    mse = float(np.mean((model.predict(Xt) - Yt) ** 2))
                    ctrl = {name: ModelController(model, name=name)}
                    res = closed_loop(real, ctrl, loop, reference=reference, timing=False)
                    rms = float(res.score(name).rms_error_deg)
                    curves.setdefault(name, {}).setdefault(n, {})[seed] = (mse / floor.mse, rms)
                got = [(name, *curves[name][n][seed]) for name, _, _ in fits]
                shown = " / ".join(f"{name} {r:.2f}x {c:.3f} deg" for name, r, c in got)
                console.print(
                    f"seed {seed} n={n:<4} {shown} "
                    f"[{time.perf_counter() - t_start:.0f} s, load {os.getloadavg()[0]:.1f}]"
                )
                if args.json:  # every finished point is kept: a long run can stop any time
                    write(document(curves, calibrations, args, floors, real_design, prior,
                                   selections, load_start, t_start))  # fmt: skip

    doc = document(
        curves, calibrations, args, floors, real_design, prior, selections, load_start, t_start
    )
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


if __name__ == "__main__":
    raise SystemExit(main())
