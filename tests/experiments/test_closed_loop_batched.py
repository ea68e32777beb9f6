"""The closed loop settles every controller's commands in one batch: the same bytes.

With the simulator as the pose source, :func:`closed_loop` settles all controllers'
commands in one call (one balanced map over the workers), each distinct command
once. Every command settles on its own, so the per-target table must be identical,
byte for byte, to calling the source once per controller (what a user-given source,
a real robot, gets), on one process or two.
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
        "same": lambda t: np.asarray(base(t)),  # the baseline's commands again
        "saturated": lambda t: 1e3 * np.asarray(base(t)),  # clipped at the stroke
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
    assert errs.nunique() == 4  # "same" repeats the baseline's answers


class CountingSim(Simulator):
    """The simulator, counting the commands it settles."""

    rows = 0

    def settle_many(self, L, start=None):  # type: ignore[no-untyped-def]
        CountingSim.rows += len(L)
        return super().settle_many(L, start=start)


def test_each_distinct_command_settles_once() -> None:
    sim = CountingSim(RobotDesign.preset("tensegrity-spine", segments=1))
    base = DecoupledTransferFunction()
    targets = paper_targets(limit_deg=40, step_deg=20)
    n = len(targets.targets)
    ref = closed_loop(sim, {"baseline": base}, targets, timing=False).reference
    CountingSim.rows = 0
    res = closed_loop(
        sim,
        {
            "baseline": base,
            "same": lambda t: np.asarray(base(t)),
            "zero": lambda t: np.zeros_like(base(t)),
        },
        targets,
        timing=False,
        reference=ref,
    )
    # the baseline's commands once, the zero command once (every target's is the same)
    distinct = len(np.unique(np.asarray(base(targets.targets)), axis=0))
    assert CountingSim.rows == distinct + 1 < 3 * n
    frame = res.per_target.set_index(["controller", "set", "target_alpha", "target_beta"])
    a, b = frame.loc["baseline"], frame.loc["same"]
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    zero = frame.loc["zero"][["reached_alpha", "reached_beta"]].to_numpy()
    assert np.all(zero == zero[0]) and np.abs(zero).max() < 0.05  # at rest, straight


def test_a_worker_settles_without_importing_the_models() -> None:
    """The worker side of the closed loop's maps imports the robot layer only: a worker
    starting up must not pay for torch and the models (seconds per process)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import continuumlab

    code = (
        "import sys, numpy as np\n"
        "from continuumlab.collection.tasks import SimSpec\n"
        "from continuumlab.experiments.pose_source import measure_chunk, reference_chunk\n"
        "from continuumlab.robot import RobotDesign, Simulator\n"
        "spec = SimSpec.of(Simulator(RobotDesign.preset('ideal', segments=1)))\n"
        "m = measure_chunk((spec, np.array([[-3.0, 1.5, 1.5]])))\n"
        "r = reference_chunk((spec, np.array([[10.0, 0.0]])))\n"
        "assert abs(r.reached_deg[0, 0] - 10.0) < 0.05 and m.ok.all()\n"
        "heavy = [k for k in ('torch', 'continuumlab.experiments.closed_loop',"
        " 'continuumlab.models') if k in sys.modules]\n"
        "print(heavy)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=300,
        # this checkout's package, whichever the interpreter would find by itself
        env=dict(os.environ, PYTHONPATH=str(Path(continuumlab.__file__).parents[1])),
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip().splitlines()[-1] == "[]"
