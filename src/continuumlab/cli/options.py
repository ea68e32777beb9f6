"""Command-line options made from the one declaration of each setting.

``folds: int = option("benchmark", "folds")`` is ``--folds`` with the default,
help text, unit and range of ``[benchmark] folds`` in :mod:`continuumlab.settings`;
a setting with choices is annotated with its ``Literal`` type
(``on_leak: LeakAction = option("benchmark", "on_leak")``), so ``--help`` lists them
and any case is accepted. A list setting is an option given repeatedly
(``models: list[str] | None = option("benchmark", "models")`` reads
``--models GPR --models RF``; the commands also read the older comma form
``--models GPR,RF``).
"""

from __future__ import annotations

from typing import Any

import typer

from continuumlab.pipeline.schema import Setting
from continuumlab.pipeline.schema import section as _section

#: Marks "the declared default" (None is a default of its own: "not given").
DECLARED: Any = object()


def declared(section: str, key: str) -> Setting:
    """The declaration of ``[section] key``, for an option's help and check."""
    sec = _section(section)
    setting = None if sec is None else sec.setting(key)
    if setting is None:  # a programming error: the command names a setting that is not there
        raise KeyError(f"no setting [{section}] {key}")
    return setting


def help_text(section: str, key: str, extra: str = "") -> str:
    """The declared help of ``[section] key`` as a sentence, with what it accepts.

    Examples
    --------
    >>> help_text("benchmark", "folds")
    'Cross-validation folds (by target): an integer >= 2 and <= 50.'
    """
    s = declared(section, key)
    text = s.help[:1].upper() + s.help[1:]
    # a single choice is shown by --help itself (<group|refuse|warn>), a flag needs no words
    if s.is_list or (s.choices is None and s.type not in (str, bool)):
        text += f": {s.describe()}"
    text += "."
    if extra:
        text += " " + extra + ("" if extra.endswith(".") else ".")
    return text


def option(
    section: str,
    key: str,
    *flags: str,
    default: Any = DECLARED,
    extra: str = "",
    **kwargs: Any,
) -> Any:
    """``typer.Option`` for ``[section] key``: its default, help, unit, range and choices.

    Parameters
    ----------
    section, key : str
        The setting in :mod:`continuumlab.settings` (``"benchmark"``, ``"folds"``).
    *flags : str
        The option's names; default ``--key-with-dashes``.
    default : optional
        Instead of the declared default (None: "not given", for ``run``'s overrides).
    extra : str
        A sentence added to the declared help (what this command does with it).
    **kwargs
        Passed on to ``typer.Option``.
    """
    s = declared(section, key)
    value = s.default if default is DECLARED else default
    if value is None and s.default not in (None, "", False):
        # "not given" leaves the configuration's value: say what that is by default
        shown = ", ".join(map(str, s.default)) if s.is_list else s.default
        extra = f"{extra} Default: {shown}.".strip() if extra else f"Default: {shown}."
    if isinstance(value, list):
        value = list(value)
    if s.choices is not None:
        kwargs.setdefault("case_sensitive", False)
    if s.is_list:
        kwargs.setdefault("metavar", "NAME" if s.type is str else s.type.__name__.upper())
    return typer.Option(value, *flags, help=help_text(section, key, extra), **kwargs)
