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
