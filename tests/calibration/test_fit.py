"""Recovery of known design parameters from simulated measurements."""

from __future__ import annotations

import numpy as np
import pytest

from continuumlab.calibration import calibrate
from continuumlab.data.dataset import Dataset
from continuumlab.errors import DesignError, SimulationError
from continuumlab.robot.simulator import Simulator
from simulated_lab import ANGLE_NOISE_DEG, measured, small_design


def _estimates(cal):
    return {p.name: p for p in cal.result.parameters}


def test_recovers_stiffness_pretension_and_radius_within_three_standard_errors():
    start = small_design()
    true = start.replace(
        bending_stiffness_Nm2=1.3 * start.bending_stiffness_Nm2,
        pretension_N=1.2 * start.pretension_N,
        tendon_radius_mm=36.0,
    )
    ds = measured(true, stroke_mm=10.0)
    names = ["bending_stiffness_Nm2", "pretension_N", "tendon_radius_mm"]
    cal = calibrate(ds, start, names, starts=2, refine=1, seed=0)
    got = _estimates(cal)
    truth = true.to_dict()
    for name in names:
        p = got[name]
        assert p.identifiable, f"{name}: {p.note}"
        assert p.standard_error is not None and p.standard_error > 0
        z = abs(p.estimate - truth[name]) / p.standard_error
        assert z < 3.0, f"{name}: {p.estimate:.5g} vs true {truth[name]:.5g} ({z:.1f} SE)"
    assert cal.design.to_dict()["tendon_radius_mm"] == pytest.approx(
        got["tendon_radius_mm"].estimate
    )
    for r in cal.result.residuals:
        # held out: by target, never fitted on; down to the tracker's noise
        assert r.heldout_after is not None and r.heldout_before is not None
        assert r.heldout_after < 1.5 * ANGLE_NOISE_DEG, r
        assert r.heldout_after < r.heldout_before / 2, r
        assert r.noise_sd == pytest.approx(ANGLE_NOISE_DEG, rel=0.4)
    held = set(cal.measurements.groups[cal.heldout_rows])
    assert held and not held & set(cal.measurements.groups[cal.fit_rows])


def test_force_scale_is_not_identifiable_without_gravity():
    # Without gravity the statics are unchanged when every force scales by one factor
    # (joint springs EI/s, cable stiffness, pretension): the third of the three is a
    # combination of the other two's effects, whatever the data.
    start = small_design("ideal", cable_stiffness_N_per_m=5000.0)
    true = start.replace(bending_stiffness_Nm2=1.3 * start.bending_stiffness_Nm2)
    ds = measured(true, targets=16, repeats=2)
    names = ["bending_stiffness_Nm2", "cable_stiffness_N_per_m", "pretension_N"]
    cal = calibrate(ds, start, names, starts=0, refine=1, holdout_fraction=0.25)
    got = _estimates(cal)
    flagged = cal.result.not_identifiable()
    assert flagged == ["pretension_N"], [(p.name, p.note) for p in cal.result.parameters]
    assert got["pretension_N"].estimate == start.pretension_N
    assert got["pretension_N"].standard_error is None
    assert "bending_stiffness_Nm2" in got["pretension_N"].note
    assert "not identifiable (held at start): pretension_N" in cal.result.summary_line()
    # with the force scale fixed by the pretension, the other two are found
    for name in ("bending_stiffness_Nm2", "cable_stiffness_N_per_m"):
        p = got[name]
        assert abs(p.estimate - true.to_dict()[name]) < 3 * p.standard_error, p


def test_same_seed_same_result_serial_or_parallel():
    start = small_design()
    ds = measured(start.replace(pretension_N=20.0), targets=10, repeats=2)
    a = calibrate(ds, start, ["pretension_N"], starts=0, refine=1, workers=1)
    b = calibrate(ds, start, ["pretension_N"], starts=0, refine=1, workers=2)
    assert a.result == b.result
    np.testing.assert_array_equal(a.after, b.after)


def test_unknown_parameter_lists_the_valid_names():
    start = small_design()
    ds = measured(start, targets=12, repeats=2)
    with pytest.raises(
        DesignError, match=r"unknown calibration parameter 'stiffness'.*pretension_N"
    ):
        calibrate(ds, start, ["stiffness"])


def test_commands_beyond_the_design_are_one_error():
    start = small_design(max_stroke_mm=3.0)
    ds = measured(small_design(), targets=12, repeats=2, stroke_mm=6.0)
    with pytest.raises(SimulationError, match="do not fit the design"):
        calibrate(ds, start, ["pretension_N"], starts=0)


@pytest.mark.slow
def test_recovers_friction_replaying_the_recorded_path():
    # friction makes the pose depend on the path: an out-and-back sweep recorded in order
    # (each pose settled from the one before it, as the robot moved) shows the band
    start = small_design(vertebrae_per_segment=3, tendon_friction_coefficient=0.05)
    true = start.replace(tendon_friction_coefficient=0.2)
    sim = Simulator(true)
    s = np.linspace(0.0, 1.0, 9)
    out = np.column_stack([-8.0 * s, 4.0 * s, 4.0 * s])
    path = np.vstack([out, out[::-1], -out, -out[::-1]])
    pose, X = None, []
    for L in path:
        pose = sim.settle(L, start=pose)
        X.append([pose.alpha, pose.beta])
    rng = np.random.default_rng(0)
    X = np.asarray(X) + rng.normal(0.0, 0.01, (len(X), 2))
    ds = Dataset.from_arrays(X, path, trajectory=np.zeros(len(X), int), step=np.arange(len(X)))
    cal = calibrate(ds, start, ["tendon_friction_coefficient"], starts=0, holdout_fraction=0)
    (p,) = cal.result.parameters
    assert cal.result.replayed_in_order
    assert p.identifiable and abs(p.estimate - 0.2) < 3 * p.standard_error, p
    assert p.standard_error < 0.05  # the band tells friction apart from none
