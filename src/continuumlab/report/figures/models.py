"""Figures of the model benchmark.

* Per model, the paper's figure: predicted (red) against actual (blue) tendon
  lengths L1, L2, L3 on the held-out test samples, with the absolute error
  (grey), three stacked panels.
* For the networks (BNN, RNN), the paper's MAE over epochs, training and validation.
* One figure the paper lacks: test MSE against computation time (fit time, and
  the latency of one query as a control loop pays it), with the noise floor, so
  that a model for a real-time loop can be chosen at a glance.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from pathlib import Path

import matplotlib as mpl
import numpy as np
from matplotlib.patches import Patch

from continuumlab.data.units import label as unit_label
from continuumlab.evaluate.benchmark import Leaderboard
from continuumlab.report.figures.style import COLORS, new_figure, save
from continuumlab.report.writing import FileJob, write_files

#: The paper's full names of the eight models (figure titles).
MODEL_TITLES = {
    "RF": "Random Forest",
    "GB": "Gradient Boosting",
    "Lasso": "Lasso Regression",
    "Ridge": "Ridge Regression",
    "SVR": "Support Vector Regressor",
    "GPR": "Gaussian Process Regressor",
    "BNN": "Bayesian Neural Network",
    "RNN": "Recurrent Neural Network",
}
#: A 1 kHz control loop leaves 1000 µs per step for everything, the model included.
LOOP_BUDGET_US = 1000.0


def _span(board: Leaderboard) -> str:
    """'L1..L3' or 'x' or 'x..z': the outputs a mean runs over."""
    outs = board.outputs
    return outs[0] if len(outs) == 1 else f"{outs[0]}..{outs[-1]}"


def _what(board: Leaderboard) -> str:
    """'tendon lengths' for the project's L1, L2, ...; else the output names."""
    if all(re.fullmatch(r"L\d+", o) for o in board.outputs):
        return "tendon lengths"
    return ", ".join(board.outputs)


def _title(model: str) -> str:
    full = MODEL_TITLES.get(model)
    return f"{full} ({model})" if full else model


def predictions_figure(board: Leaderboard, model: str, path: str | os.PathLike[str]) -> Path:
    """Write the predicted-against-actual figure of one model to ``path``.

    Parameters
    ----------
    board : Leaderboard
        A benchmark result holding ``model``'s test predictions.
    model : str
        Model name, e.g. ``"GB"``.
    path : path-like
        PNG (or any format matplotlib writes) to create.

    Returns
    -------
    Path
    """
    pred = board.predictions[model]
    actual = board.Y_test
    n_out = actual.shape[1]
    fig, axes = new_figure(n_out, 1, width=10, height=2.4 * n_out + 0.6, sharex=True)
    axes = np.atleast_1d(axes)
    sample = np.arange(len(actual))
    row = next((r for r in board.rows if r["model"] == model), {})
    for j, (ax, name) in enumerate(zip(axes, board.outputs, strict=True)):
        err = np.abs(pred[:, j] - actual[:, j])
        # The error is ~100x smaller than the lengths: on their own axis, or it is invisible.
        ax_err = ax.twinx()
        ax_err.fill_between(sample, 0, err, color=COLORS["error"], alpha=0.55, lw=0, step="mid")
        ax_err.set_ylim(0, 3.0 * float(err.max()) if err.max() > 0 else 1.0)
        unit = board.unit(name)
        ax_err.set_ylabel(f"|error| [{unit}]" if unit else "|error|", color="#616161")
        ax_err.tick_params(axis="y", colors="#616161")
        ax_err.grid(False)
        ax_err.spines["right"].set_visible(True)
        ax.set_zorder(ax_err.get_zorder() + 1)  # lengths drawn over the error band
        ax.patch.set_visible(False)
        ax.plot(sample, actual[:, j], color=COLORS["actual"], lw=1.2, label="actual")
        ax.plot(sample, pred[:, j], color=COLORS["predicted"], lw=0.9, ls="--", label="predicted")
        ax.set_ylabel(unit_label(name, unit))
        mae = row.get(f"mae_{name}", float(err.mean()))
        u = f" {unit}" if unit else ""
        ax.set_title(f"{name}: MAE {mae:.3g}{u}, max |error| {err.max():.3g}{u}", loc="left")
        if j == 0:
            handles = ax.get_legend_handles_labels()[0]
            handles.append(
                Patch(color=COLORS["error"], alpha=0.55, label="absolute error (right axis)")
            )
    fig.legend(handles=handles, loc="outside lower center", ncols=3)
    axes[-1].set_xlabel("held-out test sample (dataset order)")
    ratio = row.get("mse_ratio_to_noise_floor", math.nan)
    ratio_txt = ""
    if math.isfinite(ratio):
        ratio_txt = (
            f", test MSE {ratio:.3g}× the noise floor"
            if ratio < 1e3
            else f", test MSE {ratio:,.0f}× the noise floor"
        )
    fig.suptitle(f"{_title(model)}: predicted vs actual {_what(board)}{ratio_txt}")
    return save(fig, path)


