"""Checkpoints of a collection: a folder of finished chunks, tied to its exact arguments.

Every finished chunk is written (atomically) as ``<phase>-<number>.npz``; the
folder's ``manifest.json`` holds the digest of everything the result depends
on (robot, design, repeats, noise, seed, solver settings, chunk size, version),
so a rerun with the same arguments continues where an interrupted one stopped,
and a rerun with other arguments is refused instead of mixing two collections.

The manifest also holds the SHA-256 of every chunk, recorded after the chunk
is in place: a chunk whose bytes no longer match (edited, truncated, damaged)
is refused on resume with one line that names the folder and says to delete
it -- its values never reach the dataset. A chunk file without a recorded hash
(a run stopped between the two writes) or a deleted chunk is computed again.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import shutil
import zipfile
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
        self.chunks: dict[str, str] = {}
        self._key = key
        if manifest.is_file():
            old = self._read_manifest(manifest)
            if old.get("digest") != self.digest:
                raise DatasetError(
                    f"{self.path}: checkpoint of a different collection (other robot, design, "
                    "repeats, noise or seed); delete the folder or choose another checkpoint"
                )
            self.chunks = old["chunks"]
        else:
            if self.path.exists() and any(self.path.iterdir()):
                raise DatasetError(f"{self.path}: exists and is not a collection checkpoint")
            self._write_manifest()

    def damaged(self, what: str) -> DatasetError:
        """The one-line error of a damaged checkpoint: names the folder, says to delete it."""
        return DatasetError(
            f"{self.path}: damaged checkpoint ({what}); delete the folder {self.path} "
            "to collect again from the start"
        )

    def _read_manifest(self, manifest: Path) -> dict[str, Any]:
        try:
            old = json.loads(manifest.read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError):
            raise self.damaged(f"unreadable {MANIFEST}") from None
        if not isinstance(old, dict):
            raise self.damaged(f"{MANIFEST} is not a JSON object")
        chunks = old.setdefault("chunks", {})
        if not isinstance(chunks, dict) or not all(
            isinstance(k, str) and isinstance(v, str) for k, v in chunks.items()
        ):
            raise self.damaged(f"{MANIFEST} has malformed chunk hashes")
        return old

    def _write_manifest(self) -> None:
        assert self.path is not None
        doc = {"digest": self.digest, "key": self._key, "chunks": self.chunks}
        with atomic_path(self.path / MANIFEST) as tmp:
            tmp.write_text(json.dumps(doc, default=str, sort_keys=True), encoding="utf-8")

    def _file(self, phase: str, i: int) -> Path:
        assert self.path is not None
        return self.path / f"{phase}-{i:05d}.npz"

    def get(self, phase: str, i: int) -> dict[str, NDArray[Any]] | None:
        """Chunk ``i`` of ``phase`` as saved, or None when it is not done yet.

        Raises
        ------
        DatasetError
            The chunk's bytes do not match the hash in the manifest, or it cannot
            be read: one line naming the folder and saying to delete it.
        """
        if self.path is None:
            return None
        f = self._file(phase, i)
        expected = self.chunks.get(f.name)
        if expected is None or not f.is_file():
            # not done, stopped before its hash was recorded, or deleted: compute it again
            return None
        try:
            raw = f.read_bytes()
        except OSError as exc:
            raise self.damaged(f"{f.name}: {exc.strerror or exc}") from None
        if hashlib.sha256(raw).hexdigest() != expected:
            raise self.damaged(f"{f.name} was changed: its SHA-256 does not match {MANIFEST}")
        try:
            with np.load(io.BytesIO(raw), allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
            raise self.damaged(f"{f.name}: {type(exc).__name__}: {exc}") from None

    def put(self, phase: str, i: int, arrays: dict[str, NDArray[Any]]) -> None:
        """Keep chunk ``i`` of ``phase`` (atomically), then its hash in the manifest."""
        if self.path is None:
            return
        buffer = io.BytesIO()
        np.savez(buffer, **arrays)  # type: ignore[arg-type]  # numpy's stub types **kwds as bool
        raw = buffer.getvalue()
        f = self._file(phase, i)
        with atomic_path(f) as tmp:
            tmp.write_bytes(raw)
        self.chunks[f.name] = hashlib.sha256(raw).hexdigest()
        self._write_manifest()


def remove_checkpoint(path: str | os.PathLike[str]) -> None:
    """Delete a checkpoint folder written by :func:`~continuumlab.collection.collect.collect`.

    Call it after the dataset is saved; a folder without a manifest is left alone.
    """
    p = Path(path)
    if (p / MANIFEST).is_file():
        shutil.rmtree(p)
