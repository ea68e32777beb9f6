"""The figure of a design sweep: every robot variant side by side.

Three panels over the variants (one bar each): (a) the share of the targets the
robot reaches, (b) how far the paper's decoupled transfer function is from it
(RMS length error, mm) and (c) the best model's test MSE against the variant's
noise floor (mm², log scale): the floor is what repeats of one target differ by,
so a bar near its tick is a robot that the model has learned as well as the
measurements allow.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from continuumlab.report.figures.style import COLORS, new_figure, save


def variants_figure(table: Any, path: str | os.PathLike[str]) -> list[Path]:
    """Draw the summary of a design sweep and write it to ``path`` (PNG; SVG beside it
    inside :func:`~continuumlab.report.figures.style.also_save_as`).

    Parameters
    ----------
    table : DataFrame
        One row per variant with ``variant``, ``reachable_share``,
        ``baseline_rmse_mm``, ``noise_floor_mse_mm2`` and, optionally,
        ``best_model`` and ``best_mse_mm2``.
    path : path-like
        The PNG file.

    Returns
    -------
    list of Path
        The files written (the PNG, and the SVG when one was written).
    """
    # "segments=2, tendon_radius_mm=30.0": the values on the ticks, the names on the axis
    pairs = [[part.partition("=") for part in str(v).split(", ")] for v in table["variant"]]
    params = [name for name, _, _ in pairs[0]] if pairs else []
    ticks = ["\n".join(value or name for name, _, value in p) for p in pairs]
    axis = "variant: " + ", ".join(params) if params else "variant"
    x = np.arange(len(ticks))
    width = max(10.0, 0.9 * len(ticks) + 6.0)
    fig, (ax_reach, ax_base, ax_fit) = new_figure(1, 3, width=width, height=4.6)
    ax_reach.bar(x, 100 * table["reachable_share"].to_numpy(float), color=COLORS["actual"])
    ax_reach.set_ylabel("targets reached [%]")
    ax_reach.set_ylim(0, 105)
    ax_reach.set_title("(a) reach")
    ax_base.bar(x, table["baseline_rmse_mm"].to_numpy(float), color=COLORS["predicted"])
    ax_base.set_ylabel("RMS length error of the baseline [mm]")
    ax_base.set_title("(b) paper's decoupled law")
    floor = table["noise_floor_mse_mm2"].to_numpy(float)
    if "best_mse_mm2" in table:
        best = table["best_mse_mm2"].to_numpy(float)
        ax_fit.bar(x, best, color=COLORS["actual"], label="best model's test MSE")
        for k, model in enumerate(table["best_model"]):
            if np.isfinite(best[k]):
                ax_fit.annotate(str(model), (x[k], best[k]), ha="center", va="bottom", fontsize=8)
    ax_fit.scatter(x, floor, marker="_", s=600, color="black", zorder=3, label="noise floor")
    ax_fit.set_yscale("log")
    ax_fit.set_ylabel("MSE [mm²]")
    ax_fit.set_title("(c) best model vs noise floor")
    ax_fit.legend(loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=2, fontsize=8)
    for ax in (ax_reach, ax_base, ax_fit):
        ax.set_xticks(x, ticks, fontsize=8)
        ax.set_xlabel(axis, fontsize=9)
    final = save(fig, path)
    svg = final.with_suffix(".svg")
    return [final, svg] if svg.is_file() else [final]
