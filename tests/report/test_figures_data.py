"""The data-collection figures: written, labelled, unreachable targets shown."""

from __future__ import annotations

import numpy as np

from continuumlab.collection.collect import collect
from continuumlab.collection.designs import TrajectoryDesign
from continuumlab.data.dataset import Dataset
from continuumlab.report.figures.data import collection_figure, data_figures, workspace_figure
from doubles import AffineRobot


def _dataset():
    robot = AffineRobot(gain=[[0.9, 0.05], [0.0, 0.85]], limit_deg=80.0)
    return collect(robot, TrajectoryDesign(step_deg=20), repeats=2, progress=False)


def test_figures_are_written_as_png(tmp_path):
    paths = data_figures(_dataset(), tmp_path / "figs")
    assert [p.name for p in paths] == ["data_collection.png", "workspace.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list((tmp_path / "figs").glob(".*"))  # no temporary files left behind


def test_collection_figure_shows_inputs_and_outputs_in_order():
    ds = _dataset()
    fig = collection_figure(ds)
    ax_in, ax_out = fig.axes
    assert "deg" in ax_in.get_ylabel() and "mm" in ax_out.get_ylabel()
    labels = [line.get_label() for line in ax_out.get_lines()]
    assert labels == ["L1", "L2", "L3"]
    # plotted along the collection path: the first curve is yaw in path order
    np.testing.assert_array_equal(ax_in.get_lines()[0].get_ydata(), ds.in_order().frame["alpha"])


def test_workspace_figure_counts_reached_and_unreachable():
    ds = _dataset()
    n_bad = len(ds.meta["unreachable_targets"])
    assert n_bad > 0
    ax = workspace_figure(ds).axes[0]
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert f"unreachable ({n_bad})" in texts
    assert f"reached ({ds.frame['target_id'].nunique() - n_bad})" in texts


def test_figures_of_a_users_csv_without_targets(tmp_path):
    X = np.repeat(np.array([[0.0, 0.0], [10.0, 5.0], [-20.0, 3.0]]), 4, axis=0)
    ds = Dataset.from_arrays(X, np.zeros((12, 3)))
    data_figures(ds, tmp_path)
    assert (tmp_path / "workspace.png").is_file()
