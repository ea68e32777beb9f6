"""One declaration per setting: the Python defaults, the options and the file agree with it."""

from __future__ import annotations

import inspect
import tomllib

import pytest
from typer.testing import CliRunner

from continuumlab import settings
from continuumlab.settings import DEFAULTS, BenchmarkSection, RunSettings


def test_the_declarations_validate_and_name_their_values_in_any_case():
    s = BenchmarkSection(folds=3.0, models=["gpr", "RIDGE"], on_leak="Refuse")
    assert (s.folds, s.models, s.on_leak) == (3, ["GPR", "Ridge"], "refuse")
    for bad in ({"folds": 1}, {"folds": "5"}, {"folds": True}, {"models": []}, {"x": 1}):
        with pytest.raises(ValueError):
            BenchmarkSection(**bad)
    with pytest.raises(ValueError, match="multiple"):
        settings.SweepSection(step_deg=7.0)
    assert RunSettings().model_dump()["benchmark"]["folds"] == 5


@pytest.mark.parametrize(
    ("function", "parameter", "section", "key"),
    [
        ("continuumlab.evaluate.benchmark:benchmark", "folds", "benchmark", "folds"),
        ("continuumlab.evaluate.benchmark:benchmark", "test_size", "benchmark", "test_size"),
        ("continuumlab.evaluate.benchmark:benchmark", "n_trials", "benchmark", "trials"),
        ("continuumlab.evaluate.benchmark:benchmark", "on_leak", "benchmark", "on_leak"),
        ("continuumlab.identify:identify", "degree", "identify", "degree"),
        ("continuumlab.identify:identify", "grid_step_deg", "identify", "grid_step_deg"),
        ("continuumlab.collection:GridDesign", "step_deg", "collect", "step_deg"),
        ("continuumlab.collection:SobolDesign", "n", "collect", "samples"),
        ("continuumlab.collection:TrajectoryDesign", "order", "collect", "order"),
    ],
)
def test_python_defaults_are_the_declared_ones(function, parameter, section, key):
    import importlib

    module, name = function.split(":")
    target = getattr(importlib.import_module(module), name)
    default = inspect.signature(target).parameters[parameter].default
    assert default == getattr(getattr(DEFAULTS, section), key)


@pytest.mark.parametrize(
    ("command", "flag", "section", "key"),
    [
        ("benchmark", "--folds", "benchmark", "folds"),
        ("benchmark", "--trials", "benchmark", "trials"),
        ("collect", "--repeats", "collect", "repeats"),
        ("collect", "--samples", "collect", "samples"),
        ("validate", "--refine", "closed_loop", "refine"),
        ("identify", "--grid-step", "identify", "grid_step_deg"),
    ],
)
def test_options_show_the_declared_default_range_and_help(command, flag, section, key):
    from continuumlab.cli import app
    from continuumlab.pipeline.config import section as schema

    out = CliRunner().invoke(app, [command, "--help"], terminal_width=400)
    assert out.exit_code == 0
    line = next(x for x in out.stdout.splitlines() if flag in x)
    s = schema(section).setting(key)
    words = " ".join(line.split())
    assert f"[default: {s.default}]" in words
    assert s.describe() in words and s.help[1:] in words


@pytest.mark.parametrize(
    ("command", "flag", "choices"),
    [
        ("benchmark", "--on-leak", settings.LEAK_ACTIONS),
        ("benchmark", "--direction", settings.DIRECTIONS),
        ("collect", "--design", settings.DESIGN_NAMES),
        ("collect", "--order", settings.PATH_ORDERS),
        ("validate", "--preset", settings.PRESETS),
    ],
)
def test_choices_are_listed_in_help(command, flag, choices):
    from continuumlab.cli import app

    out = CliRunner().invoke(app, [command, "--help"], terminal_width=400)
    assert f"{flag} <{'|'.join(choices)}>" in out.stdout


def test_the_declared_names_are_the_registries_names():
    from continuumlab.collection.designs import _KINDS
    from continuumlab.models.zoo import MODEL_NAMES, available_models
    from continuumlab.robot.design import RobotDesign

    assert MODEL_NAMES == settings.MODEL_NAMES == available_models()[:8]
    assert tuple(RobotDesign.preset_names()) == settings.PRESETS
    assert set(settings.DESIGN_NAMES) <= set(_KINDS)
    for preset in settings.PRESETS:
        RobotDesign.preset(preset)  # every declared preset builds


