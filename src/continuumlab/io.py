"""File output: atomic writes and JSON-safe values.

Every writer in continuumlab goes through :func:`atomic_path`, so an
interruption or an error never leaves a half-written CSV, Parquet or PNG; and
every JSON document is made of the values :func:`jsonable` returns (or goes
through :func:`json_default`), the one rule for numpy scalars, arrays and paths.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from continuumlab.errors import OutputError


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    Parameters
    ----------
    path : path-like
        The final destination. Its parent folder is created if missing.

    Yields
    ------
    Path
        A temporary file in the same folder (same file system, so the final
        ``os.replace`` is atomic). It keeps ``path``'s suffix, so libraries that
        pick a format from the suffix (matplotlib, pandas) still do.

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
    fd, tmp_name = tempfile.mkstemp(prefix=f".{final.name}.", suffix=final.suffix, dir=final.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        try:
            os.replace(tmp, final)
        except OSError as exc:
            raise OutputError(f"cannot write {final}: {exc.strerror or exc}") from None
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def check_output_file(path: str | os.PathLike[str], *, create: bool = True) -> Path:
    """Make sure ``path`` can become a file: refuse a folder in its place.

    Called by :func:`atomic_path` (which also creates the parent folder), and by
    commands with ``create=False`` before long work, so that a bad ``--out`` is
    one clear error at once, not after minutes of work, and leaves nothing behind.

    Raises
    ------
    OutputError
        ``path`` is a folder, or its folder cannot be created (a file is in the way).
    """
    final = Path(path)
    if final.is_dir():
        raise OutputError(f"cannot write {final}: it is a folder; give a file name")
    check_output_folder(final.parent, create=create)
    return final


def check_output_folder(path: str | os.PathLike[str], *, create: bool = True) -> Path:
    """Make sure ``path`` is or can become a folder; create it unless ``create=False``.

    Raises
    ------
    OutputError
        A file stands at ``path`` or at one of its parents.
    """
    folder = Path(path)
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        raise OutputError(f"cannot create the folder {folder}: {existing} is a file")
    if create:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise OutputError(f"cannot create the folder {folder}: {exc.strerror or exc}") from None
        existing = folder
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
        where = f"in {folder}" if existing == folder else f"{folder}: {existing}"
        raise OutputError(f"cannot write {where} is not writable ({exc.strerror or exc})") from None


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
    """Values that strict JSON can hold: NaN and inf become null, numpy and paths plain.

    Examples
    --------
    >>> jsonable({"a": np.float64("nan"), "b": (np.int64(2), 3.5)})
    {'a': None, 'b': [2, 3.5]}
    """
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray | np.generic | Path):
        obj = json_default(obj)
        if isinstance(obj, list):
            return jsonable(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
