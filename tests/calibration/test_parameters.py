"""Design parameters by path: bounds, scales, setting them through the design's own rules."""

from __future__ import annotations

import math

import pytest

from continuumlab.calibration.parameters import (
    default_names,
    fittable_names,
    parameter,
    with_values,
)
from continuumlab.errors import DesignError
from simulated_lab import small_design


def test_log_and_linear_scales_map_the_bounds_onto_the_unit_interval():
    d = small_design()
    ei = parameter(d, "bending_stiffness_Nm2")
    assert ei.scale == "log" and ei.to_unit(ei.lower) == 0 and math.isclose(ei.to_unit(ei.upper), 1)
    assert math.isclose(ei.to_unit(ei.start), 0.5)  # start x/÷ 10: the middle of a log range
    off = parameter(d, "tendons.2.length_offset_mm")
    assert off.scale == "linear" and (off.lower, off.upper) == (-10.0, 10.0)
    assert math.isclose(off.to_value(off.to_unit(3.0)), 3.0)
    # a negative spool scale (motor direction reversed) keeps its sign
    layout = [{**t.to_dict(), "spool_scale_mm_per_unit": -0.01} for t in d.tendon_layout]
    neg = parameter(d.replace(tendons=layout), "tendons.1.spool_scale_mm_per_unit")
    assert neg.lower < neg.start < neg.upper < 0


def test_with_values_sets_nested_paths_and_the_default_layout_follows_its_radius():
    d = small_design()
    e = with_values(d, {"tendon_radius_mm": 35.0, "tendons.3.slack_mm": 0.5})
    assert [t.radius_mm for t in e.tendon_layout] == [35.0] * 3
    assert e.tendon_layout[2].slack_mm == 0.5 and e.tendon_layout[0].slack_mm == 0.0
    assert with_values(d, {"tracker_rotation_deg.2": 3.0}).tracker_rotation_deg == (0, 3.0, 0)


def test_unknown_and_non_fittable_names_list_the_valid_ones():
    d = small_design()
    for bad in ("stiffness", "tendons.4.slack_mm", "segments", "tendons.0.slack_mm", "gravity"):
        with pytest.raises(DesignError, match=r"bending_stiffness_Nm2|numbered from 1"):
            parameter(d, bad)


def test_default_set_follows_the_design_and_the_data():
    d = small_design()
    names = default_names(d, ordered=False)
    assert names[:3] == ["bending_stiffness_Nm2", "pretension_N", "tendon_radius_mm"]
    assert "tendon_friction_coefficient" not in names
    assert "tendon_friction_coefficient" in default_names(d, ordered=True)
    assert not any("spool_scale" in n for n in names)  # commands in mm
    cables = [
        {"angle_deg": a, "radius_mm": 30.0, "spool_scale_mm_per_unit": 0.01}
        for a in (0, 90, 180, 270)
    ]
    four = small_design(tendons=cables)
    assert "tendon_radius_mm" not in fittable_names(four)  # each tendon has its own
    assert "tendons.4.spool_scale_mm_per_unit" in default_names(four, ordered=False)
