"""Run the stages: reuse what is finished, resume what was interrupted, show progress.

A stage is finished when ``DIR/.stages/<name>.json`` (its manifest, written
atomically after the stage's last file) holds the stage's current key and every
file it lists still exists. The key is a SHA-256 over the stage's configuration
sections (only values that can change results), the keys of the stages it
reads, the bytes of its input files outside DIR and the package version, so a
change anywhere upstream reruns exactly the stages downstream of it. An
interrupted stage has no manifest and runs again; data collection also keeps
its finished chunks (``DIR/data.parquet.partial``) and continues from them.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from continuumlab.io import atomic_path, check_output_folder
from continuumlab.pipeline.config import RunConfig
from continuumlab.pipeline.environment import write_environment
from continuumlab.pipeline.stages import Stage, StageContext, StageOutput, default_stages

#: Folder of the stage manifests inside DIR.
MANIFESTS = ".stages"


@dataclass
class StageRecord:
    """How one stage went: ``status`` is "ran", "reused" or "skipped"."""

    name: str
    title: str
    status: str
    seconds: float = 0.0
    key: str = ""
    reason: str = ""
    headline: dict[str, str] = field(default_factory=dict)
    files: list[str] = field(default_factory=list)


@dataclass
class RunSummary:
    """The outcome of :func:`run_pipeline`.

    Attributes
    ----------
    out : Path
        The results folder.
    records : list of StageRecord
        One per stage, in order.
    seconds : float
        Wall time of the whole call.
    """

    out: Path
    records: list[StageRecord]
    seconds: float

    @property
    def report(self) -> Path:
        return self.out / "report.html"

    def record(self, name: str) -> StageRecord:
        return next(r for r in self.records if r.name == name)


def stage_key(
    stage: Stage, config: RunConfig, upstream: dict[str, str], version: str | None = None
) -> str:
    """The hash that decides whether a finished stage can be reused."""
    from continuumlab import __version__

    doc: dict[str, Any] = {
        "stage": stage.name,
        "version": version or __version__,
        "config": {s: config.results_values(s) for s in stage.sections},
        "measured": config.measured,
        "needs": {n: upstream.get(n, "absent") for n in stage.needs},
        "files": {str(p): _file_hash(p) for p in stage.input_files(config)},
    }
    text = json.dumps(doc, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def run_pipeline(
    config: RunConfig,
    out: str | os.PathLike[str],
    *,
    force: bool = False,
    stages: Sequence[Stage] | None = None,
    console: Any = None,
    show_progress: bool = True,
) -> RunSummary:
    """Run every stage into ``out``; finished stages with unchanged keys are reused.

    Parameters
    ----------
    config : RunConfig
        The resolved configuration (saved as ``DIR/config.toml``).
    out : path-like
        The results folder DIR.
    force : bool
        Recompute every stage (and drop the collection's checkpoint).
    stages : sequence of Stage, optional
        Default :func:`~continuumlab.pipeline.stages.default_stages`.
    console : rich.console.Console, optional
        Where the progress and the summary go.
    show_progress : bool
        Show the run's progress display.

    Returns
    -------
    RunSummary
    """
    from rich.console import Console

    console = console or Console()
    stages = list(stages) if stages is not None else default_stages()
    plan = [_why_skipped(stage, config) for stage in stages]
    # settings only a stage can judge fail now, not after the stages before it
    for stage, why in zip(stages, plan, strict=True):
        if not why:
            stage.check(config)
    root = check_output_folder(out)
    started = time.perf_counter()
    with atomic_path(root / "config.toml") as tmp:
        tmp.write_text(config.to_toml(), encoding="utf-8")
    write_environment(root / "environment.json")
    if force:
        _remove(root / MANIFESTS)
        _remove(root / "data.parquet.partial")

    weights = [
        0.0 if why else max(stage.estimate_s(config), 0.5)
        for stage, why in zip(stages, plan, strict=True)
    ]
    records: list[StageRecord] = []
    keys: dict[str, str] = {}
    with _Display(console, sum(weights), show_progress) as display:
        for k, (stage, why, weight) in enumerate(zip(stages, plan, weights, strict=True)):
            label = f"{k + 1}/{len(stages)} {stage.title}"
            if why:
                records.append(StageRecord(stage.name, stage.title, "skipped", reason=why))
                display.done(label, 0.0, "skipped")
                _write_run(root, config, records, stages)
                continue
            key = stage_key(stage, config, keys)
            keys[stage.name] = key
            finished = _finished(root, stage, key)
            if finished is not None:
                records.append(
                    StageRecord(
                        stage.name,
                        stage.title,
                        "reused",
                        seconds=float(finished.get("seconds", 0.0)),
                        key=key,
                        headline=finished.get("headline", {}),
                        files=finished.get("files", []),
                    )
                )
                display.done(label, weight, "reused", worked=False)
                _write_run(root, config, records, stages)
                continue
            for rel in stage.outputs:
                _remove(root / rel)
            t0 = time.perf_counter()
            display.start(label, weight)
            ctx = StageContext(config=config, out=root, progress=display.stage_progress)
            from continuumlab.report.figures.style import also_save_as

            with also_save_as(".svg"):
                result = stage.run(ctx)
            seconds = time.perf_counter() - t0
            record = StageRecord(
                stage.name,
                stage.title,
                "ran",
                seconds=seconds,
                key=key,
                headline=result.headline,
                files=_relative(root, result),
            )
            _write_manifest(root, record)
            records.append(record)
            display.done(label, weight, f"{seconds:.1f} s")
            _write_run(root, config, records, stages)
    return RunSummary(root, records, time.perf_counter() - started)


def print_summary(summary: RunSummary, console: Any = None) -> None:
    """The end summary: each stage's status and time, the headline figures, the report."""
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    console = console or Console()
    table = Table(title=f"continuumlab run: {summary.out}", title_justify="left")
    for col in ("stage", "status", "time", "result"):
        table.add_column(Text(col), justify="right" if col == "time" else "left")
    for r in summary.records:
        if r.status == "skipped":
            what = r.reason
        else:
            what = "; ".join(f"{k}: {v}" for k, v in r.headline.items() if k != "report")
        time_text = f"{r.seconds:.1f} s" if r.status != "skipped" else ""
        status = r.status if r.status != "reused" else "reused (unchanged)"
        table.add_row(Text(r.title), Text(status), Text(time_text), Text(what))
    console.print(table)
    console.print(Text(f"whole run: {summary.seconds:.1f} s"))
    if summary.report.exists():
        console.print(Text(f"report: {summary.report}"))


# ---------------------------------------------------------------------------
# manifests
# ---------------------------------------------------------------------------


def _why_skipped(stage: Stage, config: RunConfig) -> str:
    if stage.simulated and config.measured:
        return "measured data ([data] path): no simulator"
    return stage.enabled(config)


def _finished(root: Path, stage: Stage, key: str) -> dict[str, Any] | None:
    path = root / MANIFESTS / f"{stage.name}.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError):
        return None
    if doc.get("key") != key:
        return None
    if not all((root / f).is_file() for f in doc.get("files", [])):
        return None
    return doc


def _write_manifest(root: Path, record: StageRecord) -> None:
    doc = {
        "stage": record.name,
        "key": record.key,
        "seconds": round(record.seconds, 3),
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "headline": record.headline,
        "files": record.files,
    }
    with atomic_path(root / MANIFESTS / f"{record.name}.json") as tmp:
        tmp.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")


def _write_run(root: Path, config: RunConfig, records: list[StageRecord], stages: Sequence[Stage]):
    """``DIR/run.json``: what ran, what was reused or skipped and why (read by the report)."""
    done = {r.name for r in records}
    doc = {
        "mode": "measured" if config.measured else "simulated",
        "data_source": config.get("data", "path") or "simulator",
        "config_sources": config.sources,
        "stages": [
            {
                "name": r.name,
                "title": r.title,
                "status": r.status,
                "seconds": round(r.seconds, 3),
                "reason": r.reason,
                "headline": r.headline,
            }
            for r in records
        ]
        + [
            {"name": s.name, "title": s.title, "status": "pending"}
            for s in stages
            if s.name not in done
        ],
    }
    with atomic_path(root / "run.json") as tmp:
        tmp.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")


def _relative(root: Path, result: StageOutput) -> list[str]:
    out = []
    for f in result.files:
        p = Path(f)
        p = p if p.is_absolute() else Path.cwd() / p
        try:
            out.append(str(p.resolve().relative_to(root.resolve())))
        except ValueError:
            continue  # a file outside DIR is not the stage's to check
    return sorted(set(out))


def _file_hash(path: Path) -> str:
    h = hashlib.sha256()
    try:
        with open(path, "rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError:
        return "missing"
    return h.hexdigest()


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    elif path.exists() or path.is_symlink():
        path.unlink()


# ---------------------------------------------------------------------------
# the progress display
# ---------------------------------------------------------------------------


class _Display:
    """One Rich progress display for the run: a line for the whole run (with ETA),
    a line for the running stage; collection and benchmark add their own bars below.

    A stage that does not report its own progress is moved along by its elapsed
    time against its estimate (never past 95 %), so the time left keeps counting.
    """

    def __init__(self, console: Any, total: float, enabled: bool) -> None:
        self.console, self.total, self.enabled = console, total, enabled
        self._progress: Any = None
        self._run = self._stage = 0
        self._base = 0.0
        self._weight = 0.0
        self._reported = False
        self._started = 0.0
        self._stop: threading.Event | None = None

    def __enter__(self) -> _Display:
        if self.enabled:
            from rich.progress import (
                BarColumn,
                Progress,
                TaskProgressColumn,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self._progress = Progress(
                TextColumn("{task.description:<42}"),
                BarColumn(),
                TaskProgressColumn(),
                TimeElapsedColumn(),
                TextColumn("ETA"),
                TimeRemainingColumn(),
                console=self.console,
            )
            self._progress.__enter__()
            self._run = self._progress.add_task("[bold]whole run", total=max(self.total, 1e-9))
            self._stage = self._progress.add_task("", total=1.0, visible=False)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._stop is not None:  # interrupted inside a stage
            self._stop.set()
        if self._progress is not None:
            self._progress.__exit__(*exc)

    def start(self, label: str, weight: float) -> None:
        self._weight = weight
        self._reported = False
        self._started = time.perf_counter()
        if self._progress is not None:
            self._progress.reset(self._stage, total=1.0, description=label, visible=True)
            self._stop = threading.Event()
            threading.Thread(target=self._tick, args=(self._stop,), daemon=True).start()

    def _tick(self, stop: threading.Event) -> None:
        while not stop.wait(0.5):
            if self._reported or self._weight <= 0:
                continue
            share = min(0.95, (time.perf_counter() - self._started) / self._weight)
            self._progress.update(self._stage, completed=share)
            self._progress.update(self._run, completed=self._base + share * self._weight)

    def stage_progress(self, done: float, total: float, text: str) -> None:
        """A stage's own progress: moves both its line and the whole run's."""
        if self._progress is None or total <= 0:
            return
        self._reported = True
        share = min(max(done / total, 0.0), 1.0)
        self._progress.update(self._stage, completed=share, description=self._label(text))
        self._progress.update(self._run, completed=self._base + share * self._weight)

    def _label(self, text: str) -> str:
        task = self._progress.tasks[self._stage]
        head = task.description.split(" · ", 1)[0]
        return f"{head} · {text}" if text else head

    def done(self, label: str, weight: float, note: str, *, worked: bool = True) -> None:
        """A stage is over; one that did no work (reused) leaves the run's total instead
        of counting as done, so the time left is estimated from real work only."""
        if self._stop is not None:
            self._stop.set()
            self._stop = None
        if worked:
            self._base += weight
        else:
            self.total -= weight
        if self._progress is not None:
            self._progress.update(self._stage, visible=False)
            self._progress.update(self._run, total=max(self.total, 1e-9), completed=self._base)
            self._progress.console.print(f"  {label}: {note}", markup=False, highlight=False)
