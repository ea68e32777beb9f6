"""The benchmark on synthetic data with a known noise level: the floor and the best model
land at σ², nothing leaks across the split, files carry the promised keys, seeds repeat."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from sklearn.base import BaseEstimator, RegressorMixin
from sklearn.ensemble import RandomForestRegressor
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel
from sklearn.linear_model import LinearRegression, Ridge
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import PolynomialFeatures, StandardScaler

from continuumlab.data.dataset import Dataset
from continuumlab.errors import DatasetError, ModelError
from continuumlab.evaluate.benchmark import Leaderboard, benchmark

# The stand-in GP's hyperparameter search sometimes ends on a line-search stop; harmless here.
pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")

SIGMA = 0.1  # mm, noise of every tendon-length measurement
TIMING = ("fit_seconds", "cv_fit_seconds", "predict_us_per_sample", "predict_us_single")


def tendon_map(X):
    """A smooth, mildly nonlinear (quadratic) angles -> lengths map (deg -> mm)."""
    a, b = X[:, 0], X[:, 1]
    return np.c_[
        a / 1.5 + 0.002 * a**2,
        b / 1.732 - a / 3 + 0.001 * a * b,
        -b / 1.732 - a / 3 - 0.002 * b**2,
    ]


def synthetic(n_targets=60, repeats=4, sigma=SIGMA, seed=0):
    rng = np.random.default_rng(seed)
    targets = rng.uniform(-90, 90, (n_targets, 2))
    X = np.repeat(targets, repeats, axis=0)
    Y = tendon_map(X) + rng.normal(0, sigma, (len(X), 3))
    g = np.repeat(np.arange(n_targets), repeats)
    return Dataset.from_arrays(X, Y, target_id=g)


class HistoryRidge(RegressorMixin, BaseEstimator):
    """A stand-in network: quadratic ridge that records a history and the groups it saw."""

    def __init__(self, alpha=1e-6):
        self.alpha = alpha

    def fit(self, X, Y, groups=None):
        self.pipe_ = make_pipeline(PolynomialFeatures(2), Ridge(alpha=self.alpha)).fit(X, Y)
        self.groups_seen_ = None if groups is None else np.asarray(groups)
        self.history_ = {"epoch": [1, 2, 3], "train_mae": [3.0, 1.0, 0.1], "val_mae": [3, 1.2, 0.2]}
        return self

    def predict(self, X):
        return self.pipe_.predict(X)


def quad():
    return make_pipeline(PolynomialFeatures(2), LinearRegression())


def gpr():
    kernel = ConstantKernel(1.0) * RBF([1.0, 1.0]) + WhiteKernel(1e-3, (1e-9, 1.0))
    gp = GaussianProcessRegressor(kernel, normalize_y=True, random_state=0)
    return make_pipeline(StandardScaler(), gp)  # the spread must pass through the pipeline


@pytest.fixture(scope="module")
def board():
    zoo = {
        "Quad": quad(),
        "Ridge": Ridge(),
        "RF": RandomForestRegressor(30, random_state=0),
        "GPR": gpr(),
        "Net": HistoryRidge(),
    }
    return benchmark(synthetic(), zoo, folds=5, seed=0, progress=False)


def test_noise_floor_and_best_model_land_at_sigma_squared(board):
    assert board.noise_floor_mse == pytest.approx(SIGMA**2, rel=0.2)
    best = board.to_frame().loc[board.best]
    assert board.best in ("Quad", "Net", "GPR")  # the models that can represent the map
    assert 0.6 < best["mse"] / SIGMA**2 < 1.6
    assert 0.6 < best["mse_ratio_to_noise_floor"] < 1.6
    # A linear model cannot: its error is far above the floor.
    assert board.to_frame().loc["Ridge", "mse_ratio_to_noise_floor"] > 50


def test_leaderboard_contents(board):
    frame = board.to_frame()
    assert list(frame.index) == list(frame.sort_values("cv_mse").index)  # ranked by CV
    assert board.info["n_test"] + board.info["n_train"] == 240
    assert len(board.Y_test) == board.info["n_test"] == len(board.predictions["Quad"])
    # Test rows are whole targets: every test target has all of its 4 repeats.
    groups = synthetic().groups
    counts = pd.Series(groups[board.test_rows]).value_counts()
    assert (counts == 4).all()
    # Overall figures are the mean (max for max_error) of the per-output ones.
    row = frame.loc["RF"]
    assert row["mse"] == pytest.approx(np.mean([row[f"mse_L{i}"] for i in (1, 2, 3)]))
    assert row["max_error"] == max(row[f"max_error_L{i}"] for i in (1, 2, 3))
    assert row["cv_mse_std"] > 0 and np.isfinite(row["cv_r2_L2_std"])
    # The RMSE of the test predictions, recomputed here.
    err = board.predictions["RF"] - board.Y_test
    assert row["rmse_L1"] == pytest.approx(np.sqrt(np.mean(err[:, 0] ** 2)))
    for col in TIMING:
        assert (frame[col] > 0).all()
    # Calibration only for the model with a predictive spread; a fitted GP is near 95 %.
    assert np.isnan(frame.loc["Quad", "coverage_95"])
    assert 0.85 < frame.loc["GPR", "coverage_95"] <= 1.0
    assert board.std["GPR"].shape == board.Y_test.shape
    # Histories are picked up, and the networks' fit sees the groups of its rows.
    assert board.histories["Net"]["train_mae"] == [3.0, 1.0, 0.1]
    assert len(board.fitted["Net"].groups_seen_) == board.info["n_train"]


def test_seeds_repeat_and_parallel_equals_serial(board):
    zoo = {"Quad": quad(), "RF": RandomForestRegressor(30, random_state=0), "GPR": gpr()}
    again = benchmark(synthetic(), zoo, folds=5, seed=0, workers=2, progress=False)
    machine = [*TIMING, "load_average"]  # what the machine's state changes
    a = board.to_frame().loc[list(zoo)].drop(columns=machine)
    b = again.to_frame().loc[list(zoo)].drop(columns=machine)
    pd.testing.assert_frame_equal(a, b)
    np.testing.assert_array_equal(board.predictions["RF"], again.predictions["RF"])
    other = benchmark(synthetic(), {"Quad": quad()}, folds=5, seed=1, progress=False)
    assert not np.array_equal(other.test_rows, board.test_rows)


def test_unusable_rows_are_left_out_and_counted():
    ds = synthetic()
    frame = ds.frame.copy()
    bad = frame["target_id"] < 6  # six targets "not reached", with nonsense lengths
    frame.loc[bad, "reachable"] = False
    frame.loc[bad, ["L1", "L2", "L3"]] = 1e3
    board = benchmark(Dataset(frame), {"Quad": quad()}, folds=3, progress=False)
    assert board.info["n_left_out"] == 24 and board.info["n_usable"] == 216
    assert "24 of 240 rows left out" in board.notes[0]
    assert board.to_frame().loc["Quad", "mse"] < 3 * SIGMA**2  # the nonsense was not fitted


def test_without_repeats_there_is_no_floor_and_it_says_so(tmp_path):
    from continuumlab.report.figures.models import write_benchmark_figures

    board = benchmark(synthetic(n_targets=40, repeats=1), {"Quad": quad()}, folds=3, progress=False)
    assert board.noise_floor is None and "no noise floor" in board.notes[0]
    assert np.isnan(board.to_frame().loc["Quad", "mse_ratio_to_noise_floor"])
    board.save(tmp_path, models=False)
    doc = json.loads((tmp_path / "leaderboard.json").read_text())
    assert doc["noise_floor_mse"] is None and doc["models"][0]["mse_ratio_to_noise_floor"] is None
    assert len(write_benchmark_figures(board, tmp_path / "figures")) == 2


def test_files_have_the_promised_keys(board, tmp_path):
    from continuumlab.report.tables import save_leaderboard

    written = save_leaderboard(board, tmp_path, models=False)
    names = {p.name for p in written}
    assert {"leaderboard.csv", "leaderboard.md", "leaderboard.tex", "leaderboard.json"} <= names
    doc = json.loads((tmp_path / "leaderboard.json").read_text())
    assert doc["noise_floor_mse"] == pytest.approx(board.noise_floor_mse)
    assert [m["model"] for m in doc["models"]] == board.models
    keys = {"model", "mse", "mae", "r2", "fit_seconds", "predict_us_per_sample"}
    keys |= {"predict_us_single", "mse_ratio_to_noise_floor", "mse_L1", "mae_L3", "r2_L2"}
    for m in doc["models"]:
        assert keys <= set(m)
        assert isinstance(m["mse"], float)
    assert doc["models"][0]["coverage_95"] is None or doc["models"][0]["model"] == "GPR"
    csv = pd.read_csv(tmp_path / "leaderboard.csv", index_col="model")
    assert list(csv.index) == board.models
    assert csv.loc["RF", "mse"] == pytest.approx(board.to_frame().loc["RF", "mse"], rel=1e-5)
    md = (tmp_path / "leaderboard.md").read_text()
    assert md.count("\n|") == len(board.models) + 1 and "noise floor" in md
    tex = (tmp_path / "leaderboard.tex").read_text()
    assert tex.count(r"\\") == len(board.models) + 1 and r"\toprule" in tex
    # Reading it back gives the same table and test predictions.
    loaded = Leaderboard.load(tmp_path)
    assert loaded.best == board.best
    assert loaded.noise_floor_mse == pytest.approx(board.noise_floor_mse)
    np.testing.assert_allclose(loaded.predictions["GPR"], board.predictions["GPR"], rtol=1e-8)
    np.testing.assert_allclose(loaded.Y_test, board.Y_test, rtol=1e-8)
    np.testing.assert_array_equal(loaded.test_rows, board.test_rows)
    pd.testing.assert_frame_equal(loaded.to_frame(), board.to_frame(), rtol=1e-9)
    assert loaded.histories["Net"]["val_mae"] == [3, 1.2, 0.2]
    # The split travels with it: both parts, the folds and the target ids.
    assert doc["schema_version"] == 2
    for part in ("train", "test"):
        np.testing.assert_array_equal(getattr(loaded.split, part), getattr(board.split, part))
    np.testing.assert_array_equal(loaded.split.groups, board.split.groups)
    for (fa, va), (fb, vb) in zip(loaded.split.folds, board.split.folds, strict=True):
        np.testing.assert_array_equal(fa, fb)
        np.testing.assert_array_equal(va, vb)
    # Every timing carries the machine's load; the caption says it.
    assert np.isfinite(loaded.to_frame()["load_average"]).all()
    assert "load average" in loaded.caption() and loaded.info["cores"] >= 1


@pytest.mark.parametrize(
    ("damage", "needle"),
    [
        (lambda d: d.update(schema_version=9), "schema_version 9 is not one"),
        (lambda d: d.update(models=[{"mse": 1.0}]), r"models\[0\] must be an object"),
        (lambda d: d["models"][0].update(mse=[1]), r"models\[0\]\.mse must be a number"),
        (lambda d: d.update(inputs="alpha"), "inputs and outputs must be lists"),
        (lambda d: d.update(n_test=1), "test rows, leaderboard.json says 1"),
    ],
)
def test_a_damaged_leaderboard_is_one_line(board, tmp_path, damage, needle):
    board.save(tmp_path, models=False)
    path = tmp_path / "leaderboard.json"
    doc = json.loads(path.read_text())
    damage(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(DatasetError, match=needle) as info:
        Leaderboard.load(tmp_path)
    assert "\n" not in str(info.value)


def test_a_damaged_or_missing_split_is_one_line(board, tmp_path):
    board.save(tmp_path, models=False)
    split = tmp_path / "split.csv"
    frame = pd.read_csv(split)
    frame.loc[frame.index[0], "part"] = "validation"
    frame.to_csv(split, index=False)
    with pytest.raises(DatasetError, match="part must be train or test"):
        Leaderboard.load(tmp_path)
    frame = board.split.to_frame()
    test_target = frame.loc[frame["part"] == "test", "target"].iloc[0]
    frame.loc[frame["part"] == "train", "target"] = test_target  # a target on both sides
    frame.to_csv(split, index=False)
    with pytest.raises(DatasetError, match="on both sides"):
        Leaderboard.load(tmp_path)
    split.unlink()
    with pytest.raises(DatasetError, match=r"split\.csv: missing"):
        Leaderboard.load(tmp_path)


def test_ranked_by_closed_loop_puts_the_budget_first(board):
    """Closed-loop errors re-rank the table: the lowest error within the budget leads,
    a model over the budget goes after every one within it, unmeasured ones last."""
    rms = {"RF": 0.1, "Ridge": 0.5, "Quad": 0.3}
    ranked = board.ranked_by_closed_loop(rms, {"RF": False, "Ridge": True, "Quad": True})
    assert ranked.models[:2] == ["Quad", "Ridge"] and ranked.best == "Quad"
    assert set(ranked.models[2:]) == {"RF", "GPR", "Net"}  # the rest by CV MSE
    assert ranked.ranked_by == "closed_loop_rms_unseen" and board.ranked_by == "cv_mse"
    assert ranked.to_frame().loc["Quad", "closed_loop_rms_deg"] == 0.3
    assert "closed-loop error on unseen targets" in ranked.caption()


def test_clear_errors():
    with pytest.raises(ModelError, match="empty"):
        benchmark(synthetic(), {}, progress=False)
    with pytest.raises(DatasetError, match="too little data"):
        benchmark(synthetic(n_targets=5), {"Quad": quad()}, folds=5, progress=False)
    with pytest.raises(DatasetError, match=r"no leaderboard\.json"):
        Leaderboard.load("/nonexistent-folder")


# -- with the real zoo -------------------------------------------------------------------


def ordered(n_targets=40, repeats=3, seed=0):
    """Synthetic data collected along trajectories (one per repeat), so the RNN has an order."""
    rng = np.random.default_rng(seed)
    targets = rng.uniform(-90, 90, (n_targets, 2))
    X = np.concatenate([targets[rng.permutation(n_targets)] for _ in range(repeats)])
    tid = np.array([np.flatnonzero((targets == x).all(axis=1))[0] for x in X])
    Y = tendon_map(X) + rng.normal(0, SIGMA, (len(X), 3))
    traj = np.repeat(np.arange(repeats), n_targets)
    step = np.tile(np.arange(n_targets), repeats)
    return Dataset.from_arrays(X, Y, target_id=tid, trajectory=traj, step=step)


def test_rnn_reads_lagged_targets_and_falls_back_to_window_one():
    from continuumlab.models.rnn import lagged_targets
    from continuumlab.models.zoo import make_model

    ds = ordered()
    rnn = make_model("RNN", window=3, max_epochs=20, patience=20)
    board = benchmark(ds, {"RNN": rnn}, folds=3, progress=False)
    fitted = board.fitted["RNN"]
    assert fitted.window == 3
    lagged = lagged_targets(ds.X, ds.frame["trajectory"], ds.frame["step"], 3)
    np.testing.assert_allclose(board.predictions["RNN"], fitted.predict(lagged[board.test_rows]))
    assert board.histories["RNN"]["epoch"] and not board.notes

    unordered = Dataset.from_arrays(ds.X, ds.Y, target_id=ds.groups)  # no trajectory, no step
    board = benchmark(unordered, {"RNN": rnn}, folds=3, progress=False)
    assert board.fitted["RNN"].window == 1
    assert "no trajectory order, so its window is 1" in board.notes[0]


def test_real_probabilistic_models_are_calibrated():
    from continuumlab.models.zoo import make_model

    zoo = {"GPR": make_model("GPR"), "BNN": make_model("BNN", max_epochs=150, n_samples=50)}
    board = benchmark(synthetic(), zoo, folds=3, progress=False)
    frame = board.to_frame()
    assert 0.8 < frame.loc["GPR", "mse_ratio_to_noise_floor"] < 1.6
    assert 0.85 < frame.loc["GPR", "coverage_95"] <= 1.0
    assert np.isfinite(frame.loc["BNN", "nll"]) and 0 < frame.loc["BNN", "coverage_95"] <= 1
    assert set(board.histories) == {"BNN"}


# -- the command line --------------------------------------------------------------------


def _cli(*args):
    from typer.testing import CliRunner

    from continuumlab.cli import app

    return CliRunner().invoke(app, ["benchmark", *map(str, args)])


def test_cli_writes_the_leaderboard_and_figures(tmp_path):
    csv = tmp_path / "mine.csv"
    ds = synthetic(n_targets=30, repeats=3)
    frame = ds.frame[["alpha", "beta", "L1", "L2", "L3"]].rename(columns={"alpha": "yaw"})
    frame.to_csv(csv, index=False)  # a user's file: no target_id, repeats found by identical inputs
    out = tmp_path / "out"
    result = _cli(
        "--data", csv, "--inputs", "yaw,beta", "--models", "Ridge,GPR", "--folds", 3, "--out", out
    )
    assert result.exit_code == 0, result.output
    assert "Leaderboard" in result.output and "GPR" in result.output
    doc = json.loads((out / "leaderboard.json").read_text())
    assert {m["model"] for m in doc["models"]} == {"Ridge", "GPR"}
    assert doc["inputs"] == ["yaw", "beta"] and doc["n_targets"] == 30
    assert (out / "models" / "GPR.skops").exists() and (out / "models" / "Ridge.skops").exists()
    assert (out / "figures" / "accuracy_vs_time.png").stat().st_size > 10_000
    from continuumlab.models.zoo import load_model

    gpr = load_model(out / "models" / "GPR")
    X_test = pd.read_csv(out / "test_predictions.csv")[["yaw", "beta"]].to_numpy()
    expected = pd.read_csv(out / "test_predictions.csv")[["GPR_L1", "GPR_L2", "GPR_L3"]]
    np.testing.assert_allclose(gpr.predict(X_test), expected.to_numpy(), rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        # --models repeats: with the call's "--models Ridge", this asks for Ridge and XGB
        (["--models", "XGB"], "unknown model(s) XGB; known: RF, GB, Lasso, Ridge"),
        (["--outputs", "L1,L2,L9"], "missing column(s) 'L9'"),
        (["--inputs", "alpha,,beta"], "--inputs takes comma-separated names"),
        (["--folds", "9"], "too little data: 10 distinct targets, need at least 12"),
        (["--test-size", "1.5"], "--test-size: must be a number > 0 and <= 0.9"),
        (["--folds", "1"], "--folds: must be an integer >= 2 and <= 50, got 1"),
    ],
)
def test_cli_errors_are_one_line_and_write_nothing(tmp_path, args, message):
    csv = tmp_path / "small.csv"
    synthetic(n_targets=10, repeats=2).frame.to_csv(csv, index=False)
    out = tmp_path / "out"
    result = _cli("--data", csv, "--models", "Ridge", *args, "--out", out)
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and message in lines[0], lines
    assert not out.exists()


def test_cli_refuses_other_files(tmp_path):
    bad = tmp_path / "data.txt"
    bad.write_text("alpha,beta\n")
    result = _cli("--data", bad, "--out", tmp_path / "out")
    assert result.exit_code == 2 and "expected a .parquet file" in result.output
    result = _cli("--data", tmp_path / "none.parquet", "--out", tmp_path / "out")
    assert result.exit_code == 2 and "no such file" in result.output


def test_cli_parquet_with_unknown_columns(tmp_path):
    path = synthetic(n_targets=10, repeats=2).save(tmp_path / "data.parquet")
    result = _cli("--data", path, "--inputs", "yaw,pitch", "--out", tmp_path / "out")
    assert result.exit_code == 2 and "no column(s) 'yaw', 'pitch'" in result.output
    assert not (tmp_path / "out").exists()


# -- the noise floor on the test rows, and what the notes say about it -------------------


def test_noise_floor_is_that_of_the_held_out_targets():
    # Each target has its own known noise level: the floor must follow the test targets'.
    rng = np.random.default_rng(4)
    n, repeats = 60, 6
    sigma = rng.choice([0.05, 0.4], n)
    targets = rng.uniform(-90, 90, (n, 2))
    X = np.repeat(targets, repeats, axis=0)
    g = np.repeat(np.arange(n), repeats)
    Y = tendon_map(X) + rng.normal(0, 1, (len(X), 3)) * sigma[g, None]
    board = benchmark(
        Dataset.from_arrays(X, Y, target_id=g), {"Quad": quad()}, folds=3, progress=False
    )
    test_targets = np.unique(g[board.test_rows])
    expected = np.mean(sigma[test_targets] ** 2)  # known, not estimated
    everyone = np.mean(sigma**2)
    assert abs(expected - everyone) > 0.1 * everyone  # the two differ on this draw
    assert board.noise_floor_mse == pytest.approx(expected, rel=0.15)
    assert not board.notes


def test_floor_falls_back_to_all_rows_when_the_test_targets_are_single():
    from continuumlab.evaluate.splits import split_by_target

    n = 40
    # The held-out targets depend only on how many targets there are and on the seed.
    test_targets = np.unique(split_by_target(np.arange(n), folds=3, seed=0).test)
    repeats = np.where(np.isin(np.arange(n), test_targets), 1, 4)
    g = np.repeat(np.arange(n), repeats)
    rng = np.random.default_rng(0)
    X = np.repeat(rng.uniform(-90, 90, (n, 2)), repeats, axis=0)
    Y = tendon_map(X) + rng.normal(0, SIGMA, (len(X), 3))
    board = benchmark(
        Dataset.from_arrays(X, Y, target_id=g), {"Quad": quad()}, folds=3, seed=0, progress=False
    )
    assert set(g[board.test_rows]) == set(test_targets)
    assert board.noise_floor_mse == pytest.approx(SIGMA**2, rel=0.25)
    assert any("estimated from the repeats of all usable rows" in n for n in board.notes)


@pytest.mark.parametrize(
    "meta",
    [{"approach": "path"}, {"approach": "rest", "design": {"tendon_friction_coefficient": 0.1}}],
)
def test_friction_note_says_the_floor_bounds_static_models_only(meta):
    base = synthetic(n_targets=30, repeats=3)
    data = Dataset(base.frame, meta)
    board = benchmark(data, {"Quad": quad()}, folds=3, progress=False)
    assert any("bounds static (history-free) models only" in n for n in board.notes)
    # Without friction there is no such note.
    plain = Dataset(
        base.frame, {"approach": "rest", "design": {"tendon_friction_coefficient": 0.0}}
    )
    board = benchmark(plain, {"Quad": quad()}, folds=3, progress=False)
    assert not any("history-free" in n for n in board.notes)


def test_no_repeats_flag_says_the_split_is_by_row():
    base = synthetic(n_targets=40, repeats=1)
    for data in (base, Dataset(base.frame, {"no_repeats": True})):
        board = benchmark(data, {"Quad": quad()}, folds=3, progress=False)
        assert board.noise_floor is None
        assert any("effectively a split by row" in n for n in board.notes)
    repeated = benchmark(synthetic(n_targets=30, repeats=3), {"Quad": quad()}, progress=False)
    assert repeated.noise_floor is not None
    assert not any("split by row" in n for n in repeated.notes)


class NanModel(RegressorMixin, BaseEstimator):
    """A broken model: it predicts NaN everywhere."""

    def fit(self, X, Y):
        self.n_outputs_ = np.shape(Y)[1]
        return self

    def predict(self, X):
        return np.full((len(X), self.n_outputs_), np.nan)


def test_a_model_with_nan_cv_ranks_last():
    board = benchmark(
        synthetic(n_targets=30, repeats=3),
        {"AAA": NanModel(), "Quad": quad(), "Ridge": Ridge()},
        folds=3,
        progress=False,
    )
    assert np.isnan(board.to_frame().loc["AAA", "cv_mse"])
    assert board.models == ["Quad", "Ridge", "AAA"] and board.best == "Quad"


# -- what the protocol must never let through ---------------------------------------------


def test_a_memoriser_stays_far_above_the_floor_on_unseen_targets():
    """1-nearest-neighbour recalls every row it was fitted on. Fitted on the training part
    only, the held-out targets are unseen: its test MSE is the map's change over the
    distance to the nearest training target, thousands of times the noise floor. Had
    the final fit seen the test rows, it would recall them (ratio about 0)."""
    from sklearn.neighbors import KNeighborsRegressor

    board = benchmark(
        synthetic(), {"1-NN": KNeighborsRegressor(n_neighbors=1)}, folds=3, progress=False
    )
    ratio = board.to_frame().loc["1-NN", "mse_ratio_to_noise_floor"]
    assert ratio > 100, ratio


class LagEcho(RegressorMixin, BaseEstimator):
    """A stand-in with a ``window``: it predicts the first three columns of what it is given."""

    def __init__(self, window=2):
        self.window = window

    def fit(self, X, Y):
        self.n_features_in_ = np.asarray(X).shape[1]
        return self

    def predict(self, X):
        return np.asarray(X)[:, :3]


def test_history_features_keep_unusable_rows_in_the_sequence():
    """The RNN's window reads the path as the robot travelled it: a usable row right after
    an unreachable one sees that row's measured angles as its previous step."""
    ds = ordered(n_targets=40, repeats=3)
    frame = ds.frame.copy()
    frame.loc[frame["step"] % 5 == 2, "reachable"] = False  # every fifth step, on every path
    data = Dataset(frame)
    board = benchmark(data, {"Echo": LagEcho(window=2)}, folds=3, progress=False)

    usable = frame[frame["reachable"]].reset_index(drop=True)
    # The previous step of each usable row, looked up on the whole path by hand.
    by_step = frame.set_index(["trajectory", "step"])
    prev = [
        by_step.loc[(t, s - 1), ["alpha", "beta"]].to_numpy(float) if s > 0 else (a, b)
        for t, s, a, b in usable[["trajectory", "step", "alpha", "beta"]].to_numpy()
    ]
    expected = np.column_stack([np.array(prev, dtype=float), usable["alpha"].to_numpy()])
    np.testing.assert_array_equal(board.predictions["Echo"], expected[board.test_rows])
    after_gap = usable["step"].to_numpy()[board.test_rows] % 5 == 3
    assert after_gap.any()  # some test rows follow an unreachable one, and they were checked
