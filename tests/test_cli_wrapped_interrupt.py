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
