"""Stage caching: reuse when nothing changed, rerun what a change touches, resume, --force.

These use two tiny stand-in stages (no simulator), so they run in milliseconds
and count exactly how often each stage ran.
"""

from __future__ import annotations

import json
import os
import shutil

import pytest

from continuumlab.pipeline.config import resolve
from continuumlab.pipeline.runner import run_pipeline
from continuumlab.pipeline.stages import Stage, StageOutput
from continuumlab.report.run_files import RunEnvironment, RunRecord


class Counter:
    def __init__(self):
        self.calls = {"first": 0, "second": 0}
        self.interrupt = False

    def first(self, ctx):
        self.calls["first"] += 1
        path = ctx.out / "first" / "value.txt"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(str(ctx.config.get("collect", "repeats")))
        return StageOutput([path], {"repeats": path.read_text()})

    def second(self, ctx):
        self.calls["second"] += 1
        if self.interrupt:
            raise KeyboardInterrupt
        value = int((ctx.out / "first" / "value.txt").read_text())
        path = ctx.out / "second" / "double.txt"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(str(2 * value))
        return StageOutput([path])

    def stages(self):
        return [
            Stage("first", "First", ("collect",), (), ("first",), self.first),
            Stage("second", "Second", ("benchmark",), ("first",), ("second",), self.second),
        ]


def run(counter, out, **kw):
    cfg = resolve(overrides=kw.pop("overrides", {}))
    return run_pipeline(cfg, out, stages=counter.stages(), show_progress=False, **kw)


def test_second_run_reuses_every_stage(tmp_path):
    c = Counter()
    first = run(c, tmp_path)
    second = run(c, tmp_path)
    assert c.calls == {"first": 1, "second": 1}
    assert [r.status for r in first.records] == ["ran", "ran"]
    assert [r.status for r in second.records] == ["reused", "reused"]
    assert second.record("first").headline == {"repeats": "5"}


def test_a_change_reruns_its_stage_and_every_stage_after_it(tmp_path):
    c = Counter()
    run(c, tmp_path)
    run(c, tmp_path, overrides={"collect": {"repeats": 3}})
    assert c.calls == {"first": 2, "second": 2}
    assert (tmp_path / "second" / "double.txt").read_text() == "6"


def test_a_change_downstream_keeps_the_stages_before_it(tmp_path):
    c = Counter()
    run(c, tmp_path)
    run(c, tmp_path, overrides={"benchmark": {"folds": 3}})
    assert c.calls == {"first": 1, "second": 2}


def test_settings_that_cannot_change_results_do_not_rerun(tmp_path):
    c = Counter()
    run(c, tmp_path)
    run(c, tmp_path, overrides={"run": {"workers": 1}})
    assert c.calls == {"first": 1, "second": 1}


def test_a_deleted_output_reruns_its_stage(tmp_path):
    c = Counter()
    run(c, tmp_path)
    (tmp_path / "second" / "double.txt").unlink()
    run(c, tmp_path)
    assert c.calls == {"first": 1, "second": 2}


def test_force_recomputes_everything(tmp_path):
    c = Counter()
    run(c, tmp_path)
    run(c, tmp_path, force=True)
    assert c.calls == {"first": 2, "second": 2}


def test_an_interrupted_run_resumes_at_the_interrupted_stage(tmp_path):
    c = Counter()
    c.interrupt = True
    with pytest.raises(KeyboardInterrupt):
        run(c, tmp_path)
    assert (tmp_path / ".stages" / "first.json").is_file()
    assert not (tmp_path / ".stages" / "second.json").exists()
    assert [s.status for s in RunRecord.load(tmp_path).stages] == ["ran", "pending"]
    c.interrupt = False
    resumed = run(c, tmp_path)
    assert [r.status for r in resumed.records] == ["reused", "ran"]
    assert c.calls == {"first": 1, "second": 2}
    assert (tmp_path / "second" / "double.txt").read_text() == "10"


def test_resolved_config_and_environment_are_saved(tmp_path):
    import os
    import tomllib

    c = Counter()
    run(c, tmp_path, overrides={"run": {"seed": 4}})
    saved = tomllib.loads((tmp_path / "config.toml").read_text())
    assert saved["run"]["seed"] == 4
    env = RunEnvironment.load(tmp_path)
    assert env.cores == os.cpu_count()
    assert env.packages["numpy"] and env.packages["mujoco"]
    assert env.continuumlab
    # both records are written through their schemas: versioned, as they are read back
    for name in ("environment.json", "run.json"):
        assert json.loads((tmp_path / name).read_text())["schema_version"] == 1


