"""The document of ``sample_efficiency.py``: curves with intervals, the verdict, merging runs.

Every figure is kept by arm, number of targets and *seed* (``points``: lists of
``[ratio, closed-loop deg, seed]``), so that runs of other seeds or other arms
(``sample_efficiency.py --first-seed K --arms ...``) combine with ``--merge``:
per arm, ``n`` and seed. A figure that two runs both hold must agree (the same
seeds give the same curves); the merge says which it checked, and refuses
figures that disagree.
"""

from __future__ import annotations

import json
import math
import os
import time
from typing import Any

import numpy as np

#: How the reality robot differs from the prior (the nominal design).
REALITY: dict[str, Any] = {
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
TARGET_RATIO, TARGET_CL_DEG, AT = 1.5, 0.15, 100
#: Fixed controllers, one figure per seed (no data of their own).
REFERENCES = ("prior_only", "calibrated_only", "oracle")
#: Two runs' figures of one arm, n and seed agree when within this (relative).
SAME = 1e-9

#: GPR's optimiser restarts in these curves: the zoo's default until 580f0bb (now 0), kept
#: so that every arm and seed of a run is the same model (files without ``model_params``
#: were all written with it).
GPR_RESTARTS = 2

#: curves[name][n][seed] = (test MSE / floor, closed-loop RMS deg)
Curves = dict[str, dict[int, dict[int, tuple[float, float]]]]
#: selections[arm][n][seed] = (residual kept 1/0, held-out MSE of the prior alone and of
#: prior + residual (mm^2), standard error of their difference): ``_prior_selected`` arms
Selections = dict[str, dict[int, dict[int, tuple[float, ...]]]]
#: calibrations[arm][seed] = the calibrated prior's fitted values by parameter path
Calibrations = dict[str, dict[int, dict[str, float]]]


def model_params(args: Any) -> dict[str, Any]:
    """The hyperparameters set on the zoo's model for these curves (``--gpr-restarts``)."""
    return {"n_restarts_optimizer": int(args.gpr_restarts)} if args.model == "GPR" else {}


def save(doc: dict[str, Any], path: str) -> None:
    """Write ``doc`` through its schema (:class:`continuumlab.results.LearningCurves`)."""
    from continuumlab.results import LearningCurves

    LearningCurves.from_document({"schema_version": LearningCurves.VERSION, **doc}).save(path)


def interval(values: list[float]) -> tuple[float, float, float]:
    """Mean and 95 % t-interval over seeds (the mean itself twice for one seed)."""
    from scipy import stats

    v = np.asarray(values, dtype=float)
    m = float(v.mean())
    if len(v) < 2:
        return m, m, m
    h = float(stats.t.ppf(0.975, len(v) - 1) * v.std(ddof=1) / math.sqrt(len(v)))
    return m, m - h, m + h


def _figures(by_seed: dict[int, tuple[float, float]]) -> dict[str, float | int]:
    ratio = interval([r for r, _ in by_seed.values()])
    rms = interval([c for _, c in by_seed.values()])
    return {
        "test_mse_ratio": ratio[0], "test_mse_ratio_low": ratio[1],
        "test_mse_ratio_high": ratio[2], "closed_loop_rms_deg": rms[0],
        "closed_loop_rms_deg_low": rms[1], "closed_loop_rms_deg_high": rms[2],
        "seeds": len(by_seed),
    }  # fmt: skip


def document(
    curves: Curves,
    calibrations: Calibrations,
    args: Any,
    floors: dict[int, float],
    real_design: Any,
    prior: Any,
    selections: Selections,
    load_start: tuple[float, float, float],
    t_start: float,
) -> dict[str, Any]:
    """The learning-curve document of these figures (``LearningCurves``' fields)."""
    mean_floor = float(np.mean(list(floors.values()))) if floors else float("nan")
    arms: dict[str, Any] = {}
    for name, by_n in curves.items():
        if name in REFERENCES:
            continue
        rows = []
        for n in sorted(by_n):
            f = _figures(by_n[n])
            mm2 = float(f["test_mse_ratio"]) * mean_floor
            rows.append({"n_targets": n, **f, "test_mse_mm2": mm2})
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
    refs = {name: _figures(curves[name][0]) for name in REFERENCES if curves.get(name, {}).get(0)}
    seeds = sorted(floors)
    doc: dict[str, Any] = {
        "benchmark": "sample_efficiency",
        "model": args.model,
        "model_params": model_params(args),
        "seeds": args.seeds,
        "seeds_done": len(seeds),
        "seed_list": seeds,
        "repeats": args.repeats,
        "segments": args.segments,
        "limit_deg": args.limit,
        "batch": args.batch,
        "loop_targets": args.loop_targets,
        "test_targets": args.test_targets,
        "grid_steps": list(args.grid_steps),
        "quick": bool(args.quick),
        "frame": "tracker",
        "noise_floor_mse_mm2": mean_floor,
        "noise_floors_mse_mm2": [floors[s] for s in seeds],
        "first_seed": min(seeds) if seeds else args.first_seed,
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
            "values": {
                arm: [{**v, "seed": float(s)} for s, v in sorted(by_seed.items())]
                for arm, by_seed in calibrations.items()
            },
        },
        "references": refs,
        "points": {
            name: {
                str(n): [[r, c, float(s)] for s, (r, c) in sorted(by_seed.items())]
                for n, by_seed in sorted(by_n.items())
            }
            for name, by_n in curves.items()
        },
        "arms": arms,
        "selection": {
            name: {
                str(n): [[float(s), *v] for s, v in sorted(by_seed.items())]
                for n, by_seed in sorted(by_n.items())
            }
            for name, by_n in selections.items()
        },
        "load_average": {"start": list(load_start), "end": list(os.getloadavg())},
        "wall_seconds": time.perf_counter() - t_start,
    }
    doc["verdict"] = verdict(arms, refs)
    return doc


