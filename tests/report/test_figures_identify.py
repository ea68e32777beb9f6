"""Identification figures: every file written, PNG and SVG, with labelled axes."""

from __future__ import annotations

import matplotlib
import numpy as np
from sklearn.neighbors import KNeighborsRegressor

from continuumlab.data import Dataset
from continuumlab.evaluate import split_by_target
from continuumlab.identify import identify
from continuumlab.report.figures.identify import write_identify_figures


def test_identify_figures_are_written_as_png_and_svg(tmp_path):
    rng = np.random.default_rng(0)
    axis = np.arange(-60.0, 61.0, 20.0)
    X = np.repeat(np.array(np.meshgrid(axis, axis)).reshape(2, -1).T, 2, axis=0)
    Y = np.column_stack([X[:, 0] / 1.5, X[:, 1] / 1.732 - X[:, 0] / 3, -X[:, 1] / 1.732])
    ds = Dataset.from_arrays(X, Y + rng.normal(0, 0.02, Y.shape))
    split = split_by_target(ds.usable().groups, folds=3, test_size=0.2, seed=0)
    ident = identify(ds, {"KNN": KNeighborsRegressor(4).fit(X, Y)}, split=split, grid_step_deg=10.0)
    with matplotlib.rc_context({"svg.fonttype": "none"}):  # text stays text in the SVG
        paths = write_identify_figures(ident, tmp_path, step_deg=10.0)
    stems = {p.stem for p in paths}
    assert stems == {"surfaces_baseline", "surfaces_best", "surfaces_compact",
                     "surfaces_difference", "test_mse"}  # fmt: skip
    for p in paths:
        head = p.read_bytes()[:8]
        assert head.startswith(b"\x89PNG") if p.suffix == ".png" else b"<?xml" in head
    svg = (tmp_path / "surfaces_best.svg").read_text()
    for label in ("yaw α [deg]", "pitch β [deg]", "L1 [mm]", "L3 [mm]", "poly2:"):
        assert label in svg, label
    assert "ΔL2 [mm]" in (tmp_path / "surfaces_difference.svg").read_text()
    assert (tmp_path / "surfaces_difference.png").stat().st_size > 10_000
