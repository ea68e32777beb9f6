"""A Ctrl-C that lands while a library is first imported is still a Ctrl-C (exit 130)."""

from __future__ import annotations

from continuumlab.cli.app import EXIT_INTERRUPTED, run_cli


class _InterruptedDescriptor:
    def __set_name__(self, owner, name):  # what a Ctrl-C during a class definition does
        raise KeyboardInterrupt


def _collect_interrupted_while_importing(*args, **kwargs):
    class _Late:  # Python 3.11 wraps this KeyboardInterrupt into a RuntimeError
        field = _InterruptedDescriptor()

    return _Late


def test_ctrl_c_inside_a_class_definition_is_interrupted_not_a_bug(monkeypatch, tmp_path, capsys):
    import importlib

    collecting = importlib.import_module("continuumlab.collection.collect")  # the module

    monkeypatch.setattr(collecting, "collect", _collect_interrupted_while_importing)
    out = tmp_path / "data.parquet"
    code = run_cli(["collect", "--segments", "1", "--step", "45", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == EXIT_INTERRUPTED
    assert len(err) == 1 and err[0].startswith("interrupted") and "bug" not in err[0]
    assert not out.exists()


def test_the_scripts_processes_inherit_a_quiet_resource_tracker(monkeypatch):
    """After SIGTERM, loky's resource tracker (started with the script's environment)
    must not add its leaked-semaphore warnings to the one-line message."""
    import os
    import signal
    import subprocess
    import sys

    import pytest

    from continuumlab.cli.app import main

    monkeypatch.setenv("PYTHONWARNINGS", "default::DeprecationWarning")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    sigterm = signal.getsignal(signal.SIGTERM)  # main() installs its own handler
    try:
        with pytest.raises(SystemExit):
            main(["--version"])
    finally:
        signal.signal(signal.SIGTERM, sigterm)
    env = dict(os.environ)
    assert env["PYTHONWARNINGS"].startswith("default::DeprecationWarning,")  # the user's kept
    warn = (
        "import warnings; warnings.warn_explicit({!r}, UserWarning, 'resource_tracker.py', 1, "
        "module='joblib.externals.loky.backend.resource_tracker')"
    )
    for message, shown in [
        ("resource_tracker: There appear to be 1 leaked semlock objects", False),
        ("resource_tracker: /loky-1-x: FileNotFoundError(2, 'No such file')", False),
        ("a warning of another kind", True),
    ]:
        err = subprocess.run(
            [sys.executable, "-c", warn.format(message)], env=env, capture_output=True, text=True
        ).stderr
        assert (message in err) is shown, err


def test_a_second_ctrl_c_while_exiting_keeps_the_interrupted_status(tmp_path):
    """The first Ctrl-C is said and handled; one more while the interpreter unwinds
    (a Dask cluster closing) must not turn exit 130 into death by SIGINT (-2)."""
    import subprocess
    import sys

    code = (
        "import importlib, os, signal, time\n"
        "app = importlib.import_module('continuumlab.cli.app')\n"
        "app.run_cli = lambda argv=None: app.EXIT_INTERRUPTED\n"
        "try:\n"
        "    app.main([])\n"
        "finally:\n"  # SystemExit on its way up: the second Ctrl-C lands now
        "    os.kill(os.getpid(), signal.SIGINT)\n"
        "    time.sleep(0.5)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert done.returncode == EXIT_INTERRUPTED, done.stderr
    assert "Traceback" not in done.stderr