def epochs_figure(board: Leaderboard, model: str, path: str | os.PathLike[str]) -> Path:
    """Write the MAE-over-epochs figure (training and validation) of one network."""
    hist = board.histories[model]
    epoch = np.asarray(hist["epoch"])
    fig, ax = new_figure(width=6.4, height=4.0)
    ax.plot(epoch, hist["train_mae"], color=COLORS["actual"], lw=1.4, label="training MAE")
    if hist.get("val_mae"):
        val = np.asarray(hist["val_mae"], dtype=float)
        ax.plot(epoch, val, color=COLORS["predicted"], lw=1.4, label="validation MAE")
        if np.isfinite(val).any():
            best = int(np.nanargmin(val))
            ax.axvline(
                epoch[best],
                color=COLORS["desired"],
                ls=":",
                lw=1.2,
                label=f"best validation (epoch {epoch[best]:g})",
            )
    ax.set_yscale("log")
    ax.set_xlabel("epoch")
    ax.set_ylabel(f"MAE [{board.output_unit}] (mean over {_span(board)})")
    ax.set_title(f"{_title(model)}: MAE over epochs")
    ax.legend()
    return save(fig, path)


def accuracy_time_figure(board: Leaderboard, path: str | os.PathLike[str]) -> Path:
    """Write test MSE against fit time and single-query latency, all models, to ``path``."""
    fig, axes = new_figure(1, 2, width=12, height=4.6, sharey=True)
    frame = board.to_frame()
    mse = frame["mse"].to_numpy(float)
    xs = [
        (
            frame["fit_seconds"].to_numpy(float),
            "fit time on the training part [s]",
            "(a) accuracy vs training cost",
        ),
        (
            frame["predict_us_single"].to_numpy(float),
            "latency of one query [µs]",
            "(b) accuracy vs control-loop cost",
        ),
    ]
    floor = board.noise_floor_mse
    for ax, (x, label, title) in zip(axes, xs, strict=True):
        ax.scatter(x, mse, color=COLORS["predicted"], zorder=3, s=28)
        _label_points(ax, list(frame.index), x, mse)
        if floor is not None and floor > 0:
            ax.axhline(
                floor,
                color=COLORS["actual"],
                ls="--",
                lw=1.2,
                label=f"noise floor {floor:.3g} {board.mse_unit}",
            )
        ax.set_xscale("log")
        ax.set_yscale("log")
        # plain numbers; 1-2-5 steps over a short span, decades over a long one
        plain = mpl.ticker.FuncFormatter(lambda v, _: f"{v:g}")
        finite = np.asarray(x, float)[np.isfinite(x) & (np.asarray(x, float) > 0)]
        short = finite.size and finite.max() / finite.min() < 100
        subs = (1.0, 2.0, 5.0) if short else (1.0,)
        ax.xaxis.set_major_locator(mpl.ticker.LogLocator(subs=subs))
        ax.xaxis.set_major_formatter(plain)
        ax.xaxis.set_minor_formatter(mpl.ticker.NullFormatter())
        ax.margins(x=0.12, y=0.12)  # room for the names at the edges
        ax.set_xlabel(label)
        ax.set_title(title, loc="left")
    axes[1].axvline(
        LOOP_BUDGET_US,
        color=COLORS["desired"],
        ls=":",
        lw=1.2,
        label="1 kHz control loop (1000 µs per step)",
    )
    axes[0].set_ylabel(f"test MSE [{board.mse_unit}] (mean over {_span(board)})")
    for ax in axes:
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="best")
    fig.suptitle("Which model for a real-time loop? Lower is more accurate, left is faster")
    return save(fig, path)


def _label_points(ax, names: list[str], x, y) -> None:
    """Name each point; names of points close together (log axes) are stacked, not overlaid."""
    placed: list[tuple[float, float]] = []
    for name, xi, yi in sorted(zip(names, x, y, strict=True), key=lambda t: (t[2], t[1])):
        lx, ly = np.log10(max(xi, 1e-12)), np.log10(max(yi, 1e-12))
        near = sum(1 for px, py in placed if abs(px - lx) < 0.25 and abs(py - ly) < 0.12)
        placed.append((lx, ly))
        ax.annotate(
            name, (xi, yi), xytext=(5, 3 + 11 * near), textcoords="offset points", fontsize=9
        )


def benchmark_figure_jobs(board: Leaderboard, out_dir: str | os.PathLike[str]) -> list[FileJob]:
    """Every benchmark figure as an independent job (see :func:`write_benchmark_figures`).

    The jobs carry the board without its fitted models: the figures need only the
    predictions, and a worker then gets kilobytes, not the forests.
    """
    out = Path(out_dir)
    light = dataclasses.replace(board, fitted={})
    jobs = [
        FileJob(predictions_figure, (light, model, out / f"predictions_{model}.png"))
        for model in board.models
        if model in board.predictions
    ]
    jobs += [
        FileJob(epochs_figure, (light, model, out / f"epochs_{model}.png"))
        for model in board.models
        if board.histories.get(model, {}).get("train_mae")
    ]
    jobs.append(FileJob(accuracy_time_figure, (light, out / "accuracy_vs_time.png")))
    return jobs


def write_benchmark_figures(
    board: Leaderboard, out_dir: str | os.PathLike[str], *, workers: int = 1
) -> list[Path]:
    """Write every benchmark figure into ``out_dir``.

    Files: ``predictions_<MODEL>.png`` for every model with test predictions,
    ``epochs_<MODEL>.png`` for every model with a training history, and
    ``accuracy_vs_time.png``. ``workers``: processes drawing them
    (:func:`continuumlab.report.writing.write_files`; the same bytes as 1).

    Returns
    -------
    list of Path
        The figures written.
    """
    return write_files(benchmark_figure_jobs(board, out_dir), workers=workers)
