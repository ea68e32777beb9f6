"""Figures of the identification: surfaces L1, L2, L3 over (α, β), and accuracy.

As the paper's two surface figures: the original (baseline) transfer function's
L1..L3 over yaw and pitch, the best identified function's, and their difference
(masked to the reachable domain, where the identified function was fitted).
Beside them, the held-out MSE of every identified function against the noise floor.
Every figure is written as PNG and SVG.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from continuumlab.controllers.decoupled import DecoupledTransferFunction
from continuumlab.identify.identification import Identification
from continuumlab.io import atomic_path
from continuumlab.report.figures.style import COLORS, compact_png, new_figure, vectors_wanted
from continuumlab.report.writing import FileJob, write_files

__all__ = ["surface_figure", "test_mse_figure", "write_identify_figures"]


def save_both(fig: Any, stem: str | os.PathLike[str]) -> list[Path]:
    """Write ``fig`` as ``stem.png`` and ``stem.svg`` (atomically) and close it.

    Inside :func:`~continuumlab.report.figures.style.raster_only`: the PNG only.
    """
    import matplotlib.pyplot as plt

    written = []
    try:
        for suffix in (".png", ".svg") if vectors_wanted() else (".png",):
            path = Path(stem).with_suffix(suffix)
            with atomic_path(path) as tmp:
                if suffix == ".png":  # a palette PNG, as every figure's (style.compact_png)
                    tmp.write_bytes(compact_png(fig))
                else:
                    fig.savefig(tmp)
            written.append(path)
    finally:
        plt.close(fig)
    return written


def _grid(step: float = 3.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    a = np.arange(-90.0, 90.0 + 1e-9, step)
    A, B = np.meshgrid(a, a, indexing="ij")
    return A, B, np.column_stack([A.ravel(), B.ravel()])


def _inside(points: np.ndarray, hull: list | None) -> np.ndarray:
    if not hull:
        return np.ones(len(points), bool)
    from scipy.spatial import Delaunay

    return Delaunay(np.asarray(hull, float)).find_simplex(points, tol=1e-9) >= 0


def _azimuth(A: np.ndarray, B: np.ndarray, Z: np.ndarray) -> float:
    """A view 45° off the surface's mean slope, so that no plane is seen edge-on."""
    ok = np.isfinite(Z)
    if ok.sum() < 3:
        return -60.0
    M = np.column_stack([A[ok], B[ok], np.ones(int(ok.sum()))])
    (ga, gb, _), *_ = np.linalg.lstsq(M, Z[ok], rcond=None)
    if np.hypot(ga, gb) < 1e-12:
        return -60.0
    return float(np.degrees(np.arctan2(gb, ga)) - 135.0)


def surface_figure(
    values: np.ndarray,
    A: np.ndarray,
    B: np.ndarray,
    stem: str | os.PathLike[str],
    *,
    title: str,
    outputs: tuple[str, ...] = ("L1", "L2", "L3"),
    zlabel: str = "mm",
    cmap: str = "viridis",
) -> list[Path]:
    """One 3D surface per output over (α, β); ``values`` has shape (n_a, n_b, n_outputs)."""
    import matplotlib.pyplot as plt

    k = values.shape[-1]
    fig = plt.figure(figsize=(4.6 * k, 4.4), layout="constrained")
    for j in range(k):
        ax = fig.add_subplot(1, k, j + 1, projection="3d")
        Z = np.ma.masked_invalid(values[..., j])
        ax.plot_surface(A, B, Z, cmap=cmap, linewidth=0, antialiased=True)
        ax.set_xlabel("yaw α [deg]")
        ax.set_ylabel("pitch β [deg]")
        ax.set_zlabel(f"{outputs[j]} [{zlabel}]")
        ax.set_title(f"({'abcdefgh'[j]}) {outputs[j]}")
        ax.view_init(elev=28, azim=_azimuth(A, B, values[..., j]))
        ax.set_box_aspect(None, zoom=0.85)  # room for the axis labels
    fig.suptitle(title)
    return save_both(fig, stem)


