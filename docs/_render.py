"""The one renderer of the docs' measured figures: committed JSON in, Markdown out.

Every figure a page quotes from a benchmark or a full run comes from
``benchmarks/results/<name>.json`` (written by the script named on the page, run
with ``--json``) through this module, in a short ``markdown-exec`` block::

    ```python exec="on"
    import _render as R
    print(R.text("{reachable} of {targets} targets are reachable.", R.run_facts()))
    ```

It is also the mkdocs hook of ``mkdocs.yml`` (``hooks:``): :func:`on_config` puts
this folder on ``sys.path`` so that the blocks can import it. It reads files only;
nothing is measured or simulated while the site builds. ``tests/test_docs.py``
renders every figure of it against the committed JSON.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Iterable, Mapping, Sequence
from functools import cache
from pathlib import Path
from typing import Any

#: The committed figures: one JSON per benchmark (and ``run.json`` for a full run).
RESULTS = Path(__file__).resolve().parents[1] / "benchmarks" / "results"


def on_config(config: Any) -> Any:
    """mkdocs hook: make ``import _render`` work in the pages' executed blocks."""
    here = str(Path(__file__).resolve().parent)
    if here not in sys.path:
        sys.path.insert(0, here)
    return config


@cache
def load(name: str) -> dict[str, Any]:
    """``benchmarks/results/<name>.json`` (a missing file fails the build: strict)."""
    return json.loads((RESULTS / f"{name}.json").read_text(encoding="utf-8"))


def num(value: float | None, digits: int = 3) -> str:
    """``value`` to ``digits`` significant figures, thousands separated; ``–`` for none."""
    if value is None or not math.isfinite(value):
        return "–"
    if abs(value) >= 10 ** (digits - 1):
        return f"{value:,.0f}"
    text = f"{value:.{digits}g}"
    return f"{float(text):,}" if "e" not in text else text


def speed(ratio: float | None) -> str:
    """A ratio old/new seconds in words: ``1.6× faster`` or ``1.18× slower`` (``–`` for none)."""
    if ratio is None or not math.isfinite(ratio) or ratio <= 0:
        return "–"
    return f"{num(ratio, 2)}× faster" if ratio >= 1 else f"{num(1 / ratio, 2)}× slower"


def table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> str:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def text(template: str, facts: Mapping[str, str]) -> str:
    """A paragraph whose figures are ``{names}`` of ``facts`` (``str.format``)."""
    return " ".join(template.split()).format(**facts)


# ---------------------------------------------------------------------------
# the seeded full run (benchmarks/run_figures.py --run DIR --json .../run.json)
# ---------------------------------------------------------------------------
def _controller(name: str) -> dict[str, Any]:
    loop = load("run")["closed_loop"]
    return next(c for c in loop["controllers"] if c["name"] == name)


def _bend(controller: str, lo: float) -> float | None:
    bands = load("run")["closed_loop"]["by_bend"]
    return next(b["rms_error_deg"] for b in bands
                if b["controller"] == controller and b["bend_from_deg"] == lo)  # fmt: skip


def run_facts() -> dict[str, str]:
    """The full run's figures that the prose quotes, formatted, by name."""
    run = load("run")
    data, board, loop, ident = run["data"], run["benchmark"], run["closed_loop"], run["identify"]
    best, base = _controller(loop["best"]), _controller("baseline")
    compact = _controller(loop["compact"]) if loop["compact"] else None
    top = board["models"][0]
    refine = run["closed_loop"]["refinement_rms_deg"].get("baseline", [])
    facts = {
        "targets": f"{data['targets']:,}",
        "reachable": f"{data['reachable_targets']:,}",
        "unreachable": f"{data['targets'] - data['reachable_targets']:,}",
        "rows": f"{board['n_rows']:,}",
        "usable": f"{board['n_usable']:,}",
        "test_rows": f"{board['n_test']:,}",
        "folds": str(board["folds"]),
        "noise_floor": f"{board['noise_floor_mse']:.4f}",
        "top_model": top["model"],
        "top_ratio": num(top["mse_ratio_to_noise_floor"], 2),
        "fidelity": f"{ident['fidelity_r2']:.5f}",
        "function": ident["function"],
        "tolerance": num(ident["grouping_tolerance_deg"], 2),
        "draws": str(loop["n_draws"]),
        "unseen": f"{loop['n_targets']:,}",
        "per_draw": f"{loop['n_targets'] // loop['n_draws']:,}",
        "budget": f"{loop['operation_budget']:,}",
        "best": loop["best"],
        "best_rms": num(best["rms_error_deg"], 2),
        "best_low": num(best["rms_ci95_low_deg"], 2),
        "best_high": num(best["rms_ci95_high_deg"], 2),
        "best_on_grid": num(best["on_grid_rms_error_deg"], 2),
        "flatter": num(best["rms_error_deg"] / best["on_grid_rms_error_deg"], 2),
        "baseline_rms": num(base["rms_error_deg"], 3),
        "best_gain": num(base["rms_error_deg"] / best["rms_error_deg"], 3),
        "compact": loop["compact"] or "–",
        "compact_ops": "–" if compact is None else f"{compact['operations_per_command']:,.0f}",
        "compact_rms": "–" if compact is None else num(compact["rms_error_deg"], 2),
        "refine_rounds": str(max(0, len(refine) - 1)),
        "refine_from": num(refine[0], 3) if refine else "–",
        "refine_to": num(refine[-1], 2) if refine else "–",
    }
    for who, key in ((loop["best"], "best"), ("baseline", "baseline")):
        for lo, tag in ((0.0, "low"), (40.0, "mid"), (85.0, "high")):
            facts[f"{key}_bend_{tag}"] = num(_bend(who, lo), 2)
    for model in ("GB", "RF"):
        facts[f"{model}_rms"] = num(_controller(model)["rms_error_deg"], 3)
        facts[f"{model}_poly"] = num(_controller(f"poly2:{model}")["rms_error_deg"], 2)
    return facts


