"""Atomic output: a file is complete or absent; bad output paths are clear errors."""

from __future__ import annotations

import errno
import os
import shutil
import stat
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from continuumlab.errors import OutputError
from continuumlab.io import (
    atomic_path,
    check_output_file,
    check_output_folder,
    current_umask,
)
from continuumlab.result_folder import MARKER, check_result_folder, staged_folder


def test_failed_write_leaves_nothing(tmp_path):
    target = tmp_path / "out.csv"
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("interrupted")
    assert list(tmp_path.iterdir()) == []


def test_failed_rewrite_keeps_the_old_file(tmp_path):
    target = tmp_path / "out.csv"
    target.write_text("old")
    with pytest.raises(KeyboardInterrupt), atomic_path(target) as tmp:
        tmp.write_text("new but unfinished")
        raise KeyboardInterrupt
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.csv"]


def test_a_folder_in_place_of_the_file_is_a_clear_error(tmp_path):
    (tmp_path / "robot.xml").mkdir()
    with pytest.raises(OutputError, match="is a folder"):
        check_output_file(tmp_path / "robot.xml")
    with pytest.raises(OutputError, match="is a folder"), atomic_path(tmp_path / "robot.xml"):
        pass


def test_a_file_in_the_way_of_the_folder_is_a_clear_error(tmp_path):
    (tmp_path / "notes").write_text("mine")
    with pytest.raises(OutputError, match="is a file"):
        check_output_folder(tmp_path / "notes" / "results", create=False)
    with pytest.raises(OutputError, match="is a file"):
        check_output_file(tmp_path / "notes" / "a.csv")
    assert (tmp_path / "notes").read_text() == "mine"


def test_checking_without_create_leaves_no_folder(tmp_path):
    check_output_folder(tmp_path / "a" / "b", create=False)
    assert not (tmp_path / "a").exists()
    check_output_folder(tmp_path / "a" / "b")
    assert (tmp_path / "a" / "b").is_dir()


def test_jsonable_makes_strict_json_of_numpy_and_paths():
    import json
    from pathlib import Path

    import numpy as np

    from continuumlab.io import json_default, jsonable

    doc = {"a": np.float64("nan"), "b": [np.int64(2), np.inf], "c": np.arange(2), "d": Path("x")}
    assert jsonable(doc) == {"a": None, "b": [2, None], "c": [0, 1], "d": "x"}
    json.dumps(jsonable(doc), allow_nan=False)  # strict JSON: would raise on NaN
    assert json.dumps({"k": np.float32(0.5)}, default=json_default) == '{"k": 0.5}'


def test_jsonable_handles_what_the_other_clean_ups_handled():
    """The values closed_loop._clean and export._clean cleaned: one clean-up for all."""
    import json

    import numpy as np
    import pandas as pd

    from continuumlab.io import jsonable

    doc = {
        "series": pd.Series([1.5, np.nan]),  # export._clean: anything with tolist
        "matrix": np.array([[1.0, -np.inf], [np.float32(2.5), 0.0]]),
        "flag": np.bool_(False),  # closed_loop._clean: numpy scalars
        "small": np.float32(0.25),
        "nested": ({"x": (np.int32(3), float("nan"))},),
        "labels": {"b", "a"},
        7: None,
    }
    out = jsonable(doc)
    assert out == {
        "series": [1.5, None],
        "matrix": [[1.0, None], [2.5, 0.0]],
        "flag": False,
        "small": 0.25,
        "nested": [{"x": [3, None]}],
        "labels": ["a", "b"],
        "7": None,
    }
    assert type(out["flag"]) is bool and type(out["nested"][0]["x"][0]) is int
    assert json.loads(json.dumps(out, allow_nan=False)) == out


# --- what may be replaced: only a regular file (issue 13) --------------------------------


def _one_line(exc: pytest.ExceptionInfo) -> str:
    text = str(exc.value)
    assert "\n" not in text and "Traceback" not in text
    return text


