"""Every command of ``continuumlab``, tried with bad values for every option.

A table (:data:`CASES`) lists, per command, argument lists a careless or hostile
user could type; each must end the way :func:`continuumlab.cli.app.run_cli`
promises for a user error: exit code 2, exactly one line on stderr that starts
with ``error:`` and names what is wrong (the needle), no traceback, and nothing
written (the working folder is the same before and after). The cases run
in-process, through :func:`~continuumlab.cli.app.run_cli` inside Typer's
``CliRunner`` isolation (its captured streams), which is what the installed
script runs; the ways out that need a real process (the exit code of the script,
Ctrl-C with worker processes) run as subprocesses at the end.

Paths in the table are relative to the case's own empty working folder, where
:func:`workdir` has put the few files a case needs (a valid CSV, a design, a
file in the way).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from continuumlab.cli import app
from continuumlab.cli.app import EXIT_BUG, EXIT_INTERRUPTED, EXIT_USER, run_cli
from terminal import from_a_terminal

HUGE = "9" * 5000  # more digits than Python converts to an int by default
BIG_SEED = str(2**32)

#: (command, arguments after the command, text the one error line must contain)
CASES: list[tuple[str, list[str], str]] = [
    # design
    ("design", ["-o", "r.json", "--preset", "nope"], "nope"),
    ("design", ["-o", "r.json", "--segments", "0"], "segments"),
    ("design", ["-o", "r.json", "--segments", "9"], "segments"),
    ("design", ["-o", "r.json", "--segments", "-1"], "segments"),
    ("design", ["-o", "r.json", "--segments", "abc"], "--segments"),
    ("design", ["-o", "r.json", "--segments", HUGE], "--segments"),
    ("design", ["-o", "folder"], "folder"),
    ("design", ["-o", "notes.txt/r.json"], "notes.txt"),
    ("design", ["-o", "/proc/r.json"], "/proc"),
    ("design", ["-o", "existing.json"], "--force"),
    ("design", [], "--output"),
    ("design", ["-o", "r.json", "--bogus"], "--bogus"),
    # export-mjcf
    ("export-mjcf", ["-o", "r.xml", "--segments", "0"], "1 to 8"),
    ("export-mjcf", ["-o", "r.xml", "--segments", "x"], "--segments"),
    ("export-mjcf", ["-o", "r.xml", "--preset", "nope"], "nope"),
    ("export-mjcf", ["-o", "r.xml", "--robot", "missing.json"], "missing.json"),
    ("export-mjcf", ["-o", "r.xml", "--robot", "bad.json"], "bad.json"),
    ("export-mjcf", ["-o", "r.xml", "--robot", "folder"], "folder"),
    ("export-mjcf", ["-o", "folder"], "folder"),
    ("export-mjcf", ["-o", "/proc/r.xml"], "/proc"),
    ("export-mjcf", [], "--output"),
    # sweep
    ("sweep", ["--out", "S", "--segments", "0"], "segments"),
    ("sweep", ["--out", "S", "--segments", "x"], "--segments"),
    ("sweep", ["--out", "S", "--segments", "9"], "segments"),
    ("sweep", ["--out", "S", "--step", "0"], "step"),
    ("sweep", ["--out", "S", "--step", "-10"], "step"),
    ("sweep", ["--out", "S", "--step", "nan"], "step"),
    ("sweep", ["--out", "S", "--step", "abc"], "--step"),
    ("sweep", ["--out", "S", "--hold", "0"], "hold"),
    ("sweep", ["--out", "S", "--hold", "-1"], "hold"),
    ("sweep", ["--out", "S", "--preset", "nope"], "nope"),
    ("sweep", ["--out", "S", "--robot", "missing.json"], "missing.json"),
    ("sweep", ["--out", "notes.txt"], "notes.txt"),
    ("sweep", ["--out", "/proc/S"], "/proc"),
    # collect
    ("collect", ["-o", "d.parquet", "--segments", "0"], "segments"),
    ("collect", ["-o", "d.parquet", "--design", "nope"], "--design"),
    ("collect", ["-o", "d.parquet", "--repeats", "abc"], "--repeats"),
    ("collect", ["-o", "d.parquet", "--seed", "-1"], "--seed"),
    ("collect", ["-o", "d.parquet", "--seed", BIG_SEED], "--seed"),
    ("collect", ["-o", "d.parquet", "--seed", HUGE], "--seed"),
    ("collect", ["-o", "d.parquet", "--seed", "1.5"], "--seed"),
    ("collect", ["-o", "d.parquet", "--workers", "0"], "--workers"),
    ("collect", ["-o", "d.parquet", "--workers", "-3"], "--workers"),
    ("collect", ["-o", "d.parquet", "--workers", "100000"], "--workers"),
    ("collect", ["-o", "d.parquet", "--workers", "200"], "--workers"),
    ("collect", ["-o", "d.parquet", "--scheduler", "a b"], "--scheduler"),
    ("collect", ["-o", "d.txt"], "parquet"),
    ("collect", ["-o", "folder.parquet"], "folder.parquet"),
    ("collect", ["-o", "existing.parquet"], "--force"),
    ("collect", ["-o", "/proc/d.parquet"], "/proc"),
    ("collect", ["-o", "notes.txt/d.parquet"], "notes.txt"),
    ("collect", ["-o", "d.parquet", "--figures", "notes.txt"], "notes.txt"),
    ("collect", ["-o", "V.parquet", "--vary", "pretension_N=1,2"], "folder"),
    ("collect", ["-o", "d.parquet", "--preset", "nope"], "nope"),
    ("collect", ["-o", "d.parquet", "--robot", "missing.json"], "missing.json"),
    ("collect", ["-o", "d.parquet", "--segments", "1", "2"], "extra argument"),
    # inspect
    ("inspect", ["missing.csv"], "missing.csv"),
    ("inspect", [], "Missing argument"),
    ("inspect", ["good.csv", "--inputs", "alpha,alpha"], "twice"),
    ("inspect", ["good.csv", "--inputs", ",,"], "--inputs"),
    ("inspect", ["good.csv", "--outputs", "nope"], "nope"),
    ("inspect", ["good.csv", "--direction", "sideways"], "--direction"),
    ("inspect", ["good.csv", "--order", ","], "--order"),
    ("inspect", ["good.csv", "--figures", "notes.txt"], "notes.txt"),
    ("inspect", ["good.csv", "--figures", "/proc/F"], "/proc"),
    # benchmark
    (
        "calibrate",
        [
            "--data",
            "good.csv",
            "--robot",
            "existing.json",
            "--out",
            "C",
            "--holdout-fraction",
            "1.5",
        ],
        "--holdout-fraction",
    ),
    (
        "calibrate",
        ["--data", "good.csv", "--robot", "existing.json", "--out", "C", "--starts", "-1"],
        "--starts",
    ),
    (
        "calibrate",
        ["--data", "good.csv", "--robot", "existing.json", "--out", "C", "--refine", "0"],
        "--refine",
    ),
    (
        "calibrate",
        ["--data", "good.csv", "--robot", "existing.json", "--out", "C", "--seed", "-1"],
        "--seed",
    ),
    (
        "calibrate",
        ["--data", "good.csv", "--robot", "existing.json", "--out", "C", "--inputs", "alpha,roll"],
        "roll",
    ),
    (
        "calibrate",
        ["--data", "good.csv", "--robot", "existing.json", "--out", "C", "--params", "stiffness"],
        "bending_stiffness_Nm2",
    ),
    ("calibrate", ["--data", "good.csv", "--robot", "bad.json", "--out", "C"], "bad.json"),
    ("calibrate", ["--data", "good.csv", "--robot", "nope.json", "--out", "C"], "nope.json"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--folds", "1"], "--folds"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--folds", "0"], "--folds"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--folds", "1000"], "--folds"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--folds", "x"], "--folds"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--test-size", "0"], "--test-size"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--test-size", "1.5"], "--test-size"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--test-size", "nan"], "--test-size"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--test-size", "inf"], "--test-size"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--trials", "0"], "--trials"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--seed", "-1"], "--seed"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--seed", BIG_SEED], "--seed"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--workers", "0"], "--workers"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--workers", "100000"], "--workers"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--models", "nope"], "nope"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--models", ","], "--models"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--models", "GB,GB"], "twice"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--on-leak", "nope"], "--on-leak"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--direction", "up"], "--direction"),
    ("benchmark", ["--data", "good.csv", "--out", "B", "--scheduler", "a b"], "--scheduler"),
    ("benchmark", ["--data", "good.csv", "--out", "notes.txt"], "notes.txt"),
    ("benchmark", ["--data", "good.csv", "--out", "/proc/B"], "/proc"),
    ("benchmark", ["--data", "missing.parquet", "--out", "B"], "missing.parquet"),
    ("benchmark", ["--data", "good.csv"], "--out"),
    # identify
    ("identify", ["-d", "good.csv", "-m", "M", "-o", "I", "--degree", "0"], "--degree"),
    ("identify", ["-d", "good.csv", "-m", "M", "-o", "I", "--degree", "99"], "--degree"),
    ("identify", ["-d", "good.csv", "-m", "M", "-o", "I", "--degree", "2.5"], "--degree"),
    ("identify", ["-d", "good.csv", "-m", "M", "-o", "I", "--degree", HUGE], "--degree"),
    ("identify", ["-d", "good.csv", "-m", "M", "-o", "I", "--degree", "٣"], "--degree"),
    ("identify", ["-d", "good.csv", "-m", "M", "-o", "I", "--grid-step", "0"], "--grid-step"),
    ("identify", ["-d", "good.csv", "-m", "M", "-o", "I", "--grid-step", "nan"], "--grid-step"),
    ("identify", ["-d", "good.csv", "-m", "M", "-o", "I", "--grid-step", "100"], "--grid-step"),
    ("identify", ["-d", "good.csv", "-m", "M", "-o", "I", "--seed", "-1"], "--seed"),
    ("identify", ["-d", "missing.csv", "-m", "M", "-o", "I"], "missing.csv"),
    ("identify", ["-d", "good.csv", "-m", "missing", "-o", "I"], "missing"),
    ("identify", ["-d", "good.csv", "-m", "M", "-o", "notes.txt"], "notes.txt"),
    ("identify", ["-d", "good.csv", "-m", "M", "-o", "/proc/I"], "/proc"),
    # validate
    ("validate", ["--tf", "tf.json", "-o", "V", "--refine", "-1"], "--refine"),
    ("validate", ["--tf", "tf.json", "-o", "V", "--refine", "1000"], "--refine"),
    ("validate", ["--tf", "tf.json", "-o", "V", "--random", "-1"], "--random"),
    ("validate", ["--tf", "tf.json", "-o", "V", "--random", "100000000"], "--random"),
    ("validate", ["--tf", "tf.json", "-o", "V", "--seed", "-1"], "--seed"),
    ("validate", ["--tf", "tf.json", "-o", "V", "--threads", "0"], "--threads"),
    ("validate", ["--tf", "tf.json", "-o", "V", "--workers", "0"], "--workers"),
    ("validate", ["--tf", "tf.json", "-o", "V", "--workers", "100000"], "--workers"),
    ("validate", ["--tf", "missing.json", "-o", "V"], "missing.json"),
    ("validate", ["--tf", "tf.json", "-o", "V", "--models", "missing"], "missing"),
    ("validate", ["--tf", "tf.json", "-o", "V", "--segments", "0"], "segments"),
    ("validate", ["--tf", "tf.json", "-o", "V", "--preset", "nope"], "nope"),
    ("validate", ["--tf", "tf.json", "-o", "V", "--robot", "missing.json"], "missing.json"),
    ("validate", ["--tf", "tf.json", "-o", "V", "--variants", "missing"], "missing"),
    ("validate", ["--tf", "tf.json", "-o", "notes.txt"], "notes.txt"),
    ("validate", ["--tf", "tf.json", "-o", "/proc/V"], "/proc"),
    # run
    ("run", ["-o", "R", "--repeats", "0"], "repeats"),
    ("run", ["-o", "R", "--repeats", "1000"], "repeats"),
    ("run", ["-o", "R", "--workers", "0"], "workers"),
    ("run", ["-o", "R", "--workers", "100000"], "workers"),
    ("run", ["-o", "R", "--seed", "-1"], "seed"),
    ("run", ["-o", "R", "--seed", BIG_SEED], "seed"),
    ("run", ["-o", "R", "--seed", HUGE], "--seed"),
    ("run", ["-o", "R", "--segments", "0"], "segments"),
    ("run", ["-o", "R", "--segments", "9"], "segments"),
    ("run", ["-o", "R", "--folds", "1"], "folds"),
    ("run", ["-o", "R", "--test-size", "2"], "test_size"),
    ("run", ["-o", "R", "--trials", "0"], "trials"),
    ("run", ["-o", "R", "--models", "nope"], "nope"),
    ("run", ["-o", "R", "--models", "GB,GB"], "twice"),
    ("run", ["-o", "R", "--on-leak", "nope"], "--on-leak"),
    ("run", ["-o", "R", "--preset", "nope"], "nope"),
    ("run", ["-o", "R", "--robot", "missing.json"], "missing.json"),
    ("run", ["-o", "R", "--robot", "bad.json"], "bad.json"),
    ("run", ["-o", "R", "--config", "missing.toml"], "missing.toml"),
    ("run", ["-o", "R", "--config", "folder"], "folder"),
    ("run", ["-o", "R", "--config", "bad.toml"], "bad.toml"),
    ("run", ["-o", "R", "--config", "deep.toml"], "deep.toml"),
    ("run", ["-o", "R", "--config", "huge.toml"], "huge.toml"),
    ("run", ["-o", "R", "--config", "utf16.toml"], "UTF-16"),
    ("run", ["-o", "R", "--config", "wrongtype.toml"], "repeats"),
    ("run", ["-o", "R", "--data", "missing.csv"], "missing.csv"),
    ("run", ["-o", "R", "--data", "good.csv", "--inputs", ""], "--inputs"),
    ("run", ["-o", "R", "--scheduler", "a b"], "scheduler"),
    ("run", ["-o", "notes.txt"], "notes.txt"),
    ("run", ["-o", "/proc/R"], "/proc"),
    # config
    ("config", [], "--default"),
    ("config", ["--check", "missing.toml"], "missing.toml"),
    ("config", ["--check", "bad.toml"], "bad.toml"),
    ("config", ["--check", "deep.toml"], "deep.toml"),
    ("config", ["--check", "huge.toml"], "huge.toml"),
    ("config", ["--check", "wrongtype.toml"], "repeats"),
    ("config", ["--check", "folder"], "folder"),
    # report
    ("report", ["missing"], "missing"),
    ("report", ["notes.txt"], "notes.txt"),
    ("report", ["folder", "--surface-points", "1"], "--surface-points"),
    ("report", ["folder", "--surface-points", "1000"], "--surface-points"),
    ("report", [], "Missing argument"),
    # emulate (checked before the emulator starts: nothing written)
    ("emulate", ["--preset", "nope"], "nope"),
    ("emulate", ["--segments", "0"], "segments"),
    ("emulate", ["--robot", "missing.json"], "missing.json"),
    ("emulate", ["--angle-noise", "-1"], "--angle-noise"),
    ("emulate", ["--angle-noise", "x"], "--angle-noise"),
    ("emulate", ["--hardware-out", "/proc/hw.toml"], "/proc"),
    # the top level
    ("nope", [], "nope"),
]


@pytest.fixture
def workdir(tmp_path, monkeypatch) -> Path:
    """An empty working folder with the files the cases name, made the current one."""
    rows = [f"{a},{b},{a / 1.5:.4f},{b / 1.732 - a / 3:.4f},{-b / 1.732 - a / 3:.4f}"
            for a in (-20, 0, 20) for b in (-20, 0, 20) for _ in range(2)]  # fmt: skip
    (tmp_path / "good.csv").write_text("alpha,beta,L1,L2,L3\n" + "\n".join(rows) + "\n")
    (tmp_path / "bad.json").write_text("{not json")
    (tmp_path / "existing.json").write_text("{}\n")
    (tmp_path / "existing.parquet").write_bytes(b"my earlier data")
    (tmp_path / "notes.txt").write_text("my notes\n")
    (tmp_path / "tf.json").write_text("{}\n")
    (tmp_path / "bad.toml").write_text("[run\nseed = 1\n")
    (tmp_path / "deep.toml").write_text("[run]\nseed = " + "[" * 5000 + "]" * 5000 + "\n")
    (tmp_path / "huge.toml").write_text(f"[run]\nseed = {HUGE}\n")
    (tmp_path / "utf16.toml").write_bytes("[run]\nseed = 1\n".encode("utf-16"))
    (tmp_path / "wrongtype.toml").write_text('[collect]\nrepeats = "five"\n')
    (tmp_path / "folder").mkdir()
    (tmp_path / "folder.parquet").mkdir()
    (tmp_path / "M").mkdir()
    monkeypatch.chdir(tmp_path)
    return tmp_path


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` with its bytes (folders as empty entries)."""
    return {
        str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else b"")
        for p in sorted(folder.rglob("*"))
    }


