"""The configuration's sections and keys, as read from the one declaration of every setting.

The settings are declared once, as pydantic models in :mod:`continuumlab.settings`.
This module reads those declarations into plain views (:class:`Setting`,
:class:`Section`, :data:`SCHEMA`) that the configuration file, its error messages
and the command-line help are written from, and holds :data:`QUICK`, what
``--quick`` changes. Nothing here declares a type, default or range of its own.
"""

from __future__ import annotations

import types
from dataclasses import dataclass
from typing import Annotated, Any, Literal, Union, get_args, get_origin

import annotated_types as at
from pydantic import BaseModel
from pydantic.fields import FieldInfo

from continuumlab.settings import SECTIONS


@dataclass(frozen=True)
class Setting:
    """One key of the configuration, as its declaration states it.

    Attributes
    ----------
    key : str
        Name in the TOML file (and the Python argument's name).
    default : Any
        Value when nobody sets it; None means "not set" (the key is left out).
    help : str
        One line for the commented default file and ``--help``, with the unit.
    type : {int, float, str, bool}
        Type of the value (of each element of a list).
    is_list : bool
        A list of such values (never empty, no value twice).
    low, high : float, optional
        Inclusive range of a number (of each element of a list of numbers).
    open_low : bool
        ``low`` itself is not allowed.
    choices : tuple of str, optional
        Allowed strings (of each element of a list of strings), matched in any case.
    results : bool
        Whether the value can change a stage's results (worker counts cannot,
        so changing them reuses finished stages).
    example : Any
        Shown (commented out) in the default file for a key whose default is unset.
    """

    key: str
    default: Any
    help: str
    type: type
    is_list: bool = False
    low: float | None = None
    high: float | None = None
    open_low: bool = False
    choices: tuple[str, ...] | None = None
    results: bool = True
    example: Any = None

    def allowed_choices(self) -> tuple[str, ...] | None:
        """The allowed strings, or None for any."""
        return self.choices

    def describe(self) -> str:
        """The allowed values in words, for error messages and ``--help``.

        Examples
        --------
        >>> section("benchmark").setting("folds").describe()
        'an integer >= 2 and <= 50'
        """
        if self.choices is not None:
            names = ", ".join(self.choices)
            return "a list of names from " + names if self.is_list else "one of " + names
        what = {int: "an integer", float: "a number", str: "a string", bool: "true or false"}[
            self.type
        ]
        if self.is_list:
            what = "a list of " + what.removeprefix("an ").removeprefix("a ") + "s"
        if self.low is not None or self.high is not None:
            lo = "" if self.low is None else f"{'>' if self.open_low else '>='} {_num(self.low)}"
            hi = "" if self.high is None else f"<= {_num(self.high)}"
            what += " " + " and ".join(p for p in (lo, hi) if p)
        return what

    @classmethod
    def from_field(cls, key: str, field: FieldInfo) -> Setting:
        """The view of one pydantic field of a :mod:`continuumlab.settings` section."""
        kind, metadata, is_list = _unwrap(field.annotation, list(field.metadata))
        low = high = None
        open_low = False
        for m in metadata:
            if isinstance(m, at.Ge):
                low = float(m.ge)  # type: ignore[arg-type]
            elif isinstance(m, at.Gt):
                low, open_low = float(m.gt), True  # type: ignore[arg-type]
            elif isinstance(m, at.Le):
                high = float(m.le)  # type: ignore[arg-type]
        choices: tuple[str, ...] | None = None
        if get_origin(kind) is Literal:
            choices, kind = tuple(get_args(kind)), str
        extra = field.json_schema_extra if isinstance(field.json_schema_extra, dict) else {}
        return cls(
            key=key,
            default=field.default,
            help=field.description or "",
            type=kind,
            is_list=is_list,
            low=low,
            high=high,
            open_low=open_low,
            choices=choices,
            results=bool(extra.get("results", True)),
            example=extra.get("example"),
        )


def _unwrap(annotation: Any, metadata: list[Any]) -> tuple[Any, list[Any], bool]:
    """The element type, every constraint on the way to it, and whether it is a list."""
    is_list = False
    while True:
        origin = get_origin(annotation)
        if origin in (Union, types.UnionType):  # Optional: None means "not set"
            annotation = next(a for a in get_args(annotation) if a is not type(None))
        elif origin is Annotated:
            base, *extra = get_args(annotation)
            for m in extra:
                metadata += list(m.metadata) if isinstance(m, FieldInfo) else [m]
            annotation = base
        elif origin is list:
            is_list, annotation = True, get_args(annotation)[0]
            # the list's own length rule is not the elements' range
            metadata = [m for m in metadata if not isinstance(m, at.MinLen)]
        else:
            return annotation, metadata, is_list


def _num(x: float) -> str:
    """A bound in words: whole numbers in full (2147483647, not 2.14748e+09)."""
    return str(int(x)) if float(x).is_integer() else f"{x:g}"


@dataclass(frozen=True)
class Section:
    """A ``[section]`` of the file: one stage's (or the whole run's) settings."""

    name: str
    help: str
    settings: tuple[Setting, ...]
    model: type[BaseModel]

    def setting(self, key: str) -> Setting | None:
        return next((s for s in self.settings if s.key == key), None)


def _section(name: str, model: type[BaseModel]) -> Section:
    doc = (model.__doc__ or "").strip().splitlines()[0]
    settings = tuple(Setting.from_field(k, f) for k, f in model.model_fields.items())
    return Section(name, doc, settings, model)


#: Every section and key of the configuration, in the paper's order of the stages.
SCHEMA: tuple[Section, ...] = tuple(_section(n, m) for n, m in SECTIONS.items())


def section(name: str) -> Section | None:
    """The section called ``name``, or None."""
    return next((s for s in SCHEMA if s.name == name), None)


#: What ``--quick`` changes: a 2-segment robot, a 9 x 9 grid measured 3 times, 2 folds.
QUICK: dict[str, dict[str, Any]] = {
    "robot": {"segments": 2},
    "sweep": {"segments": [1, 2], "step_deg": 30.0, "hold_s": 0.6},
    # N = 2 reaches about +-48 deg (24 deg bend limit per segment)
    "collect": {"step_deg": 10.0, "limit_deg": 40.0, "repeats": 3},
    # a quick look at the networks: 150 epochs of their 600 / 500 (the leaderboard says so)
    "benchmark": {"folds": 2, "max_epochs": 150},
    "identify": {"grid_step_deg": 5.0},
    "closed_loop": {"random_targets": 20, "draws": 3, "refine": 0},
    # a quick look needs the pictures, not their printable SVG copies (a third of each figure)
    "report": {"surface_points": 21, "svg": False},
}
