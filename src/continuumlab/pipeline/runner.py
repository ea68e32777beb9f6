"""Run the stages: reuse what is finished, resume what was interrupted, show progress.

A stage is finished when ``DIR/.stages/<name>.json`` (its manifest, written
atomically after the stage's last file) holds the stage's current key and every
file it lists is still a regular file (not a symbolic link, under no linked
folder, not a fifo or device) with the SHA-256 the manifest recorded. The key is
a SHA-256 over the stage's configuration sections (only values that can change
results), the keys of the stages it reads, the bytes of its input files outside
DIR and the package version; a stage's key as seen downstream also covers the
hashes of its outputs, so a recomputed stage whose files come out different
reruns everything that reads them. A stage whose outputs were edited, removed or
replaced is recomputed, and the run says why in one line. An interrupted stage
has no manifest and runs again; data collection also keeps its finished chunks
(``DIR/data.parquet.partial``) and continues from them.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from continuumlab.io import atomic_path, check_output_folder, file_kind, jsonable
from continuumlab.pipeline.config import RunConfig
from continuumlab.pipeline.environment import write_environment
from continuumlab.pipeline.stage import calibrated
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
    check_stages(config, stages)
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
            finished, stale = _finished(root, stage, key)
            if finished is not None:
                keys[stage.name] = _seen_downstream(key, finished["files"])
                records.append(
                    StageRecord(
                        stage.name,
                        stage.title,
                        "reused",
                        seconds=float(finished.get("seconds", 0.0)),
                        key=key,
                        headline=finished.get("headline", {}),
                        files=sorted(finished["files"]),
                    )
                )
                display.done(label, weight, "reused", worked=False)
                _write_run(root, config, records, stages)
                continue
            for rel in stage.outputs:
                _remove(root / rel)
            _remove_replaced(root, finished_files(root, stage))
            t0 = time.perf_counter()
            display.start(label, weight)
            ctx = StageContext(config=config, out=root, progress=display.stage_progress)
            from continuumlab.report.figures.style import also_save_as, raster_only

            with also_save_as(".svg"), raster_only(not config.get("report", "svg")):
                result = stage.run(ctx)
            seconds = time.perf_counter() - t0
            record = StageRecord(
                stage.name,
                stage.title,
                "ran",
                seconds=seconds,
                key=key,
                reason=stale,
                headline=result.headline,
                files=_relative(root, result),
            )
            hashes = _write_manifest(root, record)
            keys[stage.name] = _seen_downstream(key, hashes)
            records.append(record)
            display.done(
                label, weight, f"{seconds:.1f} s" + (f" (rerun: {stale})" if stale else "")
            )
            _write_run(root, config, records, stages)
    return RunSummary(root, records, time.perf_counter() - started)


def check_stages(config: RunConfig, stages: Sequence[Stage] | None = None) -> None:
    """Settings only a stage can judge (``Stage.check``), for every stage that will
    run: they fail before the first stage starts, and ``config --check`` fails alike."""
    for stage in list(stages) if stages is not None else default_stages():
        if not _why_skipped(stage, config):
            stage.check(config)


def reuse_plan(
    config: RunConfig, out: str | os.PathLike[str], stages: Sequence[Stage] | None = None
) -> dict[str, str]:
    """What a rerun into ``out`` would do with each stage, without running any.

    Returns
    -------
    dict of str to str
        Stage name -> ``"reuse"``, ``"skip"``, ``"run"`` (no record, or its
        settings changed) or ``"rerun: <why>"`` (an output changed behind it).
    """
    root = Path(out)
    stages = list(stages) if stages is not None else default_stages()
    keys: dict[str, str] = {}
    plan: dict[str, str] = {}
    for stage in stages:
        if _why_skipped(stage, config):
            plan[stage.name] = "skip"
            continue
        key = stage_key(stage, config, keys)
        finished, stale = _finished(root, stage, key)
        if finished is None:
            plan[stage.name] = f"rerun: {stale}" if stale else "run"
            keys[stage.name] = key  # its outputs will be new: everything downstream runs
        else:
            plan[stage.name] = "reuse"
            keys[stage.name] = _seen_downstream(key, finished["files"])
    return plan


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
        if r.status == "skipped" or (r.status == "ran" and r.reason):
            what = r.reason if r.status == "skipped" else f"rerun: {r.reason}"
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
    if stage.simulated and config.measured and not (stage.on_calibrated and calibrated(config)):
        return "measured data ([data] path): no simulator"
    return stage.enabled(config)


def _finished(root: Path, stage: Stage, key: str) -> tuple[dict[str, Any] | None, str]:
    """The stage's manifest if it can be reused; else ``None`` and why (one line,
    empty when there is nothing to say: no manifest yet)."""
    path = root / MANIFESTS / f"{stage.name}.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError, IsADirectoryError):
        return None, ""
    if not isinstance(doc, dict) or doc.get("key") != key:
        return None, ""  # its settings or inputs changed: the usual reason to run
    files = doc.get("files")
    if not isinstance(files, dict):
        return (
            None,
            f"{MANIFESTS}/{path.name} records no output hashes (written by an older version)",
        )
    for rel, recorded in sorted(files.items()):
        problem = output_problem(root, rel, recorded)
        if problem:
            return None, f"{rel} {problem}"
    return doc, ""


def output_problem(root: Path, rel: str, recorded: Any) -> str:
    """Why the output ``DIR/rel`` is not what its stage wrote (empty when it is).

    The path is checked part by part without following links: a folder or file
    replaced by a symbolic link, a fifo or a device is refused before anything
    opens it (opening a fifo would wait forever).
    """
    parts = Path(rel).parts
    if Path(rel).is_absolute() or ".." in parts or not parts:
        return "is not a path inside the results folder"
    here = root
    for k, part in enumerate(parts):
        here = here / part
        try:
            info = os.lstat(here)
        except FileNotFoundError:
            return "is missing"
        except OSError as exc:
            return f"cannot be read ({exc.strerror or exc})"
        last = k == len(parts) - 1
        if stat.S_ISLNK(info.st_mode):
            return f"{'' if last else f'(its folder {part}) '}was replaced by a symbolic link"
        if not last and not stat.S_ISDIR(info.st_mode):
            return f"(its folder {part}) is no longer a folder"
    if not stat.S_ISREG(info.st_mode):
        kind = "folder" if stat.S_ISDIR(info.st_mode) else file_kind(info.st_mode)
        return f"was replaced by a {kind}"
    if not isinstance(recorded, dict) or info.st_size != recorded.get("bytes"):
        return "changed since its stage wrote it (size)"
    if _file_hash(here) != recorded.get("sha256"):
        return "changed since its stage wrote it (SHA-256)"
    return ""


def finished_files(root: Path, stage: Stage) -> list[str]:
    """The outputs the stage's last manifest lists (empty if it has none)."""
    try:
        doc = json.loads((root / MANIFESTS / f"{stage.name}.json").read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError, UnicodeDecodeError):
        return []
    files = doc.get("files") if isinstance(doc, dict) else None
    return [f for f in files if isinstance(f, str)] if isinstance(files, dict | list) else []