def test_a_fifo_is_refused_and_left_a_fifo(tmp_path):
    fifo = tmp_path / "out.csv"
    os.mkfifo(fifo)
    for check in (
        lambda: check_output_file(fifo, create=False),
        lambda: atomic_path(fifo).__enter__(),
    ):
        with pytest.raises(OutputError) as exc:
            check()
        assert "fifo" in _one_line(exc) and str(fifo) in str(exc.value)
    assert stat.S_ISFIFO(fifo.lstat().st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv"]  # no temporary file


def test_a_link_to_dev_null_is_refused_and_dev_null_untouched(tmp_path):
    # a link inside tmp_path: the real /dev/null is only ever looked at
    link = tmp_path / "robot.xml"
    link.symlink_to("/dev/null")
    with pytest.raises(OutputError) as exc, atomic_path(link) as tmp:
        tmp.write_text("<mujoco/>")
    assert "symbolic link (to /dev/null)" in _one_line(exc)
    assert os.readlink(link) == "/dev/null"
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)
    assert [p.name for p in tmp_path.iterdir()] == ["robot.xml"]


def test_a_link_to_a_regular_file_is_refused_not_followed(tmp_path):
    mine = tmp_path / "mine.json"
    mine.write_text("keep")
    link = tmp_path / "design.json"
    link.symlink_to(mine)
    with pytest.raises(OutputError, match="symbolic link"), atomic_path(link) as tmp:
        tmp.write_text("new")
    assert mine.read_text() == "keep" and link.is_symlink()


@pytest.mark.skipif(os.geteuid() != 0, reason="making a device node needs root")
def test_a_device_node_is_refused(tmp_path):
    node = tmp_path / "null"
    os.mknod(node, stat.S_IFCHR | 0o666, os.makedev(1, 3))  # a /dev/null of our own
    with pytest.raises(OutputError, match="character device"):
        check_output_file(node, create=False)
    assert stat.S_ISCHR(node.lstat().st_mode)


def test_a_socket_is_refused():
    import socket

    # a unix socket's path has at most 107 bytes: bind it in a short folder of its own
    short = Path(tempfile.mkdtemp(prefix="s", dir="/tmp"))
    path = short / "s.csv"
    try:
        with socket.socket(socket.AF_UNIX) as s:
            s.bind(str(path))
            with pytest.raises(OutputError, match="socket"):
                check_output_file(path)
    finally:
        shutil.rmtree(short, ignore_errors=True)


# --- modes: what a plain open() would give ---------------------------------------------


def test_new_files_and_folders_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        assert current_umask() == 0o027
        with atomic_path(tmp_path / "a.csv") as tmp:
            tmp.write_text("x")
        with staged_folder(tmp_path / "R") as stage:
            (stage / "f.txt").write_text("y")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "a.csv").stat().st_mode) == 0o640
    assert stat.S_IMODE((tmp_path / "R").stat().st_mode) == 0o750
    assert stat.S_IMODE((tmp_path / "R" / MARKER).stat().st_mode) == 0o640
    # and the same as a plain open() under that umask
    old = os.umask(0o027)
    try:
        (tmp_path / "plain").write_text("z")
    finally:
        os.umask(old)
    assert (tmp_path / "plain").stat().st_mode == (tmp_path / "a.csv").stat().st_mode


def test_a_rewritten_file_keeps_its_mode(tmp_path):
    target = tmp_path / "shared.csv"
    target.write_text("old")
    os.chmod(target, 0o664)
    with atomic_path(target) as tmp:
        tmp.write_text("new")
    assert stat.S_IMODE(target.stat().st_mode) == 0o664 and target.read_text() == "new"


# --- disk full, names too long: one line, nothing half-written ---------------------------


@pytest.mark.parametrize(
    ("code", "needle"),
    [
        (errno.ENOSPC, "disk full"),
        (errno.EDQUOT, "quota"),
        (errno.EFBIG, "too large"),
        (errno.ENAMETOOLONG, "name too long"),
        (errno.EACCES, "permission denied"),
        (errno.EROFS, "read-only"),
    ],
)
def test_write_errors_are_one_line_naming_the_file(tmp_path, code, needle):
    target = tmp_path / "leaderboard.csv"
    target.write_text("old")
    with pytest.raises(OutputError) as exc, atomic_path(target) as tmp:
        tmp.write_text("half")
        raise OSError(code, os.strerror(code), str(tmp))
    line = _one_line(exc)
    assert str(target) in line and needle in line and ".leaderboard" not in line
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["leaderboard.csv"]


