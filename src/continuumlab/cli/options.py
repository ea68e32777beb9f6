"""Command-line options made from the one declaration of each setting.

``folds: int = option("benchmark", "folds")`` is ``--folds`` with the default,
help text, unit and range of ``[benchmark] folds`` in :mod:`continuumlab.settings`;
a setting with choices is annotated with its ``Literal`` type
(``on_leak: LeakAction = option("benchmark", "on_leak")``), so ``--help`` lists them
and any case is accepted. A list setting is an option given repeatedly
(``models: list[str] | None = option("benchmark", "models")`` reads
``--models GPR --models RF``); :func:`list_option` turns what the command received
into the list, reading the comma form too (``--models GPR,RF``, as older scripts
write it) and refusing an empty or repeated name with one line.

A command with input and output columns declares them as ``[data] inputs`` and
``[data] outputs``::

    inputs: list[str] | None = option("data", "inputs", default=None)
    outputs: list[str] | None = option("data", "outputs", default=None)
    ...
    ins = list_option("--inputs", inputs) or ["alpha", "beta"]
"""

from __future__ import annotations

from collections.abc import Sequence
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
        text += f": {s.describe().replace('a list of strings', 'a list of names')}"
    text += "."
    if s.is_list:
        flag = "--" + key.replace("_", "-")
        text += f" Repeat the option ({flag} A {flag} B) or separate by commas ({flag} A,B)."
    if extra:
        text += " " + extra + ("" if extra.endswith(".") else ".")
    return text


def option(
    section: str,
    key: str,
    *flags: str,
    default: Any = DECLARED,
    extra: str = "",
    default_text: str | None = None,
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
    default_text : str, optional
        What "not given" means, where it is not the declared default (``--inputs``:
        by ``--direction``); shown as ``Default: ...``.
    **kwargs
        Passed on to ``typer.Option``.
    """
    s = declared(section, key)
    value = s.default if default is DECLARED else default
    if value is None and (default_text is not None or s.default not in (None, "", False)):
        # "not given" leaves the configuration's value: say what that is by default
        shown = ",".join(map(str, s.default)) if s.is_list else s.default
        shown = shown if default_text is None else default_text
        extra = f"{extra} Default: {shown}.".strip() if extra else f"Default: {shown}."
    if isinstance(value, list):
        value = list(value)
    if s.choices is not None:
        kwargs.setdefault("case_sensitive", False)
    if s.is_list:
        item = "NAME" if s.type is str else s.type.__name__.upper()
        kwargs.setdefault("metavar", f"{item}[,{item}...]")
    return typer.Option(value, *flags, help=help_text(section, key, extra), **kwargs)


def list_option(
    flag: str, values: Sequence[str] | None, *, example: str = "A,B", what: str = "a name"
) -> list[str] | None:
    """The names a list option received: repeated, comma-separated, or both.

    ``--inputs yaw --inputs pitch``, ``--inputs yaw,pitch`` and
    ``--inputs "yaw, pitch"`` all give ``["yaw", "pitch"]``. Not given (None or no
    value): None, so that the caller applies its default.

    Parameters
    ----------
    flag : str
        The option, for the message (``"--inputs"``).
    values : sequence of str or None
        What typer passed for a ``list[str] | None`` option.
    example : str
        A valid value, for the message.
    what : str
        What a name is, for the message (``"a column"``, ``"a model"``).

    Raises
    ------
    typer.Exit
        (through :func:`~continuumlab.cli.app.fail`: one line, exit code 2) An empty
        name (``--inputs ""``, ``--inputs yaw,``) or a name given twice.

    Examples
    --------
    >>> list_option("--inputs", ["yaw,pitch", "roll"])
    ['yaw', 'pitch', 'roll']
    >>> list_option("--inputs", None) is None
    True
    """
    from continuumlab.cli.app import fail

    if not values:
        return None
    names = [part.strip() for value in values for part in str(value).split(",")]
    shown = ",".join(map(str, values))
    if any(not n for n in names):
        raise fail(
            f"{flag} takes comma-separated names (or the option repeated: {flag} A {flag} B), "
            f"e.g. {example!r}; got {shown!r}"
        )
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise fail(f"{flag} names {what} twice: {twice!r}")
    return names