def run_in_process(argv: list[str], env: dict[str, str] | None = None) -> tuple[int, str, str]:
    """``continuumlab ARGV`` as the script runs it, in this process: (code, stdout, stderr)."""
    with CliRunner().isolation(env=env) as (out, err, _):
        code = run_cli(argv)
        return code, out.getvalue().decode(), err.getvalue().decode()


def test_the_table_covers_every_command():
    """A new command must get its bad values here too."""
    commands = {c.name or c.callback.__name__ for c in app.registered_commands if c.callback}
    assert commands == {command for command, _, _ in CASES} - {"nope"}


@pytest.mark.parametrize(
    ("command", "args", "needle"),
    CASES,
    ids=[f"{c}-{i}" for i, (c, _, _) in enumerate(CASES)],
)
def test_bad_value_is_one_error_line_exit_2_and_writes_nothing(workdir, command, args, needle):
    before = snapshot(workdir)
    code, stdout, stderr = run_in_process([command, *args])
    lines = stderr.splitlines()
    assert code == EXIT_USER, f"exit {code}\nstdout:\n{stdout}\nstderr:\n{stderr}"
    assert len(lines) == 1, stderr
    assert lines[0].startswith("error: "), lines[0]
    assert needle in lines[0], f"{needle!r} not in {lines[0]!r}"
    assert "Traceback" not in stderr + stdout
    assert len(lines[0]) < 2100  # a 5,000-digit value is cut, never echoed whole
    assert snapshot(workdir) == before


