"""Learning curves: accuracy against the number of measured targets, per design of experiment.

Two panels over the number of measured targets (log axis): (a) the held-out
test MSE of the tendon lengths over the noise floor (log scale; 1 is as good as
the measurements allow, the dotted line is the 1.5× target) and (b) the RMS tip
error in closed loop on unseen targets (deg). One colour per sampler (grid,
Sobol', adaptive); solid without the physics prior, dashed with the calibrated
prior, dotted (square markers) with the calibrated prior and the residual learned
against the prior replaying the collection's paths (``_prior_replay``), long
dash-dotted (diamonds) with the residual kept only where held-out data show it
helps (``_prior_selected``), dash-dotted
with the nominal (uncalibrated) prior; the band is the 95 %
interval over the seeds (left out where it reaches below zero, which a log axis
cannot show). Test-error ratios above :data:`RATIO_CAP` sit on the panel's top
edge (a triangle) with their value written beside them. Horizontal lines: the
targets (dotted) and the oracle, the reality robot's own inverse (solid black,
thin): no history-free map does better, so a target below it is out of reach. The
curves come from
``benchmarks/sample_efficiency.py --json`` (see ``docs/sample-efficiency.md``).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from continuumlab.report.figures.style import new_figure, save
from continuumlab.results import LearningCurves

#: Colour of each sampler.
ARM_COLORS = {"grid": "#7f7f7f", "sobol": "#1f77b4", "adaptive": "#d62728"}
#: Line style, marker and label ending of each kind of arm, by the suffix of its name.
ARM_KINDS = {
    "_nominal_prior": ("-.", "o", " + nominal prior"),
    "_prior_replay": ((0, (1, 1)), "s", " + prior, residual vs its replay"),
    "_prior_selected": ((0, (6, 1.5, 1, 1.5)), "D", " + prior, residual if held-out data agree"),
    "_prior": ("--", "o", " + prior"),
    "": ("-", "o", ""),
}


#: Test-error ratios above this are drawn at the panel's top edge, their value written
#: beside them: one model far off (a GP extrapolating from a coarse grid's corners)
#: would otherwise squash every other curve into the bottom of a log axis.
RATIO_CAP = 20.0


def _cap(ax: Axes, doc: LearningCurves, cap: float) -> None:
    """Clip the test-error panel at ``cap`` and mark the points above it by their value."""
    over = [
        (r.n_targets, r.test_mse_ratio, _arm_kind(name)[0])
        for name, arm in doc.arms.items()
        for r in arm.curve
        if r.test_mse_ratio > cap
    ]
    if not over:
        return
    low, _ = ax.get_ylim()
    ax.set_ylim(low, cap)
    for n, ratio, base in over:
        color = ARM_COLORS.get(base, "#333333")
        ax.plot([n], [cap], marker="^", color=color, markersize=6, clip_on=False)
        ax.annotate(f"{ratio:.3g}×", (n, cap), xytext=(4, -10), textcoords="offset points",
                    fontsize=7, color=color)  # fmt: skip


def _arm_kind(name: str) -> tuple[str, str]:
    """The sampler and the kind (a key of :data:`ARM_KINDS`) of an arm's name."""
    for suffix in ARM_KINDS:
        if suffix and name.endswith(suffix):
            return name.removesuffix(suffix), suffix
    return name, ""


def learning_curves_figure(doc: LearningCurves, path: str | os.PathLike[str]) -> Path:
    """Draw the learning curves of a sample-efficiency result and write them to ``path``.

    Parameters
    ----------
    doc : LearningCurves
        The benchmark's result (its ``arms``' curves and its ``references``).
    path : path-like
        The PNG file.

    Returns
    -------
    Path
        The PNG written.
    """
    fig, (ax_mse, ax_cl) = new_figure(1, 2, width=10.0, height=5.4)
    for name, arm in doc.arms.items():
        base, kind = _arm_kind(name)
        rows = arm.curve
        if not rows:
            continue
        n = [r.n_targets for r in rows]
        linestyle, marker, what = ARM_KINDS[kind]
        style = {
            "color": ARM_COLORS.get(base, "#333333"),
            "linestyle": linestyle,
            "marker": marker,
            "markersize": 3,
        }
        label = base + what
        for ax, key in ((ax_mse, "test_mse_ratio"), (ax_cl, "closed_loop_rms_deg")):
            ax.plot(n, [getattr(r, key) for r in rows], label=label, **style)
            # a log axis has no room for an interval that reaches zero: that part is left out
            low = np.array([getattr(r, f"{key}_low") for r in rows], dtype=float)
            low[low <= 0] = np.nan
            ax.fill_between(
                n, low, [getattr(r, f"{key}_high") for r in rows],
                color=style["color"], alpha=0.12, linewidth=0,
            )  # fmt: skip
    ax_mse.axhline(1.5, color="black", linestyle=":", linewidth=1, label="1.5× noise floor")
    target = ax_cl.axhline(0.15, color="black", linestyle=":", linewidth=1, label="0.15° target")
    handles = [target]
    oracle = doc.references.get("oracle")
    if oracle is not None:
        ax_mse.axhline(oracle.test_mse_ratio, color="black", linewidth=0.8,
                       label="oracle (reality's own inverse)")  # fmt: skip
        handles.append(ax_cl.axhline(oracle.closed_loop_rms_deg, color="black", linewidth=0.8,
                                     label="oracle (reality's own inverse)"))  # fmt: skip
    ax_mse.set_yscale("log")
    _cap(ax_mse, doc, RATIO_CAP)
    ax_mse.set_ylabel("test MSE / noise floor")
    ax_mse.set_title("(a) held-out test error")
    ax_cl.set_ylabel("closed-loop RMS error on unseen targets [deg]")
    ax_cl.set_title("(b) closed loop, as the tracker measures")
    for ax in (ax_mse, ax_cl):
        ax.set_xscale("log")
        ax.set_xlabel("measured targets")
    ax_cl.set_yscale("log")
    for ax in (ax_mse, ax_cl):  # plain numbers on the log axes: 16, 32, 100, not 10^1.2
        lo, hi = ax.get_ylim()  # under a decade (a floor-bound curve): ticks close enough
        dense = hi < 10 * lo  # to read, e.g. 1, 1.5, 2, 3
        subs = (1.0, 1.5, 2.0, 3.0, 5.0, 7.0) if dense else (1.0, 2.0, 5.0)
        ax.yaxis.set_major_locator(LogLocator(subs=subs))
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            axis.set_minor_formatter(NullFormatter())
    # the arms' legend under both panels (many arms would hide the curves), the
    # closed-loop panel's own lines in it
    fig.legend(handles=ax_mse.get_legend_handles_labels()[0], loc="outside lower center",
               fontsize=7, ncols=4, handlelength=3.5)  # fmt: skip
    ax_cl.legend(handles=handles, fontsize=7, handlelength=3.5)
    sizes = sorted({r.n_targets for a in doc.arms.values() for r in a.curve})
    ticks: list[int] = []
    for size in sizes:  # the measured sizes on the axis, but none crowding the one before
        if not ticks or size >= 1.15 * ticks[-1]:
            ticks.append(size)
    for ax in (ax_mse, ax_cl):
        ax.set_xticks(ticks)
    mu = doc.reality.tendon_friction_coefficient
    fig.suptitle(f"{doc.model} learning curves (reality: friction μ = {mu:g}), mean and 95 % "
                 f"interval over {doc.seeds_done} seed(s)")  # fmt: skip
    return save(fig, path)
