"""Merging learning-curve runs per arm, number of targets and seed (benchmarks/learning_curve_doc).

Runs of other seeds or other arms combine without rerunning what is done; a figure two
runs both hold must agree (the same seeds give the same curves), and the merged curve's
mean and interval are those of the seeds' figures, computed independently here.
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from scipy import stats

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
import learning_curve_doc as lcd
from continuumlab.collection.prior import PriorInverse
from continuumlab.robot.design import RobotDesign


def _run(tmp_path, name, seed, curves, floor=0.01, calibrations=None):
    """One run's JSON, as ``sample_efficiency.py --first-seed SEED --seeds 1`` writes it."""
    design = RobotDesign.preset("tensegrity-spine", segments=1)
    args = SimpleNamespace(
        model="GPR", seeds=1, repeats=2, segments=1, limit=15.0, batch=4, loop_targets=12,
        test_targets=16, grid_steps=[10.0, 5.0], quick=True, friction=0.2, first_seed=seed,
        gpr_restarts=2,
    )  # fmt: skip
    doc = lcd.document(curves, calibrations or {}, args, {seed: floor}, design,
                       PriorInverse(design, name="nominal"), {}, (0.0, 0.0, 0.0),
                       time.perf_counter())  # fmt: skip
    path = tmp_path / name
    lcd.save(doc, str(path))
    return path


def test_runs_of_other_arms_and_seeds_merge_per_arm_n_and_seed(tmp_path):
    a = _run(tmp_path, "a.json", 0, {"sobol": {16: {0: (2.0, 0.5)}, 32: {0: (1.4, 0.3)}},
                                     "oracle": {0: {0: (1.0, 0.01)}}})  # fmt: skip
    # the second run: other arms of seed 0, and one figure it repeats (sobol n=16)
    b = _run(tmp_path, "b.json", 0, {"grid": {25: {0: (3.0, 0.9)}}, "sobol": {16: {0: (2.0, 0.5)}}})
    c = _run(tmp_path, "c.json", 1, {"sobol": {16: {1: (4.0, 0.7)}}, "grid": {25: {1: (5.0, 1.1)}}})
    out = tmp_path / "merged.json"
    doc = lcd.merge([str(a), str(b), str(c)], str(out))
    assert doc["seed_list"] == [0, 1] and doc["seeds_done"] == 2
    sobol16 = doc["arms"]["sobol"]["curve"][0]
    assert sobol16["n_targets"] == 16 and sobol16["seeds"] == 2  # not 3: seed 0 once
    half = stats.t.ppf(0.975, 1) * np.std([2.0, 4.0], ddof=1) / math.sqrt(2)
    assert sobol16["test_mse_ratio"] == pytest.approx(3.0)
    assert sobol16["test_mse_ratio_high"] == pytest.approx(3.0 + half)
    assert [r["seeds"] for r in doc["arms"]["sobol"]["curve"]] == [2, 1]
    assert doc["arms"]["grid"]["curve"][0]["test_mse_ratio"] == pytest.approx(4.0)
    assert doc["references"]["oracle"]["seeds"] == 1
    assert doc["runs"][1]["reproduced"] == ["noise floor seed 0", "sobol n=16 seed 0"]
    assert doc["runs"][2]["reproduced"] == []
    # the merged file merges again with a later run, to the same curves
    again = lcd.merge([str(out), str(b)], str(tmp_path / "again.json"))
    assert again["arms"] == doc["arms"]


def test_runs_that_disagree_on_a_figure_are_refused(tmp_path):
    a = _run(tmp_path, "a.json", 0, {"sobol": {16: {0: (2.0, 0.5)}}})
    b = _run(tmp_path, "b.json", 0, {"sobol": {16: {0: (2.0, 0.6)}}})
    with pytest.raises(SystemExit, match=r"sobol n=16 of seed 0 .* the runs disagree"):
        lcd.merge([str(a), str(b)], str(tmp_path / "m.json"))
    assert not (tmp_path / "m.json").exists()
    d = _run(tmp_path, "d.json", 0, {"grid": {25: {0: (3.0, 0.9)}}}, floor=0.02)
    with pytest.raises(SystemExit, match="noise floor of seed 0"):
        lcd.merge([str(a), str(d)], str(tmp_path / "m.json"))


def test_a_file_from_before_the_seeds_were_recorded_merges_by_its_first_seed(tmp_path):
    a = _run(tmp_path, "a.json", 3, {"sobol": {16: {3: (2.0, 0.5)}}},
             calibrations={"sobol": {3: {"pretension_N": 18.0}}})  # fmt: skip
    old = json.loads(a.read_text(encoding="utf-8"))
    old.pop("seed_list")  # the layout of the files of the last session
    old["points"] = {k: {n: [p[:2] for p in pts] for n, pts in v.items()}
                     for k, v in old["points"].items()}  # fmt: skip
    old["calibrated"]["values"] = {"sobol": [{"pretension_N": 18.0}]}
    a.write_text(json.dumps(old), encoding="utf-8")
    b = _run(tmp_path, "b.json", 3, {"sobol": {16: {3: (2.0, 0.5)}}},
             calibrations={"sobol": {3: {"pretension_N": 18.0}}})  # fmt: skip
    doc = lcd.merge([str(a), str(b)], str(tmp_path / "m.json"))
    assert doc["seed_list"] == [3]
    assert doc["runs"][1]["reproduced"] == [
        "noise floor seed 3", "sobol n=16 seed 3", "sobol calibration seed 3"
    ]  # fmt: skip
