"""The one progress bar of continuumlab: Rich, with count, elapsed time and ETA."""

from __future__ import annotations

from typing import Any


def progress_bar(prefix: str = "", *, rate: bool = False, transient: bool = False) -> Any:
    """A ``rich.progress.Progress`` with the columns every long stage shows.

    Parameters
    ----------
    prefix : str
        Rich markup shown before each task's description (e.g. the stage name).
    rate : bool
        Add a column showing the task field ``rate`` (callers set it, e.g. "550/s").
    transient : bool
        Remove the bar when done (for stages that print a table afterwards).
    """
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns: list[Any] = [
        TextColumn(prefix + "{task.description:<16}"),
        BarColumn(),
        MofNCompleteColumn(),
    ]
    if rate:
        columns.append(TextColumn("{task.fields[rate]}"))
    columns += [TimeElapsedColumn(), TextColumn("ETA"), TimeRemainingColumn()]
    return Progress(*columns, transient=transient)
