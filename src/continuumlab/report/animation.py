"""An animated GIF of the robot executing the validation sweep, two controllers side by side.

Each frame shows the backbone of the robot under each controller at the same
instant of the sweep (same targets, same holds), the path its tip has traced so
far, and the target and the reached angles. Frames are drawn with matplotlib
and written with Pillow; the file is small enough to embed in the report.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

#: Most frames of the GIF (the sweep is sampled evenly in time).
MAX_FRAMES = 60
#: Seconds each frame is shown (the sweep plays faster than real time).
FRAME_S = 0.15


def write_sweep_animation(
    left: Any,
    right: Any,
    path: str | os.PathLike[str],
    *,
    labels: tuple[str, str] = ("baseline", "best"),
    max_frames: int = MAX_FRAMES,
    blit: bool = True,
) -> Path:
    """Write the side-by-side GIF of two sweeps of the same robot.

    Parameters
    ----------
    left, right : SegmentSweep
        Sweeps with the same targets and holds (from
        :func:`continuumlab.experiments.sweep.sweep`), e.g. under the paper's
        baseline and under the best model.
    path : path-like
        The ``.gif`` to write (atomically).
    labels : (str, str)
        Panel titles.
    max_frames : int
        Most frames; the motion is sampled evenly in time.
    blit : bool
        Draw the fixed axes once and only the moving parts per frame (default);
        False draws every frame whole (slower, the same pixels: the check of the
        fast path).

    Returns
    -------
    Path
    """
    import matplotlib.pyplot as plt
    from PIL import Image

    from continuumlab.io import atomic_path

    runs = (left, right)
    k = min(len(r.trajectory.t) for r in runs)
    picks = np.unique(np.linspace(0, k - 1, max(2, min(max_frames, k))).round().astype(int))
    shapes = [np.asarray(r.trajectory.backbone_mm)[:k] for r in runs]
    pts = np.concatenate([s.reshape(-1, 3) for s in shapes])
    span = float(np.max(np.ptp(pts, axis=0))) or 1.0
    centre = (pts.max(axis=0) + pts.min(axis=0)) / 2

    from matplotlib.backends.backend_agg import FigureCanvasAgg

    fig = plt.figure(figsize=(8.0, 4.2), dpi=80)
    canvas = FigureCanvasAgg(fig)  # frames are read back as pixels
    axes, lines, trails, texts = [], [], [], []
    for j, label in enumerate(labels):
        ax = fig.add_subplot(1, 2, j + 1, projection="3d")
        for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
            setter(c - span / 2, c + span / 2)
        ax.set_xlabel("x [mm]", fontsize=8, labelpad=-6)
        ax.set_ylabel("y [mm]", fontsize=8, labelpad=-6)
        ax.set_zlabel("z [mm]", fontsize=8, labelpad=-6)
        ax.tick_params(labelsize=6, pad=-2)
        ax.set_title(label, fontsize=10)
        ax.view_init(elev=20, azim=-60)
        # animated: left out of the full draw, drawn on the saved background per frame
        (line,) = ax.plot([], [], [], "o-", color="#1f77b4", lw=2.2, ms=2.5, animated=True)
        (trail,) = ax.plot([], [], [], "-", color="#d62728", lw=0.8, alpha=0.7, animated=True)
        axes.append(ax)
        lines.append(line)
        trails.append(trail)
        texts.append(ax.text2D(0.02, 0.02, "", transform=ax.transAxes, fontsize=8, animated=True))
    header = fig.suptitle("", fontsize=10, animated=True)
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.86, wspace=0.02)
    # The axes, panes and ticks never change (fixed limits and view): draw them once
    # and blit the moving parts over a copy of them, instead of laying out every
    # tick label of both 3-D axes again for each frame (most of a frame's time).
    # The 3-D projection the lines use is the axes' own, set by that first draw.
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    moving = [*lines, *trails, *texts, header]

    frames = []
    for i in picks:
        for j, run in enumerate(runs):
            traj = run.trajectory
            b = shapes[j][i]
            lines[j].set_data_3d(b[:, 0], b[:, 1], b[:, 2])
            tip = shapes[j][: i + 1, -1]
            trails[j].set_data_3d(tip[:, 0], tip[:, 1], tip[:, 2])
            texts[j].set_text(f"reached α = {traj.alpha[i]:.1f}°, β = {traj.beta[i]:.1f}°")
        traj = runs[0].trajectory
        target = runs[0].targets[int(traj.command_index[i])]
        header.set_text(
            f"N = {runs[0].segments}, validation sweep: t = {traj.t[i]:.1f} s, "
            f"target α = {target[0]:.0f}°, β = {target[1]:.0f}°"
        )
        if blit:
            canvas.restore_region(background)
            for artist in moving:
                fig.draw_artist(artist)
        else:
            for artist in moving:
                artist.set_animated(False)
            canvas.draw()
        rgba = np.asarray(canvas.buffer_rgba())
        frames.append(Image.fromarray(rgba[..., :3]).quantize(colors=64, dither=Image.Dither.NONE))
    plt.close(fig)
    final = Path(path)
    with atomic_path(final) as tmp:
        frames[0].save(
            tmp,
            format="GIF",
            save_all=True,
            append_images=frames[1:],
            duration=int(FRAME_S * 1000),
            loop=0,
            optimize=True,
        )
    return final
