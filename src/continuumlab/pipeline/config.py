"""The run's configuration: every stage's settings in one TOML file.

A configuration is a mapping ``section -> key -> value``. The sections and keys,
their types, defaults, allowed values and help texts are declared once, in
:data:`SCHEMA`; everything else (validation, the commented default file that
``continuumlab config --default`` prints, the resolved ``DIR/config.toml``) is
derived from it, so they cannot drift apart.

Precedence, lowest first: the defaults, ``--quick`` (:data:`QUICK`), the user's
``--config`` file, options given on the command line.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from continuumlab.errors import ContinuumLabError
from continuumlab.pipeline.schema import QUICK, SCHEMA, Section, Setting
from continuumlab.validation import check_seed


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
    for s in SCHEMA:
        if s.name == name:
            return s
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
            setting = sec.setting(key)
            if setting is None:
                allowed = ", ".join(s.key for s in sec.settings)
                raise ConfigError(f"{where}[{name}] unknown key {_show(key)}; allowed: {allowed}")
            if value is None:
                continue
            values[name][key] = _checked(setting, name, value, f"{where}[{name}] {key}")
    _check_together(values, where)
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
    setting = section(name).setting(key)
    if setting is None:
        raise ConfigError(f"[{name}] has no key {key!r}")
    return _checked(setting, name, value, option)


def load_toml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """Read a TOML file; ConfigError (one line, with line and column) if it cannot be used.

    UTF-8 with or without a byte-order mark is read; UTF-16, a folder, a device or
    pipe (which could block for ever), TOML nested past :data:`MAX_DEPTH` and integers
    of more than :data:`MAX_DIGITS` digits are refused with a message that says so.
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
    depth = _nesting(text)
    if depth > MAX_DEPTH:
        raise ConfigError(
            f"{p}: nested {depth} levels deep; a configuration has {MAX_DEPTH} at most"
        )
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    except (ValueError, RecursionError) as exc:
        # Python refuses to convert integers of more than 4,300 digits (ValueError)
        raise ConfigError(f"{p}: not a usable configuration: {str(exc)[:200]}") from None


#: Deepest nesting of brackets and braces read: a configuration's values are at most
#: lists (depth 2 with the table header); deeper input is hostile or a mistake, and
#: Python's TOML reader recurses once per level.
MAX_DEPTH = 32


def _nesting(text: str) -> int:
    """Deepest nesting of ``[``/``{`` outside strings and comments (an upper bound is enough)."""
    depth = deepest = 0
    quote = ""
    comment = escaped = False
    for ch in text:
        if comment:
            comment = ch != "\n"
        elif quote:
            if escaped:
                escaped = False
            elif ch == "\\" and quote == '"':
                escaped = True
            elif ch == quote or ch == "\n":
                quote = ""
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            comment = True
        elif ch in "[{":
            depth += 1
            deepest = max(deepest, depth)
        elif ch in "]}":
            depth = max(depth - 1, 0)
    return deepest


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
# checks
# ---------------------------------------------------------------------------


def _checked(setting: Setting, name: str, value: Any, where: str) -> Any:
    """The schema's check of ``value``, then the key's own rule of :data:`_RULES`."""
    value = _check(setting, value, where)
    rule = _RULES.get((name, setting.key))
    if rule is not None:
        try:
            rule(value, where)
        except ContinuumLabError as exc:
            raise ConfigError(str(exc)) from None
    return value


def _check(setting: Setting, value: Any, where: str) -> Any:
    """The value, converted (int -> float where a number is wanted), or ConfigError."""
    kind = setting.kind
    if kind.startswith("list["):
        if isinstance(value, str) or not isinstance(value, Sequence):
            raise ConfigError(f"{where}: must be {setting.describe()}, got {_show(value)}")
        if not value:
            raise ConfigError(f"{where}: must not be empty; allowed: {setting.describe()}")
        inner = Setting(
            setting.key,
            None,
            "",
            kind[5:-1],
            setting.low,
            setting.high,
            setting.choices,
            open_low=setting.open_low,
        )
        items = [_check_one(inner, v, where, setting) for v in value]
        if len(set(map(str, items))) != len(items):
            raise ConfigError(f"{where}: names a value twice: {_show(value)}")
        return items
    return _check_one(setting, value, where, setting)


