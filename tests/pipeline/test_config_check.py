"""``config --check`` refuses exactly what ``run`` refuses before its first stage.

Each hostile ``[variants]`` file goes to both commands through
:func:`~continuumlab.cli.app.run_cli`, the function the script's ``main()`` calls
for its exit code and its stderr (in-process: a subprocess per case paid ~2.4 CPU
seconds of imports each): both exit 2 with the same one-line error, and ``run``
writes nothing. The last test goes through the real script once, so ``main()``'s
own exit code and stderr are checked too.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from continuumlab.cli.app import run_cli

SCRIPT = [sys.executable, "-m", "continuumlab.cli"]

HOSTILE_VARIANTS = {
    "empty value": '["segments="]',
    "empty entry": '[""]',
    "nan": '["tendon_radius_mm=nan"]',
    "inf": '["tendon_radius_mm=inf"]',
    "dunder key": '["__class__=1,2"]',
    "key twice": '["segments=2,3", "segments=4"]',
    "empty item": '["segments=2,,3"]',
    "value twice": '["segments=2,2"]',
    "unknown key": '["os.system=1"]',
}


def _refused(args, capsys):
    """``run_cli(args)``: exit 2 and one stderr line ``error: ...``; returns the stderr."""
    code = run_cli(args)
    captured = capsys.readouterr()
    assert code == 2, (args, captured.out[-500:], captured.err)
    assert captured.err.count("\n") == 1 and captured.err.startswith("error: ")
    assert "Traceback" not in captured.out + captured.err
    return captured.err


def _stderr(args, cwd):
    done = subprocess.run([*SCRIPT, *args], cwd=cwd, capture_output=True, text=True, timeout=180)
    assert done.returncode == 2, (args, done.stdout[-500:], done.stderr)
    assert done.stderr.count("\n") == 1 and done.stderr.startswith("error: ")
    return done.stderr


@pytest.mark.parametrize("case", list(HOSTILE_VARIANTS))
def test_config_check_refuses_what_run_refuses(tmp_path, monkeypatch, capsys, case):
    monkeypatch.chdir(tmp_path)  # run's relative --out lands here, if anything
    path = tmp_path / "c.toml"
    path.write_text(f"[variants]\nvary = {HOSTILE_VARIANTS[case]}\n")
    checked = _refused(["config", "--check", str(path), "--quick"], capsys)
    ran = _refused(["run", "--config", str(path), "--quick", "--out", "r"], capsys)
    assert checked == ran
    assert not (tmp_path / "r").exists()


def test_a_key_given_twice_in_the_file_is_refused_by_both(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[variants]\nvary = ["segments=2,3"]\nvary = ["segments=4"]\n')
    checked = _stderr(["config", "--check", str(path)], tmp_path)
    assert checked == _stderr(["run", "--config", str(path), "--out", "r"], tmp_path)
