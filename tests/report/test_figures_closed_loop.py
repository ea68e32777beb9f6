"""Closed-loop figures: before/after, error vs angle, errors, refinement."""

from __future__ import annotations

import matplotlib
import numpy as np

from continuumlab.controllers import DecoupledTransferFunction
from continuumlab.experiments.closed_loop import closed_loop, paper_targets, unseen_targets
from continuumlab.report.figures.closed_loop import write_closed_loop_figures
from continuumlab.robot import RobotDesign, Simulator


def test_closed_loop_figures_are_written_with_labels(tmp_path):
    sim = Simulator(RobotDesign.preset("ideal", segments=1))

    def offset(t):  # a controller that is 1° off in yaw
        return DecoupledTransferFunction()(np.atleast_2d(t) + np.array([1.0, 0.0]))

    res = closed_loop(
        sim,
        {"baseline": DecoupledTransferFunction(), "offset": offset},
        paper_targets(limit_deg=60, step_deg=30)
        + unseen_targets(None, None, n=6, draws=2, seed=0, limit_deg=60),
        refine=1,
        timing=False,
    )
    with matplotlib.rc_context({"svg.fonttype": "none"}):
        paths = write_closed_loop_figures(res, tmp_path)
    assert {p.name for p in paths} == {
        f"{s}.{x}"
        for s in ("before_after", "error_vs_angle", "error_vs_bend", "errors", "refinement")
        for x in ("png", "svg")
    }  # fmt: skip
    svg = (tmp_path / "before_after.svg").read_text()
    for label in ("x [mm]", "z [mm]", "target direction", "original (baseline)"):
        assert label in svg, label
    svg = (tmp_path / "error_vs_angle.svg").read_text()
    assert "tip-angle error [deg]" in svg and "target α [deg]" in svg
    assert "on-grid: training targets" in svg
    assert "refinement round" in (tmp_path / "refinement.svg").read_text()
    svg = (tmp_path / "error_vs_bend.svg").read_text()
    assert "total bend √(α² + β²) of the target [deg]" in svg and "unseen targets" in svg
    svg = (tmp_path / "errors.svg").read_text()
    assert "95 % interval" in svg and "reachable unseen targets" in svg
