"""A subset of the tests, serial against pytest-xdist (``make test``'s ``-n 2 --dist loadscope``).

Runs the subset both ways, one after the other, in fresh pytest processes with
the thread caps of ``make test``; reports the wall seconds of each, the ratio,
both exit codes, and the load average at start and end of each (the machine is
shared: the ratio is the figure, and a loaded machine lowers it).

Usage: ``python benchmarks/test_suite.py [PATHS ...] [--workers 2] [--json PATH]``
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

#: Several modules with module fixtures of their own, no single module dominating.
DEFAULT = ["tests/identify", "tests/controllers", "tests/experiments"]


def _pytest(paths: list[str], extra: list[str]) -> dict:
    root = Path(__file__).resolve().parent.parent
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", MPLBACKEND="Agg")
    env["PYTHONPATH"] = str(root / "src")
    load_start = os.getloadavg()
    t0 = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "pytest", *paths, "-q", "-p", "no:cacheprovider", *extra],
        cwd=root,
        env=env,
        capture_output=True,
        text=True,
    )
    return {
        "wall_s": time.perf_counter() - t0,
        "returncode": done.returncode,
        "summary": done.stdout.strip().splitlines()[-1] if done.stdout.strip() else "",
        "load_start": load_start,
        "load_end": os.getloadavg(),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="*", default=DEFAULT)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json")
    args = ap.parse_args()
    serial = _pytest(args.paths, [])
    xdist = _pytest(args.paths, ["-n", str(args.workers), "--dist", "loadscope"])
    results = {
        "paths": args.paths,
        "workers": args.workers,
        "serial": serial,
        "xdist": xdist,
        "ratio": serial["wall_s"] / xdist["wall_s"],
    }
    print(
        f"{' '.join(args.paths)}: serial {serial['wall_s']:.0f} s, -n {args.workers} "
        f"{xdist['wall_s']:.0f} s: {results['ratio']:.2f}x; load {serial['load_start']} -> "
        f"{xdist['load_end']}"
    )
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
