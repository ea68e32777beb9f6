"""Figures of the closed loop: before and after, error against target, refinement.

``before_after``
    The paper's "before and after training": the robot's shape for several
    targets, driven by the original (baseline) function and by the best
    controller, with the target directions drawn (dashed, from the exact
    solve's tip) beside where the tip actually points (solid).
``error_vs_angle``
    Tip-angle error along the paper's yaw and pitch sweeps, baseline vs best
    (on-grid: the sweeps are training targets).
``error_vs_bend``
    RMS tip-angle error on the unseen targets against the total bend
    sqrt(α² + β²): baseline, best, the best raw model and its compact controller.
``errors``
    RMS (mean over the draws, with its 95 % interval) and max tip-angle error of
    every controller over the reachable unseen targets.
``refinement``
    RMS error after each refinement round.
Every figure is written as PNG and SVG.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from continuumlab.experiments.closed_loop import ClosedLoopResult, tip_axis
from continuumlab.report.figures.identify import save_both
from continuumlab.report.figures.style import COLORS, new_figure
from continuumlab.report.writing import FileJob, write_files

__all__ = [
    "before_after_figure",
    "error_vs_angle_figure",
    "error_vs_bend_figure",
    "errors_figure",
    "refinement_figure",
    "write_closed_loop_figures",
]

#: Targets shown in the before/after figure (deg): along both sweeps and off-axis.
SHOWN_TARGETS = ((-60.0, 0.0), (-30.0, 0.0), (30.0, 0.0), (60.0, 0.0), (0.0, -60.0), (0.0, 60.0))


def _pick(result: ClosedLoopResult, wanted=SHOWN_TARGETS) -> list[int]:
    """The unseen targets nearest to ``wanted`` (on-grid ones only when there are none)."""
    T = result.targets.targets
    reach = result.reference.reachable & result.targets.scored
    idx = []
    for t in wanted:
        d = np.hypot(*(T - np.asarray(t)).T)
        d[~reach] = np.inf
        k = int(np.argmin(d))
        if np.isfinite(d[k]) and k not in idx:
            idx.append(k)
    return idx


def before_after_figure(result: ClosedLoopResult, stem: str | os.PathLike[str]) -> list[Path]:
    """Robot shapes for several targets, baseline vs best, with target directions."""
    import matplotlib as mpl
    import matplotlib.pyplot as plt

    best = result.info.get("backbones_of", {}).get("best", result.best)
    names = [n for n in ("baseline", best) if n in result.backbones]
    idx = _pick(result)
    T = result.targets.targets
    ref_tip = result.reference.tip_mm
    frame = result.per_target
    cmap = mpl.colormaps["tab10"]
    fig = plt.figure(figsize=(6.2 * len(names), 5.6), layout="constrained")
    span = np.abs(np.concatenate([result.backbones[n][idx].reshape(-1, 3) for n in names])).max()
    arrow = 0.15 * span
    for p, name in enumerate(names):
        ax = fig.add_subplot(1, len(names), p + 1, projection="3d")
        rows = frame[frame["controller"] == name].reset_index(drop=True)
        for c, k in enumerate(idx):
            color = cmap(c % 10)
            bb = result.backbones[name][k]
            ax.plot(bb[:, 0], bb[:, 1], bb[:, 2], color=color, lw=2)
            reached = rows.loc[k, ["reached_alpha", "reached_beta"]].to_numpy(float)
            tip = bb[-1]
            ax.quiver(*ref_tip[k], *(arrow * tip_axis(T[k])[0]), color=color, ls="--", lw=1.2)
            ax.quiver(*tip, *(arrow * tip_axis(reached)[0]), color=color, lw=0.9)
            ax.scatter(*tip, color=color, marker="o", s=14)
            ax.scatter(*ref_tip[k], color=color, marker="x", s=30)
            error = rows["error_deg"].to_numpy(float)[k]
            label = f"({T[k, 0]:.1f}°, {T[k, 1]:.1f}°): error {error:.2f}°"
            ax.plot([], [], color=color, label=label)
        ax.plot([], [], "k--", lw=1.2, label="target direction (at the exact tip ×)")
        ax.plot([], [], "k-", lw=0.9, marker="o", ms=3, label="actual tip (•) and its direction")
        score = result.score(name)
        which = "original (baseline)" if name == "baseline" else f"best: {name}"
        ax.set_title(f"({'ab'[p]}) {which}, RMS {score.rms_error_deg:.3g}° on unseen targets")
        ax.set_xlabel("x [mm]")
        ax.set_ylabel("y [mm]")
        ax.set_zlabel("z [mm]")
        lim = span + arrow
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_zlim(0, lim)
        ax.view_init(elev=20, azim=-70)
        ax.legend(loc="upper left", fontsize=7.5)
    fig.suptitle(
        "Before and after: the robot driven by the original and by the best controller "
        "(unseen targets near the directions shown)"
    )
    return save_both(fig, stem)


def error_vs_angle_figure(result: ClosedLoopResult, stem: str | os.PathLike[str]) -> list[Path]:
    """Tip-angle error along the yaw and pitch sweeps, baseline vs best."""
    frame = result.per_target
    fig, axes = new_figure(1, 2, width=11, height=4.2, sharey=True)
    names = [n for n in dict.fromkeys(["baseline", result.best]) if n in set(frame["controller"])]
    styles = {"baseline": (COLORS["desired"], "o--"), result.best: (COLORS["actual"], "s-")}
    for ax, (sweep, col, sym) in zip(
        axes, [("yaw sweep", "target_alpha", "α"), ("pitch sweep", "target_beta", "β")], strict=True
    ):
        for name in names:
            rows = frame[(frame["controller"] == name) & (frame["set"] == sweep)]
            color, fmt = styles[name]
            ok = rows["reachable"].to_numpy(bool)
            ax.plot(rows[col][ok], rows["error_deg"][ok], fmt, color=color, ms=4, label=name)
            if (~ok).any():
                ax.plot(rows[col][~ok], rows["error_deg"][~ok], "x", color=color, ms=6)
        ax.set_yscale("log")
        ax.set_xlabel(f"target {sym} [deg] ({sweep}; the other angle 0)")
        ax.set_title(f"({'ab'[axes.tolist().index(ax)]}) {sweep}")
    axes[0].set_ylabel("tip-angle error [deg]")
    axes[0].plot([], [], "kx", label="unreachable target")
    axes[0].legend()
    fig.suptitle(
        "Closed-loop tip-angle error along the paper's sweeps (on-grid: training targets, "
        "not scored)"
    )
    return save_both(fig, stem)


def errors_figure(result: ClosedLoopResult, stem: str | os.PathLike[str]) -> list[Path]:
    """RMS (with its 95 % interval over the draws) and max tip-angle error of every
    controller, over the reachable unseen targets."""
    scores = sorted(result.scores, key=lambda s: s.rms_error_deg)
    fig, ax = new_figure(width=7.5, height=0.32 * len(scores) + 1.6)
    y = np.arange(len(scores))
    rms = np.array([s.rms_error_deg for s in scores])
    low = np.array([s.rms_ci95_low_deg for s in scores])
    high = np.array([s.rms_ci95_high_deg for s in scores])
    spread = np.where(np.isfinite(low), [np.maximum(rms - low, 0), np.maximum(high - rms, 0)], 0)
    ax.barh(y + 0.2, [s.max_error_deg for s in scores], 0.4, color=COLORS["error"], label="max")
    ax.barh(y - 0.2, rms, 0.4, color=COLORS["actual"], label="RMS (mean of the draws)")
    ax.errorbar(rms, y - 0.2, xerr=spread, fmt="none", ecolor="k", capsize=2, label="95 % interval")
    ax.set_yticks(y, [s.name + ("" if s.within_budget else " *") for s in scores])
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel("tip-angle error over the reachable unseen targets [deg]")
    first = scores[0] if scores else None
    what = f"{first.n_reachable} reachable unseen targets, {first.n_draws} draws" if first else ""
    ax.set_title(f"Closed loop, {what} (* over the operation budget)")
    ax.legend(loc="upper right")
    return save_both(fig, stem)


def error_vs_bend_figure(result: ClosedLoopResult, stem: str | os.PathLike[str]) -> list[Path]:
    """RMS tip-angle error on the unseen targets against the total bend sqrt(α² + β²)."""
    bend = result.by_bend()
    wanted = ["baseline", result.best, result.best_model, result.compact]
    names = [n for n in dict.fromkeys(wanted) if n is not None and n in set(bend["controller"])]
    fig, ax = new_figure(width=7.2, height=4.2)
    for c, name in enumerate(names):
        rows = bend[(bend["controller"] == name) & (bend["n_reachable"] > 0)]
        hi = np.minimum(rows["bend_to_deg"].to_numpy(float), 120.0)
        mid = 0.5 * (rows["bend_from_deg"].to_numpy(float) + hi)
        ax.plot(mid, rows["rms_error_deg"], "o-", color=f"C{c}", label=name)
    edges = sorted(set(bend["bend_from_deg"]) | {min(120.0, float(bend["bend_to_deg"].max()))})
    ax.set_xticks(edges)
    ax.set_yscale("log")
    ax.set_xlabel("total bend √(α² + β²) of the target [deg] (bins between the ticks)")
    ax.set_ylabel("RMS tip-angle error [deg]")
    ax.set_title("Closed-loop error on unseen targets against the total bend")
    ax.legend()
    return save_both(fig, stem)


def refinement_figure(result: ClosedLoopResult, stem: str | os.PathLike[str]) -> list[Path]:
    """RMS (and max) tip-angle error after each refinement round."""
    import matplotlib as mpl

    fig, ax = new_figure(width=6.4, height=4.0)
    for c, (name, rounds) in enumerate(result.refinement.items()):
        k = [r["round"] for r in rounds]
        color = f"C{c}"
        ax.plot(k, [r["rms_error_deg"] for r in rounds], "o-", color=color, label=f"{name} RMS")
        ax.plot(k, [r["max_error_deg"] for r in rounds], "^:", color=color, label=f"{name} max")
    ax.set_yscale("log")
    ax.xaxis.set_major_locator(mpl.ticker.MaxNLocator(integer=True))
    ax.set_xlabel("refinement round (0 = as identified)")
    ax.set_ylabel("tip-angle error [deg]")
    ax.set_title("Iterative refinement from measured tip angles")
    ax.legend()
    return save_both(fig, stem)


def write_closed_loop_figures(
    result: ClosedLoopResult, out_dir: str | os.PathLike[str], *, workers: int = 1
) -> list[Path]:
    """Write every closed-loop figure (PNG and SVG) into ``out_dir``.

    ``workers``: processes drawing them (:func:`continuumlab.report.writing.write_files`;
    the same bytes as 1).
    """
    out = Path(out_dir)
    jobs = []
    if result.backbones:
        jobs.append(FileJob(before_after_figure, (result, out / "before_after")))
    jobs.append(FileJob(error_vs_angle_figure, (result, out / "error_vs_angle")))
    jobs.append(FileJob(errors_figure, (result, out / "errors")))
    jobs.append(FileJob(error_vs_bend_figure, (result, out / "error_vs_bend")))
    if result.refinement:
        jobs.append(FileJob(refinement_figure, (result, out / "refinement")))
    return write_files(jobs, workers=workers)
