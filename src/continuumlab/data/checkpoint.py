"""Checkpoints of a collection: a folder of finished chunks, tied to its exact arguments.

Every finished chunk is written (atomically) as ``<phase>-<number>.npz``; the
folder's ``manifest.json`` holds the digest of everything the result depends
on (robot, design, repeats, noise, seed, solver settings, chunk size, version),
so a rerun with the same arguments continues where an interrupted one stopped,
and a rerun with other arguments is refused instead of mixing two collections.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from continuumlab.errors import DatasetError, OutputError
from continuumlab.io import atomic_path

#: Name of the file that marks a folder as a checkpoint and holds its digest.
MANIFEST = "manifest.json"


class Checkpoint:
    """A folder of finished chunks (or nothing at all when ``path`` is None).

    Parameters
    ----------
    path : path-like or None
        The folder; created on first use. None keeps nothing.
    key : dict
        Everything the result depends on (JSON-serialisable, ``str`` for the rest).

    Raises
    ------
    DatasetError
        ``path`` is a file, a folder of something else, or the checkpoint of a
        collection with other arguments.
    """

    MANIFEST = MANIFEST

    def __init__(self, path: str | os.PathLike[str] | None, key: dict[str, Any]) -> None:
        self.path = None if path is None else Path(path)
        text = json.dumps(key, sort_keys=True, default=str)
        self.digest = hashlib.sha256(text.encode()).hexdigest()[:16]
        if self.path is None:
            return
        if self.path.is_symlink():  # its chunks would go where it points, and rmtree refuses it
            raise OutputError(
                f"{self.path}: the checkpoint folder is a symbolic link (to "
                f"{os.readlink(self.path)}); remove the link and rerun"
            )
        if self.path.exists() and not self.path.is_dir():
            raise DatasetError(
                f"{self.path}: checkpoint must be a folder (or a path that does not exist yet), "
                "but it is a file"
            )
        manifest = self.path / MANIFEST
        if manifest.is_file():
            try:
                old = json.loads(manifest.read_text())
            except (OSError, ValueError):
                raise DatasetError(f"{manifest}: unreadable checkpoint manifest") from None
            if old.get("digest") != self.digest:
                raise DatasetError(
                    f"{self.path}: checkpoint of a different collection (other robot, design, "
                    "repeats, noise or seed); delete the folder or choose another checkpoint"
                )
        else:
            if self.path.exists() and any(self.path.iterdir()):
                raise DatasetError(f"{self.path}: exists and is not a collection checkpoint")
            with atomic_path(manifest) as tmp:
                tmp.write_text(json.dumps({"digest": self.digest, "key": key}, default=str))

    def _file(self, phase: str, i: int) -> Path:
        assert self.path is not None
        return self.path / f"{phase}-{i:05d}.npz"

    def get(self, phase: str, i: int) -> dict[str, NDArray[Any]] | None:
        """Chunk ``i`` of ``phase`` as saved, or None when it is not done yet."""
        if self.path is None or not self._file(phase, i).is_file():
            return None
        with np.load(self._file(phase, i), allow_pickle=False) as z:
            return {k: z[k] for k in z.files}

    def put(self, phase: str, i: int, arrays: dict[str, NDArray[Any]]) -> None:
        """Keep chunk ``i`` of ``phase`` (atomically)."""
        if self.path is None:
            return
        with atomic_path(self._file(phase, i)) as tmp, open(tmp, "wb") as fh:
            np.savez(fh, **arrays)  # type: ignore[arg-type]  # numpy's stub types **kwds as bool


def remove_checkpoint(path: str | os.PathLike[str]) -> None:
    """Delete a checkpoint folder written by :func:`~continuumlab.data.collect.collect`.

    Call it after the dataset is saved; a folder without a manifest is left alone.
    """
    p = Path(path)
    if (p / MANIFEST).is_file():
        shutil.rmtree(p)
