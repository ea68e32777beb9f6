"""``--cpu-durations``: the CPU seconds of each test, its fixtures and its subprocesses.

Wall-clock durations on a shared machine measure the neighbours as much as the test;
CPU time (user + system of the pytest process and of the child processes it waited
for, :func:`resource.getrusage`) does not. Each phase (setup, call, teardown) of a
test gets its CPU seconds as a ``("cpu_s", seconds)`` user property of its report, so
they reach the controller under pytest-xdist. At the end the slowest tests by CPU and
the sum per directory are printed; ``--cpu-json PATH`` also writes every phase's CPU
and wall seconds, one JSON object a line, as they come (a run stopped half-way keeps
what it measured).

A test that waits on another worker (the session's quick run, behind its file lock)
spends wall time but almost no CPU: the two columns together show where a worker sat
idle.
"""

from __future__ import annotations

import json
import resource
from collections import defaultdict
from pathlib import Path

import pytest


def _cpu_s() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def pytest_addoption(parser: pytest.Parser) -> None:
    group = parser.getgroup("cpu time")
    group.addoption("--cpu-durations", type=int, default=None, metavar="N",
                    help="show the N tests with most CPU seconds (0: all) and the CPU "
                    "seconds per directory")  # fmt: skip
    group.addoption("--cpu-json", default=None, metavar="PATH",
                    help="write every test phase's CPU and wall seconds to PATH")  # fmt: skip


def _enabled(config: pytest.Config) -> bool:
    return config.getoption("cpu_durations") is not None or bool(config.getoption("cpu_json"))


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]):
    report = yield
    start = getattr(item, "_cpu_start", None)
    if start is not None:
        report.user_properties = [*report.user_properties, ("cpu_s", _cpu_s() - start)]
    return report


def _timed(item: pytest.Item) -> None:
    if _enabled(item.config):
        item._cpu_start = _cpu_s()  # type: ignore[attr-defined]


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    _timed(item)


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_call(item: pytest.Item) -> None:
    _timed(item)


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_teardown(item: pytest.Item) -> None:
    _timed(item)


class _Collector:
    def __init__(self, path: str | None) -> None:
        self.rows: list[dict[str, object]] = []
        self.file = open(path, "w", encoding="utf-8") if path else None

    def pytest_runtest_logreport(self, report: pytest.TestReport) -> None:
        cpu = dict(report.user_properties).get("cpu_s")
        if cpu is None:
            return
        node = getattr(report, "node", None)  # the xdist worker that ran it
        self.rows.append(
            {
                "nodeid": report.nodeid,
                "when": report.when,
                "outcome": report.outcome,
                "cpu_s": float(cpu),
                "wall_s": report.duration,
                "worker": node.gateway.id if node is not None else None,
            }
        )
        if self.file is not None:
            self.file.write(json.dumps(self.rows[-1]) + "\n")
            self.file.flush()

    def pytest_terminal_summary(self, terminalreporter, config: pytest.Config) -> None:
        per_test: dict[str, list[float]] = defaultdict(lambda: [0.0, 0.0])
        per_dir: dict[str, list[float]] = defaultdict(lambda: [0.0, 0.0, 0])
        for row in self.rows:
            nodeid = str(row["nodeid"])
            cpu, wall = float(row["cpu_s"]), float(row["wall_s"])  # type: ignore[arg-type]
            per_test[nodeid][0] += cpu
            per_test[nodeid][1] += wall
            path = nodeid.split("::", 1)[0]
            folder = str(Path(path).parent) if path.startswith("tests/") else "src (doctests)"
            per_dir[folder][0] += cpu
            per_dir[folder][1] += wall
            if row["when"] == "call":
                per_dir[folder][2] += 1
        n = config.getoption("cpu_durations")
        if n is not None:
            tr = terminalreporter
            tr.write_sep("=", "CPU seconds per directory (cpu, wall, tests)")
            for folder, (cpu, wall, count) in sorted(per_dir.items(), key=lambda kv: -kv[1][0]):
                tr.write_line(f"{cpu:8.1f} {wall:8.1f} {count:5d}  {folder}")
            total_cpu = sum(v[0] for v in per_dir.values())
            total_wall = sum(v[1] for v in per_dir.values())
            tr.write_line(f"{total_cpu:8.1f} {total_wall:8.1f}        all")
            tr.write_sep("=", "slowest tests by CPU seconds (cpu, wall; setup+call+teardown)")
            ranked = sorted(per_test.items(), key=lambda kv: -kv[1][0])
            for nodeid, (cpu, wall) in ranked[: n or None]:
                tr.write_line(f"{cpu:8.2f} {wall:8.2f}  {nodeid}")
        if self.file is not None:
            self.file.close()


def pytest_configure(config: pytest.Config) -> None:
    if _enabled(config) and not hasattr(config, "workerinput"):  # the controller, or serial
        collector = _Collector(config.getoption("cpu_json"))
        config.pluginmanager.register(collector, "cpu_time_collector")
