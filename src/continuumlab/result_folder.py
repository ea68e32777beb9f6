"""Result folders written as a whole: complete or absent, never a mix of two runs.

Every command that writes a result folder (``benchmark``, ``identify``,
``validate``, ``sweep``, ``collect --vary``) writes it through
:func:`staged_folder`: the new folder is built beside ``--out`` and swapped into
place at the end, so the folder is always the old result or the new one, complete,
and a rerun leaves none of the old run's files (a rerun with fewer models leaves no
stale model files). A folder is replaced only when it is empty or was written
this way (it holds :data:`MARKER`): a folder of someone's own files is refused,
never emptied. Single files are :func:`continuumlab.io.atomic_path`'s.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path

from continuumlab.errors import ContinuumLabError, OutputError
from continuumlab.io import (
    atomic_path,
    check_names,
    check_output_folder,
    current_umask,
    file_kind,
    is_write_error,
    lstat_or_none,
    output_error,
)

#: The file :func:`staged_folder` leaves in every result folder it writes: the
#: sign that the folder is continuumlab's to replace on the next run.
MARKER = ".continuumlab-output"


def check_result_folder(
    path: str | os.PathLike[str],
    *,
    inputs: Iterable[str | os.PathLike[str] | None] = (),
    create: bool = False,
) -> Path:
    """Make sure ``path`` can be replaced by a result folder (see :func:`staged_folder`).

    Commands call it before their work (``create=False``), so that an ``--out``
    that would be refused is refused at once; :func:`staged_folder` calls it again
    (creating the parent folder) when it starts.

    Raises
    ------
    OutputError
        ``path`` is a file, a symbolic link, a mount point, the current folder or
        one holding it, or a non-empty folder that :func:`staged_folder` did not
        write (someone's own files are never removed), or it holds one of
        ``inputs`` (the files or folders the command reads); or its parent cannot
        be written in (the staging folder is made beside it).
    """
    final = check_names(path)
    here = Path.cwd().resolve()
    resolved = final.resolve()
    if resolved == here or resolved in here.parents:
        raise OutputError(
            f"cannot replace the folder {final}: it is the current folder or holds it; "
            "give a folder beside it"
        )
    st = lstat_or_none(final)
    if st is not None:
        if stat.S_ISLNK(st.st_mode):
            raise OutputError(
                f"cannot replace {final}: it is a symbolic link (to {os.readlink(final)}); "
                "give the folder's real path or another name"
            )
        if not stat.S_ISDIR(st.st_mode):
            kind = file_kind(st.st_mode, "file")
            raise OutputError(f"cannot create the folder {final}: it is a {kind}")
        if os.path.ismount(final):
            raise OutputError(f"cannot replace {final}: it is a mount point; give a folder in it")
        for given in inputs:
            if given is None or str(given) == "":
                continue
            where = Path(given).resolve()
            if where == resolved or resolved in where.parents:
                raise OutputError(
                    f"cannot replace the folder {final}: it holds the input {given}, which "
                    "replacing it would delete; give another folder"
                )
        foreign = _foreign_entry(final)
        if foreign is not None:
            raise OutputError(
                f"cannot replace the folder {final}: it is not empty and was not written as a "
                f"whole by a continuumlab command (no {MARKER}; it holds e.g. {foreign}); "
                "give a new or empty folder, or remove it"
            )
    check_output_folder(resolved.parent, create=create)
    return final


def _foreign_entry(folder: Path) -> str | None:
    """A name in ``folder`` when it is neither empty nor a result folder; else None."""
    try:
        names = sorted(os.listdir(folder))
    except OSError as exc:
        raise output_error(folder, exc) from None
    if not names or MARKER in names:
        return None
    return names[0]


_ORPHAN = re.compile(r"\.(staging|old)-(\d+)-")


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # someone else's process (EPERM): alive
    return True


def _sweep_orphans(final: Path) -> None:
    """Clear what a killed :func:`staged_folder` left beside ``final``.

    A staging folder of a dead process is removed; a moved-aside old folder is put
    back when ``final`` is missing (killed between the two renames), else removed.
    """
    head = f".{final.name[:64]}."
    with contextlib.suppress(OSError):
        for entry in os.scandir(final.parent):
            if not entry.name.startswith(head):
                continue
            m = _ORPHAN.match(entry.name[len(head) - 1 :])
            if m is None or _alive(int(m.group(2))) or not entry.is_dir(follow_symlinks=False):
                continue
            orphan = Path(entry.path)
            if m.group(1) == "old" and lstat_or_none(final) is None:
                with contextlib.suppress(OSError):
                    os.rename(orphan / "old", final)
            shutil.rmtree(orphan, ignore_errors=True)


def _exchange(a: Path, b: Path) -> bool:
    """Swap two folders in one step (Linux ``renameat2(RENAME_EXCHANGE)``); False if unsupported."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    rc = renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False  # old kernel or a file system without it: two renames instead
    raise OSError(err, os.strerror(err), str(b))


def _commit(stage: Path, final: Path) -> None:
    """Put ``stage`` in the place of ``final``: in one step where the system can, else two."""
    if lstat_or_none(final) is None:
        os.rename(stage, final)
        return
    # what stands there now is what gets removed: check it again at the last moment
    check_result_folder(final)
    if _exchange(stage, final):
        shutil.rmtree(stage, ignore_errors=True)  # the old folder, now at the staging name
        return
    aside = Path(
        tempfile.mkdtemp(prefix=f".{final.name[:64]}.old-{os.getpid()}-", dir=final.parent)
    )
    os.rename(final, aside / "old")
    try:
        os.rename(stage, final)
    except BaseException:
        # put the old folder back; if even that fails it stays aside, and the next
        # staged_folder into ``final`` (another process) puts it back
        with contextlib.suppress(OSError):
            os.rename(aside / "old", final)
            shutil.rmtree(aside, ignore_errors=True)
        raise
    shutil.rmtree(aside, ignore_errors=True)


def _new_folder_mode(folder: Path) -> None:
    os.chmod(folder, 0o777 & ~current_umask())


def _write_marker(stage: Path) -> None:
    doc = {"written_by": "continuumlab", "pid": os.getpid()}
    with atomic_path(stage / MARKER) as tmp:
        tmp.write_text(
            "# This folder was written by continuumlab as a whole; the next run into it\n"
            "# replaces it as a whole.\n" + json.dumps(doc) + "\n",
            encoding="utf-8",
        )


def _resume_owner(stage: Path) -> int | None:
    """The pid recorded in a kept staging folder, or None."""
    with contextlib.suppress(OSError, ValueError, IndexError, TypeError):
        text = (stage / MARKER).read_text(encoding="utf-8")
        return int(json.loads(text.splitlines()[-1])["pid"])
    return None


@contextlib.contextmanager
def staged_folder(
    out_dir: str | os.PathLike[str],
    *,
    resume: bool = False,
    inputs: Iterable[str | os.PathLike[str] | None] = (),
) -> Iterator[Path]:
    """Yield a staging folder to write a result folder into; put it at ``out_dir`` on success.

    The staging folder is made beside ``out_dir`` (same file system). When the
    block ends without an error it replaces ``out_dir`` as a whole — in one step
    on Linux (``renameat2`` exchange), else the old folder is moved aside, the new
    one moved in and the old one removed — so ``out_dir`` is always either the old
    result, complete, or the new one, complete; and none of the old run's files
    survive (a rerun with fewer models leaves no stale model files). On an error
    (or Ctrl-C) ``out_dir`` is untouched and the staging folder is removed. What a
    killed process leaves (a staging folder, a moved-aside old folder) is cleared,
    or put back, by the next :func:`staged_folder` into the same ``out_dir``.

    Parameters
    ----------
    out_dir : path-like
        The result folder: absent, empty, or written by :func:`staged_folder`
        before (it holds :data:`MARKER`); see :func:`check_result_folder`.
    resume : bool
        For work that resumes after an interruption (``collect --vary``): the
        staging folder has a fixed name (``.<name>.staging``) and is kept on an
        error, so that the next run finds what the interrupted one finished and
        goes on from there. Two processes never share it: one that finds another
        live process's staging folder stops with OutputError.
    inputs : iterable of path-like or None
        What the command reads (``--data``, ``--models``): refused when it lies in
        ``out_dir``, which the new folder would replace.

    Yields
    ------
    Path
        The staging folder (mode 0o777 less the umask), holding :data:`MARKER`.

    Raises
    ------
    OutputError
        ``out_dir`` cannot be replaced (see :func:`check_result_folder`), or
        writing ran out of room or permission: one line naming the file and the cause.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "result"
    >>> with staged_folder(out) as stage:
    ...     _ = (stage / "a.txt").write_text("one")
    >>> sorted(p.name for p in out.iterdir())
    ['.continuumlab-output', 'a.txt']
    """
    final = check_result_folder(out_dir, inputs=inputs, create=True)
    _sweep_orphans(final)
    try:
        if resume:
            stage = final.parent / f".{final.name[:64]}.staging"
            owner = _resume_owner(stage) if stage.is_dir() else None
            if owner is not None and owner != os.getpid() and _alive(owner):
                raise OutputError(
                    f"cannot write {final}: process {owner} is writing it now ({stage})"
                )
            stage.mkdir(exist_ok=True)
        else:
            stage = Path(
                tempfile.mkdtemp(
                    prefix=f".{final.name[:64]}.staging-{os.getpid()}-", dir=final.parent
                )
            )
        _new_folder_mode(stage)
    except OSError as exc:
        if isinstance(exc, ContinuumLabError) or not is_write_error(exc):
            raise
        raise output_error(final, exc) from None
    try:
        _write_marker(stage)
        yield stage
        _commit(stage, final)
    except BaseException as exc:
        if not resume or _is_empty_stage(stage):
            shutil.rmtree(stage, ignore_errors=True)
        if isinstance(exc, OutputError):
            # name the file where it was going, not the hidden staging folder
            raise OutputError(str(exc).replace(str(stage), str(final))) from None
        if is_write_error(exc):
            raise output_error(final, exc) from None  # type: ignore[arg-type]
        raise


def _is_empty_stage(stage: Path) -> bool:
    with contextlib.suppress(OSError):
        return set(os.listdir(stage)) <= {MARKER}
    return True
