"""Property tests of the run configuration's loading (``run --config``, ``config --check``).

Whatever bytes a configuration file holds, :func:`continuumlab.pipeline.config.resolve`
either returns a configuration whose every value obeys the schema, or raises
:class:`~continuumlab.pipeline.config.ConfigError` with one short line: never
another exception, never a value outside its declared range. Valid files
generated from the schema read back exactly, with or without a byte-order mark,
and the resolved file (``OUT/config.toml``) reads back as the same configuration.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from continuumlab.pipeline.config import SCHEMA, ConfigError, Setting, default_toml, resolve
from continuumlab.validation import SEED_MAX

EXAMPLES = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def toml_value(value: Any) -> str:
    """A value as TOML (JSON's strings and numbers are TOML's, except NaN and inf)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(k)} = {toml_value(v)}" for k, v in value.items()) + "}"
    return json.dumps(value)


def toml_text(doc: dict[str, dict[str, Any]]) -> str:
    lines = []
    for name, keys in doc.items():
        lines.append(f"[{json.dumps(name)}]")
        lines += [f"{json.dumps(k)} = {toml_value(v)}" for k, v in keys.items()]
    return "\n".join(lines) + "\n"


def valid_value(s: Setting) -> st.SearchStrategy[Any]:
    """Values the schema accepts for one setting."""
    kind = s.type
    if kind is bool:
        one: st.SearchStrategy[Any] = st.booleans()
    elif kind is str:
        choices = s.allowed_choices()
        one = st.sampled_from(choices) if choices else st.text("abcdefgh_", max_size=8)
    else:
        low = -1e6 if s.low is None else s.low
        high = 1e6 if s.high is None else s.high
        if s.key == "seed":
            high = min(high, SEED_MAX)
        if kind is int:
            one = st.integers(math.ceil(low) + (1 if s.open_low else 0), math.floor(high))
        else:
            one = st.floats(low, high, exclude_min=s.open_low, allow_nan=False)
    if s.is_list:
        return st.lists(one, min_size=1, max_size=4, unique_by=str)
    return one


#: Every TOML value kind, nested a little: what a careless edit could put anywhere.
ANY_VALUE = st.recursive(
    st.none().map(lambda _: "x")
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=20),
    lambda inner: (
        st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3)
    ),
    max_leaves=8,
)

SECTIONS = [sec.name for sec in SCHEMA]
KEYS = {sec.name: [s.key for s in sec.settings] for sec in SCHEMA}


@st.composite
def valid_documents(draw) -> dict[str, dict[str, Any]]:
    """A few sections, each with a few of its keys at valid values."""
    doc: dict[str, dict[str, Any]] = {}
    for sec in draw(st.lists(st.sampled_from(SCHEMA), max_size=4, unique_by=lambda s: s.name)):
        chosen = draw(
            st.lists(st.sampled_from(sec.settings), max_size=3, unique_by=lambda s: s.key)
        )
        doc[sec.name] = {s.key: draw(valid_value(s)) for s in chosen}
    return doc


@st.composite
def wild_documents(draw) -> dict[str, dict[str, Any]]:
    """Known and unknown sections and keys with values of any kind."""
    doc: dict[str, dict[str, Any]] = {}
    for name in draw(st.lists(st.sampled_from([*SECTIONS, "nope", ""]), max_size=3, unique=True)):
        keys = st.sampled_from([*KEYS.get(name, []), "nope"])
        doc[name] = draw(st.dictionaries(keys, ANY_VALUE, max_size=3))
    return doc


def obeys_schema(values: dict[str, dict[str, Any]]) -> None:
    for sec in SCHEMA:
        for s in sec.settings:
            value = values[sec.name][s.key]
            items = value if isinstance(value, list) else [value]
            for v in items:
                if v is None or isinstance(v, bool | str):
                    continue
                assert math.isfinite(v)
                assert s.low is None or v >= s.low
                assert s.high is None or v <= s.high
    assert 0 <= values["run"]["seed"] <= SEED_MAX


def load(path: Path, data: bytes):
    """resolve(file=path) of these bytes: the config, or the ConfigError's message."""
    path.write_bytes(data)
    try:
        return resolve(file=path)
    except ConfigError as exc:
        message = str(exc)
        assert "\n" not in message and len(message) < 1000, message
        return message


@EXAMPLES
@given(doc=valid_documents(), bom=st.booleans())
def test_valid_files_read_back_exactly_with_or_without_a_bom(tmp_path, doc, bom):
    path = tmp_path / "run.toml"
    cfg = load(path, ("\ufeff" if bom else "").encode() + toml_text(doc).encode())
    # the rules that tie two keys together: drawn one by one, values can break them
    assume(not (isinstance(cfg, str) and ("[sweep] " in cfg or "share a column" in cfg)))
    assert not isinstance(cfg, str), cfg
    for name, keys in doc.items():
        for key, value in keys.items():
            got = cfg.get(name, key)
            if isinstance(value, str) or (
                isinstance(value, list) and value and isinstance(value[0], str)
            ):
                assert str(got).lower() == str(value).lower()
            else:
                assert got == value
    # the resolved file, as run writes it, is the same configuration again
    again = load(tmp_path / "again.toml", cfg.to_toml().encode())
    assert not isinstance(again, str) and again.values == cfg.values


@EXAMPLES
@given(doc=wild_documents())
def test_any_document_is_a_valid_config_or_one_config_error_line(tmp_path, doc):
    out = load(tmp_path / "run.toml", toml_text(doc).encode())
    if not isinstance(out, str):
        obeys_schema(out.values)


@EXAMPLES
@given(data=st.binary(max_size=300))
def test_any_bytes_are_a_valid_config_or_one_config_error_line(tmp_path, data):
    out = load(tmp_path / "run.toml", data)
    if not isinstance(out, str):
        obeys_schema(out.values)


@EXAMPLES
@given(
    edits=st.lists(
        st.tuples(
            st.integers(0, 10**6), st.integers(0, 3), st.sampled_from('[]{}="#\\\n.0-9e_,\ufeff')
        ),
        min_size=1,
        max_size=6,
    )
)
def test_edited_default_file_is_valid_or_one_config_error_line(tmp_path, edits):
    """The commented default file with a few characters typed, deleted or replaced."""
    text = default_toml()
    for where, size, char in edits:
        at = where % (len(text) + 1)
        text = text[:at] + char + text[at + size :]
    out = load(tmp_path / "run.toml", text.encode("utf-8", "surrogatepass"))
    if not isinstance(out, str):
        obeys_schema(out.values)


@EXAMPLES
@given(digits=st.integers(15, 6000), section=st.sampled_from(SCHEMA))
def test_huge_integers_are_refused_in_one_line(tmp_path, digits, section):
    ints = [s.key for s in section.settings if s.type in (int, float) and not s.is_list]
    key = ints[0] if ints else section.settings[0].key
    text = f"[{section.name}]\n{key} = {'7' * digits}\n"
    out = load(tmp_path / "run.toml", text.encode())
    assert isinstance(out, str), f"{key} = 7 * {digits} accepted"
