"""File output: atomic files, untrusted JSON read back, and JSON-safe values.

Every writer in continuumlab goes through :func:`atomic_path`, so an
interruption or an error never leaves a half-written CSV, Parquet or PNG (result
folders, written as a whole, are :mod:`continuumlab.result_folder`'s); every JSON
file read back goes through :func:`load_json_text`; and every JSON document is
made of the values :func:`jsonable` returns (or goes through :func:`json_default`),
the one rule for numpy scalars, arrays and paths.

The rules for what may be replaced, in one place:

* an existing **regular file** is replaced (atomically; it keeps its mode, and
  its owner where we may set it; hard links to the old file keep the old content,
  as with any atomic save);
* a **folder**, a **device** (``/dev/null``), a **fifo**, a **socket** or a
  **symbolic link** (to anything: following it would write where the link
  points, replacing it would silently cut the link) is never touched:
  :class:`~continuumlab.errors.OutputError` names it;
* a new file gets the mode a plain ``open()`` would give it (``0o666`` less the
  umask), a new folder ``0o777`` less the umask;
* a result folder is replaced as a whole only when it is empty or was written by
  :func:`continuumlab.result_folder.staged_folder`: a folder of someone's own
  files is refused, never emptied.

Running out of room (``ENOSPC``, ``EDQUOT``, ``EFBIG``), a name too long, a
read-only file system or a permission denied while writing are one
:class:`~continuumlab.errors.OutputError` line naming the file and the cause.
"""

from __future__ import annotations

import contextlib
import errno
import json
import math
import os
import stat
import tempfile
import threading
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from continuumlab.errors import ContinuumLabError, OutputError

#: The longest name of one file or folder, in bytes (Linux, macOS, Windows: 255).
NAME_MAX = 255
#: The longest path the kernel takes (Linux ``PATH_MAX``), in bytes.
PATH_MAX = 4096

#: What writing can run into that is the user's to fix (room, names, permissions):
#: these become one OutputError line; any other OSError is a bug and stays itself.
_WRITE_ERRNOS = {
    errno.ENOSPC: "no space left on the device (disk full)",
    errno.EDQUOT: "disk quota exceeded",
    errno.EFBIG: "file too large for the file system or the process's file size limit",
    errno.ENAMETOOLONG: f"file name too long (at most {NAME_MAX} bytes per name)",
    errno.EACCES: "permission denied",
    errno.EPERM: "operation not permitted",
    errno.EROFS: "read-only file system",
    errno.EIO: "input/output error of the device",
}

_KINDS = (
    (stat.S_ISCHR, "character device"),
    (stat.S_ISBLK, "block device"),
    (stat.S_ISFIFO, "named pipe (fifo)"),
    (stat.S_ISSOCK, "socket"),
)


def file_kind(mode: int, default: str = "special file") -> str:
    """What a file of this ``st_mode`` is, in words ("named pipe (fifo)", ...)."""
    return next((k for test, k in _KINDS if test(mode)), default)


def output_error(path: str | os.PathLike[str], exc: OSError) -> OutputError:
    """The one-line :class:`OutputError` for ``exc`` met while writing ``path``."""
    cause = _WRITE_ERRNOS.get(exc.errno or 0) or (exc.strerror or str(exc)).lower()
    return OutputError(f"cannot write {path}: {cause}")


def is_write_error(exc: BaseException) -> bool:
    """An OSError that is the user's to fix (room, names, permissions): see :func:`output_error`."""
    return (
        isinstance(exc, OSError)
        and not isinstance(exc, ContinuumLabError)
        and exc.errno in _WRITE_ERRNOS
    )


_umask_lock = threading.Lock()
_umask_fallback: int | None = None


