"""The validation sweep's saved results: its recorded motions and its deviation table.

* :class:`SweepRecordings`: ``DIR/sweep/trajectories.npz``, every N's time
  history (for the animation) and the backbone at the end of each hold (for the
  report's rotatable shapes). A versioned file (a ``schema_version`` array in
  the archive) read without pickles; a missing array, a wrong shape or dtype,
  or another version is one :class:`~continuumlab.errors.ResultFileError` line.
* :func:`load_deviations`: ``DIR/sweep/deviations.csv``
  (:meth:`SweepResult.rms_deviation <continuumlab.experiments.sweep.SweepResult.rms_deviation>`),
  its columns checked (:data:`DEVIATION_COLUMNS`).
"""

from __future__ import annotations

import os
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from continuumlab.errors import ResultFileError
from continuumlab.io import atomic_path
from continuumlab.results import check_columns, read_csv_table

if TYPE_CHECKING:
    from continuumlab.experiments.sweep import SweepResult

__all__ = ["DEVIATION_COLUMNS", "SweepRecording", "SweepRecordings", "load_deviations"]

#: Version of the layout of ``trajectories.npz``.
VERSION = 1
#: Columns every ``deviations.csv`` has, and their kinds.
DEVIATION_COLUMNS = {
    "segments": "count",
    "axis": "text",
    "rms_deg": "number",
    "max_abs_deg": "number",
}


@dataclass(frozen=True)
class SweepRecording:
    """One N's run of the sweep: k samples of m + 1 backbone points, h holds.

    Attributes
    ----------
    segments : int
    t : ndarray of shape (k,)
        Time, s.
    alpha, beta : ndarray of shape (k,)
        Where the tip points, degrees.
    command_index : ndarray of int, shape (k,)
        The hold active at each sample (0 … h − 1).
    backbone_mm : ndarray of float32, shape (k, m + 1, 3)
        The backbone at each sample, mm (single precision: a picture, not a measurement).
    end_backbone_mm : ndarray of shape (h, m + 1, 3)
        The backbone at the end of each hold, mm.
    targets : ndarray of shape (h, 2)
        The target of each hold, degrees: the yaw sweep, then the pitch sweep.
    """

    segments: int
    t: NDArray[np.float64]
    alpha: NDArray[np.float64]
    beta: NDArray[np.float64]
    command_index: NDArray[np.int64]
    backbone_mm: NDArray[np.float32]
    end_backbone_mm: NDArray[np.float64]
    targets: NDArray[np.float64]

    @property
    def axes(self) -> NDArray[np.str_]:
        """Which sweep each hold belongs to: ``"yaw"`` for the first half, then ``"pitch"``."""
        half = len(self.targets) // 2
        return np.array(["yaw"] * half + ["pitch"] * (len(self.targets) - half))

    def end_shapes_frame(self) -> pd.DataFrame:
        """Tidy end-of-hold backbones: one row per hold and point.

        Columns: ``segments``, ``hold``, ``axis``, ``target_alpha``, ``target_beta``
        (deg), ``point`` (0: the base), ``x_mm``, ``y_mm``, ``z_mm``.
        """
        h, p = self.end_backbone_mm.shape[:2]
        hold = np.repeat(np.arange(h), p)
        xyz = self.end_backbone_mm.reshape(-1, 3)
        return pd.DataFrame(
            {
                "segments": self.segments,
                "hold": hold,
                "axis": self.axes[hold],
                "target_alpha": self.targets[hold, 0],
                "target_beta": self.targets[hold, 1],
                "point": np.tile(np.arange(p), h),
                "x_mm": xyz[:, 0],
                "y_mm": xyz[:, 1],
                "z_mm": xyz[:, 2],
            }
        )


#: Array name suffixes of one N in the archive, and their (dtype kind, number of dimensions).
_ARRAYS = {
    "t": ("f", 1),
    "alpha": ("f", 1),
    "beta": ("f", 1),
    "command_index": ("iu", 1),
    "backbone_mm": ("f", 3),
    "end_backbone_mm": ("f", 3),
    "targets": ("f", 2),
}


