"""The content of report.html, section by section, read from the files of a run.

Each ``*_section`` function reads one stage's files in DIR and returns what the
template shows (rows as formatted strings, images as data URIs); a section
whose files are missing returns ``{"present": False}``. Tables shown are also
written as CSV into ``DIR/tables/``, the report's own figures as PNG and SVG into
``DIR/report/figures/``.
"""

from __future__ import annotations

import base64
import json
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from continuumlab.io import atomic_path

#: Latency of one command a 1 kHz control loop can afford, µs.
LOOP_BUDGET_US = 1000.0


def run_record(root: Path) -> dict[str, Any]:
    """``DIR/run.json`` (what ran, in which mode); a plain simulated run when it is missing."""
    return _read_json(root / "run.json") or {"mode": "simulated", "stages": []}


def robot_section(root: Path, files: list[Path]) -> dict[str, Any]:
    path = root / "robot.json"
    if not path.is_file():
        return {"present": False}
    from continuumlab.report.figures.robot import (
        PICTURE_TARGETS,
        robot_figure,
        robot_geometry,
        robot_poses,
    )
    from continuumlab.report.interactive import robot_json
    from continuumlab.robot.design import RobotDesign

    design = RobotDesign.load(path)
    rows = [[k, _fmt_value(v), _unit(k)] for k, v in design.to_dict().items()]
    rows += [
        ["n_vertebrae (derived)", str(design.n_vertebrae), ""],
        ["length_mm (derived)", f"{design.length_mm:g}", "mm"],
        [
            "joint_stiffness_Nm_per_rad (derived)",
            f"{design.joint_stiffness_Nm_per_rad:.4g}",
            "N·m/rad",
        ],
    ]
    files.append(_write_table(root, "robot_parameters", ["parameter", "value", "unit"], rows))
    png = root / "report" / "figures" / "robot.png"
    poses = robot_poses(design, list(PICTURE_TARGETS))
    files += _both(lambda p: robot_figure(design, p, poses), png)
    views = [
        (
            ("at rest" if a == b == 0 else f"baseline command for α = {a:g}°, β = {b:g}°")
            + f": reached α = {pose.alpha:.1f}°, β = {pose.beta:.1f}°",
            robot_geometry(design, pose.backbone_mm),
        )
        for (a, b), pose in zip(PICTURE_TARGETS, poses, strict=True)
    ]
    return {
        "present": True,
        "rows": rows,
        "csv": "tables/robot_parameters.csv",
        "figure": _img(root, png, "The robot at rest and bent by the baseline"),
        "plot": script_safe(robot_json(views)),
        "segments": design.segments,
    }


def validation_section(root: Path, files: list[Path]) -> dict[str, Any]:
    folder = root / "sweep"
    if not (folder / "sweep.csv").is_file():
        return {"present": False}
    import pandas as pd

    dev = pd.read_csv(folder / "deviations.csv") if (folder / "deviations.csv").is_file() else None
    rows = []
    if dev is not None:
        rows = [
            [str(int(n)), str(axis), f"{rms:.2f}", f"{top:.2f}"]
            for n, axis, rms, top in zip(
                dev["segments"], dev["axis"], dev["rms_deg"], dev["max_abs_deg"], strict=True
            )
        ]
        files.append(
            _write_table(
                root,
                "sweep_deviations",
                ["N", "axis", "RMS deviation [deg]", "max |dev| [deg]"],
                rows,
            )
        )
    motions = sorted(folder.glob("motion_N*.png"), key=lambda p: int(re.sub(r"\D", "", p.stem)))
    shapes_plot = None
    traj_file = folder / "trajectories.npz"
    if traj_file.is_file():
        from continuumlab.report.interactive import shapes_figure

        with np.load(traj_file) as z:
            counts = sorted(int(k[1 : -len("_targets")]) for k in z.files if k.endswith("_targets"))
            shapes = {}
            for n in counts:
                targets = z[f"N{n}_targets"]
                half = len(targets) // 2
                axis = np.array(["yaw"] * half + ["pitch"] * (len(targets) - half))
                shapes[n] = (z[f"N{n}_end_backbone_mm"], targets, axis)
        shapes_plot = script_safe(shapes_figure(shapes))
    return {
        "present": True,
        "rows": rows,
        "csv": "tables/sweep_deviations.csv",
        "deviations": _img(root, folder / "deviations.png", "Deviations per number of segments N"),
        "motions": [
            _img(root, p, f"Motion over time, {p.stem[7:].replace('N', 'N = ')}") for p in motions
        ],
        "shapes_plot": shapes_plot,
    }


