"""The run's TOML configuration: defaults, precedence, and clear errors for bad files."""

from __future__ import annotations

import tomllib

import pytest
from typer.testing import CliRunner

from continuumlab.cli import app
from continuumlab.errors import ContinuumLabError
from continuumlab.pipeline.config import (
    QUICK,
    SCHEMA,
    ConfigError,
    default_config,
    default_toml,
    resolve,
)

RUNNER = CliRunner()


def test_default_file_has_every_key_and_reads_back_as_the_defaults():
    text = default_toml()
    doc = tomllib.loads(text)
    for section in SCHEMA:
        for s in section.settings:
            if s.default is None:
                assert f"# {s.key} = " in text  # unset keys shown commented out
            else:
                assert doc[section.name][s.key] == s.default
            assert f"# {s.help}" in text
    assert resolve().values == default_config().values


def test_precedence_defaults_quick_file_command_line(tmp_path):
    path = tmp_path / "run.toml"
    path.write_text("[collect]\nrepeats = 4\n[robot]\nsegments = 3\n[run]\nseed = 7\n")
    cfg = resolve(
        quick=True, file=path, overrides={"run": {"seed": 9}, "collect": {"repeats": None}}
    )
    assert cfg.get("collect", "repeats") == 4  # file beats --quick; None leaves it
    assert cfg.get("robot", "segments") == 3
    assert cfg.get("run", "seed") == 9  # command line beats the file
    assert cfg.get("benchmark", "folds") == QUICK["benchmark"]["folds"]  # from --quick
    assert cfg.sources == ["defaults", "--quick", str(path), "command line"]
    # the resolved file is a valid configuration again and gives the same values
    again = tmp_path / "again.toml"
    again.write_text(cfg.to_toml())
    assert resolve(file=again).values == cfg.values


def test_integers_are_accepted_for_numbers_and_names_are_case_insensitive():
    cfg = resolve(overrides={"sweep": {"hold_s": 2}, "benchmark": {"models": ["gpr", "ridge"]}})
    assert cfg.get("sweep", "hold_s") == 2.0 and isinstance(cfg.get("sweep", "hold_s"), float)
    assert cfg.get("benchmark", "models") == ["GPR", "Ridge"]


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("[collect]\nrepeat = 3\n", ["[collect] unknown key 'repeat'", "allowed:", "repeats"]),
        ("[colect]\nrepeats = 3\n", ["unknown section [colect]", "collect"]),
        ('[collect]\ndesign = "spiral"\n', ["[collect] design", "grid, sobol, lhs, trajectory"]),
        ("[collect]\nrepeats = 0\n", ["[collect] repeats", ">= 1", "got 0"]),
        ('[collect]\nrepeats = "5"\n', ["[collect] repeats", "an integer"]),
        ("[collect]\nrepeats = 2.5\n", ["[collect] repeats", "an integer"]),
        ('[benchmark]\nmodels = ["GB", "XGB"]\n', ["[benchmark] models", "RF, GB", "'XGB'"]),
        ("[benchmark]\nmodels = []\n", ["[benchmark] models", "must not be empty"]),
        ("[benchmark]\ntest_size = 0\n", ["[benchmark] test_size", "> 0"]),
        ("[sweep]\nenabled = 1\n", ["[sweep] enabled", "true or false"]),
        ("[sweep]\nsegments = [1, 9]\n", ["[sweep] segments", "<= 8"]),
        ("[sweep]\nstep_deg = 7\n", ["[sweep] limit_deg (90) must be a multiple of step_deg (7)"]),
        ("[collect]\nrepeats = \n", ["not valid TOML", "line 2"]),
        ("collect = 3\n", ["[collect] must be a table"]),
    ],
)
def test_bad_files_name_file_key_and_allowed_values(tmp_path, text, expected):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        resolve(file=path)
    message = str(info.value)
    assert message.startswith(f"{path}: ")
    for part in expected:
        assert part in message
    assert "\n" not in message


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(ConfigError, match="no such configuration file"):
        resolve(file=tmp_path / "nope.toml")


def test_cli_config_default_prints_a_file_that_runs(tmp_path):
    out = RUNNER.invoke(app, ["config", "--default"])
    assert out.exit_code == 0
    assert tomllib.loads(out.stdout) == tomllib.loads(default_toml())
    path = tmp_path / "run.toml"
    path.write_text(out.stdout)
    checked = RUNNER.invoke(app, ["config", "--check", str(path)])
    assert checked.exit_code == 0 and "[benchmark]" in checked.stdout


def test_cli_run_with_a_bad_config_exits_2_before_any_work(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[benchmark]\nfolds = 1\n")
    out = RUNNER.invoke(app, ["run", "--config", str(path), "--out", str(tmp_path / "res")])
    assert isinstance(out.exception, ContinuumLabError)  # main() makes it exit 2
    assert "[benchmark] folds" in str(out.exception) and ">= 2" in str(out.exception)
    assert not (tmp_path / "res").exists()


def test_main_turns_a_config_error_into_one_line_and_exit_2(tmp_path):
    import subprocess
    import sys

    from continuumlab.settings import CollectSection

    path = tmp_path / "bad.toml"
    path.write_text("[collect]\nrepeat = 3\n")
    done = subprocess.run(
        [sys.executable, "-m", "continuumlab.cli", "run", "--config", str(path)],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=tmp_path,
    )
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f"error: {path}: [collect] unknown key 'repeat'; allowed: "
        + ", ".join(CollectSection.model_fields)
    ]


