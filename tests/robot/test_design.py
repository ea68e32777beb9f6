"""RobotDesign: presets, validation, round trips."""

from __future__ import annotations

import json

import pytest

from continuumlab.errors import DesignError
from continuumlab.robot.design import RobotDesign


def test_presets():
    assert RobotDesign.preset_names() == ["tensegrity-spine", "ideal"]
    spine = RobotDesign.preset()
    assert spine.segments == 4 and spine.mounting == "horizontal" and spine.gravity
    ideal = RobotDesign.preset("ideal", segments=1)
    assert not ideal.gravity and ideal.bend_limit_deg is None and ideal.tendon_friction_N == 0
    assert ideal.cable_stiffness_N_per_m > 10 * spine.cable_stiffness_N_per_m


def test_derived_quantities():
    d = RobotDesign.preset(segments=3)
    assert d.n_vertebrae == 15
    assert d.length_mm == pytest.approx(15 * d.vertebra_spacing_mm)
    assert d.joint_stiffness_Nm_per_rad == pytest.approx(d.bending_stiffness_Nm2 / 0.03)
    assert d.joint_limit_deg == pytest.approx(d.bend_limit_deg / 5)


def test_json_round_trip():
    d = RobotDesign.preset("ideal", segments=2)
    back = RobotDesign.from_dict(json.loads(json.dumps(d.to_dict())))
    assert back == d


@pytest.mark.parametrize(
    ("changes", "needle"),
    [
        ({"segments": 0}, "segments must be .*1"),
        ({"segments": 9}, "segments"),
        ({"segments": 2.5}, "integer"),
        ({"tendon_radius_mm": -1.0}, "tendon_radius_mm must be from 1.0 to 200.0"),
        ({"vertebra_mass_g": float("nan")}, "vertebra_mass_g"),
        ({"mounting": "sideways"}, "mounting must be one of upright, horizontal, hanging"),
        ({"gravity": "yes"}, "gravity"),
        ({"disk_radius_mm": 10.0}, "disk_radius_mm must be at least"),
        ({"pretension_N": 150.0}, "pretension_N must be below max_tension_N"),
        ({"colour": "red"}, "unknown design parameter 'colour'"),
    ],
)
def test_bad_designs_name_the_parameter(changes, needle):
    with pytest.raises(DesignError, match=needle):
        RobotDesign.preset(**changes)


def test_replace_revalidates_and_unknown_preset():
    with pytest.raises(DesignError, match="cable_stiffness_N_per_m"):
        RobotDesign.preset().replace(cable_stiffness_N_per_m=0.0)
    with pytest.raises(DesignError, match="preset must be one of"):
        RobotDesign.preset("nope")
    with pytest.raises(Exception):  # frozen  # noqa: B017
        RobotDesign.preset().segments = 2  # type: ignore[misc]
