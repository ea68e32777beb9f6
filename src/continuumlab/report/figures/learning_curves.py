"""Learning curves: accuracy against the number of measured targets, per design of experiment.

Two panels over the number of measured targets (log axis): (a) the held-out
test MSE of the tendon lengths over the noise floor (log scale; 1 is as good as
the measurements allow, the dotted line is the 1.5× target) and (b) the RMS tip
error in closed loop on unseen targets (deg). One colour per sampler (grid,
Sobol', adaptive); solid without the physics prior, dashed with it; the band is
the 95 % interval over the seeds. The curves come from
``benchmarks/sample_efficiency.py --json`` (see ``docs/sample-efficiency.md``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from matplotlib.ticker import NullFormatter, ScalarFormatter

from continuumlab.report.figures.style import new_figure, save

#: Colour of each sampler.
ARM_COLORS = {"grid": "#7f7f7f", "sobol": "#1f77b4", "adaptive": "#d62728"}


def learning_curves_figure(doc: Mapping[str, Any], path: str | os.PathLike[str]) -> Path:
    """Draw the learning curves of a sample-efficiency document and write them to ``path``.

    Parameters
    ----------
    doc : mapping
        The benchmark's JSON: ``arms`` -> name -> ``curve`` (rows with
        ``n_targets``, ``test_mse_ratio`` and ``closed_loop_rms_deg``, each with
        ``_low``/``_high``), plus ``seeds`` and ``model``.
    path : path-like
        The PNG file.

    Returns
    -------
    Path
        The PNG written.
    """
    fig, (ax_mse, ax_cl) = new_figure(1, 2, width=10.0, height=4.0)
    for name, arm in doc.get("arms", {}).items():
        base = name.removesuffix("_prior")
        prior = name.endswith("_prior")
        rows = arm.get("curve", [])
        if not rows:
            continue
        n = [r["n_targets"] for r in rows]
        style = {
            "color": ARM_COLORS.get(base, "#333333"),
            "linestyle": "--" if prior else "-",
            "marker": "o",
            "markersize": 3,
        }
        label = f"{base} + prior" if prior else base
        for ax, key in ((ax_mse, "test_mse_ratio"), (ax_cl, "closed_loop_rms_deg")):
            ax.plot(n, [r[key] for r in rows], label=label, **style)
            ax.fill_between(
                n, [r[f"{key}_low"] for r in rows], [r[f"{key}_high"] for r in rows],
                color=style["color"], alpha=0.12, linewidth=0,
            )  # fmt: skip
    ax_mse.axhline(1.5, color="black", linestyle=":", linewidth=1, label="1.5× noise floor")
    ax_mse.set_yscale("log")
    ax_mse.set_ylabel("test MSE / noise floor")
    ax_mse.set_title("(a) held-out test error")
    target = ax_cl.axhline(0.15, color="black", linestyle=":", linewidth=1, label="0.15° target")
    ax_cl.set_ylabel("closed-loop RMS error on unseen targets [deg]")
    ax_cl.set_title("(b) closed loop")
    for ax in (ax_mse, ax_cl):
        ax.set_xscale("log")
        ax.set_xlabel("measured targets")
    ax_cl.set_yscale("log")
    for ax in (ax_mse, ax_cl):  # plain numbers on the log axes: 16, 32, 100, not 10^1.2
        for axis in (ax.xaxis, ax.yaxis):
            axis.set_major_formatter(ScalarFormatter())
            axis.set_minor_formatter(NullFormatter())
    ax_mse.legend(fontsize=8, ncols=2)
    ax_cl.legend(handles=[target], fontsize=8)
    sizes = sorted(
        {r["n_targets"] for a in doc.get("arms", {}).values() for r in a.get("curve", [])}
    )
    for ax in (ax_mse, ax_cl):  # the measured sizes themselves on the axis
        ax.set_xticks(sizes if len(sizes) <= 8 else sizes[:: max(len(sizes) // 8, 1)])
    seeds = doc.get("seeds_done", doc.get("seeds", "?"))
    fig.suptitle(f"{doc.get('model', 'model')} learning curves, mean and 95 % interval over "
                 f"{seeds} seed(s)")  # fmt: skip
    return save(fig, path)
