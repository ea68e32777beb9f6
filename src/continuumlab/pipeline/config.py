"""The run's configuration: every stage's settings in one TOML file.

A configuration is a mapping ``section -> key -> value``. The sections and keys,
their types, defaults, allowed values and help texts are declared once, as the
pydantic models of :mod:`continuumlab.settings` (read here through
:data:`SCHEMA`); the models validate, and everything else (the one-line error
messages, the commented default file that ``continuumlab config --default``
prints with tomlkit, the resolved ``DIR/config.toml``) is derived from them, so
they cannot drift apart.

Precedence, lowest first: the defaults, ``--quick`` (:data:`QUICK`), the user's
``--config`` file, options given on the command line.
"""

from __future__ import annotations

import functools
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import tomlkit
from pydantic import TypeAdapter, ValidationError

from continuumlab.errors import ContinuumLabError
from continuumlab.pipeline.schema import QUICK, SCHEMA, Section, Setting
from continuumlab.pipeline.schema import section as _find
from continuumlab.settings import RunSettings


class ConfigError(ContinuumLabError, ValueError):
    """A configuration file or value is wrong; the message names file, section, key
    and the values that would be accepted."""


__all__ = [
    "QUICK",
    "SCHEMA",
    "ConfigError",
    "RunConfig",
    "Section",
    "Setting",
    "check_option",
    "resolve",
]


def section(name: str) -> Section:
    """The schema of one section; ConfigError for an unknown name."""
    found = _find(name)
    if found is not None:
        return found
    raise ConfigError(f"unknown section [{name}]; allowed: {', '.join(x.name for x in SCHEMA)}")


@dataclass
class RunConfig:
    """A complete, validated configuration: ``values[section][key]``.

    Attributes
    ----------
    values : dict of str to dict
        Every key of :data:`SCHEMA`; None where a key is not set.
    sources : list of str
        Where the values came from, lowest precedence first (``"defaults"``,
        ``"--quick"``, a file name, ``"command line"``).
    """

    values: dict[str, dict[str, Any]]
    sources: list[str] = field(default_factory=lambda: ["defaults"])

    def __getitem__(self, name: str) -> dict[str, Any]:
        return self.values[name]

    def get(self, name: str, key: str) -> Any:
        """One value: ``config.get("collect", "repeats")``."""
        return self.values[name][key]

    def results_values(self, name: str) -> dict[str, Any]:
        """The values of a section that can change results (for stage keys)."""
        sec = section(name)
        return {s.key: self.values[name][s.key] for s in sec.settings if s.results}

    @property
    def measured(self) -> bool:
        """True when the run learns from the user's measurements ([data] path)."""
        return bool(self.values["data"]["path"])

    @property
    def settings(self) -> RunSettings:
        """The same values, typed: ``config.settings.benchmark.folds``."""
        return RunSettings.model_validate(self.values)

    def to_toml(self, *, comments: bool = True) -> str:
        """The configuration as TOML (optionally with the help of every key)."""
        return _to_toml(self.values, comments=comments, header=self.sources)


def default_config() -> RunConfig:
    """The default configuration (what ``make run`` uses)."""
    return RunConfig({s.name: {x.key: _copy(x.default) for x in s.settings} for s in SCHEMA})


def default_toml() -> str:
    """The commented default file printed by ``continuumlab config --default``."""
    return _to_toml(default_config().values, comments=True, header=None)


def update(
    config: RunConfig,
    changes: Mapping[str, Mapping[str, Any]],
    source: str,
    *,
    file: str | None = None,
) -> RunConfig:
    """A new configuration with ``changes`` applied, every value checked.

    Parameters
    ----------
    config : RunConfig
        The configuration to start from (not modified).
    changes : mapping of section -> mapping of key -> value
        Unknown sections and keys are errors; None leaves a value unchanged.
    source : str
        Name of where the changes come from, recorded in ``sources``.
    file : str, optional
        File the changes were read from; error messages start with it.

    Raises
    ------
    ConfigError
        An unknown section or key, or a value of the wrong type or out of range.
    """
    where = f"{file}: " if file else ""
    values = {k: dict(v) for k, v in config.values.items()}
    for name, keys in changes.items():
        known = [s.name for s in SCHEMA]
        if name not in known:
            raise ConfigError(
                f"{where}unknown section [{_show(name)[1:-1]}]; allowed: {', '.join(known)}"
            )
        if not isinstance(keys, Mapping):
            raise ConfigError(f"{where}[{name}] must be a table of settings, got {_show(keys)}")
        sec = section(name)
        for key, value in keys.items():
            if sec.setting(key) is None:
                allowed = ", ".join(s.key for s in sec.settings)
                raise ConfigError(f"{where}[{name}] unknown key {_show(key)}; allowed: {allowed}")
            if value is not None:
                values[name][key] = value
        values[name] = _validated(name, values[name], f"{where}[{name}]")
    return RunConfig(values, [*config.sources, source])


def check_option(name: str, key: str, value: Any, option: str) -> Any:
    """A command-line value checked by the rule of ``[name] key``: the same type and range.

    For the commands that take a stage's setting as an option (``benchmark --folds``
    is ``[benchmark] folds``), so that a value ``run --config`` refuses is refused
    by the command too, before any work.

    Raises
    ------
    ConfigError
        The value is of the wrong type or out of range; the message starts with ``option``.

    Examples
    --------
    >>> check_option("benchmark", "folds", 3, "--folds")
    3
    """
    sec = section(name)
    setting = sec.setting(key)
    if setting is None:
        raise ConfigError(f"[{name}] has no key {key!r}")
    # the key's own rule only: a rule of two keys needs both, which an option alone is not
    try:
        return _adapter(name, key).validate_python(value, strict=True)
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        raise ConfigError(_problem(setting, option, err, value)) from None


