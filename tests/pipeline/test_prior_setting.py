"""``[benchmark] prior``: one declared setting that ``benchmark``, ``run`` and a config carry.

``config --check`` refuses a prior that is neither a preset nor a design file, and
the prior with ``tune``, exactly as ``run`` does before its first stage (exit 2, one
line, through :func:`~continuumlab.cli.app.run_cli`, what the script's ``main()``
calls; tests/pipeline/test_config_check.py runs the real script); a good one is
printed resolved.
"""

from __future__ import annotations

from continuumlab.cli.app import run_cli
from continuumlab.pipeline.config import resolve
from continuumlab.settings import DEFAULTS


def _run(args, capsys):
    code = run_cli(args)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_the_prior_is_a_declared_setting_off_by_default():
    assert DEFAULTS.benchmark.prior == ""
    cfg = resolve(quick=True, overrides={"benchmark": {"prior": "ideal"}})
    assert cfg["benchmark"]["prior"] == "ideal"


def test_config_check_and_run_refuse_a_prior_that_names_no_robot(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text('[benchmark]\nprior = "no-such-robot"\n')
    checked = _run(["config", "--check", str(path), "--quick"], capsys)
    ran = _run(["run", "--quick", "--prior", "no-such-robot", "--out", str(tmp_path / "o")],
               capsys)  # fmt: skip
    for code, _, err in (checked, ran):
        assert code == 2, err
        assert err.count("\n") == 1 and "no-such-robot" in err
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_config_check_refuses_the_prior_with_tuning_and_prints_a_good_one(tmp_path, capsys):
    path = tmp_path / "c.toml"
    path.write_text('[benchmark]\nprior = "ideal"\ntune = true\n')
    code, _, err = _run(["config", "--check", str(path), "--quick"], capsys)
    assert code == 2 and "not with tune" in err
    path.write_text('[benchmark]\nprior = "ideal"\n')
    code, out, err = _run(["config", "--check", str(path), "--quick"], capsys)
    assert code == 0, err
    assert 'prior = "ideal"' in out
