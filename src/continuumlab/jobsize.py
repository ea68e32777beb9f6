"""How big a job is, before it starts: targets x repeats x variants, rows, memory.

Every command that simulates or reads a table estimates its job here first and
refuses, with the estimate and the option that raises the limit, a job above
:data:`DEFAULT_MAX_ROWS` rows: ``collect --step 0.1 --repeats 100`` (3.2 million
targets, 324 million rows, about 130 GB) or ``--design sobol --samples 1000000000``
stop at once instead of growing past the machine's memory. The rules are plain
arithmetic on the settings (nothing is built), so the estimate costs nothing.

Examples
--------
>>> grid_targets(10.0, 90.0)
361
>>> JobSize(targets=361, repeats=5).rows
1805
>>> check_job(JobSize(targets=3_272_481, repeats=100), "collect", max_rows=DEFAULT_MAX_ROWS)
Traceback (most recent call last):
...
continuumlab.jobsize.JobTooLarge: collect: 3,272,481 targets x 100 repeats = 327,248,100 rows ...
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from continuumlab.errors import ContinuumLabError

__all__ = [
    "BYTES_PER_ROW",
    "DEFAULT_MAX_ROWS",
    "FIX",
    "MAX_ROWS_HELP",
    "MAX_ROWS_VAR",
    "JobSize",
    "JobTooLarge",
    "check_job",
    "check_run",
    "check_table_file",
    "default_max_rows",
    "design_targets",
    "grid_targets",
    "vary_count",
]

#: Most rows a job may make or read unless the user raises the limit (2 million
#: rows: about 0.8 GB while collecting, minutes to hours of simulation).
DEFAULT_MAX_ROWS = 2_000_000
#: Environment variable that raises (or lowers) the limit for every command.
MAX_ROWS_VAR = "CONTINUUMLAB_MAX_ROWS"
#: Memory per row while a dataset is collected and saved (float64 columns, the
#: simulator's per-target state and the copies pandas and Parquet make), bytes.
BYTES_PER_ROW = 400
#: Bytes per row of a CSV of the usual columns (alpha, beta, L1..L3 with 6 digits
#: each): how many rows a CSV holds is estimated from its size before reading it.
CSV_BYTES_PER_ROW = 40


#: The --max-rows help text, and what else shrinks a collection.
MAX_ROWS_HELP = (
    f"Refuse a job of more rows than this (targets x repeats x variants; default "
    f"{DEFAULT_MAX_ROWS:,}, or ${MAX_ROWS_VAR})."
)
FIX = "a coarser --step, fewer --samples, --repeats or --vary values"


class JobTooLarge(ContinuumLabError):
    """A job above the row limit; the message gives the estimate and the option."""


@dataclass(frozen=True)
class JobSize:
    """The size of one job.

    Attributes
    ----------
    targets : int
        Targets of the design of experiment (per variant).
    repeats : int
        Measurements per target.
    variants : int
        Robot variants (1 without ``--vary``).
    """

    targets: int
    repeats: int = 1
    variants: int = 1

    @property
    def rows(self) -> int:
        """Rows the job makes: targets x repeats x variants."""
        return self.targets * self.repeats * self.variants

    @property
    def memory_bytes(self) -> int:
        """Rough peak memory of the rows (bytes)."""
        return self.rows * BYTES_PER_ROW

    def describe(self) -> str:
        """``361 targets x 5 repeats x 4 variants = 7,220 rows``."""
        parts = [f"{self.targets:,} targets", f"{self.repeats:,} repeats"]
        if self.variants != 1:
            parts.append(f"{self.variants:,} variants")
        return " x ".join(parts) + f" = {self.rows:,} rows"


def grid_targets(step_deg: float, limit_deg: float) -> int:
    """Targets of a square grid from -limit to +limit in both angles (as ``GridDesign``)."""
    if not (step_deg > 0 and limit_deg >= 0) or not math.isfinite(step_deg / max(limit_deg, 1)):
        return 0  # the design itself refuses such a step, with its own message
    n = math.floor(2 * limit_deg / step_deg + 1e-9) + 1
    return n * n


def design_targets(
    design: str, *, step_deg: float, limit_deg: float, samples: int, budget: int = 0
) -> int:
    """Targets of a design: a grid (``grid``, ``trajectory``), ``samples`` or ``budget``."""
    if design in ("sobol", "lhs"):
        return max(int(samples), 0)
    if design == "adaptive":
        return max(int(budget), 0)
    return grid_targets(step_deg, limit_deg)


def vary_count(specs: Sequence[str]) -> int:
    """Variants of ``--vary NAME=V1,V2,...`` options (their product), without building any."""
    count = 1
    for spec in specs:
        _, _, values = str(spec).partition("=")
        count *= max(len(values.split(",")), 1)
    return count


def default_max_rows() -> int:
    """The row limit: :data:`MAX_ROWS_VAR` if set (a whole number >= 1), else the default.

    Raises
    ------
    ContinuumLabError
        The variable is set to something other than a whole number >= 1.
    """
    text = os.environ.get(MAX_ROWS_VAR, "").strip().replace("_", "")
    if not text:
        return DEFAULT_MAX_ROWS
    if not text.isdigit() or int(text) < 1:
        raise ContinuumLabError(f"{MAX_ROWS_VAR}={text!r}: give a whole number of rows >= 1")
    return int(text)


def check_job(
    job: JobSize,
    what: str,
    *,
    max_rows: int | None = None,
    option: str = "--max-rows",
    fix: str = "",
) -> JobSize:
    """Refuse ``job`` above ``max_rows`` rows (default :func:`default_max_rows`).

    Parameters
    ----------
    job : JobSize
    what : str
        The command, first in the message (``"collect"``).
    max_rows : int, optional
        The limit; None: :func:`default_max_rows`.
    option : str
        The option that raises the limit, named in the message.
    fix : str
        What else would shrink the job (``"a coarser --step or fewer --repeats"``).

    Returns
    -------
    JobSize
        ``job``, when it fits.

    Raises
    ------
    JobTooLarge
        One line: the estimate (rows and memory), the limit and how to raise it.
    """
    limit = default_max_rows() if max_rows is None else max_rows
    if not isinstance(limit, int) or isinstance(limit, bool) or limit < 1:
        raise ContinuumLabError(f"{option} must be a whole number of rows >= 1, got {limit!r}")
    if job.rows > limit:
        raise JobTooLarge(
            f"{what}: {job.describe()} (about {_gigabytes(job.memory_bytes)} in memory), above "
            f"the limit of {limit:,} rows; pass {option} {job.rows} (or set {MAX_ROWS_VAR}) "
            f"to run it anyway{f', or use {fix}' if fix else ''}"
        )
    return job


def check_table_file(
    path: str | os.PathLike[str],
    what: str,
    *,
    max_rows: int | None = None,
    option: str = MAX_ROWS_VAR,
) -> int:
    """Refuse a data file whose rows (Parquet: from its footer; CSV: from its size)
    are above the limit, before reading it; returns the estimated rows.

    Raises
    ------
    JobTooLarge
        The file holds more rows than the limit (the message gives the estimate).
    """
    p = Path(path)
    try:
        size = p.stat().st_size
    except OSError:
        return 0  # the reader says what is wrong with the path
    rows = size // CSV_BYTES_PER_ROW
    if p.suffix.lower() in (".parquet", ".pq"):
        try:
            import pyarrow.parquet as pq

            rows = pq.ParquetFile(p).metadata.num_rows
        except Exception:
            return 0
    limit = default_max_rows() if max_rows is None else max_rows
    if not isinstance(limit, int) or isinstance(limit, bool) or limit < 1:
        raise ContinuumLabError(f"{option} must be a whole number of rows >= 1, got {limit!r}")
    if rows > limit:
        raise JobTooLarge(
            f"{what}: {p} holds about {rows:,} rows ({_gigabytes(size)} on disk, about "
            f"{_gigabytes(rows * BYTES_PER_ROW)} in memory), above the limit of {limit:,} rows; "
            f"set {option}={rows} to read it anyway"
            if option == MAX_ROWS_VAR
            else f"{what}: {p} holds about {rows:,} rows, above the limit of {limit:,}; "
            f"pass {option} {rows} to read it anyway"
        )
    return int(rows)


def check_run(
    collect: Mapping[str, Any],
    variants: Sequence[str] | None,
    *,
    measured: bool,
    max_rows: int | None = None,
) -> JobSize | None:
    """The job of ``continuumlab run`` from its ``[collect]`` section and ``[variants] vary``:
    the collection (none on measured data) and the design sweep, each checked.

    Raises
    ------
    JobTooLarge
        The collection or the sweep's collections are above the limit.
    """
    targets = design_targets(
        collect["design"],
        step_deg=collect["step_deg"],
        limit_deg=collect["limit_deg"],
        samples=collect["samples"],
        budget=collect.get("budget", 0),
    )
    fix = "a coarser [collect] step_deg, fewer samples, repeats or [variants] values"
    job = None
    if not measured:
        job = check_job(JobSize(targets, collect["repeats"]), "run", max_rows=max_rows, fix=fix)
    if variants:
        sweep = JobSize(targets, collect["repeats"], vary_count(variants))
        check_job(sweep, "run (design sweep)", max_rows=max_rows, fix=fix)
    return job


def _gigabytes(n: int) -> str:
    return f"{n / 1e9:.1f} GB" if n >= 1e8 else f"{n / 1e6:.0f} MB"
