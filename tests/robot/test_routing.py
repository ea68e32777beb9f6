"""Any tendon routing: the design's tendons, the drive, the tracker, and their physics.

Oracles known independently of the simulator: the constant-curvature law
θ = ΔL / r of an antagonistic pair, the symmetry of a layout under a rotation by
its own angle step (a cyclic shift of the commands rotates the bend), a tendon's
length not depending on joints it does not run through, and the tracker's
rotation of a straight robot seen by a tilted tracker.
"""

from __future__ import annotations

import json
import math

import mujoco
import numpy as np
import pytest

from continuumlab.errors import DesignError
from continuumlab.robot.constant_curvature import routing_influence
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.interface import SimulatedRobot, check_robot
from continuumlab.robot.routing import TendonDrive, TendonSpec, tracker_rotation
from continuumlab.robot.simulator import Simulator

FOUR = [{"angle_deg": a} for a in (0, 90, 180, 270)]
#: Three segments, three tendons each at 120°, each segment's set turned by 40°.
NINE = [
    {"angle_deg": 120.0 * k + 40.0 * s, "end_segment": s + 1, "radius_mm": 30.0}
    for s in range(3)
    for k in range(3)
]


def four_tendon(**changes) -> RobotDesign:
    """The common one-segment TDCR: four tendons at 90°, r = 20 mm, no gravity, stiff cables."""
    params = {"segments": 1, "vertebrae_per_segment": 5, "tendon_radius_mm": 20.0, "tendons": FOUR}
    return RobotDesign.preset("ideal", **{**params, **changes})


def nine_tendon(preset: str = "ideal", **changes) -> RobotDesign:
    params = {"segments": 3, "vertebrae_per_segment": 3, **changes}
    return RobotDesign.preset(preset, tendons=NINE, **params)


# ---------------------------------------------------------------- the design
def test_json_form_defaults_omitted_fields(tmp_path):
    path = tmp_path / "four.json"
    path.write_text(json.dumps({"segments": 1, "tendon_radius_mm": 6.0, "disk_radius_mm": 10.0,
                                "tendons": [{"angle_deg": 0, "radius_mm": 6.0, "end_segment": 1},
                                            {"angle_deg": 90}, {"angle_deg": 180},
                                            {"angle_deg": 270, "slack_mm": 0.5}]}))  # fmt: skip
    d = RobotDesign.load(path)
    assert d.n_tendons == 4
    t = d.tendon_layout
    assert [x.angle_deg for x in t] == [0.0, 90.0, 180.0, 270.0]
    assert all(x.radius_mm == 6.0 and x.end_segment == 1 for x in t)
    assert t[3].slack_mm == 0.5 and t[0].slack_mm == 0.0 and t[1].spool_scale_mm_per_unit == 1.0
    assert RobotDesign.from_dict(json.loads(json.dumps(d.to_dict()))) == d


def test_to_dict_addresses_every_tendon_field_and_round_trips():
    d = nine_tendon(tracker_rotation_deg=(10.0, -5.0, 2.0))
    out = d.to_dict()
    assert len(out["tendons"]) == 9 and out["tracker_rotation_deg"] == [10.0, -5.0, 2.0]
    assert out["tendons"][3] == {"angle_deg": 40.0, "radius_mm": 30.0, "end_segment": 2,
                                 "length_offset_mm": 0.0, "slack_mm": 0.0,
                                 "spool_scale_mm_per_unit": 1.0}  # fmt: skip
    out["tendons"][1]["slack_mm"] = 2.0  # what a calibration does to "tendons.2.slack_mm"
    changed = RobotDesign.from_dict(out)
    assert changed.tendon_layout[1].slack_mm == 2.0 and changed != d
    assert RobotDesign.from_dict(d.to_dict()) == d


def test_old_files_and_the_spelt_out_default_are_the_default_design():
    old = {
        k: v
        for k, v in RobotDesign().to_dict().items()
        if k not in ("tendons", "tracker_rotation_deg")
    }
    assert RobotDesign.from_dict(old) == RobotDesign()
    spelt = [{"angle_deg": a, "radius_mm": 38.2, "end_segment": 4} for a in (180, 60, -60)]
    d = RobotDesign.from_dict({**old, "tendons": spelt})
    assert d == RobotDesign() and d.tendons is None and d.default_routing
    # the default layout follows the scalar radius and the number of segments
    assert RobotDesign().replace(tendon_radius_mm=20.0).tendon_layout[0].radius_mm == 20.0
    # a tendon ending on the last segment stays on the tip when segments change
    assert four_tendon().replace(segments=3).tendon_layout[0].end_segment == 3


