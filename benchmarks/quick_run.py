"""``continuumlab run --quick`` of this checkout against an earlier commit's, in one run.

Runs the quick look twice in fresh subprocesses, alternating (``--rounds`` times):
this checkout's ``src`` and the ``src`` of ``--against`` (unpacked with ``git
archive``, default 55fd042, where the second session's work on issue 22 began),
each into its own fresh folder. Reports the wall and CPU seconds of each
(median), the seconds per stage, the size of ``report.html``, the ratios, and
the load average at start and end: the machine is shared, so the ratio is the
figure, not the seconds.

Usage: ``python benchmarks/quick_run.py [--against 55fd042] [--rounds 1] [--json PATH]``
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from solver_ab import unpack

#: The commit the quick look is compared with: main when this session's issue-22 work began.
BASE_COMMIT = "55fd042"


def quick_run(src: Path, out: Path) -> dict:
    """One ``run --quick`` with ``src`` on the path: wall and CPU s, stages, report size."""
    env = dict(os.environ, PYTHONPATH=str(src), OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    env["MPLBACKEND"] = "Agg"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    cli = "from continuumlab.cli import main; main()"
    subprocess.run(
        [sys.executable, "-c", cli, "run", "--quick", "--out", str(out), "--no-progress"],
        check=True,
        capture_output=True,
        env=env,
    )
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    stages = {}
    run_json = out / "run.json"
    if run_json.is_file():
        doc = json.loads(run_json.read_text(encoding="utf-8"))
        for row in doc.get("stages", []):
            if isinstance(row, dict) and "name" in row and "seconds" in row:
                stages[str(row["name"])] = float(row["seconds"])
    return {
        "wall_s": wall,
        "cpu_s": cpu,
        "report_bytes": (out / "report.html").stat().st_size,
        "stages_s": stages,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", default=BASE_COMMIT)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--json")
    args = ap.parse_args()
    here = Path(__file__).resolve().parent.parent / "src"
    load_start = os.getloadavg()
    runs: dict[str, list[dict]] = {"now": [], "before": []}
    with tempfile.TemporaryDirectory() as tmp:
        old_src = unpack(args.against, Path(tmp) / "base")
        for k in range(args.rounds):
            for label, src in (("now", here), ("before", old_src)):
                runs[label].append(quick_run(src, Path(tmp) / f"{label}{k}"))
    med = {
        label: {key: statistics.median(r[key] for r in rs) for key in ("wall_s", "cpu_s")}
        | {"report_bytes": rs[0]["report_bytes"], "stages_s": rs[0]["stages_s"]}
        for label, rs in runs.items()
    }
    results = {
        "against": args.against,
        "rounds": args.rounds,
        "now": med["now"],
        "before": med["before"],
        "wall_ratio": med["before"]["wall_s"] / med["now"]["wall_s"],
        "cpu_ratio": med["before"]["cpu_s"] / med["now"]["cpu_s"],
        "report_size_ratio": med["now"]["report_bytes"] / med["before"]["report_bytes"],
        "load_start": load_start,
        "load_end": os.getloadavg(),
    }
    print(
        f"run --quick: {med['now']['wall_s']:.0f} s wall ({med['now']['cpu_s']:.0f} s CPU) vs "
        f"{med['before']['wall_s']:.0f} s ({med['before']['cpu_s']:.0f} s) at {args.against}: "
        f"{results['wall_ratio']:.2f}× faster wall, {results['cpu_ratio']:.2f}× CPU; report.html "
        f"{med['now']['report_bytes'] / 1e6:.1f} MB vs "
        f"{med['before']['report_bytes'] / 1e6:.1f} MB; "
        f"load {load_start} -> {results['load_end']}"
    )
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(results, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
