"""The content of report.html, section by section, read from the files of a run.

Each ``*_section`` function reads one stage's files in DIR and returns what the
template shows (rows as formatted strings, images as data URIs); a section
whose files are missing returns ``{"present": False}``. Tables shown are also
written as CSV into ``DIR/tables/``, the report's own figures as PNG and SVG into
``DIR/report/figures/``.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from continuumlab.report.run_files import AnimationSummary
from continuumlab.report.section_parts import (
    closed_loop_caption,
    figure_both,
    fmt_num,
    fmt_us,
    fmt_value,
    image_entry,
    polynomial_text,
    script_safe,
    sort_key,
    unit_of,
    write_table,
)

if TYPE_CHECKING:
    from continuumlab.evaluate.leaderboard import Leaderboard
    from continuumlab.experiments.loop_result import ClosedLoopResult

#: An empty plotly figure: the robot's 3D view of a run without saved poses.
_NO_PLOT = '{"data": [], "layout": {}}'


def run_record(root: Path) -> dict[str, Any]:
    """``DIR/run.json`` (what ran, in which mode); a plain simulated run when it is missing."""
    from continuumlab.report.run_files import RunRecord

    path = root / RunRecord.FILE
    return (RunRecord.load(path) if path.is_file() else RunRecord()).model_dump(mode="python")


def robot_section(root: Path, files: list[Path]) -> dict[str, Any]:
    path = root / "robot.json"
    if not path.is_file():
        return {"present": False}
    from continuumlab.report.figures.robot import pose_views, robot_figure
    from continuumlab.report.interactive import robot_json
    from continuumlab.robot.design import RobotDesign
    from continuumlab.robot.poses import RobotPoses

    design = RobotDesign.load(path)
    rows = [[k, fmt_value(v), unit_of(k)] for k, v in design.to_dict().items()]
    rows += [
        ["n_vertebrae (derived)", str(design.n_vertebrae), ""],
        ["length_mm (derived)", f"{design.length_mm:g}", "mm"],
        [
            "joint_stiffness_Nm_per_rad (derived)",
            f"{design.joint_stiffness_Nm_per_rad:.4g}",
            "N·m/rad",
        ],
    ]
    files.append(write_table(root, "robot_parameters", ["parameter", "value", "unit"], rows))
    png = root / "report" / "figures" / "robot.png"
    # the poses were solved by the data stage (robot_poses.json): drawn, never simulated
    poses = RobotPoses.load_for(root, design.n_vertebrae)
    if poses is not None:
        files += figure_both(lambda p: robot_figure(design, p, poses), png)
    return {
        "present": True,
        "rows": rows,
        "csv": "tables/robot_parameters.csv",
        "figure": image_entry(root, png, "The robot at rest and bent by the baseline")
        if poses
        else None,
        "plot": script_safe(robot_json(pose_views(design, poses))) if poses else _NO_PLOT,
        "segments": design.segments,
    }


def validation_section(root: Path, files: list[Path]) -> dict[str, Any]:
    folder = root / "sweep"
    if not (folder / "sweep.csv").is_file():
        return {"present": False}
    from continuumlab.experiments.sweep_files import SweepRecordings, load_deviations

    dev_file = folder / "deviations.csv"
    dev = load_deviations(dev_file) if dev_file.is_file() else None
    rows = []
    if dev is not None:
        rows = [
            [str(int(n)), str(axis), f"{rms:.2f}", f"{top:.2f}"]
            for n, axis, rms, top in zip(
                dev["segments"], dev["axis"], dev["rms_deg"], dev["max_abs_deg"], strict=True
            )
        ]
        files.append(
            write_table(
                root,
                "sweep_deviations",
                ["N", "axis", "RMS deviation [deg]", "max |dev| [deg]"],
                rows,
            )
        )
    motions = sorted(folder.glob("motion_N*.png"), key=lambda p: int(re.sub(r"\D", "", p.stem)))
    shapes_plot = None
    if (folder / SweepRecordings.FILE).is_file():
        from continuumlab.report.interactive import shapes_figure

        recordings = SweepRecordings.load(folder / SweepRecordings.FILE).runs
        shapes = {n: (r.end_backbone_mm, r.targets, r.axes) for n, r in sorted(recordings.items())}
        shapes_plot = script_safe(shapes_figure(shapes))
    return {
        "present": True,
        "rows": rows,
        "csv": "tables/sweep_deviations.csv",
        "deviations": image_entry(
            root, folder / "deviations.png", "Deviations per number of segments N"
        ),
        "motions": [
            image_entry(root, p, f"Motion over time, {p.stem[7:].replace('N', 'N = ')}")
            for p in motions
        ],
        "shapes_plot": shapes_plot,
    }


def measured_on(root: Path) -> str:
    """The robot ``DIR/data.parquet`` was measured on (its ``hardware`` line), or ""."""
    import json

    import pyarrow.parquet as pq

    from continuumlab.data.integrity import PARQUET_KEY

    path = root / "data.parquet"
    if not path.is_file():
        return ""
    try:
        info = json.loads((pq.read_schema(path).metadata or {}).get(PARQUET_KEY, b"{}"))
        line = info.get("meta", {}).get("hardware", "")
    except (OSError, ValueError, AttributeError):
        return ""  # the data stage's own checks say what is wrong with the file
    return line if isinstance(line, str) else ""


def data_section(root: Path, files: list[Path]) -> dict[str, Any]:
    from continuumlab.data.summary import DatasetSummary

    path = root / "data" / DatasetSummary.FILE
    if not path.is_file():
        return {"present": False}
    summary = DatasetSummary.load(path)
    hardware = measured_on(root)
    rows = [
        *([["measured on hardware", hardware]] if hardware else []),
        ["rows", str(summary.rows)],
        ["targets", str(summary.targets)],
        ["reachable targets", f"{summary.reachable_targets} ({summary.reachable_share:.1%})"],
        ["converged rows", f"{summary.converged_share:.1%}"],
        ["collection order known", "yes" if summary.has_order else "no"],
    ]
    for col, rng in summary.ranges.items():
        rows.append([f"range of {col}", "n/a" if rng is None else f"{rng[0]:.3f} … {rng[1]:.3f}"])
    nf = summary.noise_floor
    if nf:
        per = ", ".join(f"{k} {v:.3g}" for k, v in nf.per_output_mse.items())
        rows.append(["noise floor MSE [mm²]", f"{nf.mean_mse:.3g} ({per})"])
    files.append(write_table(root, "data_summary", ["what", "value"], rows))
    figs = [
        image_entry(
            root, root / "data" / "data_collection.png", "Inputs and outputs in collection order"
        ),
        image_entry(root, root / "data" / "workspace.png", "Reached and unreachable targets"),
    ]
    return {
        "present": True,
        "rows": rows,
        "csv": "tables/data_summary.csv",
        "figures": [f for f in figs if f],
    }


def load_leaderboard(root: Path) -> Leaderboard | None:
    """The benchmark's Leaderboard, ranked by the closed loop when that stage ran.

    With ``DIR/closed_loop/`` the rows are ordered by the one definition of
    "best" (:data:`continuumlab.experiments.cost.BEST_RULE`), so the
    leaderboard's best is the closed loop's best raw model; without it, by CV MSE.
    """
    if not (root / "benchmark" / "leaderboard.json").is_file():
        return None
    from continuumlab.evaluate.benchmark import Leaderboard

    board = Leaderboard.load(root / "benchmark")
    loop = load_closed_loop(root)
    if loop is not None:
        board = board.ranked_by_closed_loop(*loop.model_scores())
    return board


def load_closed_loop(root: Path) -> ClosedLoopResult | None:
    """``DIR/closed_loop/`` through :meth:`ClosedLoopResult.load`, or None without it."""
    if not (root / "closed_loop" / "closed_loop.json").is_file():
        return None
    from continuumlab.experiments.loop_result import ClosedLoopResult

    return ClosedLoopResult.load(root / "closed_loop")


def leaderboard_section(root: Path, board: Leaderboard | None, files: list[Path]) -> dict[str, Any]:
    if board is None:
        return {"present": False}
    from continuumlab.report.tables import HEADER, summary_rows

    header, body = list(HEADER), summary_rows(board)
    if board.ranked_by == "closed_loop_rms_unseen":
        header.append("closed-loop RMS, unseen [deg]")
        frame = board.to_frame()
        for row in body:
            row.append(fmt_num(frame.loc[row[0], "closed_loop_rms_deg"], 3))
    files.append(write_table(root, "leaderboard", header, body))
    raw = board.to_json_dict()
    return {
        "present": True,
        "header": header,
        "rows": body,
        "models": board.models,
        "best": board.best,
        "caption": board.caption(),
        "notes": board.notes,
        "floor": board.noise_floor_mse,
        "csv": "tables/leaderboard.csv",
        "json": script_safe(json.dumps(raw)),
        "accuracy": image_entry(
            root, root / "benchmark" / "figures" / "accuracy_vs_time.png", "Accuracy against cost"
        ),
    }


def models_section(root: Path, board: Leaderboard | None) -> dict[str, Any]:
    if board is None:
        return {"present": False}
    figs = root / "benchmark" / "figures"
    models = []
    for m in board.models:
        models.append(
            {
                "name": m,
                "predictions": image_entry(
                    root, figs / f"predictions_{m}.png", f"{m}: predicted vs measured"
                ),
                "epochs": image_entry(root, figs / f"epochs_{m}.png", f"{m}: training curve"),
            }
        )
    return {"present": True, "models": models}


def surfaces_section(
    root: Path, board: Leaderboard | None, points: int, files: list[Path]
) -> dict[str, Any]:
    if board is None:
        return {"present": False}
    from continuumlab.report.interactive import surfaces_figure, surfaces_static
    from continuumlab.report.surfaces import load_commands, model_surfaces

    commands = load_commands(root / "benchmark", board.models)
    if not commands or len(board.inputs) != 2:
        return {"present": False}
    X = board.X_test
    lo = np.floor(X.min(axis=0)) if len(X) else np.array([-90.0, -90.0])
    hi = np.ceil(X.max(axis=0)) if len(X) else np.array([90.0, 90.0])
    surfaces = model_surfaces(commands, (lo[0], hi[0]), (lo[1], hi[1]), points)
    best = board.best if board.best in commands else next(iter(commands))
    measured = (X, board.Y_test) if len(X) else None
    plot = surfaces_figure(surfaces, tuple(board.outputs), measured, best=best)
    png = root / "report" / "figures" / "surfaces.png"
    files += figure_both(surfaces_static, surfaces, tuple(board.outputs), best, png)
    return {
        "present": True,
        "plot": script_safe(plot),
        "static": image_entry(root, png, f"Learned map of {best}"),
        "best": best,
        "inputs": list(board.inputs),
    }


def equations_section(root: Path, files: list[Path]) -> dict[str, Any]:
    from continuumlab.identify.identification import Identification

    path = root / "identify" / "transfer_functions.json"
    if not path.is_file():
        return {"present": False}
    ident = Identification.load(path)
    terms = list(next(iter(ident.functions.values())).terms)
    functions = []
    rows = []
    for key, tf in ident.functions.items():
        # a function may carry its own terms (a compact one of higher degree)
        own, rep = list(tf.terms), ident.reports[key]
        equations = []
        for out, coefs in zip(tf.outputs, tf.coefficients.tolist(), strict=True):
            equations.append(f"{out} = {polynomial_text(own, coefs)}")
            rows += [[tf.name, out, t, f"{c:.9g}"] for t, c in zip(own, coefs, strict=True)]
        functions.append(
            {
                "name": tf.name,
                "equations": equations,
                "fidelity_r2": fmt_num(rep.fidelity_r2, 5),
                "test_mse": fmt_num(rep.test_mse, 4),
                "ratio": fmt_num(rep.mse_ratio_to_noise_floor, 3),
            }
        )
    header = ["function", "output", "term", "coefficient"]
    files.append(write_table(root, "transfer_functions", header, rows))
    figs = sorted((root / "identify" / "figures").glob("*.png"))
    return {
        "present": True,
        "terms": terms,
        "functions": functions,
        "csv": "tables/transfer_functions.csv",
        "figures": [image_entry(root, p, p.stem.replace("_", " ")) for p in figs],
    }


def closed_loop_section(root: Path, files: list[Path]) -> dict[str, Any]:
    """Every controller on unseen targets (mean RMS and its 95 % interval over the draws),
    the on-grid sweeps apart, the operation count and the timing with the machine's load."""
    section: dict[str, Any] = {"present": False}
    result = load_closed_loop(root)
    if result is not None:
        from continuumlab.experiments.cost import BEST_RULE

        header = [
            "controller",
            "RMS error, unseen [deg]",
            "95 % interval [deg]",
            "max error [deg]",
            "RMS position error [mm]",
            "on-grid RMS [deg]",
            "operations per command",
            "µs per command (load)",
        ]
        rows = [
            [
                s.name,
                fmt_num(s.rms_error_deg, 4),
                f"{fmt_num(s.rms_ci95_low_deg, 3)}–{fmt_num(s.rms_ci95_high_deg, 3)}",
                fmt_num(s.max_error_deg, 4),
                fmt_num(s.rms_position_error_mm, 4),
                fmt_num(s.on_grid_rms_error_deg, 4),
                f"{s.operations_per_command:,}" + ("" if s.within_budget else " (over budget)"),
                f"{fmt_num(s.us_per_command, 4)} ({fmt_num(s.load_average, 2)})",
            ]
            for s in sorted(result.scores, key=lambda s: sort_key(s.rms_error_deg))
        ]
        files.append(write_table(root, "closed_loop", header, rows))
        bend = result.by_bend()
        files.append(
            write_table(
                root,
                "closed_loop_by_bend",
                list(bend.columns),
                [[str(v) for v in r] for r in bend.itertuples(index=False)],
            )
        )
        first = result.scores[0]
        caption = (
            f"Scored on {first.n_targets} unseen targets ({first.n_draws} independent draw(s), "
            f"none near a training target; {first.n_reachable} reachable), mean RMS over the draws "
            "with its 95 % interval; the paper's sweeps lie on the training grid and are shown "
            f"as on-grid figures only. {BEST_RULE} Times are Python's, on "
            f"{result.info.get('cores', '?')} cores at the load average in brackets."
        )
        figs = sorted((root / "closed_loop" / "figures").glob("*.png"))
        section.update(
            present=True,
            header=header,
            rows=rows,
            best=result.best,
            caption=caption,
            notes=list(result.info.get("notes", [])),
            csv="tables/closed_loop.csv",
            figures=[image_entry(root, p, closed_loop_caption(p.stem)) for p in figs],
        )
    anim_file = root / "animation" / AnimationSummary.FILE
    if anim_file.is_file():
        anim = AnimationSummary.load(anim_file)  # a damaged file is one line, not a guess
        rows = [[k, "–" if v is None else f"{v:.3f}"] for k, v in anim.rms_deviation_deg.items()]
        files.append(
            write_table(root, "sweep_under_best", ["controller", "RMS deviation [deg]"], rows)
        )
        section["animation"] = {
            "gif": image_entry(root, root / "animation" / "sweep.gif", "The sweep, side by side"),
            "rows": rows,
            "best": anim.best,
            "csv": "tables/sweep_under_best.csv",
        }
    return section


