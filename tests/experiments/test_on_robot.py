"""The closed loop on a Robot, one target at a time, through the valid region."""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.controllers.decoupled import DecoupledTransferFunction
from continuumlab.experiments.on_robot import closed_loop_on_robot, refine_on_robot, summarise
from continuumlab.hardware.envelope import ValidRegion
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.interface import SimulatedRobot
from continuumlab.robot.simulator import Simulator

DESIGN = RobotDesign.preset("ideal", segments=1)
REGION = ValidRegion([[-20, -20], [20, -20], [20, 20], [-20, 20]])


def test_errors_are_where_the_robot_rests_and_the_region_refuses_or_clamps():
    targets = np.array([[10.0, -5.0], [30.0, 0.0]])
    baseline = DecoupledTransferFunction()
    sent = []

    class Counting(SimulatedRobot):
        def command(self, L_mm):
            sent.append(np.asarray(L_mm, dtype=float))
            super().command(L_mm)

    robot = Counting(DESIGN)
    refused = closed_loop_on_robot(robot, {"baseline": baseline}, targets, region=REGION)
    assert list(refused["refused"]) == [False, True] and len(sent) == 1  # nothing for 30°
    assert np.isnan(refused["error_deg"].iloc[1])
    # the measured error is the static rest pose's for the baseline's lengths
    rest = Simulator(DESIGN).settle(baseline(targets[0]))
    expected = np.hypot(rest.alpha - 10.0, rest.beta + 5.0)
    assert refused["error_deg"].iloc[0] == pytest.approx(expected, abs=0.02)
    clamped = closed_loop_on_robot(
        SimulatedRobot(DESIGN), {"baseline": baseline}, targets, region=REGION,
        region_mode="clamp",
    )  # fmt: skip
    row = clamped.iloc[1]
    assert row["clamped"] and (row["sent_alpha"], row["sent_beta"]) == (20.0, 0.0)
    assert "clamped to (20, 0)" in row["note"]
    assert row["error_deg"] == pytest.approx(10.0, abs=1.5)  # scored against the 30° asked
    table = summarise(clamped)
    assert table.loc["baseline", "clamped"] == 1 and table.loc["baseline", "refused"] == 0


def test_refinement_on_the_robot_reduces_the_baseline_error():
    # chord routing and cable stretch: the baseline misses by a fraction of a degree
    design = RobotDesign.preset("tensegrity-spine", segments=1)
    targets = np.array([[15.0, -5.0], [-10.0, 12.0]])
    table = refine_on_robot(
        SimulatedRobot(design), DecoupledTransferFunction(), targets, 3, region=None
    )
    by_round = table.groupby("round")["error_deg"].max()
    assert by_round.iloc[0] > 0.3  # something to refine
    assert by_round.iloc[-1] < 0.1 * by_round.iloc[0]  # each round corrects what it saw
    assert list(table["round"]) == [0, 1, 2, 3] * 2


def test_a_four_tendon_robot_is_driven_and_refined_through_every_tendon():
    from continuumlab.controllers.decoupled import baseline_controller

    base = DESIGN.to_dict()
    four = [{"angle_deg": a, "end_segment": 1} for a in (0.0, 90.0, 180.0, 270.0)]
    design = RobotDesign.from_dict(base | {"tendons": four})
    ctrl = baseline_controller(design)
    targets = np.array([[8.0, -4.0], [30.0, 0.0]])
    rows = closed_loop_on_robot(SimulatedRobot(design), {"routing": ctrl}, targets, region=REGION)
    assert list(rows["refused"]) == [False, True]
    assert {"L1", "L2", "L3", "L4"} <= set(rows.columns)
    assert rows[["L1", "L2", "L3", "L4"]].iloc[1].isna().all()  # nothing sent, nothing read
    # the ideal robot follows the constant-curvature law its baseline is: a small error
    assert rows["error_deg"].iloc[0] < 0.5
    table = refine_on_robot(SimulatedRobot(design), ctrl, targets[:1], 1, region=REGION)
    assert list(table["round"]) == [0, 1]
