"""The closed loop settles every controller's commands in one batch: the same bytes.

With the simulator as the pose source, :func:`closed_loop` settles all controllers'
commands in one call (one balanced map over the workers). Every command settles on
its own, so the per-target table must be identical, byte for byte, to calling the
source once per controller (what a user-given source, a real robot, gets), on one
process or two.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from continuumlab.controllers import DecoupledTransferFunction
from continuumlab.experiments.closed_loop import closed_loop, paper_targets
from continuumlab.experiments.pose_source import SimulatorPoseSource
from continuumlab.robot import RobotDesign, Simulator


class Counting(SimulatorPoseSource):
    """The simulator, counting its calls (a user-given source: called per controller)."""

    calls = 0

    def __call__(self, L):  # type: ignore[no-untyped-def]
        Counting.calls += 1
        return super().__call__(L)


def test_batched_settles_give_the_per_controller_bytes() -> None:
    sim = Simulator(RobotDesign.preset("tensegrity-spine", segments=1))
    base = DecoupledTransferFunction()
    controllers = {
        "baseline": base,
        "scaled": lambda t: 0.9 * np.asarray(base(t)),
        "offset": lambda t: np.asarray(base(np.asarray(t) + np.array([3.0, -2.0]))),
    }
    targets = paper_targets(limit_deg=40, step_deg=20)
    ref = closed_loop(sim, controllers, targets, timing=False).reference
    per = closed_loop(
        sim,
        controllers,
        targets,
        timing=False,
        measure=Counting(sim),
        reference=ref,
        stroke_mm=sim.design.max_stroke_mm,
    )
    assert Counting.calls == len(controllers)
    for workers in (1, 2):
        joined = closed_loop(sim, controllers, targets, timing=False, workers=workers)
        pd.testing.assert_frame_equal(joined.per_target, per.per_target, check_exact=True)
        for a, b in zip(joined.scores, per.scores, strict=True):
            assert a.rms_error_deg == b.rms_error_deg and a.n_bad == b.n_bad
    # the three controllers really differ (the split is not of one answer copied)
    errs = per.per_target.groupby("controller")["error_deg"].mean()
    assert errs.nunique() == 3
