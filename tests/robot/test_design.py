"""RobotDesign: presets, validation, round trips."""

from __future__ import annotations

import json

import pytest

from continuumlab.errors import DesignError
from continuumlab.robot.design import RobotDesign


def test_presets():
    assert RobotDesign.preset_names() == [
        "tensegrity-spine",
        "tensegrity-spine-friction",
        "ideal",
    ]
    spine = RobotDesign.preset()
    assert spine.segments == 4 and spine.mounting == "horizontal" and spine.gravity
    ideal = RobotDesign.preset("ideal", segments=1)
    assert not ideal.gravity and ideal.bend_limit_deg is None
    assert ideal.tendon_friction_coefficient == 0 and not ideal.path_dependent
    assert ideal.cable_stiffness_N_per_m > 3 * spine.cable_stiffness_N_per_m
    friction = RobotDesign.preset("tensegrity-spine-friction")
    assert friction.path_dependent and friction.replace(tendon_friction_coefficient=0) == spine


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
        ({"pretension_N": 300.0}, "pretension_N must be below max_tension_N"),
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


def test_design_file_round_trip_and_partial_files(tmp_path):
    d = RobotDesign.preset("ideal", segments=3)
    assert RobotDesign.load(d.save(tmp_path / "robot.json")) == d
    partial = tmp_path / "mine.json"
    partial.write_text('{"segments": 2, "vertebra_mass_g": 25}')
    mine = RobotDesign.load(partial)
    assert (mine.segments, mine.vertebra_mass_g) == (2, 25)
    assert mine.replace(segments=4, vertebra_mass_g=12.0) == RobotDesign.preset()


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ('{"segments": 2,}', "not valid JSON at line 1, column 16"),
        ('{"colour": "red"}', "unknown design parameter 'colour'"),
        ('{"segments": 0}', "segments must be"),
        ("[1, 2]", "must be a dict"),
    ],
)
def test_bad_design_files_name_the_file_and_the_problem(tmp_path, text, needle):
    path = tmp_path / "robot.json"
    path.write_text(text)
    with pytest.raises(DesignError, match=needle) as info:
        RobotDesign.load(path)
    assert str(info.value).startswith(str(path))
    with pytest.raises(DesignError, match="no such design file"):
        RobotDesign.load(tmp_path / "missing.json")


# ---------------------------------------------------------------- hostile files (issue 13)
def test_a_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "robot.json"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps({"segments": 3}).encode())
    assert RobotDesign.load(path) == RobotDesign.preset(segments=3)


@pytest.mark.parametrize(
    "raw, needle",
    [
        (b'{"segments": ' + b"[" * 100_000 + b"]" * 100_000 + b"}", "nested too deeply"),
        (b'{"segments": ' + b"1" * 5000 + b"}", "an integer of 5000 digits"),
        (b'{"pretension_N": ' + b"1" * 400 + b"}", "an integer of 400 digits"),
        (b'{"pretension_N": -' + b"1" * 400 + b"}", "an integer of 400 digits"),
        (b'{"pretension_N": 1' + b"0" * 5000 + b".0}", "pretension_N must be from 0.0 to 500.0"),
        (b'{"pretension_N": NaN}', "pretension_N must be from"),
        (b'{"pretension_N": -Infinity}', "pretension_N must be from"),
        ('{"segments": 2}'.encode("utf-16"), "UTF-16 text; save the design file as UTF-8"),
        ('{"mounting": "h\xe9"}'.encode("latin-1"), "not UTF-8 text"),
        (b'{"mounting": "' + b"x" * 10_000 + b'"}', r"\(10002 characters\)"),
        (b'{"' + b"k" * 10_000 + b'": 1}', "unknown design parameter"),
        (b'{"segments": ' + b"[" * 500 + b"]" * 500 + b"}", r"segments must be an integer"),
        (b" " * 1_000_001, "larger than 1000000 bytes"),
        (b"", "not valid JSON"),
    ],
)
def test_hostile_design_files_are_one_line_design_errors(tmp_path, raw, needle):
    path = tmp_path / "robot.json"
    path.write_bytes(raw)
    with pytest.raises(DesignError, match=needle) as info:
        RobotDesign.load(path)
    message = str(info.value)
    assert message.startswith(str(path)) and "\n" not in message
    assert len(message) < 700  # a 10,000-character value is not echoed


def test_a_folder_is_not_a_design_file(tmp_path):
    with pytest.raises(DesignError, match="is a folder"):
        RobotDesign.load(tmp_path)


def test_numpy_scalars_are_plain_parameters():
    import numpy as np

    d = RobotDesign.preset(segments=np.int64(2), pretension_N=np.float32(10.0), gravity=np.True_)
    assert d == RobotDesign.preset(segments=2, pretension_N=10.0, gravity=True)
    assert type(d.segments) is int and type(d.pretension_N) is float
    assert json.loads(json.dumps(d.to_dict())) == d.to_dict()
    with pytest.raises(DesignError, match="segments must be an integer"):
        RobotDesign.preset(segments=np.float64(2.0))