def variants_section(root: Path, files: list[Path]) -> dict[str, Any]:
    """The design sweep (``DIR/variants/summary.csv``): one row per robot variant."""
    from continuumlab.collection.variant_files import VariantSummary

    path = root / "variants" / VariantSummary.FILE
    if not path.is_file():
        return {"present": False}
    summary = VariantSummary.load(path)
    table = summary.to_frame()
    header = [
        "variant",
        "targets reached [%]",
        "reach [deg]",
        "baseline RMS error [mm]",
        "noise floor [mm²]",
        "best model",
        "its test MSE [mm²]",
        "× noise floor",
    ]
    rows = [
        [
            str(r["variant"]),
            fmt_num(100 * r["reachable_share"], 3),
            fmt_num(r["reach_deg"], 3),
            fmt_num(r["baseline_rmse_mm"], 3),
            fmt_num(r["noise_floor_mse_mm2"], 3),
            r["best_model"] if isinstance(r.get("best_model"), str) else "–",
            fmt_num(r.get("best_mse_mm2"), 3),
            fmt_num(r.get("best_over_floor"), 3),
        ]
        for _, r in table.iterrows()
    ]
    files.append(write_table(root, "variants", header, rows))
    figure = image_entry(
        root, root / "variants" / "figures" / "variants.png", "The robot variants compared"
    )
    return {
        "present": True,
        "header": header,
        "rows": rows,
        "closest": summary.closest_to_floor() or "",
        "csv": "tables/variants.csv",
        "figures": [f for f in (figure,) if f is not None],
    }