@dataclass(frozen=True)
class SweepRecordings:
    """Every N's :class:`SweepRecording`: ``DIR/sweep/trajectories.npz``.

    Attributes
    ----------
    runs : dict of int to SweepRecording
        By number of segments N, in the order swept.
    """

    runs: dict[int, SweepRecording]

    FILE: ClassVar[str] = "trajectories.npz"

    @classmethod
    def from_result(cls, result: SweepResult) -> SweepRecordings:
        """The recordings of a :class:`~continuumlab.experiments.sweep.SweepResult`."""
        runs = {}
        for run in result.runs:
            traj = run.trajectory
            runs[int(run.segments)] = SweepRecording(
                segments=int(run.segments),
                t=np.asarray(traj.t, dtype=float),
                alpha=np.asarray(traj.alpha, dtype=float),
                beta=np.asarray(traj.beta, dtype=float),
                command_index=np.asarray(traj.command_index, dtype=np.int64),
                backbone_mm=np.asarray(traj.backbone_mm, dtype=np.float32),
                end_backbone_mm=np.asarray(traj.end_poses.backbone_mm, dtype=float),
                targets=np.asarray(run.targets, dtype=float),
            )
        return cls(runs)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the archive atomically (``path``: the file or its folder)."""
        target = Path(path)
        target = target / self.FILE if target.is_dir() else target
        arrays: dict[str, Any] = {"schema_version": np.array(VERSION)}
        for n, rec in self.runs.items():
            for name in _ARRAYS:
                arrays[f"N{n}_{name}"] = getattr(rec, name)
        with atomic_path(target) as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        return target

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> SweepRecordings:
        """Read an archive written by :meth:`save` (a file of before versions is version 1).

        Raises
        ------
        ResultFileError
            Missing, not an npz archive, of another version, an N with a missing
            array, or arrays of the wrong dtype or inconsistent shapes.
        """
        p = Path(path)
        p = p / cls.FILE if p.is_dir() else p
        if not p.is_file():
            raise ResultFileError(f"{p}: no such file")
        try:
            with np.load(p, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except (zipfile.BadZipFile, ValueError, OSError, EOFError) as exc:
            text = " ".join(str(exc).split())[:120]
            raise ResultFileError(f"{p}: not a sweep recording (npz archive): {text}") from None
        version = arrays.pop("schema_version", np.array(1))
        if version.shape != () or version.dtype.kind not in "iu" or int(version) != VERSION:
            raise ResultFileError(
                f"{p}: sweep recording of schema version {version!s:.20}; this continuumlab "
                f"reads version {VERSION} (rerun the sweep stage)"
            )
        counts = sorted({_segments(k, p) for k in arrays})
        return cls({n: _recording(n, arrays, p) for n in counts})

    def to_frame(self) -> pd.DataFrame:
        """Every N's end-of-hold backbones, tidy (see :meth:`SweepRecording.end_shapes_frame`)."""
        frames = [rec.end_shapes_frame() for rec in self.runs.values()]
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def _segments(key: str, where: Path) -> int:
    head, _, name = key.partition("_")
    if not (head[:1] == "N" and head[1:].isdigit() and name in _ARRAYS):
        raise ResultFileError(f"{where}: unknown array {key[:60]!r} in a sweep recording")
    return int(head[1:])


def _recording(n: int, arrays: dict[str, NDArray[Any]], where: Path) -> SweepRecording:
    got: dict[str, NDArray[Any]] = {}
    for name, (kinds, ndim) in _ARRAYS.items():
        key = f"N{n}_{name}"
        if key not in arrays:
            raise ResultFileError(f"{where}: N = {n}: no array {key!r}")
        a = arrays[key]
        if a.dtype.kind not in kinds or a.ndim != ndim:
            raise ResultFileError(
                f"{where}: {key}: expected {ndim}-dimensional "
                f"{'integers' if kinds == 'iu' else 'numbers'}, got {a.ndim}-dimensional {a.dtype}"
            )
        got[name] = a
    k, h = len(got["t"]), len(got["targets"])
    holds = got["command_index"]
    outside = bool(holds.size) and not 0 <= int(holds.min()) <= int(holds.max()) < h
    problems = [
        (got["alpha"].shape != (k,) or got["beta"].shape != (k,), "alpha and beta: one per sample"),
        (got["command_index"].shape != (k,), "command_index: one per sample"),
        (got["backbone_mm"].shape[0] != k or got["backbone_mm"].shape[2:] != (3,), "backbone_mm"),
        (got["targets"].shape[1:] != (2,), "targets: (alpha, beta) per hold"),
        (
            got["end_backbone_mm"].shape != (h, *got["backbone_mm"].shape[1:]),
            "end_backbone_mm: one backbone per hold",
        ),
        (outside, "command_index: a hold number 0 … h − 1"),
    ]
    for bad, what in problems:
        if bad:
            raise ResultFileError(f"{where}: N = {n}: inconsistent shapes ({what})")
    return SweepRecording(
        segments=n,
        t=got["t"].astype(float),
        alpha=got["alpha"].astype(float),
        beta=got["beta"].astype(float),
        command_index=got["command_index"].astype(np.int64),
        backbone_mm=got["backbone_mm"].astype(np.float32),
        end_backbone_mm=got["end_backbone_mm"].astype(float),
        targets=got["targets"].astype(float),
    )


def load_deviations(path: str | os.PathLike[str]) -> pd.DataFrame:
    """``deviations.csv``: per N and axis, the RMS and largest |deviation| (deg).

    Raises
    ------
    ResultFileError
        Missing, not CSV, a column of :data:`DEVIATION_COLUMNS` missing or of the
        wrong kind.
    """
    p = Path(path)
    return check_columns(read_csv_table(p), DEVIATION_COLUMNS, str(p), what="deviation table")
