"""The benchmark on what real robots' measurements look like (issue 9), each failure reproduced.

Near-identical repeats (tracker noise 0.01 deg) that a split by row would leak,
three inputs with a recording order for the RNN, nine outputs that the inputs
do not determine, models that cannot run or would not fit in memory.
"""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.ensemble import RandomForestRegressor
from sklearn.linear_model import Ridge

from continuumlab.data.dataset import Dataset
from continuumlab.errors import DatasetError
from continuumlab.evaluate.benchmark import benchmark
from continuumlab.models.gpr import IndependentGPRegressor
from continuumlab.models.zoo import make_model
from realdata import nine_tendons, three_inputs_ordered, tracker_repeats

pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")


def _per_reading_ids():
    """The issue's mistake: every reading its own target id, so a 'split by target' is by row."""
    frame, pose = tracker_repeats(n_poses=60, output_noise=0.05)
    ds = Dataset(
        frame.assign(target_id=np.arange(len(frame))),
        inputs=["yaw", "pitch"],
        outputs=["c1", "c2", "c3"],
    )
    return ds, pose


def test_the_leakage_guard_groups_near_duplicates_and_the_honest_score_is_worse():
    ds, _ = _per_reading_ids()
    zoo = {"RF": RandomForestRegressor(n_estimators=30, random_state=0)}
    leaked = benchmark(ds, zoo, folds=2, progress=False, on_leak="warn")
    honest = benchmark(ds, zoo, folds=2, progress=False)
    assert any("leakage guard" in n and "kept" in n for n in leaked.notes)
    note = next(n for n in honest.notes if "leakage guard" in n)
    assert "joined into 60 targets" in note and "(0 test rows with a near-duplicate now)" in note
    # a memoriser looks far better when near-copies of its test rows are in training
    assert leaked.score("RF").mse * 5 < honest.score("RF").mse
    with pytest.raises(DatasetError, match=r"leakage guard: .* --groups COLUMN"):
        benchmark(ds, zoo, folds=2, progress=False, on_leak="refuse")


def test_gpr_on_near_repeats_is_bounded_by_their_scatter_and_not_the_worst():
    frame, pose = tracker_repeats(n_poses=40, output_noise=0.05)
    ds = Dataset(frame.assign(target_id=pose), inputs=["yaw", "pitch"], outputs=["c1", "c2", "c3"])
    gp = IndependentGPRegressor().fit(ds.X, ds.Y, groups=ds.groups)
    # the noise bound is half the repeats' floor: 0.05 mm scatter on lengths of ~20 mm
    share = 0.5 * 0.05**2 / ds.Y.var(axis=0)
    np.testing.assert_allclose(gp.noise_lower_bounds_, share, rtol=0.3)
    learned = np.array([k.k2.noise_level for k in gp.kernels_])
    assert (learned >= gp.noise_lower_bounds_ * (1 - 1e-9)).all()
    zoo = {"GPR": IndependentGPRegressor(n_restarts_optimizer=0), "Ridge": Ridge(1e-3)}
    board = benchmark(ds, zoo, folds=2, progress=False)
    # the map is smooth: a GP beats a plane and lands near the 0.05² mm² floor
    assert board.best == "GPR" and board.score("GPR").mse < 5 * 0.05**2


def test_three_inputs_with_an_order_column_run_every_kind_of_model_the_rnn_included(tmp_path):
    f = three_inputs_ordered()
    f.to_csv(tmp_path / "paths.csv", index=False)
    ds = Dataset.from_csv(
        tmp_path / "paths.csv", inputs=["x_mm", "y_mm", "z_mm"], order=["run", "t"]
    )
    assert ds.has_order and ds.units["x_mm"] == "mm"
    zoo = {
        "Ridge": make_model("Ridge"),
        "RNN": make_model("RNN", window=2, max_epochs=60, patience=60),
        "GPR": make_model("GPR", n_restarts_optimizer=0),
    }
    board = benchmark(ds, zoo, folds=2, progress=False)
    assert set(board.models) == {"Ridge", "RNN", "GPR"}
    assert board.predictions["RNN"].shape == (len(board.Y_test), 3)
    assert board.fitted["RNN"].n_features_in_ == 6  # 2 steps x 3 inputs
    assert board.units["L1"] == "mm" and board.mse_unit == "mm²"


class _TwoInputsOnly(RegressorMixin, BaseEstimator):
    """A model that cannot take three inputs (as the RNN could not before)."""

    def fit(self, X, y):
        if np.shape(X)[1] != 2:
            raise ValueError(f"X must have shape (n, 2), got {np.shape(X)}")
        return self

    def predict(self, X):  # pragma: no cover - never reached on 3 inputs
        return np.zeros((len(X), 3))


def test_a_model_that_cannot_run_is_skipped_with_its_reason_and_the_others_run():
    ds = Dataset(three_inputs_ordered(), inputs=["x_mm", "y_mm", "z_mm"])
    board = benchmark(
        ds, {"Old": _TwoInputsOnly(), "Ridge": make_model("Ridge")}, folds=2, progress=False
    )
    assert board.models == ["Ridge"]
    assert "X must have shape (n, 2)" in board.skipped["Old"]
    assert any(n.startswith("Old skipped: ValueError: X must have shape") for n in board.notes)


def test_the_memory_check_skips_a_model_that_would_not_fit_before_fitting_it():
    ds = Dataset(three_inputs_ordered(), inputs=["x_mm", "y_mm", "z_mm"])
    zoo = {"GPR": IndependentGPRegressor(max_exact_rows=10**9), "Ridge": make_model("Ridge")}
    # exact GP on ~190 rows: 8 n² (k + 2) bytes is about 1.5 MB; allow 1 MB per fit
    board = benchmark(ds, zoo, folds=2, progress=False, memory_budget=2**20)
    assert board.models == ["Ridge"]
    assert "would need about" in board.skipped["GPR"]


def test_nine_outputs_not_determined_by_three_inputs_raise_a_warning():
    ds = nine_tendons()
    zoo = {"Ridge": make_model("Ridge"), "BNN": make_model("BNN", max_epochs=80)}
    board = benchmark(ds, zoo, folds=2, progress=False)
    assert board.predictions["Ridge"].shape[1] == 9
    text = " ".join(board.notes)
    assert "explains only R²" in text and "the other direction is learnable" in text
    assert "learn L1, L2, L3, L4, L5, L6, L7, L8, L9 -> p0, p1, p2" in text
    assert "not determined by the inputs" in text
