"""The report of results made in Python (a notebook): saved as ``continuumlab run`` saves them.

:func:`report` writes each result given into the folder layout of a run
(``data.parquet`` and ``data/``, ``benchmark/``, ``identify/``, ``closed_loop/``,
each with its figures), then ``report.html`` from that folder, as ``continuumlab
report FOLDER`` does. Results not given are left out of the page.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

from continuumlab.io import atomic_path, check_output_folder, json_default

if TYPE_CHECKING:
    from continuumlab.data.dataset import Dataset
    from continuumlab.evaluate.leaderboard import Leaderboard
    from continuumlab.experiments.closed_loop import ClosedLoopResult
    from continuumlab.identify.identification import Identification


def report(
    folder: str | os.PathLike[str],
    *,
    data: Dataset | None = None,
    leaderboard: Leaderboard | None = None,
    identification: Identification | None = None,
    closed_loop: ClosedLoopResult | None = None,
    figures: bool = True,
    surface_points: int = 31,
) -> Path:
    """Save the results into ``folder`` (as a run's) and write its ``report.html``.

    Parameters
    ----------
    folder : path-like
        The results folder (created if missing; results already there are replaced).
    data : Dataset, optional
        The measurements: ``data.parquet``, ``data/summary.json`` and its figures.
    leaderboard : Leaderboard, optional
        :func:`~continuumlab.evaluate.benchmark.benchmark`'s result: ``benchmark/``.
    identification : Identification, optional
        :func:`~continuumlab.identify.identify`'s result: ``identify/``.
    closed_loop : ClosedLoopResult, optional
        :func:`~continuumlab.experiments.closed_loop.closed_loop`'s result: ``closed_loop/``.
    figures : bool
        Also draw each result's figures (as the run does).
    surface_points : int
        Grid points per axis of the 3D surfaces.

    Returns
    -------
    Path
        The page, ``folder/report.html``.
    """
    from continuumlab.report.html import write_report

    root = Path(folder)
    check_output_folder(root)
    if data is not None:
        data.save(root / "data.parquet")
        if figures and tuple(data.inputs) == ("alpha", "beta"):
            from continuumlab.report.figures.data import data_figures

            data_figures(data, root / "data")
        with atomic_path(root / "data" / "summary.json") as tmp:
            text = json.dumps(data.summary(), indent=2, default=json_default)
            tmp.write_text(text + "\n", encoding="utf-8")
    if leaderboard is not None:
        from continuumlab.report.tables import save_leaderboard

        save_leaderboard(leaderboard, root / "benchmark")
        if figures:
            from continuumlab.report.figures.models import write_benchmark_figures

            write_benchmark_figures(leaderboard, root / "benchmark" / "figures")
    if identification is not None:
        identification.save(root / "identify")
        if figures:
            from continuumlab.report.figures.identify import write_identify_figures

            write_identify_figures(identification, root / "identify" / "figures")
    if closed_loop is not None:
        closed_loop.save(root / "closed_loop")
        if figures:
            from continuumlab.report.figures.closed_loop import write_closed_loop_figures

            write_closed_loop_figures(closed_loop, root / "closed_loop" / "figures")
    return write_report(root, surface_points=surface_points)[-1]
