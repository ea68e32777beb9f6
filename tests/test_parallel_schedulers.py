"""--scheduler addresses: checked before any work; listeners that are not Dask fail in time.

Every server here binds 127.0.0.1 only, on a free port, and is stopped by its fixture.
"""

from __future__ import annotations

import contextlib
import http.server
import socket
import subprocess
import sys
import threading
import time

import pytest
from typer.testing import CliRunner

from continuumlab import parallel
from continuumlab.cli.app import run_cli
from continuumlab.errors import ContinuumLabError
from continuumlab.parallel import backend, parse_scheduler, probe_scheduler

BAD_ADDRESSES = [
    ("", "empty"),
    ("ws://127.0.0.1:8786", "ws://"),
    ("wss://127.0.0.1:8786", "wss://"),
    ("tls://127.0.0.1:8786", "tls://"),
    ("ucx://127.0.0.1:8786", "ucx://"),
    ("inproc://x", "inproc://"),
    ("http://127.0.0.1:8787", "http://"),
    ("tcp://127.0.0.1:0", "port '0'"),
    ("tcp://127.0.0.1:-1", "port '-1'"),
    ("tcp://127.0.0.1:99999", "port '99999'"),
    ("tcp://127.0.0.1:65536", "port '65536'"),
    ("tcp://127.0.0.1:", "port ''"),
    ("tcp://127.0.0.1:8786abc", "port"),
    ("tcp://:8786", "host"),
    ("tcp://", "host"),
    ("tcp://-bad-:8786", "host"),
    ("tcp://host_name:8786", "host"),
    ("tcp://host:8786/path", "path"),
    ("tcp://user@host:8786", "user"),
    ("tcp://[::1:8786", "IPv6"),
    ("tcp://[zz::1]:8786", "IPv6"),
    ("tcp://host 8786", "blanks"),
    ("local\n", "blanks"),
    ("tcp://h\x00:1", "control"),
    ("x" * 400, "blanks or control"),
]


@pytest.mark.parametrize(("address", "needle"), BAD_ADDRESSES)
def test_bad_addresses_are_one_line_errors_before_any_work(address, needle):
    with pytest.raises(ContinuumLabError, match="--scheduler") as info:
        parse_scheduler(address)
    assert needle in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(ContinuumLabError, match="--scheduler"):
        with backend(address, 1):
            raise AssertionError("the block must not run")


@pytest.mark.parametrize(
    ("address", "parsed"),
    [
        ("tcp://127.0.0.1:8786", ("127.0.0.1", 8786)),
        ("TCP://cluster.lab:1", ("cluster.lab", 1)),
        ("cluster.lab", ("cluster.lab", 8786)),
        ("10.0.0.2:65535", ("10.0.0.2", 65535)),
        ("tcp://[::1]:9000", ("::1", 9000)),
        ("local", None),
    ],
)
def test_good_addresses(address, parsed):
    assert parse_scheduler(address) == parsed


@contextlib.contextmanager
def _listener(behaviour: str):
    """A TCP listener on 127.0.0.1 that is no Dask scheduler; yields its port."""
    if behaviour == "http":
        server = http.server.HTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
        thread = threading.Thread(target=server.serve_forever, daemon=True)
        thread.start()
        try:
            yield server.server_address[1]
        finally:
            server.shutdown()
            server.server_close()
        return
    sock = socket.socket()
    sock.bind(("127.0.0.1", 0))
    sock.listen(4)
    stop = threading.Event()
    accepted = []

    def serve():
        sock.settimeout(0.1)
        while not stop.is_set():
            try:
                conn, _ = sock.accept()
            except OSError:
                continue
            accepted.append(conn)
            if behaviour == "close":
                conn.close()
            elif behaviour == "garbage":
                conn.sendall(b"HTTP/1.0 200 OK\r\n\r\nhello")
            # "silent": keep it open, say nothing

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield sock.getsockname()[1]
    finally:
        stop.set()
        thread.join()
        for conn in accepted:
            conn.close()
        sock.close()