# ---------------------------------------------------------------------------
# hostile or careless files: one ConfigError line, never another exception
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "needle"),
    [
        ("\ufeff[collect]\nrepeats = 4\n".encode(), None),  # a BOM is read like UTF-8
        ("[collect]\nrepeats = 4\n".encode("utf-16"), "UTF-16"),
        (b"[collect]\nrepeats = \xff\n", "UTF-8"),
        (b"[run]\nseed = " + b"[" * 100_000 + b"]" * 100_000 + b"\n", "nested"),
        (b"[run]\nseed = " + b"{a = " * 50 + b"1" + b"}" * 50 + b"\n", "seed: must be an"),
        (b"[run]\nseed = " + b"{a = " * 50_000 + b"1" + b"}" * 50_000 + b"\n", "nested"),
        (b"[" + b"a." * 3000 + b"b]\n", None),  # a deep table header: an unknown section
        (b"[run]\nseed = " + b"9" * 5000 + b"\n", "4300"),  # beyond Python's int conversion
        (b"[run]\nseed = " + b"9" * 400 + b"\n", "seed"),
        (b"[run]\nseed = 4294967296\n", "2147483647"),
        (b"[run]\nseed = -1\n", "seed"),
        (b"[run]\nworkers = 100000\n", "workers"),
        (b"[sweep]\nhold_s = " + b"9" * 400 + b"\n", "hold_s"),  # an int beyond any float
        (b"[sweep]\nstep_deg = 5e-324\n", "too fine"),
        (b"[sweep]\nstep_deg = nan\n", "step_deg"),
        (b"[collect]\nrepeats = 1e400\n", "repeats"),
        (b'[collect]\nrepeats = "5"\n', "repeats"),
        (b"[collect]\nrepeats = true\n", "repeats"),
        (b"[collect]\nrepeats = [5]\n", "repeats"),
        (b"[collect]\nrepeats = {n = 5}\n", "repeats"),
        (b"[collect]\nrepeats = 1979-05-27\n", "repeats"),
        (b"[benchmark]\nmodels = []\n", "empty"),
        (b'[benchmark]\nmodels = "GPR"\n', "models"),
        (b'[benchmark]\nmodels = ["GPR", ["RF"]]\n', "models"),
        (b"collect = 5\n", "table"),
        (b'[run]\nscheduler = "' + b"x" * 200_000 + b'"\n[run.x]\n', "unknown key 'x'"),
        (b'[data]\ninputs = ["' + b"a" * 100_000 + b'"]\noutputs = 3\n', "outputs"),
    ],
)
def test_hostile_files_are_one_config_error_line(tmp_path, data, needle):
    path = tmp_path / "run.toml"
    path.write_bytes(data)
    if needle is None:
        try:
            cfg = resolve(file=path)
        except ConfigError as exc:
            assert "\n" not in str(exc) and len(str(exc)) < 1000
        else:
            assert cfg.get("collect", "repeats") == 4
        return
    with pytest.raises(ConfigError, match=needle) as info:
        resolve(file=path)
    message = str(info.value)
    assert "\n" not in message and len(message) < 1000, message[:2000]


def test_a_fifo_or_a_folder_is_refused_without_reading(tmp_path):
    import os

    fifo = tmp_path / "run.toml"
    os.mkfifo(fifo)  # reading it would block for ever
    with pytest.raises(ConfigError, match="not a regular file"):
        resolve(file=fifo)
    with pytest.raises(ConfigError, match="folder"):
        resolve(file=tmp_path)


@pytest.mark.parametrize(
    ("overrides", "needle"),
    [
        ({"nope": {}}, "unknown section"),
        ({"run": {"nope": 1}}, "unknown key"),
        ({"run": 5}, "table"),
        ({"run": {"seed": "7"}}, "seed"),
        ({"run": {"seed": 2**31}}, "seed"),
        ({"collect": {"repeats": float("nan")}}, "repeats"),
        ({"benchmark": {"models": "GPR"}}, "models"),
    ],
)
def test_python_api_misuse_of_resolve_is_a_config_error(overrides, needle):
    with pytest.raises(ConfigError, match=needle):
        resolve(overrides=overrides)


def test_check_option_shares_the_schema_rule_with_the_command_line():
    from continuumlab.pipeline.config import check_option

    assert check_option("benchmark", "folds", 3, "--folds") == 3
    with pytest.raises(ConfigError, match=r"^--folds: .*>= 2"):
        check_option("benchmark", "folds", 1, "--folds")
    with pytest.raises(ConfigError, match=r"^--seed: .*2147483647"):
        check_option("run", "seed", 2**40, "--seed")
    with pytest.raises(ConfigError, match="no key"):
        check_option("benchmark", "nope", 1, "--nope")
    with pytest.raises(ConfigError, match="unknown section"):
        check_option("nope", "folds", 1, "--folds")
