"""How ``make test`` shares its tests between pytest-xdist workers (``--dist loadgroup``).

xdist's own ``loadgroup`` keeps the tests marked ``xdist_group`` together and sends
every other test on its own, so a module's module-scoped fixtures (trained models,
small runs) would be built once on each worker; its ``loadscope`` keeps modules
together but splits them by class, ignores the groups and hands out the modules with
the most tests first, which leaves a module of few slow tests for the end. Here, with
``--dist loadgroup``:

- a unit of work is a group (``xdist_group``) or else a whole module (file);
- every module with a test that uses the session's quick run (``quick_run``,
  tests/conftest.py) is in the group ``quick_run``, so one worker runs the quick run
  and its readers while the other gets on with the rest, rather than waiting behind
  the quick run's file lock;
- a worker that needs work gets the heaviest unit left: the groups first, then the
  modules by the CPU seconds they took in a measured run (:data:`SECONDS`, written by
  ``python tests/xdist_schedule.py RUN.jsonl`` from a ``--cpu-json`` run), a module
  not in it by its number of tests. A stale table costs only balance, never a test.

Any other ``--dist`` is xdist's own.
"""

from __future__ import annotations

import json
import sys
from collections import defaultdict
from pathlib import Path

import pytest

#: CPU seconds per module file, measured (see the module docstring).
SECONDS_FILE = Path(__file__).with_name("module_seconds.json")
#: Seconds assumed per test of a module that is not in the table.
DEFAULT_TEST_S = 0.2
#: The group of every module whose tests read the session's quick run.
QUICK_RUN_GROUP = "quick_run"


def _load_seconds() -> dict[str, float]:
    try:
        return {str(k): float(v) for k, v in json.loads(SECONDS_FILE.read_text()).items()}
    except (OSError, ValueError):
        return {}


@pytest.hookimpl(tryfirst=True)
def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Mark every test of a module that uses ``quick_run`` as the group ``quick_run``
    (before xdist reads the marks: tryfirst)."""
    modules = {item.nodeid.split("::", 1)[0] for item in items
               if "quick_run" in getattr(item, "fixturenames", ())}  # fmt: skip
    for item in items:
        if item.nodeid.split("::", 1)[0] in modules and not item.get_closest_marker("xdist_group"):
            item.add_marker(pytest.mark.xdist_group(QUICK_RUN_GROUP))


@pytest.hookimpl(optionalhook=True)  # pytest -p no:xdist still runs
def pytest_xdist_make_scheduler(config: pytest.Config, log):  # type: ignore[no-untyped-def]
    if config.getvalue("dist") != "loadgroup":
        return None
    from xdist.scheduler import LoadScopeScheduling

    seconds = _load_seconds()

    class ModulesAndGroups(LoadScopeScheduling):
        """xdist's scope scheduling with modules and groups as units, heaviest first."""

        def _split_scope(self, nodeid: str) -> str:
            if nodeid.rfind("@") > nodeid.rfind("]"):  # "...::test@group"
                return "@" + nodeid.rsplit("@", 1)[-1]
            return nodeid.split("::", 1)[0]

        def _weight(self, scope: str) -> float:
            if scope.startswith("@"):
                return float("inf")
            return seconds.get(scope, DEFAULT_TEST_S * len(self.workqueue[scope]))

        def _assign_work_unit(self, node) -> None:  # type: ignore[no-untyped-def]
            heaviest = max(self.workqueue, key=self._weight)
            self.workqueue.move_to_end(heaviest, last=False)
            super()._assign_work_unit(node)

    return ModulesAndGroups(config, log)


def module_seconds(run: Path) -> dict[str, float]:
    """CPU seconds per module file from a ``--cpu-json`` run (JSON lines)."""
    total: dict[str, float] = defaultdict(float)
    for line in run.read_text(encoding="utf-8").splitlines():
        row = json.loads(line)
        total[row["nodeid"].split("::", 1)[0].split("@", 1)[0]] += row["cpu_s"]
    return {k: round(v, 1) for k, v in sorted(total.items(), key=lambda kv: -kv[1])}


if __name__ == "__main__":
    # python tests/xdist_schedule.py RUN.jsonl: refresh tests/module_seconds.json
    SECONDS_FILE.write_text(json.dumps(module_seconds(Path(sys.argv[1])), indent=1) + "\n")