def test_the_seed_reruns_only_the_stages_that_draw_random_numbers(tmp_path):
    c = Counter()
    stages = c.stages()
    stages[1] = Stage("second", "Second", ("run", "benchmark"), ("first",), ("second",), c.second)
    cfg = resolve()
    run_pipeline(cfg, tmp_path, stages=stages, show_progress=False)
    run_pipeline(
        resolve(overrides={"run": {"seed": 1}}), tmp_path, stages=stages, show_progress=False
    )
    assert c.calls == {"first": 1, "second": 2}


# --- outputs that changed behind the cache's back: recomputed, never reused ---------


def _tamper_edit(out, target):
    target.write_text("6")  # same size, other bytes: only the SHA-256 tells


def _tamper_grow(out, target):
    target.write_text("5000")


def _tamper_empty(out, target):
    target.write_bytes(b"")


def _tamper_symlink(out, target):
    # a link to a file of our own with the very same bytes: a link is never reused
    own = out.parent / f"{out.name}-elsewhere.txt"
    own.write_text(target.read_text())
    target.unlink()
    target.symlink_to(own)


def _tamper_folder_link(out, target):
    copy = out.parent / f"{out.name}-first-copy"
    shutil.copytree(target.parent, copy)
    shutil.rmtree(target.parent)
    target.parent.symlink_to(copy, target_is_directory=True)


def _tamper_fifo(out, target):
    target.unlink()
    os.mkfifo(target)


def _tamper_folder(out, target):
    target.unlink()
    target.mkdir()


def _tamper_old_manifest(out, target):
    path = out / ".stages" / "first.json"
    doc = json.loads(path.read_text())
    doc["files"] = sorted(doc["files"])  # the former format: names without hashes
    path.write_text(json.dumps(doc))


TAMPERS = {
    "edited": (_tamper_edit, "SHA-256"),
    "grown": (_tamper_grow, "size"),
    "emptied": (_tamper_empty, "size"),
    "symlink": (_tamper_symlink, "symbolic link"),
    "folder symlink": (_tamper_folder_link, "its folder first"),
    "fifo": (_tamper_fifo, "fifo"),
    "folder": (_tamper_folder, "folder"),
    "old manifest": (_tamper_old_manifest, "older version"),
}


@pytest.mark.parametrize("tamper", list(TAMPERS))
def test_a_changed_output_is_recomputed_and_says_why(tmp_path, tamper):
    out = tmp_path / "out"
    c = Counter()
    run(c, out)
    target = out / "first" / "value.txt"
    make, why = TAMPERS[tamper]
    make(out, target)
    again = run(c, out)
    first = again.record("first")
    named = ".stages/first.json" if tamper == "old manifest" else "first/value.txt"
    assert first.status == "ran" and why in first.reason and named in first.reason
    assert "\n" not in first.reason
    assert target.is_file() and not target.is_symlink() and not target.parent.is_symlink()
    assert target.read_text() == "5"
    # the same bytes again: the second stage reads nothing new and is reused
    assert again.record("second").status == "reused"
    assert c.calls == {"first": 2, "second": 1}
    # nothing outside DIR was written through a link
    for own in tmp_path.glob("out-*"):
        assert own.is_dir() or own.read_text() == "5"


def test_a_recomputed_output_that_differs_reruns_what_reads_it(tmp_path):
    c = Counter()
    run(c, tmp_path)
    (tmp_path / "first" / "value.txt").write_text("7")
    c.first = lambda ctx, f=c.first: _write_other(ctx, f)  # now writes something else
    again = run(c, tmp_path)
    assert [r.status for r in again.records] == ["ran", "ran"]
    assert (tmp_path / "second" / "double.txt").read_text() == "14"


def _write_other(ctx, first):
    result = first(ctx)
    result.files[0].write_text("7")
    return result


def test_a_manifest_naming_a_path_outside_dir_is_not_followed(tmp_path):
    out = tmp_path / "out"
    c = Counter()
    run(c, out)
    outside = tmp_path / "outside.txt"
    outside.write_text("mine")
    path = out / ".stages" / "second.json"
    doc = json.loads(path.read_text())
    doc["files"]["../outside.txt"] = {"sha256": "0" * 64, "bytes": 4}
    path.write_text(json.dumps(doc))
    again = run(c, out)
    assert again.record("second").status == "ran"
    assert "outside" in again.record("second").reason and outside.read_text() == "mine"


def test_an_unchanged_rerun_reports_no_reason(tmp_path):
    c = Counter()
    run(c, tmp_path)
    again = run(c, tmp_path)
    assert [(r.status, r.reason) for r in again.records] == [("reused", ""), ("reused", "")]