def recommendation(
    board: Leaderboard | None, ctx: dict[str, Any], files: list[Path], root: Path
) -> dict[str, Any]:
    """One recommendation: the best controller by :data:`~continuumlab.experiments.cost.BEST_RULE`.

    With a closed loop it is ``closed_loop.json``'s best; without one (no robot
    to drive), the model with the lowest cross-validated MSE, and the reasons
    say that the rule could not be applied.
    """
    if board is None:
        return {"present": False}
    from continuumlab.experiments.cost import BEST_RULE

    frame = board.to_frame()
    floor = board.noise_floor_mse
    result = load_closed_loop(root)
    reasons: list[str] = []
    if result is not None:
        choice = result.best
        pick = result.score(choice)
        reasons.append(BEST_RULE)
        text = f"closed-loop RMS on unseen targets {pick.rms_error_deg:.3g}°"
        if math.isfinite(pick.rms_ci95_low_deg):
            text += f" (95 % {pick.rms_ci95_low_deg:.3g}–{pick.rms_ci95_high_deg:.3g}°)"
        names = {s.name for s in result.scores}
        if "baseline" in names and choice != "baseline":
            base = result.score("baseline").rms_error_deg
            text += f"; the paper's baseline: {base:.3g}°"
            if pick.rms_error_deg > 0:
                text += f", {base / pick.rms_error_deg:.3g}× more"
        reasons.append(text)
        reasons.append(
            f"{pick.operations_per_command:,} operations per command; "
            f"{fmt_us(pick.us_per_command)} µs in Python at load average {pick.load_average:.2g}"
        )
        for s in result.scores:
            if not s.within_budget and s.rms_error_deg < pick.rms_error_deg:
                reasons.append(
                    f"{s.name} comes closer ({s.rms_error_deg:.3g}°) but costs "
                    f"{s.operations_per_command:,} operations per command, over the budget"
                )
        if result.best_model is not None:
            reasons.append(
                f"best raw model: {result.best_model}; compact controller: "
                f"{result.compact or 'none'}"
            )
    else:
        choice = board.best
        reasons.append(
            "no closed loop ran, so the rule (" + BEST_RULE + ") could not be applied: "
            "this is the model with the lowest cross-validated MSE"
        )
    model = choice.split(":", 1)[-1] if ":" in choice else choice
    if model in frame.index:
        r = frame.loc[model]
        text = f"test MSE {r['mse']:.3g} {board.mse_unit}"
        if floor:
            text += f" ({r['mse'] / floor:.3g}× the noise floor)"
        reasons.append(text if model == choice else f"distilled from {model}: {text}")
    rows = [["use", choice], *(["because", r] for r in reasons)]
    files.append(write_table(root, "recommendation", ["what", "text"], rows))
    return {
        "present": True,
        "choice": choice,
        "reasons": reasons,
        "csv": "tables/recommendation.csv",
    }


