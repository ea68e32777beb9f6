"""The learning-curve section: present with the benchmark's JSON, the prior side by side;
the file read through its schema (:class:`continuumlab.results.LearningCurves`)."""

from __future__ import annotations

import json
import re

import pytest

from continuumlab.errors import ResultFileError
from continuumlab.report.html import write_report
from continuumlab.report.learning_section import LEARNING_CURVES_FILE, learning_curves_section
from continuumlab.results import LearningCurves


def _arm(ns, ratios, rms):
    rows = [
        {"n_targets": n, "test_mse_ratio": r, "test_mse_ratio_low": r * 0.9,
         "test_mse_ratio_high": r * 1.1, "closed_loop_rms_deg": c,
         "closed_loop_rms_deg_low": c * 0.9, "closed_loop_rms_deg_high": c * 1.1,
         "test_mse_mm2": r * 0.01, "seeds": 2}
        for n, r, c in zip(ns, ratios, rms, strict=True)
    ]  # fmt: skip
    reached = [n for n, r in zip(ns, ratios, strict=True) if r <= 1.5]
    return {"curve": rows, "targets_to_1_5x_floor": min(reached) if reached else None,
            "test_mse_ratio_at_100": ratios[-1], "closed_loop_rms_deg_at_100": rms[-1],
            "at_100_is_n": ns[-1]}  # fmt: skip


def _ref(ratio, rms):
    return {"test_mse_ratio": ratio, "test_mse_ratio_low": ratio, "test_mse_ratio_high": ratio,
            "closed_loop_rms_deg": rms, "closed_loop_rms_deg_low": rms,
            "closed_loop_rms_deg_high": rms, "seeds": 2}  # fmt: skip


DOC = {
    "schema_version": LearningCurves.VERSION,
    "benchmark": "sample_efficiency",
    "model": "GPR",
    "seeds": 2,
    "seeds_done": 2,
    "first_seed": 0,
    "repeats": 5,
    "segments": 4,
    "limit_deg": 90.0,
    "batch": 16,
    "loop_targets": 20,
    "test_targets": 100,
    "grid_steps": [45.0, 20.0],
    "quick": False,
    "frame": "tracker",
    "noise_floor_mse_mm2": 0.01,
    "noise_floors_mse_mm2": [0.01, 0.01],
    "reality": {
        "bending_stiffness_scale": 1.3,
        "pretension_scale": 1.2,
        "tendon_friction_coefficient": 0.2,
        "tracker_rotation_deg": [1.0, 0.0, 0.0],
        "design": {"segments": 4},
    },
    "prior": {"name": "tensegrity-spine"},
    "calibrated": {
        "parameters": ["pretension_N"],
        "targets": 16,
        "values": {"adaptive": [{"pretension_N": 18.0}]},
    },
    "references": {"oracle": _ref(1.1, 0.05), "prior_only": _ref(80.0, 1.2)},
    "points": {"adaptive": {"16": [[5.0, 0.3], [5.0, 0.3]]}},
    "load_average": {"start": [1.0, 1.0, 1.0], "end": [2.0, 2.0, 2.0]},
    "wall_seconds": 10.0,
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
    assert sec["reality"]["pretension_scale"] == 1.2 and "design" not in sec["reality"]


def test_the_replayed_residual_gets_its_own_columns_when_the_run_has_it(tmp_path):
    arms = {**DOC["arms"], "adaptive_prior_replay": _arm([16, 100], [1.3, 1.1], [0.03, 0.02])}
    (tmp_path / LEARNING_CURVES_FILE).write_text(json.dumps({**DOC, "arms": arms}))
    sec = learning_curves_section(tmp_path, [])
    assert len(sec["header"]) == 10 and sec["header"][3] == "prior, residual vs replay"
    rows = {r[0]: r for r in sec["rows"]}
    # per figure: without prior, with prior, with the replayed residual
    assert rows["adaptive"][1:4] == ["–", "100", "16"]
    assert rows["adaptive"][7:10] == ["0.2", "0.1", "0.02"]
    assert rows["grid"][8:10] == ["–", "–"]
    arms["sobol_prior_selected"] = _arm([16, 100], [1.1, 1.1], [0.02, 0.02])
    (tmp_path / LEARNING_CURVES_FILE).write_text(json.dumps({**DOC, "arms": arms}))
    sec = learning_curves_section(tmp_path, [])
    assert len(sec["header"]) == 13 and sec["header"][3:5] == [
        "prior, residual if it helps held-out", "prior, residual vs replay"
    ]  # fmt: skip
    rows = {r[0]: r for r in sec["rows"]}
    assert rows["sobol"][1:5] == ["–", "–", "16", "–"] and rows["adaptive"][4] == "16"


def test_the_file_is_read_through_its_schema(tmp_path):
    path = tmp_path / LEARNING_CURVES_FILE
    path.write_text(json.dumps(DOC))
    doc = LearningCurves.load(path)
    assert doc.references["oracle"].closed_loop_rms_deg == 0.05
    assert doc.arms["adaptive_prior"].targets_to_1_5x_floor == 100
    # a misspelt key, a number as text, another version: one line naming what is wrong
    for bad, what in (
        ({**DOC, "seedz": 2}, "seedz"),
        ({**DOC, "seeds": "2"}, "seeds"),
        ({**DOC, "schema_version": 99}, "schema version 99"),
    ):
        path.write_text(json.dumps(bad))
        with pytest.raises(ResultFileError, match=what):
            LearningCurves.load(path)
        assert learning_curves_section(tmp_path, [])["present"] is False


def test_absent_or_damaged_file_leaves_the_section_absent_and_the_page_drawn(tmp_path):
    assert learning_curves_section(tmp_path, []) == {"present": False}
    (tmp_path / LEARNING_CURVES_FILE).write_text("{not json")
    assert learning_curves_section(tmp_path, [])["present"] is False
    write_report(tmp_path)
    html = (tmp_path / "report.html").read_text()
    section = re.search(r'<section id="learning-curves">(.*?)</section>', html, re.S)
    assert section and "No learning curves in this run" in section.group(1)


def test_a_far_off_test_error_sits_on_the_top_edge_with_its_value():
    from matplotlib.figure import Figure

    from continuumlab.report.figures.learning_curves import RATIO_CAP, _cap

    arms = {**DOC["arms"], "grid": _arm([25, 100], [662.0, 4.0], [40.0, 0.3])}
    doc = LearningCurves.from_document({**DOC, "arms": arms})
    ax = Figure().subplots()
    ax.set_yscale("log")
    ax.plot([25, 100], [662.0, 4.0])
    _cap(ax, doc, RATIO_CAP)
    assert ax.get_ylim()[1] == RATIO_CAP
    assert [t.get_text() for t in ax.texts] == ["662×"]  # the only point above the cap