def test_case_counts_per_command(capsys):
    """The entry-point counts of the closing note (printed with pytest -s)."""
    counts = Counter(command for command, _, _ in CASES)
    with capsys.disabled():
        print("\nbad-value cases per command:", dict(sorted(counts.items())))
    assert all(n >= 5 for c, n in counts.items() if c != "nope")


# ---------------------------------------------------------------------------
# --force: collect and design refuse to replace an existing file without it
# ---------------------------------------------------------------------------


def test_design_force_overwrites_and_without_it_the_file_is_kept(workdir):
    code, _, stderr = run_in_process(["design", "-o", "existing.json", "--segments", "2"])
    assert code == EXIT_USER and "pass --force" in stderr
    assert (workdir / "existing.json").read_text() == "{}\n"
    code, _, stderr = run_in_process(
        ["design", "-o", "existing.json", "--segments", "2", "--force"]
    )
    assert code == 0, stderr
    assert '"segments": 2' in (workdir / "existing.json").read_text()


def test_collect_force_overwrites_an_existing_dataset(workdir):
    args = ["collect", "--segments", "1", "--step", "90", "--repeats", "2", "--no-progress"]
    code, _, stderr = run_in_process([*args, "-o", "existing.parquet"])
    assert code == EXIT_USER and "pass --force" in stderr
    assert (workdir / "existing.parquet").read_bytes() == b"my earlier data"
    code, _, stderr = run_in_process([*args, "-o", "existing.parquet", "--force"])
    assert code == 0, stderr
    data = pd.read_parquet(workdir / "existing.parquet")
    assert len(data) == 9 * 2  # 3 x 3 targets at step 90, 2 repeats


