"""OptiTrack NatNet: the frame-of-data bytes, Motive's y-up convention in the project's
swing angles, the tracking-valid flag, stale data and a stream that drops out."""

from __future__ import annotations

import socket
import struct
import threading
import time

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

from continuumlab.cli.app import run_cli
from continuumlab.errors import HardwareError
from continuumlab.hardware.config import HardwareConfig
from continuumlab.hardware.emulator import free_udp_port
from continuumlab.hardware.natnet import (
    VERSIONS,
    LabeledMarker,
    MarkerSet,
    NatNetFrame,
    RigidBody,
    pack_frame,
    unpack_frame,
)
from continuumlab.hardware.optitrack import NatNetTracker, frame_pose
from continuumlab.hardware.robot import HardwareRobot


def _frame(tip: Rotation, tip_m=(0.0, 0.3, 0.0), base: Rotation | None = None,
           base_m=(0.0, 0.0, 0.0), valid: bool = True, t: float = 1.0) -> NatNetFrame:  # fmt: skip
    base = base or Rotation.identity()
    return NatNetFrame(
        frame_number=3,
        rigid_bodies=(
            RigidBody(1, np.array(base_m), base.as_quat()),
            RigidBody(2, np.array(tip_m), tip.as_quat(), 1e-4, valid),
        ),
        timestamp_s=t,
    )


def test_a_frame_built_field_by_field_from_the_spec_is_read():
    # NatNet 3.1, written here with struct from the layout, independently of pack_frame
    name = b"tip\0"
    body = struct.pack("<i", 1) + name + struct.pack("<i", 1) + struct.pack("<3f", 1, 2, 3)
    payload = (
        struct.pack("<i", 41)  # frame number
        + body  # one marker set "tip" with one marker
        + struct.pack("<i", 0)  # legacy markers
        + struct.pack("<i", 1)
        + struct.pack("<i3f4ffh", 7, 0.5, 1.0, -0.25, 0.0, 0.0, 0.0, 1.0, 0.001, 1)
        + struct.pack("<i", 0)  # skeletons
        + struct.pack("<i", 1) + struct.pack("<i3ffhf", 65537, 1, 2, 3, 0.01, 0, 0.0)
        + struct.pack("<i", 0) + struct.pack("<i", 0)  # force plates, devices
        + struct.pack("<IId3Q", 0, 0, 123.25, 1, 2, 3)
        + struct.pack("<h", 0) + struct.pack("<i", 0)
    )  # fmt: skip
    frame = unpack_frame(struct.pack("<HH", 7, len(payload)) + payload, (3, 1))
    assert frame is not None and frame.frame_number == 41 and frame.timestamp_s == 123.25
    (rb,) = frame.rigid_bodies
    assert rb.id == 7 and rb.tracking_valid
    np.testing.assert_array_equal(rb.position_m, [0.5, 1.0, -0.25])
    assert frame.marker_sets[0].name == "tip" and frame.labeled_markers[0].id == 65537
    # ... and pack_frame writes exactly these bytes
    again = pack_frame(frame, (3, 1))
    assert again == struct.pack("<HH", 7, len(payload)) + payload


@pytest.mark.parametrize("version", VERSIONS)
def test_every_version_round_trips_and_a_wrong_version_is_one_line(version):
    tip = Rotation.from_euler("xz", [10, -20], degrees=True)
    frame = _frame(tip)
    frame = NatNetFrame(
        9, frame.rigid_bodies, 2.5,
        (MarkerSet("tip", np.ones((3, 3))), MarkerSet("all", np.zeros((6, 3)))),
        (LabeledMarker(2 << 16 | 1, np.ones(3)),),
    )  # fmt: skip
    data = pack_frame(frame, version)
    back = unpack_frame(data, version)
    assert back is not None and back.timestamp_s == 2.5 and len(back.marker_sets) == 2
    np.testing.assert_allclose(back.body(2).quaternion_xyzw, tip.as_quat(), atol=1e-7)
    other = (3, 1) if version == (4, 1) else (4, 1)
    with pytest.raises(HardwareError, match=r"bitstream version|cut short"):
        unpack_frame(data, other)
    with pytest.raises(HardwareError, match="cut short"):
        unpack_frame(data[:-20], version)
    assert unpack_frame(struct.pack("<HH", 5, 0), version) is None  # a model definition


