"""Measurements simulated on a known design, for the calibration tests."""

from __future__ import annotations

import numpy as np
import pandas as pd

from continuumlab.data.dataset import Dataset
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.simulator import Simulator

#: Tracker noise on the measured angles, std, deg (a good optical tracker).
ANGLE_NOISE_DEG = 0.02


def small_design(preset: str = "tensegrity-spine", **changes) -> RobotDesign:
    """One segment of four vertebrae (unless ``changes`` say otherwise): a few ms per pose."""
    return RobotDesign.preset(preset, **{"segments": 1, "vertebrae_per_segment": 4, **changes})


def measured(
    true: RobotDesign,
    *,
    targets: int = 24,
    repeats: int = 3,
    stroke_mm: float = 6.0,
    noise_deg: float = ANGLE_NOISE_DEG,
    seed: int = 0,
) -> Dataset:
    """Commands drawn at random, settled on ``true``, angles measured with tracker noise.

    Each command is measured ``repeats`` times (the repeats give the noise floor);
    the commands themselves are exact (encoders).
    """
    rng = np.random.default_rng(seed)
    L = rng.uniform(-stroke_mm, stroke_mm, (targets, 3))
    poses = Simulator(true).settle_many(L)
    X = np.repeat(np.column_stack([poses.alpha, poses.beta]), repeats, axis=0)
    X = X + rng.normal(0.0, noise_deg, X.shape)
    Y = np.repeat(L, repeats, axis=0)
    return Dataset.from_arrays(X, Y, target_id=np.repeat(np.arange(targets), repeats))


def lab_csv(ds: Dataset, path, *, names=("yaw", "pitch")) -> None:
    """The dataset as a lab would write it: its own column names, a target column."""
    f = ds.frame
    pd.DataFrame(
        {
            names[0]: f["alpha"],
            names[1]: f["beta"],
            "L1": f["L1"],
            "L2": f["L2"],
            "L3": f["L3"],
            "target_id": f["target_id"],
        }
    ).to_csv(path, index=False)