# ---------------------------------------------------------------------------
# internal errors: exit 1, one line with the hint; the traceback only on request
# ---------------------------------------------------------------------------


def _broken_design(*args, **kwargs):
    raise ZeroDivisionError("float division by zero")


@pytest.mark.parametrize("debug", [False, True])
def test_a_bug_is_exit_1_with_a_hint_and_a_traceback_only_in_debug(workdir, monkeypatch, debug):
    monkeypatch.setattr("continuumlab.cli.robot.robot_design", _broken_design)
    env = {"CONTINUUMLAB_DEBUG": "1" if debug else ""}
    code, _, stderr = run_in_process(["design", "-o", "r.json"], env=env)
    assert code == EXIT_BUG
    last = stderr.splitlines()[-1]
    assert last.startswith("internal error: ZeroDivisionError: float division by zero")
    assert "this is a bug" in last and "CONTINUUMLAB_DEBUG=1" in last
    assert ("Traceback" in stderr) is debug
    assert len(stderr.splitlines()) == 1 or debug
    assert not (workdir / "r.json").exists()


def test_full_disk_is_a_user_error_not_a_bug(workdir, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(28, "No space left on device", "r.json")

    monkeypatch.setattr("continuumlab.cli.robot.robot_design", full)
    code, _, stderr = run_in_process(["design", "-o", "r.json"])
    assert code == EXIT_USER
    assert stderr == "error: r.json: No space left on device\n"


def test_help_and_success_exit_0(workdir):
    code, stdout, _ = run_in_process(["--help"])
    assert code == 0 and "collect" in stdout
    code, stdout, _ = run_in_process(["config", "--default"])
    assert code == 0 and "[run]" in stdout


# ---------------------------------------------------------------------------
# the real script: exit codes seen by a shell, Ctrl-C with worker processes
# ---------------------------------------------------------------------------

SCRIPT = [sys.executable, "-m", "continuumlab.cli"]


def test_script_user_error_and_usage_error_are_one_line_exit_2(workdir):
    for args, needle in (
        (["run", "--seed", "-1"], "seed"),
        (["collect", "--repeats", "x"], "--repeats"),
    ):
        done = subprocess.run(
            [*SCRIPT, *args], cwd=workdir, capture_output=True, text=True, timeout=120
        )
        assert done.returncode == EXIT_USER
        assert done.stderr.count("\n") == 1 and done.stderr.startswith("error: ")
        assert needle in done.stderr


def _interrupt_collect(
    folder: Path, *extra: str, after: str = "*.npz"
) -> subprocess.CompletedProcess:
    """Start a 2-worker collection, press Ctrl-C (SIGINT to its process group, as a
    terminal does) once a file matching ``after`` is in its checkpoint (``*.npz``: the
    workers finished a first chunk; ``manifest.json``: the collection has just
    started, its workers are starting); its outcome."""
    # 13 x 13 targets: 3 inverse chunks of 64 and 6 path chunks on 2 workers, so the
    # collection is still running when the first chunk is in
    args = ["collect", "--segments", "2", "--step", "15", "--repeats", "2", "--workers", "2"]
    proc = subprocess.Popen(
        [*SCRIPT, *args, *extra, "--no-progress", "-o", "d.parquet"],
        cwd=folder,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        preexec_fn=from_a_terminal,
    )
    partial = folder / "d.parquet.partial"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and proc.poll() is None:
        if partial.is_dir() and any(partial.glob(after)):
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the collection ended before it could be interrupted"
    os.killpg(proc.pid, signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(proc.args, proc.returncode, stdout, stderr)


@pytest.mark.slow
def test_ctrl_c_with_local_workers_is_one_line_130_and_a_rerun_resumes(tmp_path):
    done = _interrupt_collect(tmp_path)
    assert done.returncode == EXIT_INTERRUPTED, done.stderr
    assert done.stderr == "interrupted; rerun to resume\n"  # no worker's traceback
    kept = sorted(p.name for p in (tmp_path / "d.parquet.partial").glob("*.npz"))
    assert kept, "the finished chunks are kept for the rerun"
    again = subprocess.run(
        [*SCRIPT, "collect", "--segments", "2", "--step", "15", "--repeats", "2",
         "--workers", "2", "--no-progress", "-o", "d.parquet"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert again.returncode == 0, again.stderr
    assert len(pd.read_parquet(tmp_path / "d.parquet")) == 13 * 13 * 2
    assert not (tmp_path / "d.parquet.partial").exists()


@pytest.mark.slow
def test_ctrl_c_on_a_local_dask_cluster_is_one_line_130(tmp_path):
    pytest.importorskip("distributed")
    # the cluster is up when the checkpoint's manifest is written: its workers are busy
    # importing and starting the first tasks, where a worker's traceback would show
    done = _interrupt_collect(tmp_path, "--scheduler", "local", after="manifest.json")
    assert done.returncode == EXIT_INTERRUPTED, done.stderr
    assert done.stderr == "interrupted; rerun to resume\n"


def test_ctrl_c_in_a_command_that_does_not_resume_says_only_interrupted(workdir, monkeypatch):
    def pressed(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("continuumlab.cli.robot.robot_design", pressed)
    assert run_in_process(["design", "-o", "r.json"])[::2] == (EXIT_INTERRUPTED, "interrupted\n")
    monkeypatch.setattr("continuumlab.cli.data.robot_design", pressed)
    code, _, stderr = run_in_process(["collect", "-o", "d.parquet"])
    assert (code, stderr) == (EXIT_INTERRUPTED, "interrupted; rerun to resume\n")