@pytest.mark.parametrize(
    ("tendons", "segments", "message"),
    [
        ([{"angle_deg": 0}, {"angle_deg": 360}, {"angle_deg": 90}], 1, "same hole"),
        ([{"angle_deg": 0}, {"angle_deg": 90, "end_segment": 3}], 2, "end_segment must be"),
        ([{"angle_deg": 0}, {"angle_deg": 180}, {"angle_deg": 90, "end_segment": 1}], 2,
         "segment 2 has fewer than 2 non-collinear"),
        ([{"angle_deg": 0}, {"angle_deg": 90, "spool_scale_mm_per_unit": 0}], 1, "nonzero"),
        ([{"angle_deg": 0}, {"angle": 90}], 1, "tendons.2: unknown key 'angle'"),
        ([{"angle_deg": 0}, {"angle_deg": 90, "radius_mm": 500}], 1, "tendons.2.radius_mm"),
        ([{"angle_deg": 0}], 1, "2 to 16 tendons"),
        ({"angle_deg": 0}, 1, "a list of tendons"),
    ],
)  # fmt: skip
def test_bad_routings_are_refused_with_one_line(tendons, segments, message):
    with pytest.raises(DesignError, match=message):
        RobotDesign.from_dict({"segments": segments, "tendons": tendons})


def test_bad_tracker_rotation_and_a_disk_too_small_are_refused():
    with pytest.raises(DesignError, match="tracker_rotation_deg must be 3 angles"):
        RobotDesign(tracker_rotation_deg=(1.0, 2.0))  # type: ignore[arg-type]
    with pytest.raises(DesignError, match=r"tracker_rotation_deg.2 must be a number"):
        RobotDesign(tracker_rotation_deg=(1.0, float("nan"), 0.0))
    with pytest.raises(DesignError, match="widest tendon radius"):
        RobotDesign.from_dict({"disk_radius_mm": 40.0, "tendons": [
            {"angle_deg": 0, "radius_mm": 45.0}, {"angle_deg": 90}]})  # fmt: skip


# ---------------------------------------------------------------- the drive
def test_drive_inverts_scale_offset_and_slack():
    specs = (
        TendonSpec(0.0, 6.0, 1, length_offset_mm=1.5, slack_mm=2.0, spool_scale_mm_per_unit=-0.2),
        TendonSpec(90.0, 6.0, 1),
    )
    drive = TendonDrive(specs)
    L = np.array([[-5.0, 1.0], [3.0, -2.0], [0.0, 0.0]])
    np.testing.assert_allclose(drive.lengths_mm(drive.commands(L)), L, atol=1e-12)
    # inside the deadband the cable does not move
    u_dead = (-1.0 - 1.5) / -0.2  # a pull of 1 mm at the drive, within the 2 mm slack
    assert drive.lengths_mm(np.array([u_dead, 0.0]))[0] == 0.0


def test_simulator_applies_the_drive_to_commands_in_motor_units():
    plain = Simulator(four_tendon())
    scaled = [{**t, "spool_scale_mm_per_unit": 0.5, "length_offset_mm": -1.0} for t in FOUR]
    sim = Simulator(four_tendon(tendons=scaled))
    u = np.array([[-6.0, 2.0, 6.0, 2.0], [4.0, 2.0, 2.0, 2.0]])
    np.testing.assert_array_equal(
        sim.settle_many(u).angles, plain.settle_many(0.5 * u - 1.0).angles
    )
    slack = Simulator(four_tendon(tendons=[{**t, "slack_mm": 1.0} for t in FOUR]))
    # the slack takes up the first mm of every pull: -3 mm moves the cable by -2 mm
    a = slack.settle([-3.0, 0.0, 0.0, 0.0]).angles
    np.testing.assert_array_equal(a, plain.settle([-2.0, 0.0, 0.0, 0.0]).angles)
    with pytest.raises(Exception, match="spool scale"):
        sim.settle([1000.0, 0.0, 0.0, 0.0])


# ---------------------------------------------------------------- the tracker
def test_a_tilted_tracker_sees_the_straight_robot_tilted_the_other_way():
    # tracker frame turned by +10° about the base's y axis: base z = (−sin 10°, 0, cos 10°)
    # in the tracker's coordinates, i.e. the straight robot points 10° toward the tracker's −x
    d = RobotDesign.preset("ideal", segments=1, tracker_rotation_deg=(0.0, 10.0, 0.0))
    p = Simulator(d).settle([0.0, 0.0, 0.0])
    assert p.alpha == pytest.approx(-10.0, abs=1e-9) and p.beta == pytest.approx(0.0, abs=1e-9)
    np.testing.assert_allclose(
        p.tip_mm, tracker_rotation((0.0, 10.0, 0.0)).T @ [0, 0, d.length_mm], atol=1e-9
    )


def test_a_tracker_turned_about_the_backbone_turns_the_bend():
    base = Simulator(RobotDesign.preset("ideal", segments=1)).settle([-5.0, 2.5, 2.5])
    turned = Simulator(RobotDesign.preset("ideal", segments=1, tracker_rotation_deg=(90.0, 0, 0)))
    p = turned.settle([-5.0, 2.5, 2.5])
    # tracker x = base y, tracker y = −base x: a bend toward base −x is toward tracker +y (β < 0)
    assert p.alpha == pytest.approx(0.0, abs=1e-9)
    assert p.beta == pytest.approx(base.alpha, abs=1e-9)