def data_section(root: Path, files: list[Path]) -> dict[str, Any]:
    summary = _read_json(root / "data" / "summary.json")
    if summary is None:
        return {"present": False}
    rows = [
        ["rows", str(summary["rows"])],
        ["targets", str(summary["targets"])],
        ["reachable targets", f"{summary['reachable_targets']} ({summary['reachable_share']:.1%})"],
        ["converged rows", f"{summary['converged_share']:.1%}"],
        ["collection order known", "yes" if summary["has_order"] else "no"],
    ]
    for col, rng in summary["ranges"].items():
        rows.append([f"range of {col}", "n/a" if rng is None else f"{rng[0]:.3f} … {rng[1]:.3f}"])
    nf = summary.get("noise_floor")
    if nf:
        per = ", ".join(f"{k} {v:.3g}" for k, v in nf["per_output_mse"].items())
        rows.append(["noise floor MSE [mm²]", f"{nf['mean_mse']:.3g} ({per})"])
    files.append(_write_table(root, "data_summary", ["what", "value"], rows))
    figs = [
        _img(root, root / "data" / "data_collection.png", "Inputs and outputs in collection order"),
        _img(root, root / "data" / "workspace.png", "Reached and unreachable targets"),
    ]
    return {
        "present": True,
        "rows": rows,
        "csv": "tables/data_summary.csv",
        "figures": [f for f in figs if f],
    }


def load_leaderboard(root: Path) -> Any:
    if not (root / "benchmark" / "leaderboard.json").is_file():
        return None
    from continuumlab.evaluate.benchmark import Leaderboard

    return Leaderboard.load(root / "benchmark")


def leaderboard_section(root: Path, board: Any, files: list[Path]) -> dict[str, Any]:
    if board is None:
        return {"present": False}
    from continuumlab.report.tables import HEADER, summary_rows

    header, body = list(HEADER), summary_rows(board)
    files.append(_write_table(root, "leaderboard", header, body))
    raw = json.loads((root / "benchmark" / "leaderboard.json").read_text(encoding="utf-8"))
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
        "accuracy": _img(
            root, root / "benchmark" / "figures" / "accuracy_vs_time.png", "Accuracy against cost"
        ),
    }


def models_section(root: Path, board: Any) -> dict[str, Any]:
    if board is None:
        return {"present": False}
    figs = root / "benchmark" / "figures"
    models = []
    for m in board.models:
        models.append(
            {
                "name": m,
                "predictions": _img(
                    root, figs / f"predictions_{m}.png", f"{m}: predicted vs measured"
                ),
                "epochs": _img(root, figs / f"epochs_{m}.png", f"{m}: training curve"),
            }
        )
    return {"present": True, "models": models}


def surfaces_section(root: Path, board: Any, points: int, files: list[Path]) -> dict[str, Any]:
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
    files += _both(surfaces_static, surfaces, tuple(board.outputs), best, png)
    return {
        "present": True,
        "plot": script_safe(plot),
        "static": _img(root, png, f"Learned map of {best}"),
        "best": best,
        "inputs": list(board.inputs),
    }


