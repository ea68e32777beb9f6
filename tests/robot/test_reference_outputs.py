"""The default design gives the numbers recorded before tendon routing existed.

``data/reference_outputs.npz`` was written by ``reference_outputs.py`` on main at
813d606 (three fixed tendons, no ``tendons`` field): static solves at N = 1..4 and
with capstan friction, the inverse solve, a small collection and short dynamic
holds. The same computations now, with the design given without ``tendons`` and
with the three-tendon layout spelt out, must agree to 1e-12.
"""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.robot.design import RobotDesign, TendonSpec

from .reference_outputs import FILE, compute, designs


def _spelt_out() -> dict[str, RobotDesign]:
    """The same designs with their tendons listed as a design file would list them."""
    out = {}
    for key, d in designs().items():
        tendons = [
            {"angle_deg": a, "radius_mm": d.tendon_radius_mm, "end_segment": d.segments}
            for a in (180.0, 60.0, -60.0)
        ]
        out[key] = RobotDesign.from_dict({**d.to_dict(), "tendons": tendons})
        assert out[key] == d
        assert all(isinstance(t, TendonSpec) for t in out[key].tendon_layout)
    return out


@pytest.mark.parametrize("make", [designs, _spelt_out], ids=["no-tendons-key", "spelt-out"])
def test_default_routing_reproduces_the_recorded_outputs(make) -> None:
    recorded = np.load(FILE)
    now = compute(make)
    assert set(now) == set(recorded.files)
    for key in recorded.files:
        old, new = recorded[key], now[key]
        assert old.shape == new.shape, key
        if old.dtype.kind in "fc":
            np.testing.assert_allclose(new, old, rtol=0, atol=1e-12, err_msg=key)
        else:
            np.testing.assert_array_equal(new, old, err_msg=key)
