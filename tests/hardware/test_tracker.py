"""The tracker's pose convention, converted to the project's swing angles."""

from __future__ import annotations

import socket
import time

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from continuumlab.errors import HardwareError
from continuumlab.hardware.emulator import free_udp_port
from continuumlab.hardware.tracker import UdpJsonTracker, pose_message, relative_pose
from continuumlab.robot.constant_curvature import bend_from_lengths


def test_a_bend_toward_plus_x_is_positive_alpha_and_toward_minus_y_positive_beta():
    toward_x = Rotation.from_euler("y", 25, degrees=True).as_quat()  # z axis tilts to +x
    a, b, _, _ = relative_pose(None, None, toward_x, [0, 0, 100])
    assert (round(a, 9), round(b, 9)) == (25.0, 0.0)
    toward_minus_y = Rotation.from_euler("x", 25, degrees=True).as_quat()  # z tilts to -y
    a, b, _, _ = relative_pose(None, None, toward_minus_y, [0, 0, 100])
    assert (round(a, 9), round(b, 9)) == (0.0, 25.0)
    # and these are the angles of the constant-curvature law: pulling tendon 1 (at -x)
    # bends toward -x, i.e. negative alpha
    assert bend_from_lengths(np.array([-10.0, 5.0, 5.0]), 38.2)[0] < 0


def test_twist_is_kept_apart_and_the_base_registration_is_undone():
    R_tip = Rotation.from_rotvec(np.radians([12.0, -30.0, 0.0])) * Rotation.from_euler(
        "z", 7.0, degrees=True
    )
    R_base = Rotation.from_euler("xyz", [180, 20, -65], degrees=True)
    p_base = np.array([100.0, -50.0, 800.0])
    tip_in_base = np.array([-20.0, 10.0, 140.0])
    a, b, tw, p = relative_pose(
        R_base.as_quat(), p_base, (R_base * R_tip).as_quat(), p_base + R_base.apply(tip_in_base)
    )
    # rotation vector (β, α, 0): α = -30, β = 12
    assert a == pytest.approx(-30.0, abs=1e-9) and b == pytest.approx(12.0, abs=1e-9)
    assert tw == pytest.approx(7.0, abs=1e-9)
    np.testing.assert_allclose(p, tip_in_base, atol=1e-9)


def test_udp_stream_on_localhost_and_stale_frames():
    port = free_udp_port()
    tracker = UdpJsonTracker("127.0.0.1", port, max_age_s=0.2)
    try:
        with pytest.raises(HardwareError, match="no tip pose received"):
            tracker.latest()
        R = Rotation.from_euler("y", 10, degrees=True).as_matrix()
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(b"not json\n", ("127.0.0.1", port))
            s.sendto(pose_message(1.5, 1, None, None), ("127.0.0.1", port))  # tip hidden
            s.sendto(pose_message(2.5, 2, R, [0, 0, 150.0]), ("127.0.0.1", port))
        sample = tracker.wait(2.0)
        assert sample.t == 2.5 and sample.alpha == pytest.approx(10.0)
        assert tracker.frames == 1  # the bad line and the hidden tip are no frames
        time.sleep(0.3)
        with pytest.raises(HardwareError, match=r"old \(max_age_s = 0.2\); motion stopped"):
            tracker.latest()
    finally:
        tracker.close()
