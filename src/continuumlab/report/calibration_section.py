"""The report's calibration section: the robot fitted to the measurements (``DIR/calibrate/``).

Read from the calibrate stage's files through their owners (``CalibrationResult.load``,
``RobotDesign.load``); its figures are the stage's own (drawn from the fit, never
by running the simulator here).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from continuumlab.report.section_parts import fmt_num, image_entry, write_table


def _se(value: float | None) -> str:
    return "–" if value is None else f"{value:.3g}"


def calibration_section(root: Path, files: list[Path]) -> dict[str, Any]:
    """Parameter table, residuals before and after, figures; ``{"present": False}`` without
    a calibration in ``root``."""
    from continuumlab.calibration import CalibrationResult

    folder = root / "calibrate"
    if not (folder / CalibrationResult.FILE).is_file():
        return {"present": False}
    result = CalibrationResult.load(folder)
    params = [
        [
            p.name,
            p.unit,
            fmt_num(p.start, 5),
            fmt_num(p.estimate, 5),
            _se(p.standard_error),
            f"{p.lower:.4g} – {p.upper:.4g}",
            "yes" if p.identifiable else f"no: {p.note} (held at start)",
        ]
        for p in result.parameters
    ]
    head = ["parameter", "unit", "start", "estimate", "standard error", "bounds", "identifiable"]
    files.append(write_table(root, "calibration_parameters", head, params))
    residuals = [
        [
            r.column,
            r.unit,
            fmt_num(r.noise_sd, 3),
            fmt_num(r.fit_before, 3),
            fmt_num(r.fit_after, 3),
            fmt_num(r.heldout_before, 3),
            fmt_num(r.heldout_after, 3),
        ]
        for r in result.residuals
    ]
    rhead = [
        "pose column",
        "unit",
        "noise SD",
        "fitted, start",
        "fitted, calibrated",
        "held out, start",
        "held out, calibrated",
    ]
    files.append(write_table(root, "calibration_residuals", rhead, residuals))
    figures = [
        image_entry(
            root,
            folder / "figures" / "calibration_fit.png",
            "Simulated against measured pose, start and calibrated design",
        ),
        image_entry(
            root,
            folder / "figures" / "calibration_residuals.png",
            "Simulated minus measured pose against the measured bend",
        ),
    ]
    return {
        "present": True,
        "summary": result.summary_line(),
        "params_head": head,
        "params": params,
        "residuals_head": rhead,
        "residuals": residuals,
        "rows": f"{result.fit_rows} fitted rows, {result.heldout_rows} held-out rows "
        f"({result.heldout_targets} targets)",
        "weighting": result.weighting,
        "in_order": result.replayed_in_order,
        "rule": result.identifiability_rule,
        "figures": [f for f in figures if f],
        "csv": "tables/calibration_parameters.csv",
    }
