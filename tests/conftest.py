"""Shared test configuration: cap threads so the suite fits 2 cores."""

from __future__ import annotations

import os
import shutil

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import matplotlib
import pytest

matplotlib.use("Agg")

# Property tests (tests/properties/, Hypothesis): the same examples on every run by
# default, so the suite's verdict does not depend on the day; HYPOTHESIS_PROFILE=explore
# draws fresh examples (and keeps failures in .hypothesis/) to hunt for new cases.
from hypothesis import settings as _hypothesis_settings

_hypothesis_settings.register_profile("repeatable", derandomize=True, database=None)
_hypothesis_settings.register_profile("explore", derandomize=False)
_hypothesis_settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "repeatable"))

try:  # torch is heavy; cap it only if a test imports it
    import torch

    torch.set_num_threads(1)
except ImportError:  # pragma: no cover
    pass


# --- one small end-to-end run, shared by tests/pipeline and tests/report/test_html.py ---

#: Models of the shared run: a linear, a tree, a kernel and a network model (with a
#: training curve); small, so the whole run takes seconds, yet every kind is there.
QUICK_RUN_MODELS = ("Ridge", "GB", "GPR", "RNN")


@pytest.fixture(scope="session")
def quick_run(tmp_path_factory):
    """``continuumlab run --quick --models Ridge,GB,GPR,RNN`` into a fresh folder.

    One run per test session, however many pytest-xdist workers need it: the
    workers share the session's temporary root, and the first to get there runs
    it under a file lock while the others wait, then find it finished (a marker
    written after a successful run; a failed or half-written run is done again).
    Returns the folder; tests must not change it (copy it first). Under ``make test``
    (``--dist loadgroup``, tests/xdist_schedule.py) every module that uses it is in one
    group on one worker, so no worker sits waiting on the lock; the lock keeps any
    other ``--dist`` correct.
    """
    from filelock import FileLock
    from typer.testing import CliRunner

    from continuumlab.cli import app

    base = tmp_path_factory.getbasetemp()
    # under xdist each worker's basetemp is a folder of the session's own root
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    out = root / "quick_run_shared"
    done = root / "quick_run_shared.done"
    with FileLock(str(root / "quick_run_shared.lock")):
        if not done.is_file():
            if out.exists():
                shutil.rmtree(out)
            args = ["run", "--quick", "--out", str(out), "--models", ",".join(QUICK_RUN_MODELS)]
            result = CliRunner().invoke(app, [*args, "--no-progress"])
            if result.exception is not None and not isinstance(result.exception, SystemExit):
                raise result.exception
            assert result.exit_code == 0, result.output
            done.write_text("ok\n", encoding="utf-8")
    return out
