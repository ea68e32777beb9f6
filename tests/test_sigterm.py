"""SIGTERM (what ``timeout``, ``kill`` and batch schedulers send) is handled like Ctrl-C.

Each test starts the real ``continuumlab`` script, sends a real SIGTERM to its main
process only (as ``timeout`` does) while it works, and checks: exit code 143, one
line, no staging folder left beside the result, and a rerun that finishes (or resumes).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from continuumlab.cli.app import EXIT_TERMINATED

SCRIPT = [sys.executable, "-m", "continuumlab.cli"]


def _terminate_when(args: list[str], cwd: Path, ready) -> subprocess.CompletedProcess:
    proc = subprocess.Popen(
        [*SCRIPT, *args], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None and not ready():
        time.sleep(0.02)
    if proc.poll() is not None:
        raise AssertionError(f"the command ended before it could be stopped: {proc.stderr.read()}")
    os.kill(proc.pid, signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=300)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


def _staging(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if ".staging" in p.name)


def _chunks(folder: Path) -> list[Path]:
    """The checkpoint's finished chunks: not the hidden temporary file of one being written
    (``.inverse-00000.npz.XXXX.npz``, which a SIGTERM rightly removes)."""
    return [p for p in folder.glob("*.npz") if not p.name.startswith(".")]


def _data(path: Path) -> Path:
    rng = np.random.default_rng(0)
    targets = rng.uniform(-60, 60, (60, 2))
    rows = np.repeat(targets, 2, axis=0)
    frame = pd.DataFrame(rows, columns=["alpha", "beta"])
    for k, w in enumerate((1 / 1.5, -1 / 3, 1 / 3)):
        frame[f"L{k + 1}"] = w * frame["alpha"] + 0.01 * frame["beta"] ** 2 / (k + 1)
        frame[f"L{k + 1}"] += rng.normal(0, 0.01, len(frame))
    frame.to_csv(path, index=False)
    return path


def test_sigterm_in_a_result_folder_command_removes_its_staging_folder(tmp_path):
    data = _data(tmp_path / "d.csv")
    args = ["benchmark", "--data", str(data), "--out", "b"]
    done = _terminate_when(args, tmp_path, lambda: bool(_staging(tmp_path)))
    assert done.returncode == EXIT_TERMINATED == 143, done.stderr
    assert done.stderr == "terminated\n"
    assert _staging(tmp_path) == [] and not (tmp_path / "b").exists()


@pytest.mark.slow
def test_sigterm_during_collect_is_one_line_143_and_a_rerun_resumes(tmp_path):
    args = ["collect", "--segments", "2", "--step", "15", "--repeats", "2", "--workers", "2",
            "--no-progress", "-o", "d.parquet"]  # fmt: skip
    partial = tmp_path / "d.parquet.partial"
    done = _terminate_when(args, tmp_path, lambda: partial.is_dir() and bool(_chunks(partial)))
    assert done.returncode == 143, done.stderr
    assert done.stderr == "terminated; rerun to resume\n"  # no worker's traceback
    assert _chunks(partial), "the finished chunks are kept for the rerun"
    again = subprocess.run([*SCRIPT, *args], cwd=tmp_path, capture_output=True, text=True,
                           timeout=600)  # fmt: skip
    assert again.returncode == 0, again.stderr
    assert len(pd.read_parquet(tmp_path / "d.parquet")) == 13 * 13 * 2
    assert not partial.exists() and _staging(tmp_path) == []