def test_mse_figure(ident: Identification, stem: str | os.PathLike[str]) -> list[Path]:
    """Held-out MSE of every identified function, as a multiple of the noise floor."""
    keys = list(ident.functions)
    floor = ident.noise_floor_mse
    vals = np.array([ident.reports[k].test_mse for k in keys])
    ratio = vals / floor if floor else vals
    model = [ident.reports[k].model_test_mse for k in keys]
    fig, ax = new_figure(width=7.5, height=4.2)
    x = np.arange(len(keys))
    ax.bar(x - 0.2, ratio, 0.4, color=COLORS["predicted"], label="identified polynomial")
    mratio = [np.nan if m is None else (m / floor if floor else m) for m in model]
    ax.bar(x + 0.2, mratio, 0.4, color=COLORS["actual"], label="its source model")
    if floor:
        ax.axhline(1.0, color="k", lw=1, ls="--", label="noise floor")
        ax.axhline(1.5, color="k", lw=0.8, ls=":", label="1.5 × noise floor")
    ax.set_yscale("log")
    top = np.nanmax(np.concatenate([ratio, np.asarray(mratio, dtype=float)]))
    ax.set_ylim(top=top * 40)  # room for the legend above the bars
    ax.set_xticks(x, [ident.functions[k].name for k in keys], rotation=35, ha="right")
    ax.set_ylabel("held-out MSE / noise floor" if floor else "held-out MSE [mm²]")
    ax.set_title("Identified functions on the benchmark's held-out targets")
    ax.legend(loc="upper left", ncols=2)
    return save_both(fig, stem)


def write_identify_figures(
    ident: Identification,
    out_dir: str | os.PathLike[str],
    *,
    step_deg: float = 3.0,
    baseline: Callable[[np.ndarray], np.ndarray] | None = None,
    workers: int = 1,
) -> list[Path]:
    """Write every identification figure (PNG and SVG) into ``out_dir``.

    ``surfaces_baseline``, ``surfaces_best`` (the best paper-form function),
    ``surfaces_compact`` (when made), ``surfaces_difference`` (best − baseline,
    inside the reachable domain) and ``test_mse``. ``step_deg``: the surfaces' grid step.
    ``baseline``: the robot's baseline controller (default the paper's law); a
    robot of another tendon count without one gets no baseline surfaces.
    ``workers``: processes drawing them (:func:`continuumlab.report.writing.write_files`;
    the same bytes as 1).

    Returns
    -------
    list of Path
    """
    out = Path(out_dir)
    A, B, P = _grid(step_deg)
    shape = (*A.shape, -1)
    inside = _inside(P, ident.info.get("reachable_hull_deg"))
    best = ident.functions[ident.best]
    law = baseline or DecoupledTransferFunction()
    base = np.asarray(law(P), dtype=float)
    has_baseline = base.shape[1] == len(best.outputs)
    jobs: list[FileJob] = []

    def add(write: Callable[..., list[Path]], *args: Any, **kwargs: Any) -> None:
        jobs.append(FileJob(write, args, kwargs))

    if has_baseline:
        add(
            surface_figure,
            base.reshape(shape),
            A,
            B,
            out / "surfaces_baseline",
            title="Original (baseline) transfer function: L = decoupled law of α, β",
            outputs=tuple(f"L{j + 1}" for j in range(base.shape[1])),
        )
    add(
        surface_figure,
        np.where(inside[:, None], best(P), np.nan).reshape(shape),
        A,
        B,
        out / "surfaces_best",
        title=f"{best.name}: the paper-form function with the lowest test MSE (reachable domain)",
        outputs=best.outputs,
    )
    # The compact of the first model (the leaderboard's order); which compact is the
    # controller to use is decided in closed loop.
    compact = next(iter(ident.compacts.values()), None)
    if compact is not None:
        comp = ident.functions[compact]
        add(
            surface_figure,
            np.where(inside[:, None], comp(P), np.nan).reshape(shape),
            A,
            B,
            out / "surfaces_compact",
            title=f"Compact controller {comp.name}, degree {comp.degree} (reachable domain)",
            outputs=comp.outputs,
        )
    if has_baseline:
        diff = np.where(inside[:, None], best(P) - base, np.nan)
        add(
            surface_figure,
            diff.reshape(shape),
            A,
            B,
            out / "surfaces_difference",
            title=f"Difference {best.name} − baseline (what the identification adds)",
            outputs=tuple(f"Δ{o}" for o in best.outputs),
            cmap="coolwarm",
        )
    add(test_mse_figure, ident, out / "test_mse")
    return write_files(jobs, workers=workers)
