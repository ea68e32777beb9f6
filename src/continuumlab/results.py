"""One versioned schema per saved result: the one way a result file is written and read.

Every JSON result that continuumlab reads back (``data/summary.json``,
``robot_poses.json``, ``variants/summary.csv``'s rows, ...) is a subclass of
:class:`SavedResult`: a pydantic model whose fields *are* the file's schema,
with a :attr:`~SavedResult.VERSION`, a :meth:`~SavedResult.save` and a
:meth:`~SavedResult.load`. Readers (the report, the pipeline, the CLI, tests) go
through ``load``; nothing parses these files with hard-coded keys.

The rules, the same for every result:

* **Version.** A file carries ``"schema_version"``. A file of another version is
  refused with one line naming both versions (no silent guess at an old or a
  newer layout). A result that existed before versions were written declares
  ``UNVERSIONED_IS = 1``: a file without the key is read as version 1 (the same
  layout); for a newer result a missing version is an error. A result whose
  layout changed lists the older versions it still reads in ``READS_VERSIONS``
  and turns their documents into the current layout in :meth:`~SavedResult.upgrade`.
* **Types.** Strict: a number where text belongs, text where a number belongs, a
  boolean for a number, are errors (nothing is coerced). Integers are accepted
  for floats.
* **Not-a-number.** Written as ``null`` (:func:`continuumlab.io.jsonable`), read
  back as ``None``; a field that may be missing a value is typed ``float | None``.
  A ``NaN`` or ``Infinity`` token in a file is an error (strict JSON has none).
* **Extra keys.** Refused (``extra="forbid"``), so that a misspelt key edited
  into a file is an error, not a silently ignored setting; a schema that keeps
  free-form extras says so in its own docstring.
* **Errors.** Every failure (missing, unreadable, not UTF-8, not JSON, nested too
  deeply, wrong type, missing key, extra key, other version) is one
  :class:`~continuumlab.errors.ResultFileError` line (or the result's own
  :attr:`~SavedResult.ERROR` type) that names the file and what is wrong.
* **Writing.** Atomic (:func:`continuumlab.io.atomic_path`): an interrupted save
  leaves the old file or none.

Examples
--------
>>> import tempfile, pathlib
>>> class Reach(SavedResult):
...     VERSION = 1
...     FILE = "reach.json"
...     reach_deg: float
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> Reach(reach_deg=75.0).save(d).name
'reach.json'
>>> Reach.load(d).reach_deg
75.0
>>> _ = (d / "reach.json").write_text('{"schema_version": 1, "reach_deg": "far"}')
>>> Reach.load(d)
Traceback (most recent call last):
...
continuumlab.errors.ResultFileError: .../reach.json: reach_deg: Input should be a valid number
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, Self

from pydantic import BaseModel, ConfigDict, ValidationError

from continuumlab.errors import ContinuumLabError, ResultFileError
from continuumlab.io import JSONDocumentError, atomic_path, jsonable, load_json_text

if TYPE_CHECKING:
    import pandas as pd

__all__ = [
    "CurveArm",
    "CurvePoint",
    "CurveReference",
    "LearningCurves",
    "SavedResult",
    "check_columns",
    "read_csv_table",
    "read_result_text",
    "validation_line",
]

#: The key every versioned result file carries.
VERSION_KEY = "schema_version"


class SavedResult(BaseModel):
    """Base of every saved result: its fields are the file's schema (see the module).

    Subclasses set :attr:`VERSION` (raise it whenever the layout changes) and
    :attr:`FILE` (the file name inside a result folder), and may set
    :attr:`ERROR` (the project error type raised for a bad file) and
    :attr:`UNVERSIONED_IS` (the version a file without ``schema_version`` is).
    """

    model_config = ConfigDict(
        extra="forbid", strict=True, frozen=True, allow_inf_nan=False, validate_default=True
    )

    #: Version of the layout this class reads and writes.
    VERSION: ClassVar[int] = 1
    #: File name in a result folder (``save``/``load`` accept the folder or the file).
    FILE: ClassVar[str] = "result.json"
    #: What the file is, in words, for error messages.
    WHAT: ClassVar[str] = "result file"
    #: Project error type for a bad file.
    ERROR: ClassVar[type[ContinuumLabError]] = ResultFileError
    #: Version a file without ``schema_version`` is read as; None: such a file is refused.
    UNVERSIONED_IS: ClassVar[int | None] = None
    #: Older versions still read (through :meth:`upgrade`); others are refused.
    READS_VERSIONS: ClassVar[frozenset[int]] = frozenset()

    # ------------------------------------------------------------------ writing
    def to_document(self) -> dict[str, Any]:
        """The JSON document: ``schema_version`` first, then the fields (NaN as null)."""
        body = jsonable(self.model_dump(mode="python"))
        return {VERSION_KEY: self.VERSION, **body}

    def to_json(self) -> str:
        """The file's text (strict JSON, two-space indent, a final newline)."""
        return json.dumps(self.to_document(), indent=2, allow_nan=False) + "\n"

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the result atomically to ``path`` (a file, or a folder: ``path / FILE``).

        Returns
        -------
        Path
            The file written.
        """
        target = self._file(path, must_exist=False)
        with atomic_path(target) as tmp:
            tmp.write_text(self.to_json(), encoding="utf-8")
        return target

    # ------------------------------------------------------------------ reading
    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Self:
        """Read a file written by :meth:`save` (``path``: the file or its folder).

        Raises
        ------
        ResultFileError
            (or the class's :attr:`ERROR`) One line naming the file and what is
            wrong: missing, unreadable, not JSON, another schema version, a wrong
            type, a missing or an unknown key.
        """
        target = cls._file(path, must_exist=True)
        return cls.from_json(read_result_text(target, cls.ERROR), where=str(target))

    @classmethod
    def from_json(cls, text: str | bytes, *, where: str | None = None) -> Self:
        """Parse :meth:`to_json`'s text (through :func:`continuumlab.io.load_json_text`)."""
        where = where or cls.WHAT
        try:
            doc = load_json_text(text)
        except JSONDocumentError as exc:
            raise cls.ERROR(f"{where}: {exc}; not a {cls.WHAT}") from None
        return cls.from_document(doc, where=where)

    @classmethod
    def from_document(cls, doc: Any, *, where: str | None = None) -> Self:
        """Check a parsed document against the schema and build the result."""
        where = where or cls.WHAT
        body = cls.check_version(doc, where=where)
        try:
            return cls.model_validate(body)
        except ValidationError as exc:
            raise cls.ERROR(f"{where}: {validation_line(exc)}") from None

    @classmethod
    def check_version(cls, doc: Any, *, where: str | None = None) -> dict[str, Any]:
        """The document without its ``schema_version``, if it is an object of this version.

        Readers with checks of their own (the transfer functions) call this first,
        so that a file of another version is named as such, not as a wrong key.
        """
        where = where or cls.WHAT
        if not isinstance(doc, dict):
            raise cls.ERROR(f"{where}: expected a JSON object, got {_json_type(doc)}")
        body = dict(doc)
        version = body.pop(VERSION_KEY, cls.UNVERSIONED_IS)
        if version is None:
            raise cls.ERROR(
                f"{where}: no {VERSION_KEY!r}; not a {cls.WHAT} of this continuumlab "
                f"(version {cls.VERSION})"
            )
        if type(version) is int and version in cls.READS_VERSIONS and version != cls.VERSION:
            return cls.upgrade(body, version, where=where)
        if type(version) is not int or version != cls.VERSION:
            shown = str(version) if type(version) is int else repr(version)
            raise cls.ERROR(
                f"{where}: {cls.WHAT} of schema version {shown[:20]}; this continuumlab "
                f"reads version {cls.VERSION} (rerun the stage that writes it)"
            )
        return body

    @classmethod
    def upgrade(cls, body: dict[str, Any], version: int, *, where: str) -> dict[str, Any]:
        """A document of an older version (one of :attr:`READS_VERSIONS`) in this layout.

        ``body`` comes without its ``schema_version``; the result is checked against
        the current schema afterwards, like a current file. Subclasses that list
        older versions override this.
        """
        raise cls.ERROR(f"{where}: {cls.WHAT} of schema version {version} cannot be upgraded")

    @classmethod
    def _file(cls, path: str | os.PathLike[str], *, must_exist: bool) -> Path:
        p = Path(path)
        if p.is_dir() or (not p.suffix and not must_exist and not p.exists()):
            return p / cls.FILE
        return p


def read_result_text(path: Path, error: type[ContinuumLabError] = ResultFileError) -> str:
    """A result file's text; a missing, unreadable or non-UTF-8 file is one ``error`` line."""
    try:
        return path.read_text(encoding="utf-8-sig")  # a byte-order mark is no error
    except FileNotFoundError:
        raise error(f"{path}: no such file") from None
    except IsADirectoryError:
        raise error(f"{path}: is a folder, not a file") from None
    except UnicodeDecodeError as exc:
        raise error(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise error(f"{path}: cannot be read ({exc.strerror or exc})") from None


def validation_line(exc: ValidationError) -> str:
    """The first problem pydantic found, as ``where: what`` (and how many more)."""
    errors = exc.errors(include_url=False, include_input=False)
    first = errors[0]
    loc = ".".join(str(part) for part in first["loc"]) or "the document"
    kind, msg = first["type"], first["msg"]
    if kind == "extra_forbidden":
        msg = "unknown key (not in this schema; a typo?)"
    elif kind == "missing":
        msg = "missing key"
    more = f" (and {len(errors) - 1} more problems)" if len(errors) > 1 else ""
    return f"{loc}: {msg}{more}"


def read_csv_table(path: Path, error: type[ContinuumLabError] = ResultFileError) -> pd.DataFrame:
    """A CSV result table; missing, unreadable or not CSV is one ``error`` line.

    A CSV file has no place for a version: its schema is its required columns
    and their kinds, checked by :func:`check_columns`.
    """
    import pandas as pd

    if not path.is_file():
        raise error(f"{path}: no such file")
    try:
        return pd.read_csv(path, encoding="utf-8-sig")
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        text = " ".join(str(exc).split())[:160]
        raise error(f"{path}: not a CSV table ({text})") from None
    except OSError as exc:
        raise error(f"{path}: cannot be read ({exc.strerror or exc})") from None


def check_columns(
    frame: pd.DataFrame,
    required: Mapping[str, str],
    where: str,
    *,
    optional: Mapping[str, str] | None = None,
    error: type[ContinuumLabError] = ResultFileError,
    what: str = "result table",
) -> pd.DataFrame:
    """The table with every known column of its kind: ``"text"``, ``"number"``, ``"count"``.

    Required columns must be there; optional ones are checked where they are;
    other columns are kept as they are. Numbers may be empty (NaN); counts are
    whole numbers >= 0.

    Raises
    ------
    error
        ``where: no column 'x'``, or the column and row (as a spreadsheet counts
        them: the header is row 1) of a cell that is not of its kind.
    """
    import pandas as pd

    missing = [c for c in required if c not in frame.columns]
    if missing:
        raise error(f"{where}: no column {missing[0]!r}; not a {what}")
    out = frame.copy()
    kinds = {**required, **(optional or {})}
    for col in [c for c in frame.columns if c in kinds]:
        values, label = frame[col], f"{where}: column {col!r}"
        if kinds[col] == "text":
            out[col] = values.astype(object).where(values.notna(), None)
            continue
        numbers = pd.to_numeric(values, errors="coerce")
        bad = numbers.isna() & values.notna()
        if bad.any():
            row = int(bad.to_numpy().argmax())
            shown = str(values.iloc[row])[:40]
            raise error(f"{label}, row {row + 2}: {shown!r} is not a number")
        if kinds[col] == "count":
            finite = numbers.dropna().to_numpy(dtype=float)
            if not all(math.isfinite(v) and v >= 0 and v.is_integer() for v in finite):
                raise error(f"{label}: counts are whole numbers >= 0")
            out[col] = numbers
        else:
            out[col] = numbers.astype(float)
    return out


def _json_type(value: Any) -> str:
    return {list: "an array", str: "a string", bool: "a boolean", type(None): "null"}.get(
        type(value), "a number"
    )


# ---------------------------------------------------------------------------
# the learning curves of benchmarks/sample_efficiency.py
# ---------------------------------------------------------------------------


class _Part(BaseModel):
    """A nested part of a saved result: as strict as the result itself."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


class CurvePoint(_Part):
    """One number of measured targets of one arm: means and 95 % intervals over seeds.

    ``test_mse_ratio``: held-out test MSE over the noise floor; ``test_mse_mm2`` that
    ratio times the mean floor (mm²); ``closed_loop_rms_deg``: RMS tip error on unseen
    targets (deg, as the tracker measures); ``_low``/``_high``: the interval's ends.
    """

    n_targets: int
    test_mse_ratio: float
    test_mse_ratio_low: float
    test_mse_ratio_high: float
    test_mse_mm2: float
    closed_loop_rms_deg: float
    closed_loop_rms_deg_low: float
    closed_loop_rms_deg_high: float
    seeds: int


class CurveArm(_Part):
    """One arm (a sampler, with or without the prior): its curve and the targets' figures."""

    curve: list[CurvePoint]
    targets_to_1_5x_floor: int | None
    closed_loop_rms_deg_at_100: float | None
    test_mse_ratio_at_100: float | None
    at_100_is_n: int | None


class CurveReference(_Part):
    """A fixed controller (no data of its own): its figures over the seeds, as in a point."""

    test_mse_ratio: float
    test_mse_ratio_low: float
    test_mse_ratio_high: float
    closed_loop_rms_deg: float
    closed_loop_rms_deg_low: float
    closed_loop_rms_deg_high: float
    seeds: int


class CurveReality(_Part):
    """How the reality robot differs from the prior: the factors, friction, tracker turn."""

    bending_stiffness_scale: float
    pretension_scale: float
    tendon_friction_coefficient: float
    tracker_rotation_deg: list[float]
    design: dict[str, Any]


class CurveCalibration(_Part):
    """The calibrated prior: fitted parameters, targets it is fitted on, values per arm and seed."""

    parameters: list[str]
    targets: int
    values: dict[str, list[dict[str, float]]]


class LearningCurves(SavedResult):
    """``sample_efficiency.json``: accuracy against the number of measured targets.

    Written by ``benchmarks/sample_efficiency.py --json``; read by the report's
    learning-curve section and the docs. ``arms`` by name (``grid``, ``sobol``,
    ``adaptive``, each also ``_prior``; ``sobol_nominal_prior``); ``references``:
    ``prior_only``, ``calibrated_only``, ``oracle`` (reality's own inverse);
    ``points``: every seed's (ratio, closed-loop deg, seed) by arm and ``n`` (text),
    so that runs of other seeds or arms can be merged; ``runs``: the merged runs,
    free-form (file, seeds, arms, wall time, load average, figures reproduced);
    ``seed_list``: the seeds of ``noise_floors_mse_mm2`` (None in files before it);
    ``model_params``: the hyperparameters set on the zoo's ``model`` (None: before it);
    ``selection``: per ``_prior_selected`` arm and ``n``, every seed's ``[seed, kept,
    held-out MSE of the prior, of prior + residual, standard error of the difference]``.
    """

    VERSION: ClassVar[int] = 1
    FILE: ClassVar[str] = "sample_efficiency.json"
    WHAT: ClassVar[str] = "learning-curve result"

    benchmark: str
    model: str
    seeds: int
    seeds_done: int
    first_seed: int
    repeats: int
    segments: int
    limit_deg: float
    batch: int
    loop_targets: int
    test_targets: int
    grid_steps: list[float]
    quick: bool
    frame: str
    noise_floor_mse_mm2: float
    noise_floors_mse_mm2: list[float]
    reality: CurveReality
    prior: dict[str, Any]
    calibrated: CurveCalibration
    references: dict[str, CurveReference]
    points: dict[str, dict[str, list[list[float]]]]
    arms: dict[str, CurveArm]
    load_average: dict[str, list[float]]
    wall_seconds: float
    verdict: list[str]
    runs: list[dict[str, Any]] | None = None
    seed_list: list[int] | None = None
    model_params: dict[str, Any] | None = None
    selection: dict[str, dict[str, list[list[float]]]] | None = None