def verdict(arms: dict[str, Any], refs: dict[str, Any]) -> list[str]:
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
    for name in ("adaptive_prior", "adaptive_prior_selected"):
        ap = arms.get(name)
        if not ap:
            continue
        n = ap["targets_to_1_5x_floor"]
        ok = n is not None and n <= AT
        lines.append(f"{name} within {TARGET_RATIO}x floor with <= {AT} targets: "
                     f"{'met' if ok else 'not met'} (reached at {n})")  # fmt: skip
        cl = ap["closed_loop_rms_deg_at_100"]
        ok = cl is not None and cl < TARGET_CL_DEG
        lines.append(f"{name} closed loop < {TARGET_CL_DEG} deg at {AT}: "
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


def _seeds_of(d: dict[str, Any], path: str) -> list[int]:
    """The seeds of a run's document, in the order of its floors."""
    if d.get("seed_list") is not None:
        return [int(s) for s in d["seed_list"]]
    if d["seeds_done"] != 1:  # a file from before seed_list: its lists are seed order
        raise SystemExit(f"{path}: a run of several seeds without seed_list cannot be merged")
    return [int(d["first_seed"])]


def _agree(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    return all(abs(x - y) <= SAME * max(1.0, abs(x)) for x, y in zip(a, b, strict=True))


def merge(paths: list[str], out: str) -> dict[str, Any]:
    """Write the document of several runs of one configuration to ``out``; return it.

    Figures are combined per arm, ``n`` and seed. Raises SystemExit (one line) when
    the runs' configurations differ or two runs disagree on a figure.
    """
    from types import SimpleNamespace

    from continuumlab.collection.prior import PriorRecord
    from continuumlab.robot.design import RobotDesign

    docs = [json.loads(open(p, encoding="utf-8").read()) for p in paths]
    for d in docs:  # a file from before model_params: GPR then restarted twice
        if d.get("model_params") is None:
            d["model_params"] = (
                {"n_restarts_optimizer": GPR_RESTARTS} if d["model"] == "GPR" else {}
            )
    same = ("model", "model_params", "repeats", "segments", "limit_deg", "batch", "loop_targets",
            "test_targets", "grid_steps", "quick", "reality")  # fmt: skip
    for d, p in zip(docs[1:], paths[1:], strict=True):
        bad = [k for k in same if d.get(k) != docs[0].get(k)]
        if bad:
            raise SystemExit(f"{p}: not the configuration of {paths[0]} ({', '.join(bad)} differ)")
    curves: Curves = {}
    calibrations: Calibrations = {}
    selections: Selections = {}
    floors: dict[int, float] = {}
    checked: list[list[str]] = [[] for _ in docs]
    seen: dict[tuple[str, int], tuple[float, ...]] = {}

    def put(store: dict[int, Any], seed: int, value: Any, figures: tuple[float, ...],
            what: str, k: int) -> None:  # fmt: skip
        if seed in store:
            old = seen[(what, seed)]
            if len(old) != len(figures) or not _agree(old, figures):
                raise SystemExit(f"{paths[k]}: {what} of seed {seed} is {figures}, "
                                 f"another run has {old}: the runs disagree")  # fmt: skip
            checked[k].append(f"{what} seed {seed}")
        store[seed] = value
        seen[(what, seed)] = figures

    for k, (d, p) in enumerate(zip(docs, paths, strict=True)):
        seeds = _seeds_of(d, p)
        for s, f in zip(seeds, d["noise_floors_mse_mm2"], strict=True):
            put(floors, s, float(f), (float(f),), "noise floor", k)
        for name, by_n in d["points"].items():
            for n, pts in by_n.items():
                for i, pt in enumerate(pts):
                    seed = int(pt[2]) if len(pt) > 2 else seeds[i]
                    store = curves.setdefault(name, {}).setdefault(int(n), {})
                    figs = (float(pt[0]), float(pt[1]))
                    put(store, seed, figs, figs, f"{name} n={n}", k)
        for name, by_n in (d.get("selection") or {}).items():
            for n, rows in by_n.items():
                store = selections.setdefault(name, {}).setdefault(int(n), {})
                for row in rows:
                    figs = tuple(float(x) for x in row[1:])
                    put(store, int(row[0]), figs, figs, f"{name} selection n={n}", k)
        for arm, vals in d["calibrated"]["values"].items():
            for i, v in enumerate(vals):
                seed = int(v.get("seed", seeds[i]))
                fitted = {key: x for key, x in v.items() if key != "seed"}
                figs = tuple(float(fitted[key]) for key in sorted(fitted))
                put(calibrations.setdefault(arm, {}), seed, fitted, figs, f"{arm} calibration", k)
    d0 = docs[0]
    args = SimpleNamespace(
        model=d0["model"], seeds=len(floors), repeats=d0["repeats"],
        gpr_restarts=d0["model_params"].get("n_restarts_optimizer", GPR_RESTARTS),
        segments=d0["segments"], limit=d0["limit_deg"], batch=d0["batch"],
        loop_targets=d0["loop_targets"], test_targets=d0["test_targets"],
        grid_steps=d0["grid_steps"], quick=d0["quick"],
        friction=d0["reality"]["tendon_friction_coefficient"], first_seed=min(floors),
    )  # fmt: skip
    real = RobotDesign.from_dict(d0["reality"]["design"])
    prior = PriorRecord.model_validate(
        {k: v for k, v in d0["prior"].items() if k != "schema_version"}
    ).inverse()
    t0 = time.perf_counter() - sum(d["wall_seconds"] for d in docs)
    doc = document(curves, calibrations, args, floors, real, prior, selections,
                   tuple(d0["load_average"]["start"]), t0)  # fmt: skip
    doc["runs"] = [
        {
            "file": os.path.basename(p),
            "seeds": _seeds_of(d, p),
            "arms": sorted(d["points"]),
            "wall_seconds": d["wall_seconds"],
            "load_average": d["load_average"],
            "reproduced": checked[k],
        }
        for k, (p, d) in enumerate(zip(paths, docs, strict=True))
    ]
    save(doc, out)
    for line in doc["verdict"]:
        print(line)
    for k, p in enumerate(paths):
        figures = [c for c in checked[k] if not c.startswith("noise floor")]
        if figures:
            print(f"{os.path.basename(p)}: reproduced {', '.join(figures)}")
    return doc
