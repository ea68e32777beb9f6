"""A run's own records, as the report reads them back: ``DIR/run.json``,
``DIR/environment.json`` and ``DIR/animation/animation.json``.

All are versioned :class:`~continuumlab.results.SavedResult` schemas (the rules
of :mod:`continuumlab.results`), written by the pipeline (the runner and
:func:`continuumlab.pipeline.environment.write_environment`) and read only
through :meth:`~continuumlab.results.SavedResult.load`. Files written before
versions are version 1.

Extra keys: run.json and environment.json describe a run for people (what ran, on which
machine), and the runner may record more about a stage over time; keys this
version does not know are **kept** (not refused), so that a newer record still
shows. The keys the report uses are checked (types, allowed values).
``animation.json`` is a result (two figures and the name they belong to): unknown
keys are refused, as :mod:`continuumlab.results` does by default.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, JsonValue, model_validator

from continuumlab.results import SavedResult

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["AnimationSummary", "RunEnvironment", "RunRecord", "StageEntry"]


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


class AnimationSummary(SavedResult):
    """``DIR/animation/animation.json``: the validation sweep under the baseline and the
    best controller (what the GIF beside it shows), as RMS deviations.

    Written by the pipeline's ``animation`` stage, read by the report's closed-loop
    section.

    Attributes
    ----------
    best : str
        The controller swept beside the baseline: the closed loop's best (a name as
        in ``closed_loop.json``, ``"poly2:GPR"``, ``"compact:GPR"``, a model's name)
        or, without a closed loop, the benchmark's best model.
    rms_deviation_deg : dict of str to float or None
        RMS deviation of the reached tip angle from the target over the sweep (deg),
        by controller: ``"baseline"`` and ``best`` (None: not a number).

    Examples
    --------
    >>> doc = AnimationSummary(best="GPR", rms_deviation_deg={"baseline": 4.0, "GPR": 1.5})
    >>> AnimationSummary.from_json(doc.to_json()).rms_deviation_deg["GPR"]
    1.5
    """

    VERSION = 1
    UNVERSIONED_IS = 1  # written before versions with the same two keys
    FILE = "animation.json"
    WHAT = "animation summary"

    best: Annotated[str, Field(min_length=1, max_length=200)]
    rms_deviation_deg: dict[str, Annotated[float, Field(ge=0)] | None]

    @model_validator(mode="after")
    def _both_swept(self) -> AnimationSummary:
        missing = [k for k in ("baseline", self.best) if k not in self.rms_deviation_deg]
        if missing:
            raise ValueError(f"rms_deviation_deg has no {missing[0]!r} (the sweep of 'best')")
        return self
