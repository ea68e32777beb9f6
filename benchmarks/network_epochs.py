"""What fewer epochs, or an early stop on a plateau, cost the networks on one dataset.

Runs :func:`continuumlab.evaluate.benchmark.benchmark` once (one split, one set of
seeds, 5-fold CV by target and the held-out test share) on a zoo of the two
networks at their defaults and in the variants below, side by side, and
reports for each variant the epochs its final fit trained, the seconds of its
six fits (one thread each), its held-out test MSE and CV MSE, and their change
against the default of the same network, with the default's CV spread beside
it, plus the load average at the start and the end (the machine is shared).

Usage::

    python benchmarks/network_epochs.py --data RUN/data.parquet [--workers 2] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

#: Variant name -> (network, keywords of make_model). "BNN" and "RNN" are the settings of
#: 55fd042 (before issue 22's second session), spelled out: the base of every change.
VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "BNN": ("BNN", {"max_epochs": 600, "patience": 300, "min_delta": 0.0}),
    "BNN half epochs": ("BNN", {"max_epochs": 300, "patience": 150, "min_delta": 0.0}),
    "BNN plateau stop": ("BNN", {"max_epochs": 600, "patience": 100, "min_delta": 0.01}),
    "RNN": ("RNN", {"max_epochs": 500, "patience": 150, "min_delta": 0.0}),
    "RNN half epochs": ("RNN", {"max_epochs": 250, "patience": 75, "min_delta": 0.0}),
    "RNN plateau stop": ("RNN", {"max_epochs": 500, "patience": 50, "min_delta": 0.005}),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, help="a dataset (e.g. a seeded run's data.parquet)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json")
    args = ap.parse_args()

    from continuumlab.data.dataset import Dataset
    from continuumlab.evaluate.benchmark import benchmark
    from continuumlab.models.zoo import make_model

    data = Dataset.load(args.data)
    zoo = {name: make_model(net, args.seed, **kw) for name, (net, kw) in VARIANTS.items()}
    load_start = os.getloadavg()
    board = benchmark(data, zoo, seed=args.seed, workers=args.workers, progress=False)
    load_end = os.getloadavg()
    folds = int(board.info["folds"])
    rows = {row["model"]: row for row in board.rows}
    variants = {}
    for name, (net, kw) in VARIANTS.items():
        row, base = rows[name], rows[net]
        variants[name] = {
            "network": net,
            "settings": kw,
            "epochs": len(board.histories[name]["epoch"]),
            "fits_s": float(row["fit_seconds"]) + folds * float(row["cv_fit_seconds"]),
            "test_mse": float(row["mse"]),
            "cv_mse": float(row["cv_mse"]),
            "cv_mse_std": float(row["cv_mse_std"]),
            "test_mse_change": float(row["mse"]) / float(base["mse"]) - 1.0,
            "cv_mse_change": float(row["cv_mse"]) / float(base["cv_mse"]) - 1.0,
            "within_default_spread": bool(
                abs(float(row["mse"]) - float(base["mse"])) <= float(base["cv_mse_std"])
            ),
        }
        v = variants[name]
        print(
            f"{name:18} {v['epochs']:4d} epochs  {v['fits_s']:6.1f} s  test MSE "
            f"{v['test_mse']:.4f} ({v['test_mse_change']:+.0%})  CV {v['cv_mse']:.4f} "
            f"({v['cv_mse_change']:+.0%})"
        )
    results = {
        "data": str(args.data),
        "n_usable": int(board.info["n_usable"]),
        "folds": folds,
        "workers": args.workers,
        "variants": variants,
        "load_start": list(load_start),
        "load_end": list(load_end),
    }
    print(f"load {load_start} -> {load_end}")
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
