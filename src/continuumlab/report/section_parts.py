"""Small pieces the report's sections share: embedded images, CSV tables, number formats.

Read by :mod:`continuumlab.report.sections` and its siblings; nothing here reads a
stage's result files (their owners' ``load`` does that).
"""

from __future__ import annotations

import base64
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

from continuumlab.io import atomic_path


def image_entry(root: Path, path: Path, caption: str) -> dict[str, str] | None:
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


def figure_both(draw: Callable[..., Any], *args: Any) -> list[Path]:
    """Call a figure writer for ``args[-1]`` (a .png) and write the same figure as SVG."""
    from continuumlab.report.figures.style import also_save_as

    png = Path(args[-1])
    with also_save_as(".svg"):
        draw(*args)
    return [p for p in (png, png.with_suffix(".svg")) if p.is_file()]  # no SVG: raster_only


def write_table(root: Path, name: str, header: list[str], rows: list[list[str]]) -> Path:
    import csv

    path = root / "tables" / f"{name}.csv"
    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(header)
        writer.writerows(rows)
    return path


def script_safe(text: str) -> str:
    """JSON text that can sit inside a <script> element (:func:`report.html.json_script`)."""
    from continuumlab.report.html import json_script

    return json_script(text)


SYMBOLS = (("alpha", "α"), ("beta", "β"), ("^2", "²"), ("^3", "³"), ("^4", "⁴"), ("*", "·"))


def polynomial_text(terms: list[str], coefs: list[float]) -> str:
    """``0.667 α − 0.333 β + …`` from term names and coefficients."""
    parts = []
    for term, c in zip(terms, coefs, strict=True):
        if c == 0:
            continue
        name = term
        for a, b in SYMBOLS:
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


UNITS = (
    ("_Nm2", "N·m²"),
    ("_Nms_per_rad", "N·m·s/rad"),
    ("_Ns_per_m", "N·s/m"),
    ("_N_per_m", "N/m"),
    ("_mm", "mm"),
    ("_deg", "deg"),
    ("_g", "g"),
    ("_N", "N"),
)


def unit_of(name: str) -> str:
    return next((u for suffix, u in UNITS if name.endswith(suffix)), "")


def fmt_value(v: Any) -> str:
    if v is None:
        return "none"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def finite(v: Any) -> bool:
    return isinstance(v, int | float) and math.isfinite(v)


def fmt_us(v: float) -> str:
    """Microseconds as a reader counts them: ``1,500``, ``606``, ``3.2``."""
    return f"{v:,.0f}" if v >= 100 else f"{v:.2g}"


def sort_key(v: float) -> float:
    return v if math.isfinite(v) else math.inf


def closed_loop_caption(stem: str) -> str:
    captions = {
        "error_vs_angle": "Tip-angle error along the paper's sweeps (on-grid: training targets)",
        "error_vs_bend": "Tip-angle error on unseen targets against the total bend",
        "errors": "RMS tip-angle error of every controller on unseen targets (95 % interval)",
    }
    return captions.get(stem, stem.replace("_", " "))


def fmt_num(v: Any, digits: int) -> str:
    return f"{v:.{digits}g}" if finite(v) else "–"