def equations_section(root: Path, files: list[Path]) -> dict[str, Any]:
    doc = _read_json(root / "identify" / "transfer_functions.json")
    if doc is None:
        return {"present": False}
    terms = list(doc["terms"])
    functions = []
    rows = []
    for key, fn in doc["functions"].items():
        # a function may carry its own terms (a compact one of higher degree)
        own = list(fn.get("terms", terms))
        name = str(fn.get("name", key))
        equations = []
        for out, coefs in fn["coefficients"].items():
            equations.append(f"{out} = {_polynomial(own, coefs)}")
            rows += [[name, out, t, f"{c:.9g}"] for t, c in zip(own, coefs, strict=True)]
        functions.append(
            {
                "name": name,
                "equations": equations,
                "fidelity_r2": _fmt_num(fn.get("fidelity_r2"), 5),
                "test_mse": _fmt_num(fn.get("test_mse"), 4),
                "ratio": _fmt_num(fn.get("mse_ratio_to_noise_floor"), 3),
            }
        )
    header = ["function", "output", "term", "coefficient"]
    files.append(_write_table(root, "transfer_functions", header, rows))
    figs = sorted((root / "identify" / "figures").glob("*.png"))
    return {
        "present": True,
        "terms": terms,
        "functions": functions,
        "csv": "tables/transfer_functions.csv",
        "figures": [_img(root, p, p.stem.replace("_", " ")) for p in figs],
    }


def closed_loop_section(root: Path, files: list[Path]) -> dict[str, Any]:
    section: dict[str, Any] = {"present": False}
    doc = _read_json(root / "closed_loop" / "closed_loop.json")
    if doc is not None:
        keys = ("rms_error_deg", "max_error_deg", "rms_position_error_mm", "us_per_command")
        header = [
            "controller",
            "RMS error [deg]",
            "max error [deg]",
            "RMS position error [mm]",
            "µs per command",
        ]
        rows = [[c["name"], *(_fmt_num(c.get(k), 4) for k in keys)] for c in doc["controllers"]]
        files.append(_write_table(root, "closed_loop", header, rows))
        figs = sorted((root / "closed_loop" / "figures").glob("*.png"))
        section.update(
            present=True,
            header=header,
            rows=rows,
            best=doc.get("best"),
            csv="tables/closed_loop.csv",
            figures=[_img(root, p, p.stem.replace("_", " ")) for p in figs],
        )
    anim = _read_json(root / "animation" / "animation.json")
    if anim is not None:
        rms = anim["rms_deviation_deg"]
        rows = [[k, f"{v:.3f}"] for k, v in rms.items()]
        files.append(
            _write_table(root, "sweep_under_best", ["controller", "RMS deviation [deg]"], rows)
        )
        section["animation"] = {
            "gif": _img(root, root / "animation" / "sweep.gif", "The sweep, side by side"),
            "rows": rows,
            "best": anim["best"],
            "csv": "tables/sweep_under_best.csv",
        }
    return section


def variants_section(root: Path, files: list[Path]) -> dict[str, Any]:
    """The design sweep (``DIR/variants/summary.csv``): one row per robot variant."""
    import pandas as pd

    path = root / "variants" / "summary.csv"
    if not path.is_file():
        return {"present": False}
    table = pd.read_csv(path)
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
            _fmt_num(100 * r["reachable_share"], 3),
            _fmt_num(r["reach_deg"], 3),
            _fmt_num(r["baseline_rmse_mm"], 3),
            _fmt_num(r["noise_floor_mse_mm2"], 3),
            r["best_model"] if isinstance(r.get("best_model"), str) else "–",
            _fmt_num(r.get("best_mse_mm2"), 3),
            _fmt_num(r.get("best_over_floor"), 3),
        ]
        for _, r in table.iterrows()
    ]
    files.append(_write_table(root, "variants", header, rows))
    ratio = pd.to_numeric(table.get("best_over_floor", pd.Series(dtype=float)), errors="coerce")
    closest = str(table["variant"].iloc[int(np.nanargmin(ratio))]) if ratio.notna().any() else ""
    figure = _img(
        root, root / "variants" / "figures" / "variants.png", "The robot variants compared"
    )
    return {
        "present": True,
        "header": header,
        "rows": rows,
        "closest": closest,
        "csv": "tables/variants.csv",
        "figures": [f for f in (figure,) if f is not None],
    }


