"""The report's learning-curve section: accuracy against measured targets, with and without prior.

It appears when the run folder holds ``sample_efficiency.json`` (written by
``benchmarks/sample_efficiency.py --json``, or copied into the run; read through
its schema, :class:`~continuumlab.results.LearningCurves`): the curves
are drawn into ``figures/learning_curves.png`` and every sampler is one row, its
figures without and with the physics prior side by side.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from continuumlab.errors import ContinuumLabError
from continuumlab.report.section_parts import fmt_num, image_entry, write_table
from continuumlab.results import CurveArm, LearningCurves

#: The file the section reads, in the run folder.
LEARNING_CURVES_FILE = LearningCurves.FILE


def learning_curves_section(root: Path, files: list[Path]) -> dict[str, Any]:
    """Rows per sampler (without | with prior) and the curves' figure; ``present`` False without."""
    path = root / LEARNING_CURVES_FILE
    if not path.is_file():
        return {"present": False}
    try:
        doc = LearningCurves.load(path)
    except ContinuumLabError as exc:  # damaged or of another version: said, the page is drawn
        return {"present": False, "error": str(exc)}
    arms = doc.arms
    from continuumlab.report.figures.learning_curves import learning_curves_figure

    png = learning_curves_figure(doc, root / "figures" / "learning_curves.png")
    files.append(png)
    # without and with the prior; where the run has those arms, with the residual kept
    # only where held-out data show it helps, and learned against the prior's replay
    kinds = [("", "without prior"), ("_prior", "with prior")]
    for suffix, label in (("_prior_selected", "prior, residual if it helps held-out"),
                          ("_prior_replay", "prior, residual vs replay")):  # fmt: skip
        if any(name.endswith(suffix) for name in arms):
            kinds.append((suffix, label))
    header = ["sampler"]
    for what in ("targets to ≤ 1.5× floor", "× floor at 100", "closed loop at 100 [deg]"):
        header += [what] + [label for _, label in kinds[1:]]
    rows = []
    for base in ("grid", "sobol", "adaptive"):
        got = [arms.get(f"{base}{suffix}") for suffix, _ in kinds]
        if all(a is None for a in got):
            continue

        def cells(key: str, got: list[CurveArm | None] = got) -> list[str]:
            values = [None if x is None else getattr(x, key) for x in got]
            return ["–" if v is None else fmt_num(v, 3) for v in values]

        rows.append([base, *cells("targets_to_1_5x_floor"), *cells("test_mse_ratio_at_100"),
                     *cells("closed_loop_rms_deg_at_100")])  # fmt: skip
    files.append(write_table(root, "learning_curves", header, rows))
    figure = image_entry(root, png, "Learning curves: test error and closed loop vs targets")
    reality = doc.reality.model_dump(exclude={"design"})
    return {
        "present": True,
        "header": header,
        "rows": rows,
        "csv": "tables/learning_curves.csv",
        "figures": [f for f in (figure,) if f is not None],
        "verdict": list(doc.verdict),
        "reality": reality,
        "model": doc.model,
    }
