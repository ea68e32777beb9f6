"""How a run was made, as the report reads it back: ``DIR/run.json`` and ``DIR/environment.json``.

Both are versioned :class:`~continuumlab.results.SavedResult` schemas (the rules
of :mod:`continuumlab.results`), written by the pipeline (the runner and
:func:`continuumlab.pipeline.environment.write_environment`) and read only
through :meth:`~continuumlab.results.SavedResult.load`. Files written before
versions are version 1.

Extra keys: both records describe a run for people (what ran, on which
machine), and the runner may record more about a stage over time; keys this
version does not know are **kept** (not refused), so that a newer record still
shows. The keys the report uses are checked (types, allowed values).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Literal

from pydantic import BaseModel, ConfigDict, Field, JsonValue

from continuumlab.results import SavedResult

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["RunEnvironment", "RunRecord", "StageEntry"]


class StageEntry(BaseModel):
    """One stage in ``run.json``: its name, title, status and why.

    Attributes
    ----------
    name, title : str
    status : str
        ``ran``, ``reused``, ``skipped``, ``pending``, ... (the runner's words).
    seconds : float or None
        Wall time, s.
    reason : str
        Why it was reused or skipped (empty: it ran).
    headline : dict of str to str
        The stage's one-line results ("best model": "GPR: test MSE ...").
    """

    model_config = ConfigDict(extra="allow", strict=True, frozen=True, allow_inf_nan=False)

    name: str
    title: str
    status: str
    seconds: float | None = None
    reason: str = ""
    headline: dict[str, JsonValue] = Field(default_factory=dict)


class RunRecord(SavedResult):
    """``DIR/run.json``: what ran, in which mode, what was reused or skipped and why.

    Attributes
    ----------
    mode : "simulated" or "measured"
    data_source : str
        ``simulator`` or the measured data's file.
    config_sources : list of str
        Where the configuration came from (defaults, files, options).
    stages : list of StageEntry
    """

    model_config = ConfigDict(extra="allow")

    VERSION = 1
    UNVERSIONED_IS = 1
    FILE = "run.json"
    WHAT = "run record"

    mode: Literal["simulated", "measured"] = "simulated"
    data_source: str = "simulator"
    config_sources: list[str] = Field(default_factory=list)
    stages: list[StageEntry] = Field(default_factory=list)

    def to_frame(self) -> pd.DataFrame:
        """One row per stage: ``name``, ``title``, ``status``, ``seconds``, ``reason``."""
        import pandas as pd

        columns = ["name", "title", "status", "seconds", "reason"]
        rows = [[getattr(s, c) for c in columns] for s in self.stages]
        return pd.DataFrame(rows, columns=columns)


class RunEnvironment(SavedResult):
    """``DIR/environment.json``: the software and machine a run was computed with.

    Attributes
    ----------
    continuumlab, python, platform, machine : str
    cores, usable_cores : int or None
    threads : dict of str to str or None
        The thread caps in the environment (``OMP_NUM_THREADS``, ...).
    packages : dict of str to str or None
        Every declared dependency's installed version (None: missing).
    started : str
        When the run started (ISO 8601).
    """

    model_config = ConfigDict(extra="allow")

    VERSION = 1
    UNVERSIONED_IS = 1
    FILE = "environment.json"
    WHAT = "environment record"

    continuumlab: str
    python: str
    platform: str = ""
    machine: str = ""
    cores: int | None = None
    usable_cores: int | None = None
    threads: dict[str, str | None] = Field(default_factory=dict)
    packages: dict[str, str | None] = Field(default_factory=dict)
    started: str = ""