@pytest.mark.parametrize(
    ("behaviour", "needle"),
    [
        ("http", "sent no Dask greeting"),
        ("silent", "sent no Dask greeting"),
        ("close", "closed the connection"),
        ("garbage", "not a Dask greeting"),
    ],
)
def test_a_listener_that_is_not_dask_fails_within_the_timeout(behaviour, needle):
    with _listener(behaviour) as port:
        started = time.monotonic()
        with pytest.raises(ContinuumLabError, match=needle) as info:
            probe_scheduler("127.0.0.1", port, 1.0)
        # the bound tells a timeout that worked (1 s) from a hang, with room for a busy
        # machine: a wall-clock bound on speed would fail under load
        assert time.monotonic() - started < 30
    assert "not a Dask scheduler" in str(info.value) and "\n" not in str(info.value)


def test_nothing_listening_is_one_line():
    with socket.socket() as s:  # a port that was free a moment ago
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(ContinuumLabError, match="cannot connect"):
        probe_scheduler("127.0.0.1", port, 1.0)


def test_a_silent_scheduler_through_backend_is_one_error_in_time(monkeypatch):
    pytest.importorskip("distributed", reason="the Dask extra is not installed")
    monkeypatch.setattr(parallel, "CONNECT_TIMEOUT_S", 1.0)
    with _listener("http") as port:
        started = time.monotonic()
        with pytest.raises(ContinuumLabError, match="not a Dask scheduler"):
            with backend(f"tcp://127.0.0.1:{port}", 1):
                raise AssertionError("the block must not run")
        assert time.monotonic() - started < 60  # a timeout that worked, not a hang


@pytest.mark.parametrize("command", ["collect", "benchmark", "run", "validate"])
@pytest.mark.parametrize("address", ["", "ws://127.0.0.1:1"])
def test_every_command_refuses_a_bad_scheduler_with_exit_2(tmp_path, command, address):
    data = tmp_path / "data.csv"
    rows = [f"{a},{b},{a / 90},{b / 90},{-a / 90}" for a in range(-40, 41, 20) for b in (0, 10)]
    data.write_text("alpha,beta,L1,L2,L3\n" + "\n".join(rows) + "\n")
    argv = {
        "collect": [
            "collect",
            "--segments",
            "1",
            "--step",
            "45",
            "-o",
            str(tmp_path / "d.parquet"),
        ],
        "benchmark": ["benchmark", "--data", str(data), "--out", str(tmp_path / "b")],
        "run": ["run", "--quick", "--out", str(tmp_path / "r")],
        "validate": ["validate", "--tf", str(tmp_path / "tf.json"), "--out", str(tmp_path / "v")],
    }[command]
    # in-process through run_cli, what the script runs (the script's own exit code is
    # checked below and in tests/test_entry_points.py): a refusal needs no new process
    code, stderr = _run_in_process([*argv, "--scheduler", address])
    assert code == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and "--scheduler" in lines[0] and "Traceback" not in stderr
    assert not (tmp_path / "r").exists() and not (tmp_path / "d.parquet").exists()


#: The script in a real process, its connection timeout cut from 30 s to 2 s: the
#: process must still end by itself (no Dask thread left holding it) with exit code 2.
_SHORT_TIMEOUT_SCRIPT = (
    "import sys, continuumlab.parallel as p; p.CONNECT_TIMEOUT_S = 2.0; "
    "from continuumlab.cli.app import main; main()"
)


def test_run_against_a_silent_listener_ends_in_time_with_exit_2(tmp_path):
    with _listener("silent") as port:
        done = subprocess.run(
            [
                sys.executable,
                "-c",
                _SHORT_TIMEOUT_SCRIPT,
                "collect",
                "--segments",
                "1",
                "--step",
                "45",
                "-o",
                str(tmp_path / "d.parquet"),
                "--scheduler",
                f"tcp://127.0.0.1:{port}",
            ],
            capture_output=True,
            text=True,
            # a hang is caught here; no bound on speed (a busy machine takes its time
            # to start the process), the error below says the 2 s timeout ran out
            timeout=600,
        )
    if "distributed" in done.stderr and "pip install" in done.stderr:
        pytest.skip("the Dask extra is not installed")
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip().count("\n") == 0 and "not a Dask scheduler" in done.stderr
    assert "within 2 s" in done.stderr  # the shortened timeout is the one that ran out
    assert not (tmp_path / "d.parquet").exists()


def _run_in_process(argv: list[str]) -> tuple[int, str]:
    """``continuumlab ARGV`` as the script runs it, in this process: (code, stderr)."""
    with CliRunner().isolation() as (_, err, _):
        code = run_cli(argv)
        return code, err.getvalue().decode()
