"""A run's reads of its saved fits: once per process (load_model_once) against once per stage.

Identify, closed loop, the animation's best controller and the report's surfaces
each read the benchmark's final fits: four reads of every model before
(:func:`continuumlab.models.zoo.load_model`), one now (:func:`load_model_once`).
Both ways on the same folder in one process (``DIR/benchmark/models`` of a finished
run); reports the seconds, the ratio, whether the predictions agree, and the
load average at start and end (the machine is shared: the ratio is the figure).

Usage: ``python benchmarks/model_loads.py DIR [--reads 4] [--json PATH]``
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

from continuumlab.models import zoo


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path, help="a finished run folder (DIR)")
    ap.add_argument("--reads", type=int, default=4, help="stages that read the fits")
    ap.add_argument("--json")
    args = ap.parse_args()
    folder = args.run / "benchmark" / "models"
    names = sorted({p.stem for p in folder.iterdir() if p.suffix in (".skops", ".json")})
    load_start = os.getloadavg()
    t0 = time.perf_counter()
    for _ in range(args.reads):
        before = {n: zoo.load_model(folder / n) for n in names}
    per_stage = time.perf_counter() - t0
    t0 = time.perf_counter()
    for _ in range(args.reads):
        now = {n: zoo.load_model_once(folder / n) for n in names}
    once = time.perf_counter() - t0
    X = np.random.default_rng(0).uniform(-40, 40, (50, 2))

    def predict(m: Any) -> np.ndarray:
        window = int(m.get_params().get("window", 1) or 1)  # RNN: a history of held targets
        return np.asarray(m.predict(np.tile(X, (1, window))))

    same = all(np.array_equal(predict(before[n]), predict(now[n])) for n in names)
    results = {
        "models": names,
        "reads": args.reads,
        "per_stage_s": per_stage,
        "once_s": once,
        "ratio": per_stage / once,
        "same_predictions": bool(same),
        "load_start": load_start,
        "load_end": os.getloadavg(),
    }
    print(
        f"{len(names)} saved fits read by {args.reads} stages: {once:.1f} s once per run vs "
        f"{per_stage:.1f} s once per stage: {results['ratio']:.2f}x; same predictions: {same}; "
        f"load {load_start} -> {results['load_end']}"
    )
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
