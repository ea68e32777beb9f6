"""The robot picture's geometry, the sweep animation, and the model surfaces."""

from __future__ import annotations

import json
import math
import types
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from continuumlab.experiments.robot_pictures import picture_poses
from continuumlab.report.animation import write_sweep_animation
from continuumlab.report.figures.robot import disk_frames, robot_figure, robot_geometry
from continuumlab.report.surfaces import FittedModelCommand, model_surfaces
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.poses import RobotPoses


def arc(radius_mm: float, angle_rad: float, n: int) -> np.ndarray:
    """Points of a planar arc from the origin, starting along +z and bending toward +x."""
    s = np.linspace(0.0, angle_rad, n)
    return np.column_stack([radius_mm * (1 - np.cos(s)), np.zeros(n), radius_mm * np.sin(s)])


def test_disk_frames_are_orthonormal_and_follow_the_backbone():
    b = arc(300.0, math.radians(70), 200)
    frames = disk_frames(b)
    for f in frames:
        np.testing.assert_allclose(f @ f.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(f) == pytest.approx(1.0)
    # at the tip the disk has turned by the arc's angle about y: z axis along the tangent
    tip_tangent = np.array([math.sin(math.radians(70)), 0.0, math.cos(math.radians(70))])
    np.testing.assert_allclose(frames[-1][2], tip_tangent, atol=1e-3)
    # a planar bend gives no twist: the y axis stays the base's
    np.testing.assert_allclose(frames[-1][1], [0.0, 1.0, 0.0], atol=1e-9)


def test_tendon_paths_follow_the_constant_curvature_law():
    """On an arc of angle θ the tendon at angle φ changes length by −r θ cos φ."""
    design = RobotDesign.preset("ideal")
    theta = math.radians(60)
    b = arc(400.0, theta, 400)
    geo = robot_geometry(design, b)
    straight = np.linalg.norm(np.diff(b, axis=0), axis=1).sum()
    for k, phi in enumerate((180.0, 60.0, -60.0)):
        path = geo["tendons"][k]
        length = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
        expected = -design.tendon_radius_mm * theta * math.cos(math.radians(phi))
        assert length - straight == pytest.approx(expected, rel=1e-3)
        # every hole sits at the tendon radius from its disk's centre
        np.testing.assert_allclose(
            np.linalg.norm(path - b, axis=1), design.tendon_radius_mm, rtol=1e-12
        )
    np.testing.assert_allclose(
        np.linalg.norm(geo["disks"] - b[:, None, :], axis=2), design.disk_radius_mm, rtol=1e-12
    )


@pytest.fixture(scope="module")
def robot_run(tmp_path_factory):
    """A run folder as the data stage leaves it for the robot: the design and its poses."""
    root = tmp_path_factory.mktemp("run")
    design = RobotDesign.preset(segments=1)
    design.save(root / "robot.json")
    picture_poses(design).save(root / "robot_poses.json")
    return root


def test_robot_figure_is_written(robot_run, tmp_path):
    design = RobotDesign.load(robot_run / "robot.json")
    path = robot_figure(design, tmp_path / "robot.png", RobotPoses.load(robot_run))
    with Image.open(path) as im:
        assert im.width > 800 and im.height > 300


def test_the_report_draws_the_robot_without_the_simulator(robot_run, tmp_path, monkeypatch):
    """The report draws the saved poses: with the simulator blocked, the same page and figure."""
    import shutil
    import sys

    import continuumlab.robot.simulator as simulator
    from continuumlab.report.html import write_report

    first = tmp_path / "first"
    shutil.copytree(robot_run, first)
    write_report(first)
    blocked = tmp_path / "blocked"
    shutil.copytree(robot_run, blocked)

    def no_simulator(*args, **kwargs):
        raise AssertionError("the report built a simulator")

    monkeypatch.setattr(simulator, "Simulator", no_simulator)
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` now fails
    write_report(blocked)
    png = Path("report") / "figures" / "robot.png"
    with Image.open(first / png) as a, Image.open(blocked / png) as b:
        assert a.size == b.size
        assert np.array_equal(np.asarray(a), np.asarray(b))
    page = (blocked / "report.html").read_text(encoding="utf-8")
    assert 'id="plot-robot"' in page
    # the 3D view's menu names each saved pose with the angles its tip reached
    for pose in RobotPoses.load(robot_run).poses:
        a, b = (round(v, 1) + 0.0 for v in (pose.alpha, pose.beta))
        title = f"{pose.label}: reached α = {a:.1f}°, β = {b:.1f}°"
        assert json.dumps(title, ensure_ascii=False)[1:-1] in page  # as the plot JSON writes it


def test_the_report_module_never_names_the_simulator():
    """A figure-maker never runs the simulator (issue 23): nothing under report/ builds one."""
    import importlib

    # the package itself: continuumlab.report, the attribute, is the front door's function
    folder = Path(importlib.import_module("continuumlab.report").__file__ or "").parent
    offenders = [
        str(p.relative_to(folder))
        for p in folder.rglob("*.py")
        if "Simulator" in p.read_text(encoding="utf-8")
    ]
    assert offenders == []


def test_a_run_without_saved_poses_shows_the_design_without_a_picture(robot_run, tmp_path):
    from continuumlab.report.sections import robot_section

    (tmp_path / "robot.json").write_bytes((robot_run / "robot.json").read_bytes())
    files: list[Path] = []
    section = robot_section(tmp_path, files)
    assert section["present"] and section["figure"] is None and section["rows"]
    assert not (tmp_path / "report" / "figures" / "robot.png").exists()


def test_poses_of_another_robot_are_an_error_naming_the_file(robot_run, tmp_path):
    from continuumlab.errors import ResultFileError
    from continuumlab.report.sections import robot_section

    RobotDesign.preset(segments=2).save(tmp_path / "robot.json")
    (tmp_path / "robot_poses.json").write_bytes((robot_run / "robot_poses.json").read_bytes())
    with pytest.raises(ResultFileError, match=r"robot_poses.json: solved for a robot of"):
        robot_section(tmp_path, [])


def fake_run(n_frames: int, bend_deg: float):
    t = np.linspace(0, 1, n_frames)
    shapes = np.stack(
        [arc(200.0, math.radians(bend_deg) * (i + 1) / n_frames, 11) for i in range(n_frames)]
    )
    traj = types.SimpleNamespace(
        t=t,
        alpha=np.linspace(0, bend_deg, n_frames),
        beta=np.zeros(n_frames),
        command_index=np.zeros(n_frames, dtype=int),
        backbone_mm=shapes,
    )
    return types.SimpleNamespace(segments=1, targets=np.array([[bend_deg, 0.0]]), trajectory=traj)


def test_animation_has_one_frame_per_sample_up_to_the_cap(tmp_path):
    path = write_sweep_animation(
        fake_run(12, 30), fake_run(12, 40), tmp_path / "a.gif", max_frames=5
    )
    with Image.open(path) as im:
        assert im.format == "GIF" and im.n_frames == 5
        assert im.width > 2 * im.height * 0.8  # two panels side by side


def test_blitted_animation_frames_equal_frames_drawn_whole(tmp_path):
    """The fast path (axes drawn once, moving parts blitted) changes no frame's pixels.

    Against every frame drawn whole, over a sweep whose tip moves across the view.
    """
    runs = (fake_run(8, 30), fake_run(8, 60))
    fast = write_sweep_animation(*runs, tmp_path / "fast.gif", max_frames=8)
    whole = write_sweep_animation(*runs, tmp_path / "whole.gif", max_frames=8, blit=False)
    with Image.open(fast) as a, Image.open(whole) as b:
        assert a.n_frames == b.n_frames == 8
        for k in range(8):
            a.seek(k)
            b.seek(k)
            pa = np.asarray(a.convert("RGB"), dtype=int)
            pb = np.asarray(b.convert("RGB"), dtype=int)
            assert pa.shape == pb.shape
            # the same picture: a pixel or two may round differently where
            # anti-aliased edges meet, never a line or a label
            assert np.mean(np.any(pa != pb, axis=2)) < 1e-3, k


def test_surfaces_of_a_linear_model_are_the_model():
    """A model with a history window gets the held target; the grid is z[beta][alpha]."""

    class Linear:
        def get_params(self):
            return {"window": 3}

        def predict(self, X):
            assert X.shape[1] == 6  # three steps of (alpha, beta)
            a, b = X[:, -2], X[:, -1]
            return np.column_stack([a / 1.5, b / 1.732 - a / 3, -b / 1.732 - a / 3])

    s = model_surfaces({"lin": FittedModelCommand(Linear(), "lin")}, (-30, 30), (-10, 10), points=5)
    z = s["models"]["lin"]
    assert z.shape == (3, 5, 5)
    A, B = np.meshgrid(s["alpha"], s["beta"])
    np.testing.assert_allclose(z[0], A / 1.5)
    np.testing.assert_allclose(z[1], B / 1.732 - A / 3)


def test_continuumlab_report_on_damaged_poses_is_one_user_error(robot_run, tmp_path):
    """``continuumlab report DIR``: a damaged poses file is the project's error (main()
    prints it as one ``error:`` line with exit 2), naming the file and the key."""
    import shutil

    from typer.testing import CliRunner

    from continuumlab.cli import app
    from continuumlab.errors import ResultFileError

    folder = tmp_path / "run"
    shutil.copytree(robot_run, folder)
    (folder / "robot_poses.json").write_text('{"schema_version": 1, "n_vertebrae": "five"}')
    result = CliRunner().invoke(app, ["report", str(folder)])
    assert isinstance(result.exception, ResultFileError)
    assert str(result.exception) == (
        f"{folder / 'robot_poses.json'}: n_vertebrae: Input should be a valid integer "
        "(and 1 more problems)"
    )