def recommendation(
    board: Any, ctx: dict[str, Any], files: list[Path], root: Path
) -> dict[str, Any]:
    """One recommendation from accuracy, closed-loop error and latency."""
    if board is None:
        return {"present": False}
    frame = board.to_frame()
    floor = board.noise_floor_mse
    cl = ctx["closed_loop"]
    reasons: list[str] = []
    choice = board.best
    loop_rms = None
    if cl.get("present"):
        doc = _read_json(root / "closed_loop" / "closed_loop.json") or {}
        entries = [c for c in doc.get("controllers", []) if _finite(c.get("rms_error_deg"))]
        fast = [
            c
            for c in entries
            if _finite(c.get("us_per_command")) and c["us_per_command"] <= LOOP_BUDGET_US
        ]
        pool = fast or entries
        if pool:
            pick = min(pool, key=lambda c: c["rms_error_deg"])
            choice, loop_rms = pick["name"], pick["rms_error_deg"]
            where = "of the controllers that fit a 1 kHz loop" if fast else "of all controllers"
            text = f"lowest closed-loop error {where}: RMS {pick['rms_error_deg']:.3g}°"
            base = next((c for c in entries if c["name"] == "baseline"), None)
            if base is not None and choice != "baseline":
                text += f" (the paper's baseline: {base['rms_error_deg']:.3g}°)"
            reasons.append(text)
            slow = [
                c for c in entries if c not in pool and c["rms_error_deg"] < pick["rms_error_deg"]
            ]
            for c in slow:
                reasons.append(
                    f"{c['name']} comes closer ({c['rms_error_deg']:.3g}°) but needs "
                    f"{_us(c['us_per_command'])} µs per command"
                )
            if _finite(pick.get("us_per_command")):
                reasons.append(f"{_us(pick['us_per_command'])} µs per command")
    model = choice.split(":", 1)[-1] if ":" in choice else choice
    if model in frame.index:
        r = frame.loc[model]
        text = f"test MSE {r['mse']:.3g} mm²"
        if floor:
            text += f" ({r['mse'] / floor:.3g}× the noise floor)"
        if model == choice:
            best = (
                f"the lowest cross-validated MSE of the {len(frame)} models"
                if model == board.best
                else f"the lowest cross-validated MSE is {board.best}'s"
            )
            reasons.insert(0, f"{text}; {best}")
        else:
            reasons.append(f"distilled from {model}: {text}")
        if loop_rms is None:
            lat = float(r["predict_us_single"])
            anim = dict((cl.get("animation") or {}).get("rows") or [])
            if model in anim:
                rms = float(anim[model])
                text = f"on the robot, through the validation sweep: RMS deviation {rms:.3g}°"
                if "baseline" in anim:
                    text += f" (the paper's baseline: {float(anim['baseline']):.3g}°)"
                reasons.append(text)
            fits = "fits" if lat <= LOOP_BUDGET_US else "does not fit"
            reasons.append(f"{_us(lat)} µs per query ({fits} a 1 kHz loop)")
            if lat > LOOP_BUDGET_US:
                best_mse = float(r["mse"])
                ok = frame[
                    (frame["mse"] <= 2 * best_mse) & (frame["predict_us_single"] <= LOOP_BUDGET_US)
                ]
                if len(ok):
                    alt = ok["predict_us_single"].idxmin()
                    reasons.append(
                        f"for a 1 kHz loop use {alt} ({_us(ok.loc[alt, 'predict_us_single'])} µs, "
                        f"test MSE {ok.loc[alt, 'mse']:.3g} mm²)"
                    )
    rows = [["use", choice], *(["because", r] for r in reasons)]
    files.append(_write_table(root, "recommendation", ["what", "text"], rows))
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
    files.append(_write_table(root, "stages", ["stage", "status", "seconds", "why"], rows))
    config = (
        (root / "config.toml").read_text(encoding="utf-8")
        if (root / "config.toml").is_file()
        else ""
    )
    env = _read_json(root / "environment.json") or {}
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
            f"{len(lb['models'])} models compared on held-out targets; best by CV: "
            f"{lb['best']}{floor}."
        )
    rec = ctx["recommendation"]
    if rec.get("present"):
        lines.append(f"Recommendation: {rec['choice']} ({'; '.join(rec['reasons'])}).")
    return lines