def test_default_file_comes_from_the_declarations():
    from continuumlab.pipeline.config import default_toml

    text = default_toml()
    doc = tomllib.loads(text)
    assert doc == {
        name: {k: v for k, v in values.items() if v is not None}
        for name, values in DEFAULTS.model_dump().items()
    }
    field = BenchmarkSection.model_fields["folds"]
    assert f"# {field.description}; an integer >= 2 and <= 50\nfolds = 5\n" in text


@pytest.mark.parametrize(
    "args", [["--models", "gpr", "--models", "Ridge"], ["--models", "gpr,Ridge"]]
)
def test_models_is_a_repeated_option_and_reads_the_comma_form_too(tmp_path, monkeypatch, args):
    import continuumlab.pipeline as pipeline
    from continuumlab.cli import app

    seen = {}
    real = pipeline.resolve

    def resolve(**kw):
        seen["config"] = real(**kw)
        raise SystemExit(0)  # the options were read and checked; no run

    monkeypatch.setattr(pipeline, "resolve", resolve)
    out = CliRunner().invoke(app, ["run", "--out", str(tmp_path / "r"), *args])
    assert out.exit_code == 0, out.output
    assert seen["config"].get("benchmark", "models") == ["GPR", "Ridge"]


@pytest.mark.parametrize(
    "args",
    [
        ["--inputs", "yaw", "--inputs", "pitch", "--outputs", "a", "--outputs", "b,c"],
        ["--inputs", "yaw,pitch", "--outputs", "a,b,c"],
        ["--inputs", "yaw, pitch", "--outputs", "a", "--outputs", "b", "--outputs", "c"],
    ],
)
def test_inputs_and_outputs_are_repeated_options_and_read_the_comma_form_too(
    tmp_path, monkeypatch, args
):
    import continuumlab.pipeline as pipeline
    from continuumlab.cli import app

    seen = {}
    real = pipeline.resolve

    def resolve(**kw):
        seen["config"] = real(**kw)
        raise SystemExit(0)  # the options were read and checked; no run

    monkeypatch.setattr(pipeline, "resolve", resolve)
    csv = tmp_path / "mine.csv"
    csv.write_text("yaw,pitch,a,b,c\n0,0,1,2,3\n")
    out = CliRunner().invoke(app, ["run", "--out", str(tmp_path / "r"), "--data", str(csv), *args])
    assert out.exit_code == 0, out.output
    assert seen["config"].get("data", "inputs") == ["yaw", "pitch"]
    assert seen["config"].get("data", "outputs") == ["a", "b", "c"]


@pytest.mark.parametrize("command", ["inspect", "benchmark", "run"])
def test_list_options_show_as_lists_in_help(command):
    from continuumlab.cli import app

    out = CliRunner().invoke(app, [command, "--help"], terminal_width=400)
    words = " ".join(out.stdout.split())
    for flag in ("--inputs", "--outputs"):
        assert f"{flag} NAME[,NAME...]" in words
        assert f"a list of names. Repeat the option ({flag} A {flag} B)" in words
    if command == "benchmark":
        assert "Default: by --direction, alpha,beta (inverse) or L1,L2,L3 (forward)" in words


@pytest.mark.parametrize(
    ("values", "expected"),
    [
        (None, None),
        ([], None),
        (["yaw"], ["yaw"]),
        (["yaw", "pitch"], ["yaw", "pitch"]),
        (["yaw,pitch", " roll "], ["yaw", "pitch", "roll"]),
    ],
)
def test_list_option_reads_repeats_and_commas(values, expected):
    from continuumlab.cli.options import list_option

    assert list_option("--inputs", values) == expected


@pytest.mark.parametrize(
    ("values", "needle"),
    [
        ([""], "--inputs takes comma-separated names (or the option repeated"),
        (["yaw", ""], "--inputs takes comma-separated names"),
        (["yaw,"], "--inputs takes comma-separated names"),
        (["yaw", "yaw"], "--inputs names a column twice: 'yaw'"),
        (["yaw,pitch", "pitch"], "--inputs names a column twice: 'pitch'"),
    ],
)
def test_list_option_refuses_empty_and_repeated_names_in_one_line(capsys, values, needle):
    import typer

    from continuumlab.cli.options import list_option

    with pytest.raises(typer.Exit) as exit_info:
        list_option("--inputs", values, what="a column")
    assert exit_info.value.exit_code == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1


def test_a_resolved_configuration_reads_back_as_the_typed_settings():
    from continuumlab.pipeline.config import resolve

    cfg = resolve(quick=True, overrides={"benchmark": {"on_leak": "WARN"}})
    typed = cfg.settings
    assert typed.benchmark.folds == 2 and typed.benchmark.on_leak == "warn"
    assert typed.model_dump() == cfg.values
