"""Figures of a calibration: drawn from the :class:`~continuumlab.calibration.Calibration`
object (its simulated poses), never by running the simulator.

* ``calibration_fit.png``: per measured pose column, simulated against measured,
  for the start design and the calibrated one, fitted rows and held-out targets
  apart, with the line of equality.
* ``calibration_residuals.png``: per pose column, simulated minus measured against
  the measured bend √(α² + β²) (or the row number when the data have no angles),
  start and calibrated, with ±1 noise standard deviation shaded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from continuumlab.calibration import Calibration
from continuumlab.data.units import label
from continuumlab.report.figures.style import COLORS, new_figure, save


def fit_figure(cal: Calibration, path: Path) -> Path:
    """Simulated against measured, per pose column (start and calibrated design)."""
    m = cal.measurements
    k = len(m.columns)
    fig, axes = new_figure(1, k, width=4.2 * k, height=4.0, squeeze=False)
    for j, column in enumerate(m.columns):
        ax = axes[0, j]
        unit = m.units[j]
        meas = m.poses[:, j]
        for rows, part, marker in (
            (cal.fit_rows, "fitted", "o"),
            (cal.heldout_rows, "held out", "^"),
        ):
            if len(rows) == 0:
                continue
            ax.scatter(
                meas[rows],
                cal.before[rows, j],
                s=10,
                marker=marker,
                alpha=0.5,
                color=COLORS["desired"],
                label=f"start design, {part}",
            )
            ax.scatter(
                meas[rows],
                cal.after[rows, j],
                s=10,
                marker=marker,
                alpha=0.7,
                color=COLORS["predicted"],
                label=f"calibrated, {part}",
            )
        lo = float(min(meas.min(), cal.before[:, j].min(), cal.after[:, j].min()))
        hi = float(max(meas.max(), cal.before[:, j].max(), cal.after[:, j].max()))
        ax.plot([lo, hi], [lo, hi], color="black", lw=0.8, label="simulated = measured")
        ax.set_xlabel("measured " + label(column, unit))
        ax.set_ylabel("simulated " + label(column, unit))
        ax.set_title(column)
        if j == 0:
            ax.legend(loc="upper left", fontsize=8)
    fig.suptitle("Simulated pose (driven by the measured commands) against the measured pose")
    return save(fig, path)


def residual_figure(cal: Calibration, path: Path) -> Path:
    """Simulated minus measured against the measured bend, per pose column."""
    m = cal.measurements
    k = len(m.columns)
    bend = m.bend_deg
    x = bend if bend is not None else np.arange(len(m), dtype=float)
    xlabel = "measured bend √(α² + β²) [deg]" if bend is not None else "row"
    noise = {r.column: r.noise_sd for r in cal.result.residuals}
    fig, axes = new_figure(k, 1, width=6.4, height=2.6 * k, squeeze=False, sharex=True)
    for j, column in enumerate(m.columns):
        ax = axes[j, 0]
        unit = m.units[j]
        sd = noise.get(column)
        if sd is not None:
            ax.axhspan(-sd, sd, color=COLORS["error"], alpha=0.25, label="±1 noise SD (repeats)")
        ax.axhline(0.0, color="black", lw=0.8)
        ax.scatter(
            x,
            cal.before[:, j] - m.poses[:, j],
            s=8,
            alpha=0.5,
            color=COLORS["desired"],
            label="start design",
        )
        ax.scatter(
            x,
            cal.after[:, j] - m.poses[:, j],
            s=8,
            alpha=0.7,
            color=COLORS["predicted"],
            label="calibrated",
        )
        ax.set_ylabel("simulated − measured\n" + label(column, unit))
        if j == 0:
            ax.legend(loc="upper left", fontsize=8, ncols=3)
    axes[-1, 0].set_xlabel(xlabel)
    fig.suptitle("Residuals of the simulated pose, every row (fitted and held out)")
    return save(fig, path)


def write_calibration_figures(cal: Calibration, folder: Path) -> list[Path]:
    """Both figures into ``folder`` (made if absent); the paths written."""
    folder.mkdir(parents=True, exist_ok=True)
    return [
        fit_figure(cal, folder / "calibration_fit.png"),
        residual_figure(cal, folder / "calibration_residuals.png"),
    ]


def write_calibration(cal: Calibration, folder: Path, *, figures: bool = True) -> list[Path]:
    """A calibration folder: :meth:`Calibration.save`'s files and, with ``figures``, the
    figures in ``folder/figures`` (``calibrate --out`` and the run's calibrate stage)."""
    written = cal.save(folder)
    if figures:
        written += write_calibration_figures(cal, folder / "figures")
    return written