def test_motive_y_up_rotations_in_the_projects_swing_angles():
    # y-up: the backbone runs along Motive's +y; the robot's x is Motive's x, its y is -z
    cases = [
        ("z", 25.0, (-25.0, 0.0)),  # about Motive z: the tip leans to -x: alpha < 0
        ("x", 25.0, (0.0, 25.0)),  # about Motive x: the tip leans to +z = robot -y: beta > 0
        ("y", 40.0, (0.0, 0.0)),  # about the backbone: twist only
    ]
    for axis, deg, (alpha, beta) in cases:
        pose, miss = frame_pose(_frame(Rotation.from_euler(axis, deg, degrees=True)), 2, 1)
        assert miss is None and pose is not None
        a, b, tw, tip_mm = pose
        assert (a, b) == pytest.approx((alpha, beta), abs=1e-5)
        assert tw == pytest.approx(40.0 if axis == "y" else 0.0, abs=1e-5)
        np.testing.assert_allclose(tip_mm, [0, 0, 300.0], atol=1e-3)  # 0.3 m up, in mm
    # z-up Motive: the backbone along +z, the project's own axes
    pose, _ = frame_pose(_frame(Rotation.from_euler("y", 25, degrees=True)), 2, 1, "z")
    assert pose is not None and pose[:2] == pytest.approx((25.0, 0.0), abs=1e-5)


def test_a_registered_base_anywhere_in_the_room_is_undone():
    rng = np.random.default_rng(4)
    M = Rotation.from_euler("x", -90, degrees=True)  # the robot's axes in a y-up body
    for _ in range(5):
        alpha, beta, twist = rng.uniform(-40, 40, 3)
        swing = Rotation.from_rotvec(np.radians([beta, alpha, 0.0]))
        R_rel = swing * Rotation.from_euler("z", twist, degrees=True)
        base = Rotation.from_euler("y", rng.uniform(-180, 180), degrees=True)  # a yawed base
        p_base = rng.uniform(-1, 1, 3)
        tip_in_base_mm = rng.uniform(-50, 50, 3) + np.array([0.0, 0.0, 200.0])
        tip = base * M * R_rel * M.inv()
        p_tip = p_base + (base * M).apply(tip_in_base_mm) / 1e3
        pose, _ = frame_pose(_frame(tip, p_tip, base, p_base), 2, 1)
        assert pose is not None
        assert pose[:3] == pytest.approx((alpha, beta, twist), abs=1e-4)
        np.testing.assert_allclose(pose[3], tip_in_base_mm, atol=1e-3)  # float32 in m


def _send(port: int, *datagrams: bytes) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for d in datagrams:
            s.sendto(d, ("127.0.0.1", port))


def test_tracker_on_localhost_tracking_valid_flag_and_stale_data():
    port = free_udp_port()
    tracker = NatNetTracker("127.0.0.1", port, max_age_s=0.2, tip_id=2, base_id=1,
                            version="3.1")  # fmt: skip
    try:
        with pytest.raises(HardwareError, match="no tip pose received"):
            tracker.latest()
        v = (3, 1)
        tilted = Rotation.from_euler("x", 15, degrees=True)
        _send(port, b"\x07\x00\xff\x00garbage", pack_frame(_frame(tilted, t=4.0), v))
        sample = tracker.wait(2.0)
        assert sample.t == 4.0 and sample.beta == pytest.approx(15.0, abs=1e-5)
        assert tracker.frames == 1  # the garbage is no frame, and it stopped nothing
        # the tip's markers hidden: frames go on, with its tracking-valid flag off
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            _send(port, pack_frame(_frame(tilted, valid=False, t=5.0), v))
            time.sleep(0.02)
        with pytest.raises(
            HardwareError,
            match=r"old \(max_age_s = 0.2\) \(rigid body 2 "
            r"\(the tip\) not tracked: its markers are hidden\); motion stopped",
        ):
            tracker.latest()  # fmt: skip
        _send(port, pack_frame(NatNetFrame(4, (RigidBody(9, np.zeros(3), np.array(
            [0, 0, 0, 1.0])),), 6.0), v))  # fmt: skip
        time.sleep(0.1)
        with pytest.raises(HardwareError, match=r"no rigid body 2 \(the tip\).*ids seen: 9"):
            tracker.latest()
    finally:
        tracker.close()


