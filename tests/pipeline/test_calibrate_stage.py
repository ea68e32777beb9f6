"""``run --data FILE --calibrate``: the calibrate stage, the simulated stages it enables,
and the report's section on the calibrated robot."""

from __future__ import annotations

import pytest

from continuumlab.calibration import calibrate
from continuumlab.pipeline import resolve
from continuumlab.pipeline.runner import _why_skipped
from continuumlab.pipeline.stage import StageContext
from continuumlab.pipeline.stages import default_stages
from continuumlab.report.calibration_section import calibration_section
from continuumlab.report.figures.calibration import write_calibration
from continuumlab.report.html import write_report
from continuumlab.robot.design import RobotDesign
from simulated_lab import lab_csv, measured, small_design


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lab")
    start = small_design()
    start.save(folder / "start.json")
    ds = measured(start.replace(pretension_N=20.0), targets=10, repeats=2)
    lab_csv(ds, folder / "lab.csv")
    cal = calibrate(ds, start, ["pretension_N"], starts=0)
    return folder, cal


def _config(lab, calibrate: bool):
    folder, _ = lab
    data = {"path": str(folder / "lab.csv"), "inputs": ["yaw", "pitch"]}
    robot = {"design_file": str(folder / "start.json")}
    return resolve(overrides={"data": data, "robot": robot, "calibrate": {"enabled": calibrate}})


def test_calibrating_runs_the_sweep_and_closed_loop_on_measured_data(lab):
    plan = {s.name: _why_skipped(s, _config(lab, True)) for s in default_stages()}
    assert plan["calibrate"] == plan["sweep"] == plan["closed_loop"] == ""
    assert plan["animation"] and plan["variants"]  # still no simulator for those
    plan = {s.name: _why_skipped(s, _config(lab, False)) for s in default_stages()}
    assert plan["calibrate"] == "[calibrate] enabled = false"
    assert plan["sweep"].startswith("measured data") and plan["closed_loop"]


def test_the_simulated_stages_get_the_calibrated_design(lab, tmp_path):
    _, cal = lab
    write_calibration(cal, tmp_path / "calibrate", figures=False)
    ctx = StageContext(config=_config(lab, True), out=tmp_path)
    assert ctx.design() == cal.design != RobotDesign.load(lab[0] / "start.json")


def test_the_report_shows_the_calibrated_robot(lab, tmp_path):
    _, cal = lab
    write_calibration(cal, tmp_path / "calibrate")
    files: list = []
    section = calibration_section(tmp_path, files)
    assert section["present"]
    (row,) = section["params"]
    assert row[0] == "pretension_N" and row[3] == f"{cal.result.parameters[0].estimate:.5g}"
    assert [r[0] for r in section["residuals"]] == ["alpha", "beta"]
    assert len(section["figures"]) == 2
    write_report(tmp_path)
    page = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert 'id="calibration-parameters"' in page and "pretension_N" in page
    assert calibration_section(tmp_path / "calibrate", [])["present"] is False