# ---------------------------------------------------------------- four tendons
def test_four_tendons_follow_the_constant_curvature_law():
    d = four_tendon()
    sim = Simulator(d)
    for theta_deg in (1.0, 3.0):
        dL = math.radians(theta_deg) * d.tendon_radius_mm  # θ = ΔL / r
        p = sim.settle([-dL, 0.0, dL, 0.0])  # tendon 1 at 0° (+x) in, tendon 3 out
        assert p.alpha == pytest.approx(theta_deg, rel=0.01)
        assert abs(p.beta) < 1e-9


def test_four_tendons_rotate_with_their_commands_and_balance():
    sim = Simulator(four_tendon())
    p1 = sim.settle([-4.0, 0.0, 2.0, 0.0])
    p2 = sim.settle([0.0, -4.0, 0.0, 2.0])  # the same pull, one tendon on (90°, +y)
    # a bend toward +y is β < 0: (α, β) turned by 90° is (0, −α)
    assert p2.alpha == pytest.approx(0.0, abs=1e-9)
    assert p2.beta == pytest.approx(-p1.alpha, abs=1e-9)
    still = sim.settle([-3.0, 0.0, -3.0, 0.0])  # 0° and 180° pulled alike
    assert abs(still.alpha) < 1e-9 and abs(still.beta) < 1e-9
    assert still.tensions_N[0] == pytest.approx(still.tensions_N[2], rel=1e-9)


def test_simulated_four_tendon_robot_keeps_the_robot_contract():
    reversed_motors = [{**t, "spool_scale_mm_per_unit": -2.0} for t in FOUR]
    for tendons in (FOUR, reversed_motors):
        check_robot(SimulatedRobot(four_tendon(tendons=tendons)))


# ---------------------------------------------------------------- nine tendons
def test_a_tendon_runs_only_through_the_segments_before_its_anchor():
    d = nine_tendon()
    sim = Simulator(d)
    m = sim.model
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    J = np.zeros((m.ntendon, m.nv))
    mujoco.mju_sparse2dense(J, data.ten_J, m.ten_J_rownnz, m.ten_J_rowadr, m.ten_J_colind)
    dofs_per_segment = 3 * d.vertebrae_per_segment  # three hinges per vertebra
    for i, t in enumerate(d.tendon_layout):
        beyond = J[i, t.end_segment * dofs_per_segment :]
        assert not beyond.any(), f"tendon {i + 1} depends on joints past segment {t.end_segment}"
        assert np.abs(J[i, : t.end_segment * dofs_per_segment]).max() > 0


def test_the_constant_curvature_command_of_segment_1_bends_segment_1_only():
    d = nine_tendon()
    sim = Simulator(d)
    bends = np.zeros(6)
    bends[0] = 6.0  # segment 1 by 6° toward +x, segments 2 and 3 straight
    L = routing_influence(d.tendon_layout, 3) @ bends
    p = sim.settle(L)
    q = np.degrees(p.qpos.reshape(3, d.vertebrae_per_segment, 2).sum(axis=1))  # per segment
    assert q[0, 0] == pytest.approx(6.0, rel=0.02)
    assert np.abs(q[1:]).max() < 0.05 * 6.0
    assert p.alpha == pytest.approx(6.0, rel=0.02)


def test_nine_tendons_are_symmetric_under_a_turn_by_120_degrees():
    sim = Simulator(nine_tendon())
    L = np.array([-3.0, 1.0, 2.0, 0.5, -1.0, 0.5, 1.0, 0.0, -1.0])
    shifted = L.reshape(3, 3)[:, [2, 0, 1]].ravel()  # tendon k's command to tendon k+1
    a, b = sim.settle(L).angles, sim.settle(shifted).angles
    # the layout turned by +120° about z: the bend direction (α, −β) turns by +120°
    c, s = math.cos(math.radians(120)), math.sin(math.radians(120))
    x, y = a[0], -a[1]
    np.testing.assert_allclose([b[0], -b[1]], [c * x - s * y, s * x + c * y], atol=1e-7)


def test_capstan_friction_with_tendons_of_several_lengths():
    free = Simulator(nine_tendon("tensegrity-spine"))
    tiny = Simulator(nine_tendon("tensegrity-spine", tendon_friction_coefficient=1e-9))
    real = Simulator(nine_tendon("tensegrity-spine-friction"))
    L = np.array([-4.0, 2.0, 2.0, -2.0, 1.0, 1.0, 0.0, 0.0, 0.0])
    p_free, p_tiny, p_real = free.settle(L), tiny.settle(L), real.settle(L)
    assert p_tiny.converged and p_real.converged
    np.testing.assert_allclose(p_tiny.angles, p_free.angles, atol=1e-6)
    # friction holds the robot back from the frictionless pose, but not by much
    assert 0 < abs(p_real.alpha - p_free.alpha) < 2.0
    traj = real.run([L], hold_s=0.02)
    assert np.isfinite(traj.alpha).all() and traj.tensions_N.shape[1] == 9
