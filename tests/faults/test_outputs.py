"""Faults while writing results: a result folder is complete or absent, never half-written.

Injected here, on the writers every command uses (issue 13):

* a full disk at **every write index** of a benchmark save (leaderboard, tables,
  models) and of an identify save (functions, equations, C headers): the k-th
  temporary file is a link to ``/dev/full``, so its writer gets ``ENOSPC`` from
  the kernel at its first write, whatever library writes it;
* Ctrl-C at every write index; a failing final rename;
* ``SIGKILL`` at random moments of a loop of staged writes (another process);
* a real small ``tmpfs`` that fills up (skipped, with its reason, where mounting
  is not permitted);
* the stale-output case of the issue through the CLI (``benchmark --models
  Ridge,GPR`` then ``--models Ridge`` into the same ``--out``) and the CLI's
  answers to output paths that cannot be written (300-character names, fifos,
  links to ``/dev/null``).

After each fault: the error is one :class:`~continuumlab.errors.OutputError` line
naming the file where it was going (never the hidden staging folder), the old
folder is byte-identical (or the folder is absent after a failed first run), and
no temporary file or staging folder is left.
"""

from __future__ import annotations

import errno
import importlib
import os
import signal
import stat
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import continuumlab.result_folder as crf
from continuumlab.errors import OutputError
from continuumlab.result_folder import MARKER, staged_folder

REAL_MKSTEMP = tempfile.mkstemp


