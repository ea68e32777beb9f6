"""A subset of the tests as they were and as they are, one after the other in one run.

The old configuration is the tests of a reference commit (default ``f8676d5``, before
issue 22's test work: subprocess refusals, ``--dist loadscope``); the new one is this
checkout's tests with ``make test``'s ``--dist loadgroup`` (tests/xdist_schedule.py).
Both run the same package (this checkout's ``src``) in fresh pytest processes with
``make test``'s thread caps and 2 workers. For each: wall seconds, the CPU seconds of
pytest and every process it waited for (``RUSAGE_CHILDREN``: what a busy machine does
not inflate), the exit code, the summary line with the tests that failed, and the
load average at start and end;
then the ratios old / new. The machine is shared: the CPU ratio is the figure.

Usage: ``python benchmarks/test_suite.py [PATHS ...] [--old-rev REV] [--json PATH]``
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: The tests issue 22 changed most (CLI refusals, the scheduler checks): every kind of
#: change in one subset, small enough for a shared machine.
DEFAULT = ["tests/test_jobsize.py", "tests/test_parallel_schedulers.py"]
#: main before issue 22's test work.
OLD_REV = "f8676d5"


def _children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _pytest(tree: Path, paths: list[str], dist: str, workers: int) -> dict[str, object]:
    env = dict(os.environ, OMP_NUM_THREADS="1", MKL_NUM_THREADS="1", MPLBACKEND="Agg")
    env["PYTHONPATH"] = str(ROOT / "src")
    args = ["-n", str(workers), "--dist", dist] if workers > 1 else []
    load_start = os.getloadavg()
    cpu0, t0 = _children_cpu_s(), time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "pytest", *paths, "-q", "-p", "no:cacheprovider", *args],
        cwd=tree,
        env=env,
        capture_output=True,
        text=True,
    )
    lines = done.stdout.strip().splitlines()
    return {
        "dist": dist,
        "wall_s": round(time.perf_counter() - t0, 2),
        "cpu_s": round(_children_cpu_s() - cpu0, 2),
        "returncode": done.returncode,
        "summary": lines[-1].strip("= ") if lines else "",
        # pytest's -ra lines: which tests failed, and the first words of why
        "failed": [line[:300] for line in lines if line.startswith(("FAILED", "ERROR"))],
        "load_start": [round(x, 2) for x in load_start],
        "load_end": [round(x, 2) for x in os.getloadavg()],
    }


def _old_tree(rev: str, into: Path) -> Path:
    """The tests, the pytest configuration and conftest.py of ``rev`` in ``into``."""
    archive = subprocess.run(
        ["git", "archive", rev, "tests", "conftest.py", "pyproject.toml"],
        cwd=ROOT,
        capture_output=True,
        check=True,
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="*", default=DEFAULT)
    ap.add_argument("--old-rev", default=OLD_REV)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        old = _pytest(_old_tree(args.old_rev, Path(tmp)), args.paths, "loadscope", args.workers)
    new = _pytest(ROOT, args.paths, "loadgroup", args.workers)
    results = {
        "paths": args.paths,
        "workers": args.workers,
        "old_rev": args.old_rev,
        "old": old,
        "new": new,
        "cpu_ratio": round(float(old["cpu_s"]) / float(new["cpu_s"]), 2),  # type: ignore[arg-type]
        "wall_ratio": round(float(old["wall_s"]) / float(new["wall_s"]), 2),  # type: ignore[arg-type]
    }
    print(
        f"{' '.join(args.paths)}: old ({args.old_rev}, loadscope) {old['cpu_s']} CPU s / "
        f"{old['wall_s']} s wall [{old['summary']}]; new (loadgroup) {new['cpu_s']} CPU s / "
        f"{new['wall_s']} s wall [{new['summary']}]; CPU {results['cpu_ratio']}x, wall "
        f"{results['wall_ratio']}x; load {old['load_start']} -> {new['load_end']}"
    )
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