def test_the_hardware_file_names_a_natnet_tracker(tmp_path):
    text = tmp_path / "x.toml"
    base = '[robot]\npreset = "ideal"\n[bus]\nport = "/dev/pts/9"\n' + "".join(
        f"[[servo]]\nid = {k}\nspool_radius_mm = 10.0\n" for k in (1, 2, 3)
    )
    text.write_text(base + '[tracker]\nkind = "natnet"\nlisten = "239.255.42.99:1511"\n'
                    'tip_id = 4\nbase_id = 3\nversion = "3.1"\n')  # fmt: skip
    t = HardwareConfig.load(text).tracker
    assert (t.kind, t.port, t.tip_id, t.base_id, t.version, t.up_axis) == (
        "natnet", 1511, 4, 3, "3.1", "y")  # fmt: skip
    assert HardwareConfig.load(text).to_toml().count("tip_id = 4") == 1
    for bad, msg in (('version = "4.0"', "version must be one of 3.0, 3.1, 4.1"),
                     ("base_id = 4", "must differ from tip_id"),
                     ('up_axis = "x"', "up_axis must be one of y, z")):  # fmt: skip
        text.write_text(base + f'[tracker]\nkind = "natnet"\nlisten = "1.2.3.4:1511"\n'
                        f"tip_id = 4\n{bad}\n")  # fmt: skip
        with pytest.raises(HardwareError, match=msg):
            HardwareConfig.load(text)
    text.write_text(base + '[tracker]\nlisten = "127.0.0.1:5005"\ntip_id = 2\n')
    with pytest.raises(HardwareError, match=r"\[tracker\] tip_id is for kind = \"natnet\" only"):
        HardwareConfig.load(text)


def test_the_emulated_optitrack_reads_the_robots_pose(natnet_emulator, tmp_path, capsys):
    hw = natnet_emulator.config(tmp_path / "hw.toml")
    assert hw.tracker.kind == "natnet"
    assert run_cli(["hardware", "check", "--hardware", str(hw.path)]) == 0
    assert "tracker natnet://127.0.0.1:" in capsys.readouterr().out
    with HardwareRobot(hw) as robot:
        robot.command([-6.0, 3.0, 3.0])  # pull tendon 1 (at -x): the tip bends to -x
        robot.wait_still()
        m = robot.measure()
        alpha, beta = natnet_emulator.send("pose")
    # what the decoder reads through Motive's frame is the simulator's pose, within noise
    assert m.alpha < -2.0 and abs(m.alpha - alpha) < 0.5 and abs(m.beta - beta) < 0.5