def current_umask() -> int:
    """The process's umask, read without changing it.

    Linux (4.7 and later) shows it in ``/proc/self/status``, which can be read
    at every call: always current, no race. Elsewhere the only way is to set it
    and set it back, which a thread creating a file at that moment could see; so
    that is done once, under a lock, and remembered.
    """
    global _umask_fallback
    with contextlib.suppress(OSError, ValueError):
        with open("/proc/self/status", encoding="ascii", errors="replace") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    with _umask_lock:
        if _umask_fallback is None:
            _umask_fallback = os.umask(0o022)
            os.umask(_umask_fallback)
        return _umask_fallback


def check_names(path: str | os.PathLike[str]) -> Path:
    """Refuse a path the file system cannot hold: a name over 255 bytes, a path over 4096.

    Raises
    ------
    OutputError
        Naming the part that is too long and its length, without echoing a long
        path whole.
    """
    p = Path(path)
    for part in p.parts:
        n = len(os.fsencode(part))
        if n > NAME_MAX:
            short = part if len(part) <= 40 else part[:20] + "…" + part[-12:]
            raise OutputError(
                f"cannot write {short!r}: a name of {n} bytes; "
                f"a file or folder name has at most {NAME_MAX}"
            )
    n = len(os.fsencode(os.path.abspath(p)))
    if n >= PATH_MAX:
        raise OutputError(f"cannot write {p.name!r}: its path is {n} bytes; at most {PATH_MAX - 1}")
    return p


def lstat_or_none(path: Path) -> os.stat_result | None:
    """``path.lstat()``, or None where nothing is there; other errors as OutputError."""
    try:
        return path.lstat()
    except FileNotFoundError:
        return None
    except NotADirectoryError:
        return None  # a file in the way of a parent folder: check_output_folder names it
    except OSError as exc:
        raise output_error(path, exc) from None