@functools.cache
def _adapter(name: str, key: str) -> TypeAdapter[Any]:
    """The validator of one field of section ``name``, apart from its model."""
    field = section(name).model.model_fields[key]
    form: Any = Annotated[(field.annotation, *field.metadata)]
    return TypeAdapter(form)


def load_toml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a TOML file; ConfigError (one line, with line and column) if it cannot be used.

    UTF-8 with or without a byte-order mark is read; UTF-16, a folder, a device or
    pipe (which could block for ever), TOML nested too deeply for Python's reader and
    integers of more than 4,300 digits are refused with a message that says so.
    """
    p = Path(path)
    if p.is_dir():
        raise ConfigError(f"{p}: is a folder; give a .toml file")
    if p.exists() and not p.is_file():
        raise ConfigError(f"{p}: not a regular file; give a .toml file")
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{p}: no such configuration file") from None
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read the configuration ({exc.strerror or exc})") from None
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise ConfigError(f"{p}: the file is UTF-16; save it as UTF-8")
    try:
        text = raw.decode("utf-8-sig")  # a byte-order mark, as Windows editors write, is fine
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{p}: not UTF-8 text (byte {exc.start}); save the configuration as UTF-8"
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    except RecursionError:
        # Python's TOML reader recurses once per level of brackets and braces
        raise ConfigError(f"{p}: nested too deeply to be a configuration") from None
    except ValueError as exc:
        # Python refuses to convert integers of more than 4,300 digits
        raise ConfigError(f"{p}: not a usable configuration: {str(exc)[:200]}") from None


def resolve(
    *,
    quick: bool = False,
    file: str | os.PathLike[str] | None = None,
    overrides: Mapping[str, Mapping[str, Any]] | None = None,
) -> RunConfig:
    """Defaults, then ``--quick``, then the file, then command-line overrides.

    Examples
    --------
    >>> resolve(quick=True).get("robot", "segments")
    2
    >>> resolve(overrides={"run": {"seed": 3}}).get("run", "seed")
    3
    """
    config = default_config()
    if quick:
        config = update(config, QUICK, "--quick")
    if file is not None:
        config = update(config, load_toml(file), str(file), file=str(file))
    if overrides:
        config = update(config, overrides, "command line")
    return config


# ---------------------------------------------------------------------------
# checks: the declaration's model validates, this turns its error into one line
# ---------------------------------------------------------------------------


def _validated(name: str, values: Mapping[str, Any], label: str) -> dict[str, Any]:
    """``values`` of section ``name`` checked by its model; plain values, or ConfigError.

    The message starts with ``label`` (``"FILE: [section]"``), then the key.
    """
    sec = section(name)
    try:
        checked = sec.model.model_validate(dict(values))
    except ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        raise ConfigError(_message(sec, values, err, label)) from None
    return checked.model_dump()


def _message(sec: Section, values: Mapping[str, Any], err: Any, label: str) -> str:
    """One error of the model in one line, naming the key and what it accepts."""
    loc = err["loc"]
    setting = sec.setting(str(loc[0])) if loc else None
    if setting is None:  # a rule of two keys (the model's own)
        return f"{label} {err['msg']}"
    return _problem(setting, f"{label} {setting.key}", err, values[setting.key])


def _problem(setting: Setting, where: str, err: Any, value: Any) -> str:
    """``where: what is wrong`` for one key's value (``err``: pydantic's first error)."""
    if err["type"] == "too_short":
        return f"{where}: must not be empty; allowed: {setting.describe()}"
    if err["type"] == "twice":
        return f"{where}: names a value twice: {_show(value)}"
    return f"{where}: must be {setting.describe()}, got {_show(err['input'])}"


# ---------------------------------------------------------------------------
# TOML output, written with tomlkit from the declarations
# ---------------------------------------------------------------------------


def _to_toml(values: Mapping[str, Mapping[str, Any]], *, comments: bool, header) -> str:
    doc = tomlkit.document()
    doc.add(tomlkit.comment("continuumlab run configuration: every stage's settings."))
    if header:
        doc.add(tomlkit.comment("resolved from: " + ", ".join(header)))
    else:
        doc.add(tomlkit.comment("Use it with: continuumlab run --config run.toml"))
        doc.add(tomlkit.comment("Keys left out keep these defaults; unknown keys are errors."))
    for sec in SCHEMA:
        table = tomlkit.table()
        if comments:
            table.add(tomlkit.comment(sec.help))
        for s in sec.settings:
            value = values[sec.name][s.key]
            if comments:
                table.add(tomlkit.comment(f"{s.help}; {s.describe()}"))
            if value is None:
                example = "" if s.example is None else tomlkit.item(s.example).as_string()
                table.add(tomlkit.comment(f"{s.key} = {example}  (unset)".replace(" =   ", " = ")))
            else:
                table.add(s.key, value)
        doc.add(tomlkit.nl())
        doc.add(sec.name, table)
    return tomlkit.dumps(doc)


def _show(value: Any, limit: int = 80) -> str:
    """``repr(value)``, cut to ``limit`` characters: a bad value may be megabytes long."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _copy(value: Any) -> Any:
    return list(value) if isinstance(value, list) else value
