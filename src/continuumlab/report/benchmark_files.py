"""The benchmark stage's folder written as independent jobs: tables, models, figures.

:func:`continuumlab.report.tables.save_leaderboard` writes the leaderboard's
data and tables here (milliseconds); each fitted model
(:func:`continuumlab.models.zoo.save_model`: seconds for a booster of 1,200
trees) and each figure is one :class:`~continuumlab.report.writing.FileJob`. The
models are saved in this process (shipping one to a worker costs about what saving
it does); the figures are drawn side by side on the run's workers. The stages
after the benchmark in this process take the fitted model itself
(:func:`continuumlab.models.zoo.remember_saved_model`), not its file.
"""

from __future__ import annotations

import os
from pathlib import Path

from continuumlab.evaluate.leaderboard import Leaderboard
from continuumlab.report.figures.models import benchmark_figure_jobs
from continuumlab.report.tables import save_leaderboard
from continuumlab.report.writing import FileJob, write_files

__all__ = ["model_jobs", "write_benchmark_folder"]

#: Relative cost of saving a model against drawing a figure (see FileJob.cost).
MODEL_COST = 2.0


def write_benchmark_folder(
    board: Leaderboard, out_dir: str | os.PathLike[str], *, workers: int = 1
) -> list[Path]:
    """Write every file of a benchmark's folder; return them.

    ``leaderboard.csv``, the tables, ``leaderboard.json``, ``split.csv``,
    ``test_predictions.csv``, ``histories.json`` (:func:`save_leaderboard`), then
    ``models/<NAME>.*`` (in this process) and ``figures/*.png``, drawn by ``workers``
    processes (:func:`continuumlab.report.writing.write_files`; the same files as with 1).
    """
    from continuumlab.models.zoo import remember_saved_model

    out = Path(out_dir)
    files = save_leaderboard(board, out, models=False)
    # The models are saved here: pickling a fitted model to a worker costs about what
    # saving it does (a booster of 1,200 trees); the figures only need arrays. Measured
    # on 2026-12-21, calm: 8 figures 9.3-9.8 s here against 5.4 s on 2 warm workers.
    files += write_files(model_jobs(board, out / "models"), workers=1)
    files += write_files(benchmark_figure_jobs(board, out / "figures"), workers=workers)
    for name, model in board.fitted.items():
        # the stages after the benchmark in this process need not read it back
        remember_saved_model(out / "models" / name, model)
    return files


def model_jobs(board: Leaderboard, folder: Path) -> list[FileJob]:
    """One job per fitted model: its files under ``folder`` (:func:`save_model_files`)."""
    return [
        FileJob(save_model_files, (model, folder / name), cost=MODEL_COST)
        for name, model in board.fitted.items()
    ]


def save_model_files(model: object, stem: Path) -> list[Path]:
    """Save one fitted model (:func:`continuumlab.models.zoo.save_model`); its files.

    Torch models write tensors (``.pt``) beside their description (``.json``).
    """
    from continuumlab.models.zoo import save_model

    main = Path(save_model(model, stem))
    return [main] + [p for p in [main.with_suffix(".pt")] if p.exists()]
