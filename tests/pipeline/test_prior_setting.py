"""``[benchmark] prior``: one declared setting that ``benchmark``, ``run`` and a config carry.

``config --check`` refuses a prior that is neither a preset nor a design file, and
the prior with ``tune``, exactly as ``run`` does before its first stage (the real
script, exit 2, one line); a good one is printed resolved.
"""

from __future__ import annotations

import subprocess
import sys

from continuumlab.pipeline.config import resolve
from continuumlab.settings import DEFAULTS

SCRIPT = [sys.executable, "-m", "continuumlab.cli"]


def _run(args, cwd):
    return subprocess.run([*SCRIPT, *args], cwd=cwd, capture_output=True, text=True, timeout=180)


def test_the_prior_is_a_declared_setting_off_by_default():
    assert DEFAULTS.benchmark.prior == ""
    cfg = resolve(quick=True, overrides={"benchmark": {"prior": "ideal"}})
    assert cfg["benchmark"]["prior"] == "ideal"


def test_config_check_and_run_refuse_a_prior_that_names_no_robot(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[benchmark]\nprior = "no-such-robot"\n')
    checked = _run(["config", "--check", str(path), "--quick"], tmp_path)
    ran = _run(["run", "--quick", "--prior", "no-such-robot", "--out", str(tmp_path / "o")],
               tmp_path)  # fmt: skip
    for done in (checked, ran):
        assert done.returncode == 2, done.stderr
        assert done.stderr.count("\n") == 1 and "no-such-robot" in done.stderr
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())


def test_config_check_refuses_the_prior_with_tuning_and_prints_a_good_one(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[benchmark]\nprior = "ideal"\ntune = true\n')
    done = _run(["config", "--check", str(path), "--quick"], tmp_path)
    assert done.returncode == 2 and "not with tune" in done.stderr
    path.write_text('[benchmark]\nprior = "ideal"\n')
    done = _run(["config", "--check", str(path), "--quick"], tmp_path)
    assert done.returncode == 0, done.stderr
    assert 'prior = "ideal"' in done.stdout
