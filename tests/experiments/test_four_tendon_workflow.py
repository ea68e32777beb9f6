"""The workflow on a four-tendon robot read from a design file: collect -> benchmark ->
identify -> closed loop, each stage with four tendon commands (L1..L4)."""

from __future__ import annotations

import json

import numpy as np
from sklearn.neighbors import KNeighborsRegressor

from continuumlab.collection.collect import collect
from continuumlab.collection.designs import GridDesign
from continuumlab.collection.noise import Noise
from continuumlab.evaluate import benchmark
from continuumlab.experiments.closed_loop import closed_loop, standard_controllers
from continuumlab.experiments.targets import paper_targets
from continuumlab.identify import identify
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.simulator import Simulator


def test_collect_benchmark_identify_closed_loop_on_four_tendons(tmp_path):
    path = tmp_path / "four.json"
    path.write_text(json.dumps({
        "segments": 1, "vertebrae_per_segment": 3, "tendon_radius_mm": 20.0,
        "disk_radius_mm": 30.0, "gravity": False, "mounting": "upright",
        "tendons": [{"angle_deg": a} for a in (0, 90, 180, 270)],
    }))  # fmt: skip
    design = RobotDesign.load(path)
    sim = Simulator(design)
    box = (-20.0, 20.0)
    data = collect(sim, GridDesign(10.0, box, box), repeats=2, noise=Noise(), progress=False)
    assert data.outputs == ("L1", "L2", "L3", "L4") and data.Y.shape == (50, 4)
    # every target inside the 24° bend cone is reached; the four corners (28°) are not
    unreachable = np.array(data.meta["unreachable_targets"])
    assert len(unreachable) == 4 and (np.hypot(*unreachable.T) > design.bend_limit_deg).all()
    board = benchmark(data, {"KNN": KNeighborsRegressor(2)}, folds=2, progress=False)
    ident = identify(data, board.fitted, split=board.split, grid_step_deg=5.0, compact=False)
    fn = ident.functions[ident.best]
    assert fn.outputs == ("L1", "L2", "L3", "L4")
    controllers = standard_controllers({"best": fn}, design=design)
    result = closed_loop(sim, controllers, paper_targets(limit_deg=20, step_deg=10), timing=False)
    # the routing's constant-curvature baseline falls short (cable stretch against the stiff
    # NiTi backbone); the polynomial identified from the data brings the tip within a degree
    base, learned = result.score("baseline").rms_error_deg, result.score(fn.name).rms_error_deg
    assert learned < 1.0 and learned < base / 2
    assert np.isfinite(result.per_target["error_deg"]).all()
