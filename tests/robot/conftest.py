"""Shared helpers for the robot tests: one tolerance helper, small simulators."""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.robot.design import RobotDesign
from continuumlab.robot.simulator import Simulator


def assert_angles_close(actual, expected, atol_deg: float, what: str = "angles") -> None:
    """Assert that angle arrays (degrees) agree within ``atol_deg``, with a readable message."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    err = np.abs(actual - expected).max()
    assert err <= atol_deg, f"{what}: max deviation {err:.4f}° > {atol_deg}°\n{actual}\n{expected}"


def gravity_droop_estimate_deg(design: RobotDesign) -> float:
    """Small-deflection tip pitch (degrees) of a horizontal robot at zero command.

    Independent of MuJoCo: joints at mid-gap with springs EI/s, point masses at the
    disks, three taut cables acting as springs k·r²·sin²φ on the sum of the joint
    angles, and the pretension's chord shortening (−T0·h/2 per tendon and joint).
    Gravity acts along the base's +y axis, i.e. toward negative pitch.
    """
    n, s = design.n_vertebrae, design.vertebra_spacing_mm * 1e-3
    m, g = design.vertebra_mass_g * 1e-3, 9.81
    r, kp, T0 = design.tendon_radius_mm * 1e-3, design.cable_stiffness_N_per_m, design.pretension_N
    z_joint = (np.arange(1, n + 1) - 0.5) * s
    z_mass = np.arange(1, n + 1) * s
    torque = np.array([m * g * np.sum(z_mass[z_mass > z] - z) for z in z_joint])
    sin2 = np.sum(np.sin(np.deg2rad([180.0, 60.0, -60.0])) ** 2)
    K = (design.joint_stiffness_Nm_per_rad - 3 * T0 * (s / 2) / 2) * np.eye(n)
    K += sin2 * kp * r**2 * np.ones((n, n))
    return float(np.degrees(np.linalg.solve(K, -torque).sum()))


@pytest.fixture(scope="session")
def angles_close():
    """The shared tolerance helper (pytest's importlib mode cannot import conftest)."""
    return assert_angles_close


@pytest.fixture(scope="session")
def droop_estimate():
    """The independent small-deflection droop estimate."""
    return gravity_droop_estimate_deg


@pytest.fixture(scope="session")
def ideal1() -> Simulator:
    """Ideal robot, one segment, no gravity."""
    return Simulator(RobotDesign.preset("ideal", segments=1))


@pytest.fixture(scope="session")
def spine1() -> Simulator:
    """Default robot, one segment."""
    return Simulator(RobotDesign.preset("tensegrity-spine", segments=1))
