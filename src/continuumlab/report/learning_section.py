"""The report's learning-curve section: accuracy against measured targets, with and without prior.

It appears when the run folder holds ``sample_efficiency.json`` (written by
``benchmarks/sample_efficiency.py --json``, or copied into the run): the curves
are drawn into ``figures/learning_curves.png`` and every sampler is one row, its
figures without and with the physics prior side by side.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from continuumlab.report.section_parts import fmt_num, image_entry, write_table

#: The file the section reads, in the run folder.
LEARNING_CURVES_FILE = "sample_efficiency.json"


def read_json(path: Path) -> Any:
    """The learning curves' JSON document, or None when it cannot be read (then no section)."""
    import json

    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return None


def learning_curves_section(root: Path, files: list[Path]) -> dict[str, Any]:
    """Rows per sampler (without | with prior) and the curves' figure; ``present`` False without."""
    path = root / LEARNING_CURVES_FILE
    if not path.is_file():
        return {"present": False}
    doc = read_json(path)
    if not isinstance(doc, dict):  # damaged: the section says it is absent, the page is drawn
        return {"present": False}
    arms = doc.get("arms", {})
    from continuumlab.report.figures.learning_curves import learning_curves_figure

    png = learning_curves_figure(doc, root / "figures" / "learning_curves.png")
    files.append(png)
    header = [
        "sampler",
        "targets to ≤ 1.5× floor",
        "with prior",
        "× floor at 100",
        "with prior",
        "closed loop at 100 [deg]",
        "with prior",
    ]
    rows = []
    for base in ("grid", "sobol", "adaptive"):
        plain, prior = arms.get(base), arms.get(f"{base}_prior")
        if plain is None and prior is None:
            continue

        def cells(key: str, a: Any = plain, p: Any = prior) -> list[str]:
            return ["–" if not x or x.get(key) is None else fmt_num(x[key], 3) for x in (a, p)]

        rows.append([base, *cells("targets_to_1_5x_floor"), *cells("test_mse_ratio_at_100"),
                     *cells("closed_loop_rms_deg_at_100")])  # fmt: skip
    files.append(write_table(root, "learning_curves", header, rows))
    figure = image_entry(root, png, "Learning curves: test error and closed loop vs targets")
    reality = doc.get("reality", {})
    return {
        "present": True,
        "header": header,
        "rows": rows,
        "csv": "tables/learning_curves.csv",
        "figures": [f for f in (figure,) if f is not None],
        "verdict": [str(v) for v in doc.get("verdict", [])],
        "reality": {k: v for k, v in reality.items() if k != "design"},
        "model": str(doc.get("model", "")),
    }