# ---------------------------------------------------------------------------
# helpers
# ---------------------------------------------------------------------------


def _img(root: Path, path: Path, caption: str) -> dict[str, str] | None:
    """An embedded image (data URI) with links to its PNG and SVG files."""
    if not path.is_file():
        return None
    mime = {".png": "image/png", ".gif": "image/gif"}[path.suffix.lower()]
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    svg = path.with_suffix(".svg")
    return {
        "src": f"data:{mime};base64,{data}",
        "caption": caption,
        "file": str(path.relative_to(root)),
        "svg": str(svg.relative_to(root)) if svg.is_file() else "",
    }


def _both(draw: Callable[..., Any], *args: Any) -> list[Path]:
    """Call a figure writer for ``args[-1]`` (a .png) and write the same figure as SVG."""
    from continuumlab.report.figures.style import also_save_as

    png = Path(args[-1])
    with also_save_as(".svg"):
        draw(*args)
    return [png, png.with_suffix(".svg")]


def _write_table(root: Path, name: str, header: list[str], rows: list[list[str]]) -> Path:
    import csv

    path = root / "tables" / f"{name}.csv"
    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows(rows)
    return path


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError):
        return None


def script_safe(text: str) -> str:
    """JSON text that can sit inside a <script> element (:func:`report.html.json_script`)."""
    from continuumlab.report.html import json_script

    return json_script(text)


_SYMBOLS = (("alpha", "α"), ("beta", "β"), ("^2", "²"), ("^3", "³"), ("^4", "⁴"), ("*", "·"))


def _polynomial(terms: list[str], coefs: list[float]) -> str:
    """``0.667 α − 0.333 β + …`` from term names and coefficients."""
    parts = []
    for term, c in zip(terms, coefs, strict=True):
        if c == 0:
            continue
        name = term
        for a, b in _SYMBOLS:
            name = name.replace(a, b)
        mag = f"{abs(c):.4g}"
        body = mag if term == "1" else f"{mag} {name}"
        sign = "−" if c < 0 else "+"
        parts.append((sign, body))
    if not parts:
        return "0"
    first_sign, first = parts[0]
    text = ("−" if first_sign == "−" else "") + first
    return text + "".join(f" {s} {b}" for s, b in parts[1:])


_UNITS = (
    ("_Nm2", "N·m²"),
    ("_Nms_per_rad", "N·m·s/rad"),
    ("_Ns_per_m", "N·s/m"),
    ("_N_per_m", "N/m"),
    ("_mm", "mm"),
    ("_deg", "deg"),
    ("_g", "g"),
    ("_N", "N"),
)


def _unit(name: str) -> str:
    return next((u for suffix, u in _UNITS if name.endswith(suffix)), "")


def _fmt_value(v: Any) -> str:
    if v is None:
        return "none"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def _finite(v: Any) -> bool:
    return isinstance(v, int | float) and math.isfinite(v)


def _us(v: float) -> str:
    """Microseconds as a reader counts them: ``1,500``, ``606``, ``3.2``."""
    return f"{v:,.0f}" if v >= 100 else f"{v:.2g}"


def _fmt_num(v: Any, digits: int) -> str:
    return f"{v:.{digits}g}" if _finite(v) else "–"