def provenance(root: Path, run: dict[str, Any], files: list[Path]) -> dict[str, Any]:
    stages = run.get("stages", [])
    rows = []
    for s in stages:
        # the report stage is running while it writes this page
        status = "this page" if s["status"] in ("pending", "running") else s["status"]
        seconds = f"{s.get('seconds', 0):.1f}" if status in ("ran", "reused") else ""
        rows.append([s.get("title", s["name"]), status, seconds, s.get("reason", "")])
    files.append(write_table(root, "stages", ["stage", "status", "seconds", "why"], rows))
    config = (
        (root / "config.toml").read_text(encoding="utf-8")
        if (root / "config.toml").is_file()
        else ""
    )
    from continuumlab.report.run_files import RunEnvironment

    env_file = root / RunEnvironment.FILE
    env = RunEnvironment.load(env_file).model_dump(mode="python") if env_file.is_file() else {}
    return {"stages": rows, "config": config, "environment": env, "csv": "tables/stages.csv"}


def summary_lines(ctx: dict[str, Any]) -> list[str]:
    lines = []
    if ctx["measured"]:
        lines.append(
            f"Learned from your own measurements ({ctx['run'].get('data_source')}); the simulator "
            "stages (validation sweep, animation) were skipped."
        )
    v = ctx["validation"]
    if v.get("present") and v["rows"]:
        n_max = max(v["rows"], key=lambda r: int(r[0]))[0]
        rms = max(float(r[2]) for r in v["rows"] if r[0] == n_max)
        lines.append(f"Baseline transfer function at N = {n_max}: RMS deviation up to {rms:.2f}°.")
    lb = ctx["leaderboard"]
    if lb.get("present"):
        floor = f"; noise floor {lb['floor']:.3g} mm²" if lb["floor"] else ""
        lines.append(
            f"{len(lb['models'])} models compared on held-out targets{floor}; "
            + (
                f"best raw model in closed loop on unseen targets: {lb['best']}."
                if ctx["closed_loop"].get("present")
                else f"lowest CV MSE: {lb['best']} (no closed loop ran)."
            )
        )
    rec = ctx["recommendation"]
    if rec.get("present"):
        # the rule itself stands in the recommendation section; here only the figures
        from continuumlab.experiments.cost import BEST_RULE

        why = [r for r in rec["reasons"] if r != BEST_RULE]
        lines.append(f"Recommendation: {rec['choice']} ({'; '.join(why)}).")
    return lines