def sweep_table() -> str:
    """Per N: the tip reached at the sweep's ends, RMS deviation, twist, tip position error."""

    def pair(r: Mapping[str, Any], key: str, digits: int = 3, unit: str = "°") -> str:
        return f"{num(r['yaw_' + key], digits)}{unit} / {num(r['pitch_' + key], digits)}{unit}"

    rows = []
    for r in load("run")["sweep"]:
        rows.append([
            str(r["segments"]),
            f"{r['yaw_reached_low_deg']:.1f}° / {r['yaw_reached_high_deg']:.1f}°",
            f"{r['pitch_reached_low_deg']:.1f}° / {r['pitch_reached_high_deg']:.1f}°",
            pair(r, "rms_deviation_deg"),
            pair(r, "max_twist_deg", 2),
            pair(r, "rms_tip_error_mm", 2, " mm"),
        ])  # fmt: skip
    header = ["N", "reached at yaw −90° / +90°", "reached at pitch −90° / +90°",
              "RMS deviation yaw / pitch", "largest twist yaw / pitch",
              "RMS tip position error yaw / pitch"]  # fmt: skip
    return table(header, rows)


def leaderboard_table() -> str:
    """The benchmark's models in its own order (CV MSE), with the load of each timing."""
    rows = [
        [
            m["model"],
            num(m["mse"], 2),
            num(m["mse_ratio_to_noise_floor"], 3),
            f"{num(m['cv_mse'], 2)} ± {num(m['cv_mse_std'], 1)}",
            num(m["fit_seconds"], 2),
            num(m["predict_us_single"], 3),
            num(m["load_average"], 2),
        ]
        for m in load("run")["benchmark"]["models"]
    ]
    header = ["model", "test MSE (mm²)", "× noise floor", "CV MSE (mm², ± sd over folds)",
              "fit (s)", "one query (µs)", "load average"]  # fmt: skip
    return table(header, rows)


def closed_loop_table() -> str:
    """Raw models, the baseline, the best's compact and paper-form functions and ``direct``."""
    loop = load("run")["closed_loop"]
    shown = {loop["compact"], f"poly2:{loop['best_model']}", "poly2:direct"}
    rows = []
    for c in loop["controllers"]:
        if c["kind"] not in ("model", "baseline") and c["name"] not in shown:
            continue
        name = {"baseline": "the paper's baseline"}.get(c["name"], c["name"])
        if c["name"] == loop["best"]:
            name += " (best)"
        elif c["name"] == loop["compact"]:
            name += f" (degree {load('run')['identify']['compact_degree']})"
        rows.append([
            name,
            num(c["rms_error_deg"]),
            f"{num(c['rms_ci95_low_deg'])}–{num(c['rms_ci95_high_deg'])}",
            num(c["max_error_deg"]),
            num(c["on_grid_rms_error_deg"], 2),
            num(c["rms_position_error_mm"]),
            f"{c['operations_per_command']:,.0f}",
        ])  # fmt: skip
    header = ["controller", "RMS tip-angle error, unseen (°)", "95 % interval (°)", "max (°)",
              "on-grid RMS (°)", "RMS tip position (mm)", "operations per command"]  # fmt: skip
    return table(header, rows)


def equations() -> str:
    """The best raw model's degree-2 function, as the report prints it."""
    return "```\n" + "\n".join(load("run")["identify"]["equations"]) + "\n```"


def stage_seconds() -> str:
    """``sweep 123 s, data 9 s, ...``: the full run's stage times."""
    secs = load("run")["stage_seconds"]
    return ", ".join(f"{name} {num(s, 2)} s" for name, s in secs.items() if s)


def readme_table() -> str:
    """The README's table (GitHub runs no code: ``tests/test_docs.py`` checks that the
    README holds exactly this text, so its figures are the run's)."""
    run = load("run")
    loop = run["closed_loop"]
    board = {m["model"]: m for m in run["benchmark"]["models"]}
    lines = [
        "| controller | test MSE (mm²) | × noise floor "
        "| closed-loop RMS, unseen targets (95 % interval) |",
        "|---|---|---|---|",
    ]
    for c in loop["controllers"]:
        if c["kind"] == "model" and c["name"] == "Lasso":
            continue  # shown with Ridge
        if c["kind"] not in ("model", "baseline") and c["name"] != loop["compact"]:
            continue
        name = c["name"]
        if name == loop["best"]:
            name += " (best)"
        elif name == loop["compact"]:
            degree, ops = run["identify"]["compact_degree"], c["operations_per_command"]
            name += f", a degree-{degree} polynomial of {ops:,.0f} operations"
        elif name == "Ridge":
            name += " (Lasso alike)"
        elif name == "baseline":
            name = "the paper's baseline"
        m = board.get(c["name"])
        mse = "" if m is None else num(m["mse"], 2)
        ratio = "" if m is None else num(m["mse_ratio_to_noise_floor"], 3)
        rms = (f"{c['rms_error_deg']:.3g}° ({c['rms_ci95_low_deg']:.3g}–"
               f"{c['rms_ci95_high_deg']:.3g}°)")  # fmt: skip
        lines.append(f"| {name} | {mse} | {ratio} | {rms} |")
    return "\n".join(lines)
