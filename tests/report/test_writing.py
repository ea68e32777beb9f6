"""A stage's files written on workers are the files written serially, byte for byte."""

from __future__ import annotations

import numpy as np
import pytest
from sklearn.ensemble import RandomForestRegressor
from sklearn.linear_model import LinearRegression

from continuumlab.data.dataset import Dataset
from continuumlab.evaluate.benchmark import benchmark
from continuumlab.models.zoo import load_model
from continuumlab.report.benchmark_files import write_benchmark_folder
from continuumlab.report.figures.style import also_save_as
from continuumlab.report.writing import FileJob, write_files


@pytest.fixture(scope="module")
def board():
    rng = np.random.default_rng(1)
    X = np.repeat(rng.uniform(-60, 60, (30, 2)), 3, axis=0)
    Y = np.c_[X[:, 0] / 1.5, X[:, 1] / 1.732 - X[:, 0] / 3, -X[:, 1] / 1.732 - X[:, 0] / 3]
    Y = Y + rng.normal(0, 0.1, Y.shape)
    ds = Dataset.from_arrays(X, Y, target_id=np.repeat(np.arange(30), 3))
    zoo = {"Ridge": LinearRegression(), "RF": RandomForestRegressor(n_estimators=5, random_state=0)}
    return benchmark(ds, zoo, folds=2, progress=False)


def _pngs(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*.png")}


def test_benchmark_folder_on_two_workers_is_the_serial_folder(board, tmp_path):
    serial = write_benchmark_folder(board, tmp_path / "serial", workers=1)
    parallel = write_benchmark_folder(board, tmp_path / "parallel", workers=2)
    # the same files, listed in the same order
    assert [p.relative_to(tmp_path / "serial") for p in serial] == [
        p.relative_to(tmp_path / "parallel") for p in parallel
    ]
    pngs = _pngs(tmp_path / "serial")
    assert {"figures/predictions_RF.png", "figures/accuracy_vs_time.png"} <= set(pngs)
    assert pngs == _pngs(tmp_path / "parallel")  # every figure the same bytes
    X = board.X_test
    for name in ("Ridge", "RF"):  # a model saved by a worker predicts what the fitted one does
        a = load_model(tmp_path / "serial" / "models" / name).predict(X)
        b = load_model(tmp_path / "parallel" / "models" / name).predict(X)
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(b, board.fitted[name].predict(X))


def test_jobs_keep_their_order_and_the_callers_extra_formats(board, tmp_path):
    from continuumlab.report.figures.models import accuracy_time_figure, predictions_figure

    jobs = [
        FileJob(predictions_figure, (board, "Ridge", tmp_path / "a.png")),
        FileJob(accuracy_time_figure, (board, tmp_path / "b.png"), cost=5.0),  # runs first
    ]
    with also_save_as(".svg"):
        written = write_files(jobs, workers=2)
    assert [p.name for p in written] == ["a.png", "b.png"]
    assert (tmp_path / "a.svg").is_file() and (tmp_path / "b.svg").is_file()


def test_a_job_that_returns_no_path_is_refused(tmp_path):
    with pytest.raises(TypeError, match="must return the path"):
        write_files([FileJob(len, ((1, 2),))])


def test_raster_only_writes_no_svg_here_or_on_workers(board, tmp_path):
    from continuumlab.report.figures.identify import save_both
    from continuumlab.report.figures.models import accuracy_time_figure, predictions_figure
    from continuumlab.report.figures.style import new_figure, raster_only

    jobs = [
        FileJob(predictions_figure, (board, "Ridge", tmp_path / "a.png")),
        FileJob(accuracy_time_figure, (board, tmp_path / "b.png")),
    ]
    with also_save_as(".svg"), raster_only():
        written = write_files(jobs, workers=2)
    assert [p.name for p in written] == ["a.png", "b.png"]
    fig, ax = new_figure()
    ax.plot([0, 1], [0, 1])
    with raster_only():  # the PNG + SVG writer of the identification and closed-loop figures
        assert [p.name for p in save_both(fig, tmp_path / "c")] == ["c.png"]
    assert not list(tmp_path.glob("*.svg"))
    fig, ax = new_figure()
    ax.plot([0, 1], [0, 1])
    assert [p.name for p in save_both(fig, tmp_path / "d")] == ["d.png", "d.svg"]  # outside
