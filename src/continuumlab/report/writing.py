"""A stage's files written by independent jobs, serially or on the run's workers.

A stage's figures (and the benchmark's saved models) do not depend on each
other: each is one :class:`FileJob`, a module-level function and its
arguments, and :func:`write_files` maps them over
:func:`continuumlab.parallel.imap`. With ``workers=1`` they run here, in
order; with more they run in the local worker processes that the stage's own
parallel work (the benchmark's fits, the closed loop's settles) has already
started, so both cores draw instead of one. A job writes the same bytes
wherever it runs: it gets the same arguments, and the figure style is set
when its module is imported (:mod:`continuumlab.report.figures.style`), in a
worker as here. The formats :func:`~continuumlab.report.figures.style.also_save_as`
adds in this process, or :func:`~continuumlab.report.figures.style.raster_only`
takes away, go with each job.

Every file is written atomically by the job itself, so a job that fails
leaves no half-written file; the error is raised here, after the others.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from continuumlab.parallel import imap
from continuumlab.report.figures import style

__all__ = ["FileJob", "write_files"]

#: What a job's function returns: the file it wrote, or the files.
Written = Path | Sequence[Path]


@dataclass(frozen=True)
class FileJob:
    """One independent piece of a stage's output: ``write(*args, **kwargs)``.

    Attributes
    ----------
    write : callable
        A module-level function (pickled by name for a worker) that writes its
        files and returns their path(s), e.g.
        :func:`continuumlab.report.figures.models.predictions_figure`.
    args : tuple
        Its positional arguments (picklable), the output path among them.
    kwargs : mapping
        Its keyword arguments.
    cost : float
        Relative cost (any unit): the costliest jobs start first, so that the
        last job to finish is a short one.
    """

    write: Callable[..., Written]
    args: tuple[Any, ...]
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    cost: float = 1.0


def write_files(jobs: Sequence[FileJob], *, workers: int = 1) -> list[Path]:
    """Run every job; return the files written, in the order of ``jobs``.

    Parameters
    ----------
    jobs : sequence of FileJob
        Independent jobs (no job reads another's file).
    workers : int
        1 runs them here, in order; more runs them on that many local
        processes (or the current Dask cluster, see :func:`continuumlab.parallel.imap`).

    Returns
    -------
    list of Path
        Each job's files in its own order, the jobs in the order given
        (whichever finished first).

    Examples
    --------
    >>> import tempfile
    >>> folder = Path(tempfile.mkdtemp())
    >>> jobs = [FileJob(Path.write_text, (folder / f"{i}.txt", str(i))) for i in range(2)]
    >>> [p.name for p in write_files(jobs)]  # write_text returns a count, not a path
    Traceback (most recent call last):
    ...
    TypeError: a FileJob's function must return the path(s) it wrote, got int
    """
    suffixes = style.extra_suffixes()  # empty inside raster_only
    raster = not style.vectors_wanted()
    order = sorted(range(len(jobs)), key=lambda i: -jobs[i].cost)  # stable: ties keep order
    items = [(jobs[i], suffixes, raster) for i in order]
    done: dict[int, list[Path]] = {}
    for k, paths in imap(_write_one, items, workers=max(1, min(workers, len(items)))):
        done[order[k]] = paths
    return [p for i in range(len(jobs)) for p in done[i]]


def _write_one(item: tuple[FileJob, tuple[str, ...], bool]) -> list[Path]:
    """One job, with the formats of the caller's :func:`also_save_as` and
    :func:`raster_only` blocks."""
    job, suffixes, raster = item
    with style.also_save_as(*suffixes), style.raster_only(raster):
        out = job.write(*job.args, **job.kwargs)
    if isinstance(out, str | os.PathLike):
        return [Path(out)]
    if isinstance(out, Sequence) and all(isinstance(p, str | os.PathLike) for p in out):
        return [Path(p) for p in out]
    raise TypeError(
        f"a FileJob's function must return the path(s) it wrote, got {type(out).__name__}"
    )