@pytest.mark.slow
def test_a_natnet_stream_that_drops_out_mid_collection_keeps_the_rows(
    natnet_emulator, tmp_path, capsys
):
    hw = natnet_emulator.config(tmp_path / "hw.toml")
    out = tmp_path / "data.parquet"
    partial = tmp_path / "data.parquet.partial"

    def drop_out() -> None:  # the tracker's cable pulled once two rows are in
        for _ in range(600):
            if len(list(partial.glob("robot-*.npz"))) >= 2:
                break
            threading.Event().wait(0.05)
        natnet_emulator.send("pause")

    dropper = threading.Thread(target=drop_out)
    dropper.start()
    try:
        code = run_cli(["collect", "--hardware", str(hw.path), "--step",
                        "15", "--limit", "15", "--repeats", "1", "--no-progress",
                        "--out", str(out)])  # fmt: skip
    finally:
        dropper.join()
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1, err
    assert "tracker natnet://127.0.0.1" in err and "rows measured so far are kept" in err
    assert 2 <= len(list(partial.glob("robot-*.npz"))) < 9 and not out.exists()
    natnet_emulator.send("resume")
    again = ["collect", "--hardware", str(hw.path), "--step", "15",
             "--limit", "15", "--repeats", "1", "--no-progress", "--out", str(out)]  # fmt: skip
    assert run_cli(again) == 0, capsys.readouterr().err
    assert sorted(pd.read_parquet(out)["target_id"]) == list(range(9))


def test_the_hardware_file_says_how_many_tendons(tmp_path):
    from continuumlab.hardware.envelope import SafetyEnvelope
    from continuumlab.robot.design import RobotDesign

    # a one-segment four-cable robot (0/90/180/270°): one servo per tendon of its design
    four = RobotDesign.from_dict(
        {
            "tendons": [
                {"angle_deg": a, "radius_mm": 38.2, "end_segment": 1} for a in (0, 90, 180, 270)
            ]
        }
        | {
            k: v
            for k, v in RobotDesign.preset("ideal", segments=1).to_dict().items()
            if k != "tendons"
        }
    )
    four.save(tmp_path / "design.json")
    robot = '[robot]\ndesign = "design.json"\n[bus]\nport = "/dev/pts/9"\n'
    path = tmp_path / "four.toml"
    servos = "".join(f"[[servo]]\nid = {k}\nspool_radius_mm = 10.0\n" for k in (1, 2, 3, 4))
    path.write_text(robot + servos + '[tracker]\nlisten = "127.0.0.1:5005"\n')
    cfg = HardwareConfig.load(path)
    assert len(cfg.servos) == 4 and "4 Dynamixel servos (ids 1, 2, 3, 4)" in cfg.describe()
    envelope = SafetyEnvelope(cfg.limits, len(cfg.servos))
    assert envelope.check_command([-4.0, 1.0, 2.0, 1.0]).shape == (4,)
    with pytest.raises(HardwareError, match=r"a command is 4 lengths L1..L4 in mm"):
        envelope.check_command([-4.0, 2.0, 2.0])
    with pytest.raises(HardwareError, match="L4 = 40 mm is beyond the stroke limit"):
        envelope.check_command([0.0, 0.0, 0.0, 40.0])
    path.write_text(path.read_text().replace("id = 4\n", "id = 3\n"))
    with pytest.raises(HardwareError, match=r"ids must differ, got \[1, 2, 3, 3\]"):
        HardwareConfig.load(path)
    two = robot + servos.split("[[servo]]\nid = 3")[0]
    path.write_text(two + '[tracker]\nlisten = "127.0.0.1:5005"\n')
    with pytest.raises(HardwareError, match=r"needs exactly 4 \[\[servo\]\] tables .* got 2"):
        HardwareConfig.load(path)


def test_motives_multicast_group_is_joined():
    port = free_udp_port()
    try:
        tracker = NatNetTracker("239.255.42.99", port, 1.0, tip_id=2, interface="127.0.0.1")
    except HardwareError as exc:
        pytest.skip(f"no multicast on this machine's loopback: {exc}")
    try:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_IF, socket.inet_aton("127.0.0.1"))
            s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_LOOP, 1)
            frame = _frame(Rotation.from_euler("x", 10, degrees=True), t=3.0)
            for _ in range(5):
                s.sendto(pack_frame(frame), ("239.255.42.99", port))
        sample = tracker.wait(1.0)
        assert sample.t == 3.0 and sample.beta == pytest.approx(10.0, abs=1e-5)
        assert tracker.url == f"natnet://239.255.42.99:{port}"
    finally:
        tracker.close()