def _tree(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (hidden ones too) and its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def _hidden_leftovers(root: Path) -> list[str]:
    """Temporary files or staging folders anywhere under ``root`` (the marker excepted)."""
    return sorted(str(p.relative_to(root)) for p in root.rglob(".*") if p.name != MARKER)


class FaultAt:
    """Stands in for ``tempfile.mkstemp``: the k-th temporary file under ``root`` fails.

    ``kind="full"``: the temporary name is a link to ``/dev/full``, so whatever
    library writes it gets ``ENOSPC`` from the kernel (atomic_path never renames
    or chmods a link). ``kind="interrupt"``: KeyboardInterrupt at that file.
    """

    def __init__(self, root: Path, k: int, kind: str = "full") -> None:
        self.root, self.k, self.kind, self.calls = str(root), k, kind, 0

    def __call__(self, *args, **kw):
        fd, name = REAL_MKSTEMP(*args, **kw)
        if not name.startswith(self.root):
            return fd, name
        k, self.calls = self.calls, self.calls + 1
        if k != self.k:
            return fd, name
        if self.kind == "interrupt":
            os.close(fd)
            os.unlink(name)
            raise KeyboardInterrupt
        os.close(fd)
        os.unlink(name)
        os.symlink("/dev/full", name)
        return os.open(os.devnull, os.O_RDONLY), name


needs_dev_full = pytest.mark.skipif(
    not os.path.exists("/dev/full"), reason="no /dev/full here to fail writes for real"
)


# --- the results to write: a small benchmark (Ridge, GPR) and its identification ---------


@pytest.fixture(scope="module")
def results():
    """A Leaderboard of Ridge and GPR on the paper's law with noise, and its Identification."""
    from continuumlab.data.dataset import Dataset
    from continuumlab.evaluate.benchmark import benchmark
    from continuumlab.identify import identify
    from continuumlab.models.zoo import default_zoo

    rng = np.random.default_rng(0)
    a, b = np.meshgrid(np.linspace(-20, 20, 5), np.linspace(-20, 20, 5))
    X = np.repeat(np.c_[a.ravel(), b.ravel()], 2, axis=0)
    law = np.c_[X[:, 0] / 1.5, X[:, 1] / 1.732 - X[:, 0] / 3, -X[:, 1] / 1.732 - X[:, 0] / 3]
    noisy = law + rng.normal(0, 0.05, law.shape)
    ds = Dataset.from_arrays(X, noisy, target_id=np.repeat(np.arange(25), 2))
    board = benchmark(ds, default_zoo(seed=0, names=["Ridge", "GPR"]), folds=2, progress=False)
    ident = identify(ds, board.fitted, split=board.split, grid_step_deg=5.0)
    return ds, board, ident


def _save_benchmark(board, out: Path, figures: bool = False) -> None:
    """What ``benchmark`` writes, as it writes it (cli/learn.py)."""
    from continuumlab.report.tables import save_leaderboard

    with staged_folder(out) as stage:
        save_leaderboard(board, stage)
        if figures:
            from continuumlab.report.figures.models import write_benchmark_figures

            write_benchmark_figures(board, stage / "figures")


def _save_identify(ident, out: Path) -> None:
    """What ``identify --no-figures`` writes (cli/learn.py)."""
    with staged_folder(out) as stage:
        ident.save(stage)


def _writes(save, obj, root: Path, monkeypatch) -> int:
    """How many files ``save`` writes through atomic_path (the marker included)."""
    counter = FaultAt(root, -1)
    monkeypatch.setattr(tempfile, "mkstemp", counter)
    save(obj, root / "count")
    monkeypatch.setattr(tempfile, "mkstemp", REAL_MKSTEMP)
    return counter.calls


def _fault_every_index(save, obj, tmp_path, monkeypatch, *, kind: str, old: bool) -> int:
    out = tmp_path / "B"
    n = _writes(save, obj, tmp_path, monkeypatch)
    assert n >= 7  # the marker, the tables and the models (or functions and headers)
    if old:
        save(obj, out)
    before = _tree(out) if old else None
    for k in range(n):
        monkeypatch.setattr(tempfile, "mkstemp", FaultAt(tmp_path, k, kind))
        if kind == "full":
            with pytest.raises(OutputError) as exc:
                save(obj, out)
            line = str(exc.value)
            assert "\n" not in line and "disk full" in line, line
            assert str(out) in line and ".staging" not in line, line
        else:
            with pytest.raises(KeyboardInterrupt):
                save(obj, out)
        monkeypatch.setattr(tempfile, "mkstemp", REAL_MKSTEMP)
        if old:
            assert _tree(out) == before, f"write {k} of {n}: the old folder changed"
        else:
            assert not out.exists(), f"write {k} of {n}: a half-written folder"
        assert sorted(p.name for p in tmp_path.iterdir()) == (["B", "count"] if old else ["count"])
        assert _hidden_leftovers(tmp_path) == [], f"write {k}: {_hidden_leftovers(tmp_path)}"
    # and with no fault, the same call writes the new folder whole
    save(obj, out)
    assert set(_tree(out)) == set(_tree(tmp_path / "count"))
    return n


@needs_dev_full
@pytest.mark.parametrize("old", [True, False], ids=["rewrite", "first-run"])
def test_disk_full_at_every_write_of_a_benchmark_save(results, tmp_path, monkeypatch, old):
    _, board, _ = results
    _fault_every_index(_save_benchmark, board, tmp_path, monkeypatch, kind="full", old=old)


@needs_dev_full
def test_disk_full_at_every_write_of_an_identify_save(results, tmp_path, monkeypatch):
    _, _, ident = results
    _fault_every_index(_save_identify, ident, tmp_path, monkeypatch, kind="full", old=True)


@pytest.mark.parametrize("old", [True, False], ids=["rewrite", "first-run"])
def test_ctrl_c_at_every_write_of_an_identify_save(results, tmp_path, monkeypatch, old):
    _, _, ident = results
    _fault_every_index(_save_identify, ident, tmp_path, monkeypatch, kind="interrupt", old=old)


@needs_dev_full
def test_disk_full_in_a_figure_leaves_the_old_results(results, tmp_path, monkeypatch):
    """The issue's 'models without figures': a figure that cannot be written leaves the old
    folder whole, not new models beside old figures."""
    _, board, _ = results
    out = tmp_path / "B"
    _save_benchmark(board, out)
    before = _tree(out)
    n = _writes(_save_benchmark, board, tmp_path, monkeypatch)  # the figures come after these
    monkeypatch.setattr(tempfile, "mkstemp", FaultAt(tmp_path, n))
    with pytest.raises(OutputError, match=r"figures.*disk full"):
        _save_benchmark(board, out, figures=True)
    monkeypatch.setattr(tempfile, "mkstemp", REAL_MKSTEMP)
    assert _tree(out) == before and _hidden_leftovers(tmp_path) == []


@pytest.mark.parametrize("two_renames", [False, True], ids=["exchange", "two-renames"])
def test_a_failing_final_rename_leaves_the_old_folder(tmp_path, monkeypatch, two_renames):
    out = tmp_path / "B"
    with staged_folder(out) as stage:
        (stage / "a.csv").write_text("old")
    before = _tree(out)
    real_rename = os.rename

    def rename(src, dst, *a, **kw):
        if Path(dst) == out and ".staging-" in str(src):  # moving the new folder in
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(dst))
        return real_rename(src, dst, *a, **kw)

    def exchange(a, b):
        if two_renames:
            return False
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(b))

    monkeypatch.setattr(crf, "_exchange", exchange)
    monkeypatch.setattr(os, "rename", rename)
    with pytest.raises(OutputError, match="disk full"), staged_folder(out) as stage:
        (stage / "a.csv").write_text("new")
    monkeypatch.undo()
    assert _tree(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["B"]


def test_no_room_for_the_staging_folder(tmp_path, monkeypatch):
    def mkdtemp(*a, **kw):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(tempfile, "mkdtemp", mkdtemp)
    with pytest.raises(OutputError, match="disk full"), staged_folder(tmp_path / "B"):
        pass  # pragma: no cover
    assert list(tmp_path.iterdir()) == []


# --- SIGKILL at random moments -----------------------------------------------------------

WRITER = """
import sys
from pathlib import Path
from continuumlab.io import atomic_path
from continuumlab.result_folder import staged_folder
out = Path(sys.argv[1])
gen = 0
print("ready", flush=True)
while True:
    gen += 1
    with staged_folder(out) as stage:
        for i in range(20):
            with atomic_path(stage / "sub" / f"f{i:02d}.txt") as tmp:
                tmp.write_text(f"{gen}\\n" * (200 * (i + 1)))
"""


def _consistent(out: Path) -> bool:
    """A folder of one generation, every file whole: what a finished staging wrote."""
    files = sorted((out / "sub").iterdir())
    if [p.name for p in files] != [f"f{i:02d}.txt" for i in range(20)]:
        return False
    gens = set()
    for i, p in enumerate(files):
        lines = p.read_text().splitlines()
        if len(lines) != 200 * (i + 1):
            return False
        gens.update(lines)
    return len(gens) == 1 and (out / MARKER).is_file()


def test_sigkill_at_random_moments_never_leaves_a_half_folder(tmp_path):
    rng = np.random.default_rng(13)
    out = tmp_path / "R"
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    for delay in rng.uniform(0.05, 0.6, 8):
        proc = subprocess.Popen(
            [sys.executable, str(script), str(out)], stdout=subprocess.PIPE, text=True
        )
        assert proc.stdout is not None and proc.stdout.readline().strip() == "ready"
        time.sleep(float(delay))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        proc.stdout.close()
        if out.exists():
            assert _consistent(out), f"killed after {delay:.2f} s: a half-written folder"
        # what the killed writer left is cleared by the next staging into the same folder
        before = _tree(out) if out.exists() else None
        with pytest.raises(RuntimeError), staged_folder(out):
            raise RuntimeError("stop before writing")
        assert (_tree(out) if out.exists() else None) == before
        assert [p.name for p in tmp_path.iterdir() if p.name != "writer.py"] in ([], ["R"])
        assert _hidden_leftovers(tmp_path) == []


# --- a real disk that fills up -------------------------------------------------------------


@pytest.fixture
def small_disk(tmp_path):
    """A 400 KiB tmpfs at tmp_path/disk, or a skip saying why it cannot be mounted."""
    disk = tmp_path / "disk"
    disk.mkdir()
    try:
        done = subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "size=400k", "tmpfs", str(disk)],
            capture_output=True,
            text=True,
            timeout=20,
        )
    except (OSError, subprocess.TimeoutExpired) as exc:
        pytest.skip(f"cannot run mount: {exc}")
    if done.returncode != 0:
        pytest.skip(f"mount -t tmpfs not permitted here: {done.stderr.strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], capture_output=True, timeout=20)


@pytest.mark.skipif(os.geteuid() != 0, reason="mounting a small tmpfs needs root")
def test_a_real_full_disk(results, small_disk):
    """A benchmark folder (GPR's model is ~240 KiB) fits once in 400 KiB, not twice: the
    rewrite runs out of room while the old folder is still there, and leaves it whole."""
    _, board, _ = results
    out = small_disk / "B"
    _save_benchmark(board, out)
    before = _tree(out)
    with pytest.raises(OutputError) as exc:
        _save_benchmark(board, out)
    line = str(exc.value)
    assert "disk full" in line and "\n" not in line and str(out) in line
    assert _tree(out) == before
    assert [p.name for p in small_disk.iterdir()] == ["B"] and _hidden_leftovers(small_disk) == []


# --- through the CLI ----------------------------------------------------------------------


def _cli(*args):
    """Run a command in-process: (exit code, output); as main() does, a ContinuumLabError
    escaping the command is ``error: <message>`` and exit 2 (CliRunner skips main())."""
    from continuumlab.cli import app
    from continuumlab.errors import ContinuumLabError

    result = CliRunner().invoke(app, [str(a) for a in args])
    exc = result.exception
    if isinstance(exc, ContinuumLabError):
        return 2, f"error: {exc}\n"
    if exc is not None and not isinstance(exc, SystemExit):
        raise AssertionError(f"continuumlab {args[0]} crashed: {exc!r}") from exc
    return result.exit_code, result.output


def _user_error(result, *needles):
    code, output = result
    assert code == 2, output
    assert "Traceback" not in output
    line = output.strip()
    assert line.startswith("error:") and "\n" not in line, line
    for needle in needles:
        assert needle in line, line
    return line


def test_a_rerun_with_fewer_models_leaves_no_stale_files(results, tmp_path):
    """The issue's case: --models Ridge,GPR then --models Ridge into the same --out."""
    ds, _, _ = results
    data = ds.save(tmp_path / "d.parquet")
    out = tmp_path / "X"
    base = ("benchmark", "--data", data, "--folds", "2", "--out", out)
    assert _cli(*base, "--models", "Ridge,GPR")[0] == 0
    assert (out / "models" / "GPR.skops").is_file()
    assert (out / "figures" / "predictions_GPR.png").is_file()
    code, output = _cli(*base, "--models", "Ridge")
    assert code == 0, output
    names = {p.name for p in out.rglob("*")}
    assert not {n for n in names if "GPR" in n}, sorted(names)
    assert {"Ridge.skops", "predictions_Ridge.png", "leaderboard.csv"} <= names
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


@pytest.mark.parametrize(
    "command",
    [
        ["benchmark", "--data", "{data}", "--models", "Ridge", "--out", "{out}"],
        ["identify", "--data", "{data}", "--models", "{tmp}", "--out", "{out}"],
        # --tf exists (any file: the output is checked before the transfer functions are read)
        ["validate", "--tf", "{data}", "--out", "{out}"],
        ["sweep", "--segments", "1", "--out", "{out}"],
        ["collect", "--vary", "segments=1,2", "--out", "{out}"],
        ["collect", "--out", "{out}.parquet"],
        ["design", "-o", "{out}.json"],
        ["export-mjcf", "-o", "{out}.xml"],
    ],
    ids=lambda c: c[0] + ("-vary" if "--vary" in c else ""),
)
def test_a_300_character_out_is_one_line_before_any_work(results, tmp_path, command):
    ds, _, _ = results
    data = ds.save(tmp_path / "d.parquet")
    out = tmp_path / ("o" * 300)
    args = [a.format(data=data, tmp=tmp_path, out=out) for a in command]
    line = _user_error(_cli(*args), " bytes; a file or folder name has at most 255")
    assert len(line) < 200  # the long name is not echoed whole
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.parquet"]


@pytest.mark.parametrize("special", ["fifo", "link to /dev/null"])
@pytest.mark.parametrize(
    "command",
    [
        ["design", "-o", "{target}"],
        ["export-mjcf", "-o", "{target}"],
        ["collect", "--out", "{target}"],
        ["sweep", "--segments", "1", "--out", "{target}"],
    ],
    ids=lambda c: c[0],
)
def test_special_targets_are_refused_and_left_alone(tmp_path, command, special):
    target = tmp_path / ("robot.parquet" if command[0] == "collect" else "robot.json")
    if special == "fifo":
        os.mkfifo(target)
    else:
        target.symlink_to("/dev/null")  # a link in tmp_path: /dev/null itself is only read
    args = [a.format(target=target) for a in command]
    line = _user_error(_cli(*args), str(target))
    if command[0] in ("collect", "sweep"):
        assert ("fifo" if special == "fifo" else "symbolic link (to /dev/null)") in line
    if special == "fifo":
        assert stat.S_ISFIFO(target.lstat().st_mode)
    else:
        assert os.readlink(target) == "/dev/null"
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert [p.name for p in tmp_path.iterdir()] == [target.name]


def test_python_writers_refuse_special_targets(results, tmp_path):
    """Dataset.save and to_csv, RobotDesign.save: the same rule as the commands."""
    from continuumlab.robot.design import RobotDesign

    ds, _, _ = results
    fifo = tmp_path / "d.parquet"
    os.mkfifo(fifo)
    link = tmp_path / "d.csv"
    link.symlink_to("/dev/null")
    with pytest.raises(OutputError, match="fifo"):
        ds.save(fifo)
    with pytest.raises(OutputError, match="/dev/null"):
        ds.to_csv(link)
    with pytest.raises(OutputError, match="/dev/null"):
        RobotDesign().save(link)
    assert stat.S_ISFIFO(fifo.lstat().st_mode) and os.readlink(link) == "/dev/null"


def test_a_foreign_out_folder_is_refused_before_the_benchmark(results, tmp_path, monkeypatch):
    ds, _, _ = results
    data = ds.save(tmp_path / "d.parquet")

    def no_fit(*args, **kwargs):
        raise AssertionError("the models were fitted before the folder was refused")

    # refused before the fits, not after: a fit is a failure (not a clock, which a
    # busy machine would fail)
    # (the module, not the package's benchmark function of the same name)
    module = importlib.import_module("continuumlab.evaluate.benchmark")
    monkeypatch.setattr(module, "run_fits", no_fit)
    line = _user_error(
        _cli("benchmark", "--data", data, "--models", "GPR", "--out", tmp_path), "d.parquet"
    )
    assert "not empty" in line or "holds the input" in line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.parquet"]
