"""``report.html`` by part: the page as written before issue 22 against the page now.

For each run folder given, a copy of it is rendered twice in one process,
alternating ``--rounds`` times: the old way (``write_report(..., compact=False)``:
the plotly bundle as text, the plots' arrays as float64) and the new (the bundle
gzip-compressed and base64-encoded, float32 arrays). Prints and saves the bytes
of every part (the bundle, each plot's data, each embedded image, the CSS and the
page's own scripts, the rest of the markup) and the total, before / after /
ratio, and the report stage's seconds (best of the rounds) with the load average
at the start and the end: the machine is shared, so the ratio is the figure.

Usage: ``python benchmarks/report_size.py --run DIR [--label NAME] [--run DIR2 --label NAME2]
[--rounds 1] [--json PATH]`` (a label names its run in the JSON; the folder's name if none).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import tempfile
import time
from pathlib import Path

from continuumlab.report.html import write_report

#: An embedded image and the file it came from (the figure's caption links it).
_IMAGE = re.compile(r'<img src="(data:[^"]*)"[^>]*>\s*<figcaption>.*?<a href="([^"]+)">', re.S)
_SCRIPT = re.compile(r"<script([^>]*)>(.*?)</script>", re.S)


def _script_part(attrs: str, body: str) -> str:
    spec = re.search(r'id="(spec-\w+)"', attrs)
    if spec:
        return f"plot data: {spec.group(1)}"
    if 'id="leaderboard-data"' in attrs:
        return "leaderboard JSON"
    if 'id="plotly-packed"' in attrs or len(body) > 1_000_000:
        return "plotly.js bundle"
    return "page scripts"


def page_parts(html: str) -> dict[str, int]:
    """Bytes (UTF-8) of each part of a report page; ``markup and text`` is the rest."""
    parts: dict[str, int] = {}

    def add(key: str, text: str) -> None:
        parts[key] = parts.get(key, 0) + len(text.encode("utf-8"))

    for m in _SCRIPT.finditer(html):
        add(_script_part(m.group(1), m.group(2)), m.group(2))
    for m in _IMAGE.finditer(html):
        add(f"image {m.group(2)}", m.group(1))
    for m in re.finditer(r"<style>(.*?)</style>", html, re.S):
        add("CSS", m.group(1))
    total = len(html.encode("utf-8"))
    parts["markup and text"] = total - sum(parts.values())
    parts["total"] = total
    return parts


def measure(run: Path, rounds: int, label: str) -> dict[str, object]:
    """Render a copy of ``run`` the old and the new way; sizes by part and seconds."""
    seconds: dict[str, list[float]] = {"before": [], "after": []}
    pages: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / run.name
        shutil.copytree(run, copy)
        for _ in range(rounds):
            for way, compact in (("before", False), ("after", True)):
                t0 = time.perf_counter()
                write_report(copy, compact=compact)
                seconds[way].append(time.perf_counter() - t0)
                pages[way] = (copy / "report.html").read_text(encoding="utf-8")
    before, after = page_parts(pages["before"]), page_parts(pages["after"])
    names = list(dict.fromkeys([*before, *after]))
    names.remove("total")
    rows = [
        {
            "part": n,
            "before": before.get(n, 0),
            "after": after.get(n, 0),
            "ratio": before.get(n, 0) / after[n] if after.get(n) else None,
        }
        for n in [*sorted(names, key=lambda n: -before.get(n, 0)), "total"]
    ]
    best = {k: min(v) for k, v in seconds.items()}
    return {
        "run": label,
        "parts": rows,
        "total_before": before["total"],
        "total_after": after["total"],
        "size_ratio": before["total"] / after["total"],
        "seconds": seconds,
        "seconds_before": best["before"],
        "seconds_after": best["after"],
        "seconds_ratio": best["before"] / best["after"],
    }


def _table(result: dict[str, object]) -> str:
    lines = [f"{'part':<48} {'before':>12} {'after':>12} {'ratio':>7}"]
    for row in result["parts"]:  # type: ignore[attr-defined]
        ratio = f"{row['ratio']:.2f}" if row["ratio"] else "–"
        lines.append(f"{row['part'][:48]:<48} {row['before']:>12,} {row['after']:>12,} {ratio:>7}")
    lines.append(
        f"report stage: {result['seconds_before']:.1f} s before, {result['seconds_after']:.1f} s "
        f"after (ratio {result['seconds_ratio']:.2f})"
    )
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", action="append", required=True, help="a run folder (repeatable)")
    ap.add_argument("--label", action="append", default=[], help="the name of each --run")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--json")
    args = ap.parse_args()
    load_start = os.getloadavg()
    results = []
    if len(args.label) > len(args.run):
        ap.error("more --label than --run")
    labels = [*args.label, *(Path(r).name for r in args.run[len(args.label) :])]
    for run, label in zip(args.run, labels, strict=True):
        result = measure(Path(run), args.rounds, label)
        print(f"\n{label} ({run})\n{_table(result)}")
        results.append(result)
    load_end = os.getloadavg()
    print(f"load {load_start} -> {load_end}")
    if args.json:
        doc = {
            "rounds": args.rounds,
            "runs": results,
            "load_start": load_start,
            "load_end": load_end,
        }
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