def refuse_special(path: str | os.PathLike[str]) -> os.stat_result | None:
    """Refuse an existing ``path`` that is anything but a regular file; its ``lstat`` or None.

    Raises
    ------
    OutputError
        ``path`` is a folder, a symbolic link (named with where it points), a
        device, a fifo or a socket: none of them is followed or replaced.
    """
    final = Path(path)
    st = lstat_or_none(final)
    if st is None or stat.S_ISREG(st.st_mode):
        return st
    if stat.S_ISDIR(st.st_mode):
        raise OutputError(f"cannot write {final}: it is a folder; give a file name")
    if stat.S_ISLNK(st.st_mode):
        try:
            to = os.readlink(final)
        except OSError:
            to = "?"
        raise OutputError(
            f"cannot write {final}: it is a symbolic link (to {to}); continuumlab neither "
            "follows nor replaces links: remove it or give another name"
        )
    kind = file_kind(st.st_mode)
    raise OutputError(f"cannot write {final}: it is a {kind}, not a regular file; give a file name")


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    Parameters
    ----------
    path : path-like
        The final destination: absent or a regular file (anything else is
        refused, see the module's rules). Its parent folder is created if missing.

    Yields
    ------
    Path
        A temporary file in the same folder (same file system, so the final
        ``os.replace`` is atomic). It keeps ``path``'s suffix, so libraries that
        pick a format from the suffix (matplotlib, pandas) still do. On success it
        gets the mode ``path`` had, or ``0o666`` less the umask for a new file.

    Raises
    ------
    OutputError
        ``path`` cannot be a file (see :func:`refuse_special`), a name is too
        long, or writing ran out of room or permission (then nothing is left: no
        temporary file, and an old ``path`` is untouched).

    Examples
    --------
    >>> import tempfile, pathlib
    >>> d = pathlib.Path(tempfile.mkdtemp())
    >>> with atomic_path(d / "a.txt") as tmp:
    ...     _ = tmp.write_text("done")
    >>> (d / "a.txt").read_text()
    'done'
    """
    final = check_output_file(path)
    old = refuse_special(final)
    suffix = final.suffix if len(final.suffix) <= 16 else ""
    try:
        fd, tmp_name = tempfile.mkstemp(
            prefix=f".{final.name[:64]}.", suffix=suffix, dir=final.parent
        )
    except OSError as exc:
        raise output_error(final, exc) from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        # Again at the last moment: what stands there now is what would be replaced.
        old = refuse_special(final)
        _take_mode(tmp, old)
        os.replace(tmp, final)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if is_write_error(exc):
            raise output_error(final, exc) from None  # type: ignore[arg-type]
        raise


def _take_mode(tmp: Path, old: os.stat_result | None) -> None:
    """Give ``tmp`` the mode a plain ``open()`` of the final name would have left.

    ``mkstemp`` creates 0600 whatever the umask; a rewritten file keeps its mode
    (and, where we may, its owner and group), a new one gets 0o666 less the umask.
    """
    if not stat.S_ISREG(os.lstat(tmp).st_mode):
        # never chmod (or rename into place) what someone put at our temporary name
        raise OutputError(f"cannot write {tmp}: the temporary file was replaced meanwhile")
    if old is None:
        os.chmod(tmp, 0o666 & ~current_umask())
        return
    os.chmod(tmp, stat.S_IMODE(old.st_mode))
    if (old.st_uid, old.st_gid) != (os.geteuid(), os.getegid()):
        with contextlib.suppress(OSError):
            os.chown(tmp, old.st_uid, old.st_gid)


def check_output_file(path: str | os.PathLike[str], *, create: bool = True) -> Path:
    """Make sure ``path`` can become a file: refuse a folder or a special file in its place.

    Called by :func:`atomic_path` (which also creates the parent folder), and by
    commands with ``create=False`` before long work, so that a bad ``--out`` is
    one clear error at once, not after minutes of work, and leaves nothing behind.

    Raises
    ------
    OutputError
        ``path`` is a folder, a symbolic link, a device, fifo or socket; a name is
        too long; or its folder cannot be created (a file is in the way).
    """
    final = check_names(path)
    refuse_special(final)
    check_output_folder(final.parent, create=create)
    return final


def check_output_folder(path: str | os.PathLike[str], *, create: bool = True) -> Path:
    """Make sure ``path`` is or can become a folder; create it unless ``create=False``.

    Raises
    ------
    OutputError
        A file stands at ``path`` or at one of its parents, a name is too long,
        or the nearest existing folder cannot be written in.
    """
    folder = check_names(path)
    existing = folder
    while lstat_or_none(existing) is None and existing != existing.parent:
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        raise OutputError(f"cannot create the folder {folder}: {existing} is a file")
    if existing.is_dir() and not os.access(existing, os.W_OK | os.X_OK):
        where = "" if existing == folder else f": {existing} is not writable"
        raise OutputError(f"cannot write in the folder {folder}{where or ': not writable'}")
    if create:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except FileExistsError:
            raise OutputError(f"cannot create the folder {folder}: a file is in the way") from None
        except OSError as exc:
            cause = _WRITE_ERRNOS.get(exc.errno or 0) or exc.strerror or str(exc)
            raise OutputError(f"cannot create the folder {folder}: {cause}") from None
        existing = folder
    if existing.is_dir():
        _check_writable(existing, folder)
    return folder


def _check_writable(existing: Path, folder: Path) -> None:
    """Refuse a folder nothing can be written in (read-only, no permission, /proc).

    Tried for real (an empty folder made and removed at once): permission bits say
    nothing for root, a read-only mount or a pseudo file system.
    """
    try:
        os.rmdir(tempfile.mkdtemp(prefix=".continuumlab-probe-", dir=existing))
    except OSError as exc:
        cause = _WRITE_ERRNOS.get(exc.errno or 0) or exc.strerror or str(exc)
        where = "" if existing == folder else f": {existing} is not writable"
        raise OutputError(f"cannot write in the folder {folder}{where} ({cause})") from None


#: Deepest nesting accepted in a JSON document that continuumlab reads back (its own
#: files are at most five levels deep): deeper is a damaged or hostile file.
MAX_JSON_DEPTH = 32


class JSONDocumentError(ValueError):
    """A JSON text that :func:`load_json_text` refuses; the message is the reason in
    words, for the caller to put after the file's name in its own error type."""


def load_json_text(
    text: str | bytes | bytearray, *, max_depth: int = MAX_JSON_DEPTH, **kw: Any
) -> Any:
    """Parse JSON from a file continuumlab does not control: every failure is one reason.

    Python's parser raises ``RecursionError`` for arrays nested thousands deep and
    ``ValueError`` for integers of more than 4,300 digits; both, bad bytes, and
    nesting deeper than ``max_depth`` that the parser accepts become a
    :class:`JSONDocumentError`. The project's own errors raised by a hook in ``kw``
    (``parse_int=``, ``object_hook=``) pass through unchanged.

    Examples
    --------
    >>> load_json_text('{"a": [1, 2]}')
    {'a': [1, 2]}
    >>> load_json_text("[" * 40 + "]" * 40)
    Traceback (most recent call last):
    ...
    continuumlab.io.JSONDocumentError: nested deeper than 32 levels
    """
    try:
        doc = json.loads(text, **kw)
    except ContinuumLabError:
        raise
    except RecursionError:
        raise JSONDocumentError("not valid JSON (nested too deeply)") from None
    except UnicodeDecodeError as exc:
        raise JSONDocumentError(f"not UTF-8 text (byte {exc.start})") from None
    except ValueError as exc:  # JSONDecodeError, and integers beyond 4,300 digits
        text_ = " ".join(str(exc).split())
        raise JSONDocumentError(f"not valid JSON ({text_[:200]})") from None
    if json_depth(doc) > max_depth:
        raise JSONDocumentError(f"nested deeper than {max_depth} levels")
    return doc


def json_depth(value: Any) -> int:
    """Nesting depth of parsed JSON (a scalar is 0, ``[1]`` is 1), without recursion."""
    depth, stack = 0, [(value, 0)]
    while stack:
        item, level = stack.pop()
        if isinstance(item, dict):
            stack.extend((v, level + 1) for v in item.values())
        elif isinstance(item, list):
            stack.extend((v, level + 1) for v in item)
        else:
            continue
        depth = max(depth, level + 1)
    return depth


def json_default(o: Any) -> Any:
    """``json.dumps(..., default=json_default)``: numpy scalars and arrays, paths.

    Raises
    ------
    TypeError
        For any other type (what :func:`json.dumps` expects of a ``default``).
    """
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")


def jsonable(obj: Any) -> Any:
    """Values that strict JSON can hold: the one JSON clean-up of continuumlab.

    The rules: NaN and ±inf become ``null`` (strict JSON has no such number; a
    reader sees a missing value, never a silently wrong one); numpy scalars
    become Python numbers and booleans; numpy arrays and anything else with a
    ``tolist`` (pandas Series and Index) become lists, cleaned in turn; tuples
    become lists and sets sorted lists; mapping keys become strings; paths
    become strings. Anything else is returned as it is (``json.dumps`` refuses
    what it cannot write).

    Examples
    --------
    >>> jsonable({"a": np.float64("nan"), "b": (np.int64(2), 3.5)})
    {'a': None, 'b': [2, 3.5]}
    >>> jsonable({1: np.array([1.0, np.inf]), "s": {3, 1}, "ok": np.bool_(True)})
    {'1': [1.0, None], 's': [1, 3], 'ok': True}
    """
    if isinstance(obj, str | bool | int | type(None)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, set | frozenset):
        items = [jsonable(v) for v in obj]
        with contextlib.suppress(TypeError):
            items.sort()
        return items
    if isinstance(obj, np.generic):
        return jsonable(obj.item())
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if hasattr(obj, "tolist"):
        return jsonable(obj.tolist())
    return obj
