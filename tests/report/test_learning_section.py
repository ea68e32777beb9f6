"""The learning-curve section: present with the benchmark's JSON, the prior side by side."""

from __future__ import annotations

import json
import re

from continuumlab.report.html import write_report
from continuumlab.report.learning_section import LEARNING_CURVES_FILE, learning_curves_section


def _arm(ns, ratios, rms):
    rows = [
        {"n_targets": n, "test_mse_ratio": r, "test_mse_ratio_low": r * 0.9,
         "test_mse_ratio_high": r * 1.1, "closed_loop_rms_deg": c,
         "closed_loop_rms_deg_low": c * 0.9, "closed_loop_rms_deg_high": c * 1.1}
        for n, r, c in zip(ns, ratios, rms, strict=True)
    ]  # fmt: skip
    reached = [n for n, r in zip(ns, ratios, strict=True) if r <= 1.5]
    return {"curve": rows, "targets_to_1_5x_floor": min(reached) if reached else None,
            "test_mse_ratio_at_100": ratios[-1], "closed_loop_rms_deg_at_100": rms[-1]}  # fmt: skip


DOC = {
    "model": "GPR",
    "seeds": 2,
    "reality": {"pretension_scale": 1.2, "design": {"segments": 4}},
    "arms": {
        "grid": _arm([25, 100], [9.0, 4.0], [0.5, 0.3]),
        "adaptive": _arm([16, 100], [5.0, 2.0], [0.3, 0.2]),
        "adaptive_prior": _arm([16, 100], [2.0, 1.2], [0.2, 0.1]),
    },
    "verdict": ["a line"],
}


def test_section_rows_put_the_prior_beside_each_sampler(tmp_path):
    (tmp_path / LEARNING_CURVES_FILE).write_text(json.dumps(DOC))
    files: list = []
    sec = learning_curves_section(tmp_path, files)
    assert sec["present"] and (tmp_path / "figures" / "learning_curves.png").is_file()
    rows = {r[0]: r for r in sec["rows"]}
    assert set(rows) == {"grid", "adaptive"}  # sobol has no curve in this document
    # targets to 1.5x: adaptive never (–), with the prior at 100; then x floor at 100, both
    assert rows["adaptive"][1:5] == ["–", "100", "2", "1.2"]
    assert rows["grid"][2] == "–" and rows["grid"][4] == "–"  # no grid_prior arm
    assert sec["reality"] == {"pretension_scale": 1.2}


def test_absent_or_damaged_file_leaves_the_section_absent_and_the_page_drawn(tmp_path):
    assert learning_curves_section(tmp_path, []) == {"present": False}
    (tmp_path / LEARNING_CURVES_FILE).write_text("{not json")
    assert learning_curves_section(tmp_path, []) == {"present": False}
    write_report(tmp_path)
    html = (tmp_path / "report.html").read_text()
    section = re.search(r'<section id="learning-curves">(.*?)</section>', html, re.S)
    assert section and "No learning curves in this run" in section.group(1)
