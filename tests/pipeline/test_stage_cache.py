"""The stage cache on a real run: outputs changed behind its back are never reused.

Each case copies the shared quick run (``quick_run`` in tests/conftest.py),
changes one output the way a careless or hostile hand would, and asks the runner
what a rerun would do (:func:`reuse_plan`, which runs nothing): the stage that
owns the file must be recomputed, with the file named in the reason.
"""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pandas as pd
import pytest

from continuumlab.pipeline.config import resolve
from continuumlab.pipeline.runner import reuse_plan


def _edit_leaderboard(out: Path) -> Path:
    path = out / "benchmark" / "leaderboard.json"
    doc = json.loads(path.read_text())
    doc["models"].reverse()
    path.write_text(json.dumps(doc, indent=2))
    return path


def _shift_dataset_column(out: Path) -> Path:
    path = out / "data.parquet"
    frame = pd.read_parquet(path)
    column = frame.columns[-1]
    frame[column] = frame[column].shift(1).bfill()
    frame.to_parquet(path)
    return path


def _multiply_coefficients(out: Path) -> Path:
    path = out / "identify" / "transfer_functions.json"
    doc = json.loads(path.read_text())
    for entry in doc["functions"].values():
        entry["coefficients"] = {k: [2 * c for c in v] for k, v in entry["coefficients"].items()}
    path.write_text(json.dumps(doc))
    return path


def _model_files(out: Path) -> list[Path]:
    return sorted(p for p in (out / "benchmark" / "models").rglob("*") if p.is_file())


def _empty_model_file(out: Path) -> Path:
    path = _model_files(out)[0]
    path.write_bytes(b"")
    return path


def _swap_model_files(out: Path) -> Path:
    models = out / "benchmark" / "models"
    a, b = sorted(p for p in models.iterdir())[:2]
    tmp = models / "swap.tmp"
    a.rename(tmp), b.rename(a), tmp.rename(b)
    return a


def _swap_best(out: Path) -> Path:
    path = out / "closed_loop" / "closed_loop.json"
    text = path.read_text()
    doc = json.loads(text)
    best = doc.get("best")
    others = [m for m in json.loads((out / "benchmark" / "leaderboard.json").read_text())["models"]]
    other = next(m["model"] for m in others if m["model"] != best)
    doc["best"] = other
    path.write_text(json.dumps(doc))
    assert path.read_text() != text
    return path


def _link_to_own_file(out: Path) -> Path:
    path = out / "benchmark" / "leaderboard.json"
    own = out.parent / "system-like-file.json"  # stands for /etc/passwd: a file we made
    own.write_text(path.read_text())
    path.unlink()
    path.symlink_to(own)
    return path


def _fifo(out: Path) -> Path:
    path = out / "identify" / "transfer_functions.json"
    path.unlink()
    os.mkfifo(path)
    return path


def _remove(out: Path) -> Path:
    path = out / "closed_loop" / "closed_loop.json"
    path.unlink()
    return path


CASES = {
    "edited leaderboard": (_edit_leaderboard, "benchmark"),
    "dataset column shifted": (_shift_dataset_column, "data"),
    "multiplied coefficients": (_multiply_coefficients, "identify"),
    "emptied model file": (_empty_model_file, "benchmark"),
    "swapped model files": (_swap_model_files, "benchmark"),
    "best model swapped": (_swap_best, "closed_loop"),
    "symlink to a file elsewhere": (_link_to_own_file, "benchmark"),
    "fifo": (_fifo, "identify"),
    "missing": (_remove, "closed_loop"),
}


@pytest.fixture(scope="module")
def config(quick_run):
    return resolve(file=quick_run / "config.toml")


def test_an_untouched_run_is_reused_whole(quick_run, config):
    plan = reuse_plan(config, quick_run)
    assert set(plan.values()) <= {"reuse", "skip"}, plan


@pytest.mark.parametrize("case", list(CASES))
def test_a_changed_output_is_never_reused(quick_run, config, tmp_path, case):
    out = tmp_path / "run"
    shutil.copytree(quick_run, out, symlinks=True)
    tamper, owner = CASES[case]
    changed = tamper(out)
    plan = reuse_plan(config, out)
    rel = str(changed.relative_to(out))
    assert plan[owner].startswith("rerun: ") and rel.split("/")[0] in plan[owner], plan
    # everything before the owner is still reused
    names = list(plan)
    assert all(plan[n] in ("reuse", "skip") for n in names[: names.index(owner)]), plan
