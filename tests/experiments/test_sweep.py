"""The validation sweep: targets, bookkeeping, and physics on small robots."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from continuumlab.errors import CommandError
from continuumlab.experiments.sweep import SWEEP_COLUMNS, sweep, sweep_targets
from continuumlab.robot.constant_curvature import discrete_tendon_lengths
from continuumlab.robot.design import RobotDesign


def test_targets_are_the_papers_grid():
    t = sweep_targets(90, 10)
    assert t[0] == -90 and t[-1] == 90 and np.allclose(np.diff(t), 10)


@pytest.mark.parametrize("limit, step", [(90, 0), (90, -5), (90, 7), (10, 20)])
def test_bad_target_grid_is_a_clear_error(limit, step):
    with pytest.raises(CommandError, match="step"):
        sweep_targets(limit, step)


@pytest.fixture(scope="module")
def ideal_sweep():
    design = RobotDesign.preset("ideal", segments=1)
    return sweep(design, segments=[1], limit_deg=40, step_deg=20, hold_s=1.2)


def test_sweep_table_has_one_row_per_target_and_axis(ideal_sweep):
    frame = ideal_sweep.frame
    assert list(frame.columns) == list(SWEEP_COLUMNS)
    assert len(frame) == 2 * 5
    assert (frame.groupby("axis").size() == 5).all()
    yaw = frame[frame["axis"] == "yaw"]
    # deviation is reached minus desired along the swept axis
    assert np.allclose(yaw["deviation_deg"], yaw["alpha_deg"] - yaw["target_deg"])
    assert np.allclose(yaw["cross_deg"], yaw["beta_deg"])


def test_ideal_robot_follows_the_baseline_at_moderate_bends(ideal_sweep):
    # No gravity, near-inextensible cables: the baseline is the constant-curvature
    # law, so only the chord routing of the discrete disks is missing (< 2° here).
    frame = ideal_sweep.frame
    assert frame["converged"].all()
    assert np.abs(frame["deviation_deg"]).max() < 2.0
    assert np.abs(frame["cross_deg"]).max() < 0.5
    zero = frame[frame["target_deg"] == 0]
    assert np.abs(zero[["alpha_deg", "beta_deg"]].to_numpy()).max() < 0.1


def test_exact_discrete_law_removes_the_chord_error():
    # Commanding the exact discrete-disk lengths (not the paper's linear law)
    # must reach the target far better: the sweep measures the controller.
    design = RobotDesign.preset("ideal", segments=1)

    class Exact:
        name = "exact discrete law"

        def __call__(self, targets):
            return discrete_tendon_lengths(
                np.asarray(targets, float),
                design.n_vertebrae,
                design.vertebra_spacing_mm,
                design.tendon_radius_mm,
            )

    result = sweep(design, segments=[1], controller=Exact(), limit_deg=40, step_deg=20, hold_s=1.2)
    assert result.controller_name == "exact discrete law"
    assert np.abs(result.frame["deviation_deg"]).max() < 0.5


def test_bend_limit_saturates_the_default_single_segment():
    design = RobotDesign.preset("tensegrity-spine", segments=1)
    result = sweep(design, segments=[1], limit_deg=90, step_deg=45, hold_s=1.0)
    yaw = result.frame[result.frame["axis"] == "yaw"].set_index("target_deg")
    assert yaw.loc[90.0, "alpha_deg"] < 80 and yaw.loc[-90.0, "alpha_deg"] > -80
    assert yaw.loc[90.0, "at_bend_limit"] and yaw.loc[-90.0, "at_bend_limit"]


def test_csv_written_atomically_and_reads_back(ideal_sweep, tmp_path):
    path = ideal_sweep.save_csv(tmp_path / "out" / "sweep.csv")
    back = pd.read_csv(path)
    assert list(back.columns) == list(SWEEP_COLUMNS)
    assert np.allclose(back["alpha_deg"], ideal_sweep.frame["alpha_deg"], atol=1e-4)
    assert [p.name for p in path.parent.iterdir()] == ["sweep.csv"]


def test_exact_law_puts_the_tip_where_the_even_bend_does():
    # commanding the exact discrete lengths of the ideal robot bends it evenly: the
    # tip sits where the constant-curvature chain puts it (cable stretch leaves a
    # fraction of a millimetre) and does not twist
    design = RobotDesign.preset("ideal", segments=1)

    def exact(targets):
        return discrete_tendon_lengths(
            np.asarray(targets, float), design.n_vertebrae, design.vertebra_spacing_mm
        )

    result = sweep(design, segments=[1], controller=exact, limit_deg=40, step_deg=20, hold_s=1.2)
    frame = result.frame
    assert frame["tip_error_mm"].max() < 0.5
    assert frame["twist_deg"].abs().max() < 0.01
    summary = result.rms_deviation()
    assert {"max_abs_twist_deg", "rms_tip_error_mm", "max_tip_error_mm"} <= set(summary.columns)


def test_default_robot_sags_a_few_percent_in_tip_position():
    # at zero command the horizontal default robot's tip sits below its axis by the
    # backbone's sag (under 5 % of the 150 mm single segment), pointing nearly straight
    frame = sweep(segments=[1], limit_deg=20, step_deg=20, hold_s=1.0).frame
    zero = frame[frame["target_deg"] == 0]
    assert (zero["tip_error_mm"] > 0.01).all() and (zero["tip_error_mm"] < 0.05 * 150).all()


def test_hysteresis_band_grows_with_friction_and_vanishes_without():
    from continuumlab.experiments.sweep import hysteresis

    base = RobotDesign.preset("tensegrity-spine-friction", segments=1)
    loops = hysteresis(base, segments=[1], step_deg=5.0)
    loop = loops[0]
    assert loop.command_deg[0] == 0 and loop.command_deg.max() == 20.0
    assert len(loop.reached_deg) == len(loop.command_deg) == 9
    _, band = loop.band_deg()
    assert (band >= -1e-6).all() and loop.band_width_deg() > 0.01  # back above out
    stronger = hysteresis(base.replace(tendon_friction_coefficient=0.3), segments=[1], step_deg=5.0)
    assert stronger[0].band_width_deg() > 2 * loop.band_width_deg()
    none = hysteresis(base.replace(tendon_friction_coefficient=0.0), segments=[1], step_deg=5.0)
    assert none[0].band_width_deg() < 1e-4  # the static solve's tolerance
    with pytest.raises(CommandError, match="axis"):
        hysteresis(base, axis="roll")


# ---------------------------------------------------------------- issue 13
@pytest.mark.parametrize("limit", [1000.0, 181.0, -10.0, float("nan"), float("inf"), "90", True])
def test_a_limit_beyond_a_swing_names_the_limit(limit):
    with pytest.raises(CommandError, match="limit_deg"):
        sweep(segments=[1], limit_deg=limit, step_deg=10.0)


def test_a_limit_beyond_the_stroke_names_the_limit_not_a_tendon():
    # 90° needs L1 = 60 mm from the baseline: beyond a 50 mm stroke, refused before
    # any simulation with the limit named and the largest one that fits
    design = RobotDesign.preset(segments=1, max_stroke_mm=50.0)
    with pytest.raises(CommandError, match=r"limit_deg, --limit.*at most about 75°"):
        sweep(design, segments=[1], limit_deg=90.0, step_deg=10.0)


@pytest.mark.parametrize("segments", [[], ["1"], [1.5], [True], 3])
def test_bad_segment_lists_are_a_command_error(segments):
    with pytest.raises(CommandError, match="segments"):
        sweep(segments=segments, limit_deg=20.0, step_deg=20.0)


def _soft_stiff() -> RobotDesign:
    # the design: a 500 N pretension on a 1e-4 N·m² backbone (the drive
    # raised to 1 kN so that the pretension is below it): the cables press the
    # vertebrae through their compliant cones in the dynamics
    return RobotDesign.preset(
        segments=1, pretension_N=500.0, bending_stiffness_Nm2=1e-4, max_tension_N=1000.0
    )


def test_soft_stiff_design_past_its_limit_is_flagged_and_warned():
    design = _soft_stiff()
    with pytest.warns(RuntimeWarning, match=r"sweep N=1: \d+ of 6 holds .* past the bend limit"):
        result = sweep(design, segments=[1], limit_deg=30.0, step_deg=30.0, hold_s=0.5)
    frame = result.frame
    swing = np.hypot(frame["alpha_deg"], frame["beta_deg"])
    limit = design.bend_limit_deg
    past = result.runs[0].limit_excess_deg(design.joint_limit_deg) > 0.05
    bent = (frame["target_deg"] != 0).to_numpy()
    assert (swing[bent] > limit + 0.5).all()  # e.g. 25.5° against 24°
    # the zero commands too: 500 N buckles the straight state into a zigzag on the cones
    assert past.all()
    assert not frame["converged"].any()  # never reported converged


def test_sweep_command_prints_warnings_as_lines_and_names_limit(tmp_path):
    from typer.testing import CliRunner

    from continuumlab.cli import app

    runner = CliRunner()
    result = runner.invoke(app, ["sweep", "-n", "1", "--limit", "1000", "--out", str(tmp_path)])
    assert isinstance(result.exception, CommandError) and "--limit" in str(result.exception)
    robot = tmp_path / "soft.json"
    _soft_stiff().save(robot)
    out = tmp_path / "out"
    args = ["sweep", "-n", "1", "--robot", robot, "--limit", "30", "--step", "30", "--hold", "0.3"]
    result = runner.invoke(app, [str(a) for a in args] + ["--out", str(out)])
    assert result.exit_code == 0, result.output
    lines = [ln for ln in result.stderr.splitlines() if ln.strip()]
    assert lines and all(ln.startswith("warning: sweep N=1: ") for ln in lines), lines
    assert "RuntimeWarning" not in result.stderr
    assert (out / "sweep.csv").exists()


@pytest.mark.parametrize(
    "kwargs, needle",
    [
        ({"step_deg": "2.5"}, "step_deg"),
        ({"step_deg": 0.0}, "step_deg"),
        ({"amplitude_deg": float("nan")}, "amplitude_deg"),
        ({"amplitude_deg": 1e6}, "amplitude_deg"),
        ({"segments": ["1"]}, "segments"),
        ({"segments": [2.0]}, "segments"),
    ],
)
def test_bad_hysteresis_arguments_are_a_command_error(kwargs, needle):
    from continuumlab.experiments.sweep import hysteresis

    with pytest.raises(CommandError, match=needle):
        hysteresis(**kwargs)


@pytest.mark.filterwarnings("ignore:sweep N=2")  # short holds: N = 2 still moving
def test_sweep_on_threads_gives_the_same_bytes_as_serial():
    design = RobotDesign.preset(segments=1)
    kwargs = dict(segments=[2, 1], limit_deg=20, step_deg=20, hold_s=0.2)
    calls = []
    serial = sweep(design, threads=1, **kwargs)
    threaded = sweep(design, threads=2, progress=lambda *a: calls.append(a), **kwargs)
    pd.testing.assert_frame_equal(serial.frame, threaded.frame, check_exact=True)
    assert [r.segments for r in threaded.runs] == [2, 1]
    for a, b in zip(serial.runs, threaded.runs, strict=True):
        assert np.array_equal(a.trajectory.backbone_mm, b.trajectory.backbone_mm)
    assert sorted(c[0] for c in calls) == [1, 2] and all(c[1] == 2 for c in calls)


@pytest.mark.parametrize("threads", [0, 65, 1.5, True])
def test_bad_sweep_thread_counts_are_a_command_error(threads):
    with pytest.raises(CommandError, match="threads"):
        sweep(RobotDesign.preset(segments=1), segments=[1], threads=threads)