def _remove_replaced(root: Path, files: list[str]) -> None:
    """Remove listed outputs that are links or special files: the stage's writers
    rightly refuse to write through them. Nothing outside DIR is touched."""
    for rel in files:
        path = root / rel
        if ".." in Path(rel).parts or Path(rel).is_absolute():
            continue
        try:
            mode = os.lstat(path).st_mode
        except OSError:
            continue
        if stat.S_ISLNK(mode) or not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
            path.unlink()


def _seen_downstream(key: str, files: dict[str, Any]) -> str:
    """The stage's key as the stages that read it see it: its own key and its
    outputs' hashes, so different outputs rerun everything downstream."""
    text = json.dumps({"key": key, "files": files}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _write_manifest(root: Path, record: StageRecord) -> dict[str, Any]:
    """Write the stage's manifest; returns its outputs' hashes (relative path ->
    ``{"sha256", "bytes"}``)."""
    hashes = {
        rel: {"sha256": _file_hash(root / rel), "bytes": (root / rel).stat().st_size}
        for rel in record.files
    }
    doc = {
        "stage": record.name,
        "key": record.key,
        "seconds": round(record.seconds, 3),
        "finished": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "headline": record.headline,
        "files": hashes,
    }
    with atomic_path(root / MANIFESTS / f"{record.name}.json") as tmp:
        tmp.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return hashes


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
    from continuumlab.report.run_files import RunRecord

    # through its schema, as the report reads it back (NaN in a headline becomes null)
    RunRecord.model_validate(jsonable(doc)).save(root / RunRecord.FILE)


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
    """SHA-256 of a regular file's bytes; ``"missing"`` or ``"special"`` otherwise
    (a fifo given as an input file is never opened: reading it would wait)."""
    h = hashlib.sha256()
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            return "special"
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