def _check_one(setting: Setting, value: Any, where: str, outer: Setting) -> Any:
    kind = setting.kind
    bad = ConfigError(f"{where}: must be {outer.describe()}, got {_show(value)}")
    if kind == "bool":
        if not isinstance(value, bool):
            raise bad
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise bad
        choices = setting.allowed_choices()
        if choices is not None:
            canonical = {c.lower(): c for c in choices}
            if value.lower() not in canonical:
                raise bad
            return canonical[value.lower()]
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise bad
    if kind == "int":
        if isinstance(value, float) and not value.is_integer():
            raise bad
        value = int(value)
    else:
        try:
            value = float(value)
        except OverflowError:  # an integer beyond any float
            raise bad from None
        if not math.isfinite(value):
            raise bad
    low, high = setting.low, setting.high
    if low is not None and (value < low or (setting.open_low and value == low)):
        raise bad
    if high is not None and value > high:
        raise bad
    return value


#: Rules of single keys beyond the schema's type and range, shared with the command line
#: (the same function checks ``--seed``).
_RULES: dict[tuple[str, str], Callable[[Any, str], Any]] = {("run", "seed"): check_seed}


#: Most steps of the sweep from -limit_deg to +limit_deg (0.1 deg at the full +-90 deg).
MAX_SWEEP_STEPS = 1800


def _check_together(values: dict[str, dict[str, Any]], where: str) -> None:
    """Rules that involve two keys."""
    sw = values["sweep"]
    steps = 2 * sw["limit_deg"] / sw["step_deg"]
    if not steps <= MAX_SWEEP_STEPS:  # also inf, from a step of 1e-320
        raise ConfigError(
            f"{where}[sweep] step_deg ({_num(sw['step_deg'])}) is too fine for limit_deg "
            f"({_num(sw['limit_deg'])}): at most {MAX_SWEEP_STEPS} steps from -limit to +limit"
        )
    n = round(steps)
    if not math.isclose(n * sw["step_deg"], 2 * sw["limit_deg"]):
        raise ConfigError(
            f"{where}[sweep] limit_deg ({_num(sw['limit_deg'])}) must be a multiple of "
            f"step_deg ({_num(sw['step_deg'])})"
        )
    data = values["data"]
    if set(data["inputs"]) & set(data["outputs"]):
        raise ConfigError(f"{where}[data] inputs and outputs share a column")


# ---------------------------------------------------------------------------
# TOML output (tomllib reads only; the few value types here are easy to write)
# ---------------------------------------------------------------------------


def _to_toml(values: Mapping[str, Mapping[str, Any]], *, comments: bool, header) -> str:
    lines = ["# continuumlab run configuration: every stage's settings."]
    if header:
        lines.append("# resolved from: " + ", ".join(header))
    else:
        lines += [
            "# Use it with: continuumlab run --config run.toml",
            "# Keys left out keep these defaults; unknown keys are errors.",
        ]
    for sec in SCHEMA:
        lines += ["", f"[{sec.name}]"]
        if comments:
            lines.append(f"# {sec.help}")
        for s in sec.settings:
            value = values[sec.name][s.key]
            if comments:
                lines.append(f"# {s.help}; {s.describe()}")
            if value is None:
                example = "" if s.example is None else _toml_value(s.example)
                lines.append(f"# {s.key} = {example}  (unset)".replace(" =   ", " = "))
            else:
                lines.append(f"{s.key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return "[" + ", ".join(_toml_value(v) for v in value) + "]"


def _show(value: Any, limit: int = 80) -> str:
    """``repr(value)``, cut to ``limit`` characters: a bad value may be megabytes long."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _num(x: float) -> str:
    return f"{x:g}"


def _copy(value: Any) -> Any:
    return list(value) if isinstance(value, list) else value
