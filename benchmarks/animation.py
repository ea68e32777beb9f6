"""The sweep GIF's frames: blitted over axes drawn once, against every frame drawn whole.

Both ways in one process, alternating (``--rounds`` times), on two sweeps of a
planar arc bending through the view (the shape of the run's animation: two 3-D
panels, ``--frames`` frames). Reports the seconds of each (best of the rounds),
the ratio, whether every frame has the same pixels, and the load average at
start and end: the machine is shared, so the ratio is the figure, not the seconds.

Usage: ``python benchmarks/animation.py [--frames 60] [--rounds 2] [--json PATH]``
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
import types
from pathlib import Path

import numpy as np
from PIL import Image

from continuumlab.report.animation import MAX_FRAMES, write_sweep_animation


def _arc(radius_mm: float, angle_rad: float, n: int) -> np.ndarray:
    s = np.linspace(0.0, angle_rad, n)
    return np.column_stack([radius_mm * (1 - np.cos(s)), np.zeros(n), radius_mm * np.sin(s)])


def _sweep(frames: int, bend_deg: float) -> types.SimpleNamespace:
    """A stand-in for a SegmentSweep: a 200 mm arc bending to ``bend_deg`` over the frames."""
    shapes = np.stack(
        [_arc(200.0, math.radians(bend_deg) * (i + 1) / frames, 11) for i in range(frames)]
    )
    traj = types.SimpleNamespace(
        t=np.linspace(0, 1, frames),
        alpha=np.linspace(0, bend_deg, frames),
        beta=np.zeros(frames),
        command_index=np.zeros(frames, dtype=int),
        backbone_mm=shapes,
    )
    return types.SimpleNamespace(segments=1, targets=np.array([[bend_deg, 0.0]]), trajectory=traj)


def _pixels(path: Path) -> list[np.ndarray]:
    with Image.open(path) as im:
        out = []
        for k in range(im.n_frames):
            im.seek(k)
            out.append(np.asarray(im.convert("RGB")))
        return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=MAX_FRAMES)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--json")
    args = ap.parse_args()
    load_start = os.getloadavg()
    runs = (_sweep(args.frames, 30.0), _sweep(args.frames, 60.0))
    seconds: dict[str, list[float]] = {"blit": [], "whole": []}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.rounds):
            for label in ("whole", "blit"):
                t0 = time.perf_counter()
                write_sweep_animation(
                    *runs, Path(tmp) / f"{label}.gif", max_frames=args.frames, blit=label == "blit"
                )
                seconds[label].append(time.perf_counter() - t0)
        a, b = _pixels(Path(tmp) / "blit.gif"), _pixels(Path(tmp) / "whole.gif")
        same = len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    best = {k: min(v) for k, v in seconds.items()}
    results = {
        "frames": args.frames,
        "rounds": args.rounds,
        "seconds": seconds,
        "blit_s": best["blit"],
        "whole_s": best["whole"],
        "ratio": best["whole"] / best["blit"],
        "same_pixels": bool(same),
        "load_start": load_start,
        "load_end": os.getloadavg(),
    }
    print(
        f"sweep GIF, {args.frames} frames: {best['blit']:.1f} s blitted vs {best['whole']:.1f} s "
        f"drawn whole: {results['ratio']:.2f}x faster; same pixels: {same}; "
        f"load {load_start} -> {results['load_end']}"
    )
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