def test_a_real_write_error_from_the_kernel(tmp_path):
    """A write into /dev/full fails with ENOSPC: the error a full disk gives."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full here")
    with (
        pytest.raises(OutputError, match="disk full") as exc,
        atomic_path(tmp_path / "a.bin") as tmp,
    ):
        tmp.unlink()
        tmp.symlink_to("/dev/full")  # the writer follows it; atomic_path never renames it
        with open(tmp, "wb") as fh:
            fh.write(b"x" * 65536)
            fh.flush()
    _one_line(exc)
    assert list(tmp_path.iterdir()) == []
    assert stat.S_ISCHR(os.stat("/dev/full").st_mode)


def test_a_name_too_long_is_one_line_before_any_write(tmp_path):
    long = tmp_path / ("o" * 300)
    for check in (
        lambda: check_output_folder(long, create=False),
        lambda: check_output_file(long / "a.csv", create=False),
        lambda: check_result_folder(long),
        lambda: atomic_path(long / "a.csv").__enter__(),
    ):
        with pytest.raises(OutputError) as exc:
            check()
        line = _one_line(exc)
        assert "300 bytes" in line and "255" in line and len(line) < 200
    assert list(tmp_path.iterdir()) == []


def test_a_temporary_name_fits_when_the_final_name_nearly_fills_the_limit(tmp_path):
    target = tmp_path / ("n" * 250 + ".csv")
    with atomic_path(target) as tmp:
        tmp.write_text("ok")
    assert target.read_text() == "ok"


# --- result folders: complete or absent, never someone else's -----------------------------


def _tree(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


def test_staged_folder_replaces_the_whole_folder(tmp_path):
    out = tmp_path / "B"
    with staged_folder(out) as stage:
        (stage / "models").mkdir()
        (stage / "models" / "GPR.skops").write_text("gpr")
        (stage / "leaderboard.csv").write_text("Ridge,GPR")
    with staged_folder(out) as stage:
        (stage / "leaderboard.csv").write_text("Ridge")
    assert set(_tree(out)) == {MARKER, "leaderboard.csv"}
    assert [p.name for p in tmp_path.iterdir()] == ["B"]  # no staging or old folder left


@pytest.mark.parametrize("fault", [RuntimeError, KeyboardInterrupt])
def test_a_failed_staging_leaves_the_old_folder_untouched(tmp_path, fault):
    out = tmp_path / "B"
    with staged_folder(out) as stage:
        (stage / "a.txt").write_text("old")
    before = _tree(out)
    with pytest.raises(fault), staged_folder(out) as stage:
        (stage / "a.txt").write_text("new")
        raise fault
    assert _tree(out) == before
    assert [p.name for p in tmp_path.iterdir()] == ["B"]
    with pytest.raises(fault), staged_folder(tmp_path / "C") as stage:
        raise fault
    assert not (tmp_path / "C").exists()  # a first run that fails: absent


def test_the_two_rename_fallback_gives_the_same_result(tmp_path, monkeypatch):
    import continuumlab.result_folder as crf

    monkeypatch.setattr(crf, "_exchange", lambda a, b: False)  # a system without renameat2
    out = tmp_path / "B"
    for text in ("one", "two"):
        with staged_folder(out) as stage:
            (stage / f"{text}.txt").write_text(text)
    assert set(_tree(out)) == {MARKER, "two.txt"}
    assert [p.name for p in tmp_path.iterdir()] == ["B"]


def test_a_foreign_folder_is_refused_never_emptied(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("years of work")
    for check in (lambda: check_result_folder(out), lambda: staged_folder(out).__enter__()):
        with pytest.raises(OutputError) as exc:
            check()
        assert "thesis.tex" in _one_line(exc) and MARKER in str(exc.value)
    assert (out / "thesis.tex").read_text() == "years of work"
    empty = tmp_path / "empty"
    empty.mkdir()
    with staged_folder(empty) as stage:  # an empty folder may be filled
        (stage / "a").write_text("1")
    assert (empty / "a").is_file()


def test_folders_that_cannot_be_replaced_are_refused(tmp_path, monkeypatch):
    real = tmp_path / "real"
    with staged_folder(real) as stage:
        (stage / "data.parquet").write_text("input")
    link = tmp_path / "link"
    link.symlink_to(real)
    with pytest.raises(OutputError, match="symbolic link"):
        check_result_folder(link)
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(OutputError, match="fifo"):
        check_result_folder(fifo)
    with pytest.raises(OutputError, match="holds the input"):
        check_result_folder(real, inputs=[real / "data.parquet"])
    monkeypatch.chdir(real)
    for here in (Path("."), real, tmp_path):
        with pytest.raises(OutputError, match="current folder"):
            check_result_folder(here)
    assert _tree(real)["data.parquet"] == b"input"


def test_what_a_killed_run_left_is_cleared_or_put_back(tmp_path):
    out = tmp_path / "B"
    with staged_folder(out) as stage:
        (stage / "a.txt").write_text("old")
    dead = _dead_pid()
    stale = tmp_path / f".B.staging-{dead}-abc"
    stale.mkdir()
    (stale / "half.csv").write_text("half")
    with staged_folder(out) as stage:
        (stage / "a.txt").write_text("new")
    assert [p.name for p in tmp_path.iterdir()] == ["B"]
    # killed between moving the old folder aside and moving the new one in: put back
    aside = tmp_path / f".B.old-{dead}-xyz"
    aside.mkdir()
    os.rename(out, aside / "old")
    with pytest.raises(RuntimeError), staged_folder(out):
        raise RuntimeError
    assert (out / "a.txt").read_text() == "new"
    assert [p.name for p in tmp_path.iterdir()] == ["B"]


def _dead_pid() -> int:
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_resumable_staging_is_kept_on_error_and_resumed(tmp_path):
    out = tmp_path / "sweep"
    with pytest.raises(KeyboardInterrupt), staged_folder(out, resume=True) as stage:
        (stage / "segments-1.parquet").write_text("done")
        raise KeyboardInterrupt
    assert not out.exists()
    with staged_folder(out, resume=True) as stage:
        assert (stage / "segments-1.parquet").read_text() == "done"  # what was finished
        (stage / "segments-2.parquet").write_text("done too")
    assert set(_tree(out)) == {MARKER, "segments-1.parquet", "segments-2.parquet"}
    assert [p.name for p in tmp_path.iterdir()] == ["sweep"]


def test_a_resumable_staging_of_a_live_process_is_not_shared(tmp_path):
    import json
    import subprocess
    import sys

    stage = tmp_path / ".sweep.staging"
    stage.mkdir()
    proc = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        (stage / MARKER).write_text(json.dumps({"pid": proc.pid}) + "\n")
        with pytest.raises(OutputError, match=f"process {proc.pid} is writing"):
            staged_folder(tmp_path / "sweep", resume=True).__enter__()
    finally:
        proc.kill()
        proc.wait()
    assert (stage / MARKER).is_file()


# --- properties (Hypothesis) ---------------------------------------------------------------


#: One name of a file: any characters but the separator and NUL, up to 300 of them (names
#: over 255 bytes must be refused), including '.', '..', spaces, emoji and control codes.
names = st.text(st.characters(exclude_characters="/\x00", codec="utf-8"), min_size=1, max_size=300)
quick = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@quick
@given(name=names, content=st.binary(max_size=64))
def test_any_name_is_written_whole_or_refused_in_one_line(tmp_path_factory, name, content):
    folder = tmp_path_factory.mktemp("names")
    try:
        with atomic_path(folder / name) as tmp:
            tmp.write_bytes(content)
    except OutputError as exc:
        assert "\n" not in str(exc)
        assert len(os.fsencode(name)) > 255 or name in (".", "..")
        assert list(folder.iterdir()) == []
        return
    target = folder / name
    assert target.read_bytes() == content
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~current_umask()
    assert list(folder.iterdir()) == [target]  # no temporary file left


@quick
@given(umask=st.integers(0, 0o777))
def test_modes_follow_any_umask(tmp_path_factory, umask):
    folder = tmp_path_factory.mktemp("umask")
    old = os.umask(umask)
    try:
        with atomic_path(folder / "a.csv") as tmp:
            tmp.write_text("x")
        (folder / "plain.csv").write_text("x")  # what open() gives, for comparison
        if umask & 0o300 == 0:  # a folder we can still write into and enter
            with staged_folder(folder / "R") as stage:
                (stage / "b").write_text("y")
    finally:
        os.umask(old)
    assert stat.S_IMODE((folder / "a.csv").stat().st_mode) == 0o666 & ~umask
    assert (folder / "a.csv").stat().st_mode == (folder / "plain.csv").stat().st_mode
    if umask & 0o300 == 0:
        assert stat.S_IMODE((folder / "R").stat().st_mode) == 0o777 & ~umask


#: A result folder's content: relative file paths (up to 3 deep) and their bytes.
trees = st.dictionaries(
    st.lists(
        st.sampled_from(["a", "b", "models", "figures", "c.h", "x.csv"]), min_size=1, max_size=3
    ).map(lambda parts: "/".join(parts)),
    st.binary(max_size=32),
    max_size=8,
)


def _write_tree(stage: Path, tree: dict[str, bytes], fail_at: int | None) -> None:
    for k, (rel, data) in enumerate(sorted(tree.items())):
        if k == fail_at:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        path = stage / rel
        if any(p.is_file() for p in path.parents) or path.is_dir():
            continue  # a prefix of another path: a folder there, skip
        with atomic_path(path) as tmp:
            tmp.write_bytes(data)


@quick
@given(old=st.none() | trees, new=trees, fail_at=st.none() | st.integers(0, 8))
def test_a_result_folder_is_always_the_old_or_the_new_one(tmp_path_factory, old, new, fail_at):
    root = tmp_path_factory.mktemp("staged")
    out = root / "R"
    if old is not None:
        with staged_folder(out) as stage:
            _write_tree(stage, old, None)
    before = _tree(out) if old is not None else None
    fails = fail_at is not None and fail_at < len(new)
    try:
        with staged_folder(out) as stage:
            _write_tree(stage, new, fail_at)
            expected = _tree(stage)
    except OutputError as exc:
        assert fails and "disk full" in str(exc) and str(out) in str(exc)
        assert (_tree(out) if out.exists() else None) == before
    else:
        assert not fails
        assert _tree(out) == expected
    assert [p.name for p in root.iterdir()] in ([], ["R"])  # no staging or old folder left


#: Values result documents hold: nested dicts and lists of numbers, numpy scalars and
#: arrays (NaN and inf included), strings and paths.
leaves = (
    st.floats(allow_nan=True, allow_infinity=True)
    | st.integers(-(2**63), 2**63 - 1)
    | st.text(max_size=5)
    | st.booleans()
    | st.none()
    | st.floats(allow_nan=True, allow_infinity=True).map(np.float64)
    | st.integers(-(2**31), 2**31 - 1).map(np.int64)
    | st.lists(st.floats(width=32), max_size=4).map(lambda v: np.asarray(v, dtype=np.float32))
    | st.text(max_size=5).map(Path)
)
documents = st.recursive(
    leaves,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=4), inner, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=150, deadline=None)
@given(doc=documents)
def test_jsonable_always_gives_strict_json(doc):
    import json

    from continuumlab.io import jsonable

    plain = jsonable(doc)
    text = json.dumps(plain, allow_nan=False)  # raises on NaN, inf or a numpy value
    assert json.loads(text) == plain  # plain Python values: they survive the round trip


@pytest.mark.parametrize(
    "text, reason",
    [
        ("[" * 100_000 + "]" * 100_000, "nested too deeply"),
        ("[" * 33 + "]" * 33, "nested deeper than 32 levels"),
        ("1" * 5000, "not valid JSON"),
        (b'{"a": "\xff"}', "not UTF-8 text"),
        ('{"a": 1,}', "not valid JSON"),
    ],
    ids=["recursion", "depth", "5000-digits", "bytes", "syntax"],
)
def test_untrusted_json_is_one_reason(text, reason):
    from continuumlab.io import JSONDocumentError, load_json_text

    with pytest.raises(JSONDocumentError, match=reason) as info:
        load_json_text(text)
    assert "\n" not in str(info.value) and len(str(info.value)) < 260


def test_untrusted_json_at_the_depth_limit_still_loads():
    from continuumlab.io import json_depth, load_json_text

    assert json_depth(load_json_text("[" * 32 + "]" * 32)) == 32
    assert json_depth(1) == 0 and json_depth({"a": [1]}) == 2


def test_untrusted_json_passes_the_projects_own_errors_through():
    from continuumlab.errors import DesignError
    from continuumlab.io import load_json_text

    def no_ints(text):
        raise DesignError("no integers here")

    with pytest.raises(DesignError, match="no integers here"):
        load_json_text('{"a": 1}', parse_int=no_ints)
