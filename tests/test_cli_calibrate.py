"""``continuumlab calibrate``: the files it writes and its one-line errors."""

from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from continuumlab.calibration import CalibrationResult
from continuumlab.cli import app
from continuumlab.errors import ContinuumLabError, SimulationError
from continuumlab.robot.design import RobotDesign
from simulated_lab import lab_csv, measured, small_design

RUNNER = CliRunner()


def _cli(*args):
    result = RUNNER.invoke(app, [str(a) for a in args])
    exc = result.exception
    if exc is not None and not isinstance(exc, SystemExit | ContinuumLabError):
        raise AssertionError(f"crashed: {exc!r}") from exc
    return result


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """A lab's CSV (yaw, pitch columns) of a robot whose pretension is 20 N, and a start design
    that says 15 N."""
    folder = tmp_path_factory.mktemp("lab")
    start = small_design()
    start.save(folder / "start.json")
    lab_csv(measured(start.replace(pretension_N=20.0), targets=12, repeats=2), folder / "lab.csv")
    return folder


def test_writes_design_calibration_predictions_and_figures(lab, tmp_path):
    out = tmp_path / "cal"
    args = ["calibrate", "--data", lab / "lab.csv", "--inputs", "yaw,pitch", "--robot"]
    r = _cli(*args, lab / "start.json", "--params", "pretension_N", "--starts", "0", "--out", out)
    assert r.exit_code == 0, r.output
    assert r.stdout.count("\n") == 1 and "held-out RMS yaw" in r.stdout
    design = RobotDesign.load(out / "design.json")  # a design every command accepts
    result = CalibrationResult.load(out)
    (p,) = result.parameters
    assert p.name == "pretension_N" and design.pretension_N == p.estimate
    assert abs(p.estimate - 20.0) < 3 * p.standard_error
    assert [r.column for r in result.residuals] == ["yaw", "pitch"]
    assert json.loads((out / "calibration.json").read_text())["schema_version"] == 1
    header = (out / "predictions.csv").read_text().splitlines()[0]
    assert header.startswith("row,part,target,measured_yaw,start_yaw,calibrated_yaw")
    assert {f.name for f in (out / "figures").iterdir()} == {
        "calibration_fit.png",
        "calibration_residuals.png",
    }


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--inputs", "yaw,roll"], "roll"),
        (["--inputs", "yaw,pitch", "--params", "pretension_N,stiffness"], "bending_stiffness_Nm2"),
        (["--inputs", "yaw,pitch", "--holdout-fraction", "0.95"], "--holdout-fraction"),
    ],
)
def test_bad_input_is_one_line_and_no_folder(lab, tmp_path, extra, message):
    out = tmp_path / "cal"
    args = ["calibrate", "--data", lab / "lab.csv", "--robot", lab / "start.json", "--out", out]
    r = _cli(*args, *extra)
    assert r.exit_code == 2
    assert message in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert not out.exists()


def test_a_fit_that_blows_up_leaves_no_half_written_folder(lab, tmp_path, monkeypatch):
    import continuumlab.calibration as calibration

    def blow_up(*args, **kwargs):
        raise SimulationError("the simulation blew up (a pose that is not a finite number)")

    monkeypatch.setattr(calibration, "calibrate", blow_up)
    out = tmp_path / "cal"
    args = ["calibrate", "--data", lab / "lab.csv", "--inputs", "yaw,pitch"]
    r = _cli(*args, "--robot", lab / "start.json", "--out", out)
    assert r.exit_code == 2 and "blew up" in r.stderr
    assert not out.exists()
