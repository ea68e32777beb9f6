"""A leaderboard row's ratio to the noise floor where an output has no scatter at all."""

from __future__ import annotations

import math
import warnings

import numpy as np

from continuumlab.evaluate.fitting import FitResult
from continuumlab.evaluate.leaderboard import leaderboard_row
from continuumlab.evaluate.metrics import ERROR_METRICS
from continuumlab.stats import NoiseFloor


def _fit(mse):
    err = {m: np.asarray(mse, dtype=float) for m in ERROR_METRICS}
    pred = np.zeros((4, len(mse)))
    return FitResult(1.0, pred, None, err, None, (math.nan, math.nan))


def test_an_output_with_a_zero_floor_has_no_ratio_and_no_warning():
    # commands read back from encoders repeat exactly: that output's floor is 0
    floor = NoiseFloor(
        per_output_mse=np.array([0.04, 0.0]),
        output_part=np.array([0.04, 0.0]),
        input_part=np.zeros(2),
        n_targets=10,
        dof=40,
    )
    fit = _fit([0.08, 0.5])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        row = leaderboard_row(
            "Ridge",
            fit,
            [fit, fit],
            np.zeros((4, 2)),
            floor,
            ["L1", "L2"],
            fit_seconds=1.0,
            batched_us=1.0,
            single_us=1.0,
        )
    assert row["mse_ratio_to_noise_floor_L1"] == 2.0
    assert math.isnan(row["mse_ratio_to_noise_floor_L2"])
    # the overall floor (0.02 mm²) is positive, so the overall ratio is finite: 0.29 / 0.02
    assert row["mse_ratio_to_noise_floor"] == np.float64(0.29) / np.float64(0.02)
