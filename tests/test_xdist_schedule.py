"""``make test``'s scheduler (tests/xdist_schedule.py): whole modules, the quick-run
group on one worker, the heaviest unit first."""

from __future__ import annotations

import json
from types import SimpleNamespace

import xdist_schedule

#: A collection as the workers report it: a class inside b.py, two modules of the
#: quick-run group (xdist's "@group" suffix), one module measured heavy.
COLLECTION = [
    "tests/a.py::test_1",
    "tests/a.py::test_2",
    "tests/b.py::Case::test_1",
    "tests/b.py::Case::test_2",
    "tests/b.py::test_3",
    "tests/q.py::test_1@quick_run",
    "tests/r.py::test_1[x@y]@quick_run",
    "tests/heavy.py::test_1",
]


class _Config:
    option = SimpleNamespace(loadscopereorder=True)

    def getvalue(self, name):
        return {"tx": ["popen", "popen"], "dist": "loadgroup"}.get(name)


class _Worker:
    shutting_down = False

    def __init__(self, name):
        self.sent: list[str] = []
        self.gateway = SimpleNamespace(id=name)

    def send_runtest_some(self, indices):
        self.sent += [COLLECTION[i] for i in indices]

    def shutdown(self):
        self.shutting_down = True


def _scheduled(monkeypatch, tmp_path, seconds):
    table = tmp_path / "module_seconds.json"
    table.write_text(json.dumps(seconds))
    monkeypatch.setattr(xdist_schedule, "SECONDS_FILE", table)
    sched = xdist_schedule.pytest_xdist_make_scheduler(_Config(), None)
    workers = [_Worker("gw0"), _Worker("gw1")]
    for w in workers:
        sched.add_node(w)
    for w in workers:
        sched.add_node_collection(w, COLLECTION)
    sched.schedule()
    while sched.workqueue:  # each worker asks for more as it finishes
        for w in workers:
            for unit in sched.assigned_work[w].values():
                unit.update(dict.fromkeys(unit, True))
            sched._reschedule(w)
    return workers


def _module(nodeid):
    return nodeid.split("::")[0]


def test_the_group_goes_first_to_one_worker_and_modules_stay_whole(monkeypatch, tmp_path):
    first, second = _scheduled(monkeypatch, tmp_path, {"tests/heavy.py": 100.0})
    assert first.sent[:2] == COLLECTION[5:7]  # the quick-run group, together, first
    assert second.sent[0] == "tests/heavy.py::test_1"  # then the heaviest module
    assert sorted(first.sent + second.sent) == sorted(COLLECTION)  # each test once
    for module in ("tests/a.py", "tests/b.py"):  # a class does not split its module
        holders = [w for w in (first, second) if module in map(_module, w.sent)]
        assert len(holders) == 1, module


def test_without_a_table_the_module_with_more_tests_goes_first(monkeypatch, tmp_path):
    first, second = _scheduled(monkeypatch, tmp_path, {})
    assert first.sent[:2] == COLLECTION[5:7]
    assert second.sent[:3] == COLLECTION[2:5]  # b.py: 3 tests, before a.py's 2


def test_other_dist_modes_are_xdists_own():
    config = _Config()
    config.getvalue = lambda name: "loadscope" if name == "dist" else None
    assert xdist_schedule.pytest_xdist_make_scheduler(config, None) is None


def test_module_seconds_sums_a_cpu_json_run(tmp_path):
    run = tmp_path / "run.jsonl"
    rows = [
        {"nodeid": "tests/a.py::test_1", "cpu_s": 1.25},
        {"nodeid": "tests/a.py::test_2@quick_run", "cpu_s": 0.5},
        {"nodeid": "tests/b.py::C::test_1", "cpu_s": 3.0},
    ]
    run.write_text("".join(json.dumps(r) + "\n" for r in rows))
    assert xdist_schedule.module_seconds(run) == {"tests/b.py": 3.0, "tests/a.py": 1.8}
