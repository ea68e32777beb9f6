"""Configuration for every test, the doctests in ``src/`` included.

- The working directory is a fresh temporary folder for the whole session, so
  nothing a test or a library writes into "." (MuJoCo's ``MUJOCO_LOG.TXT``,
  a relative ``--out``) lands in the repository.
- ``--cpu-durations N`` shows the tests with the most CPU seconds and the sum
  per directory, a measure that a busy machine does not inflate (tests/cpu_time.py).
- The doctests get :class:`doubles.AffineRobot`, the tests' stand-in robot with
  a known inverse, by name.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")  # figures are files in tests
sys.path.insert(0, str(Path(__file__).parent / "tests"))

from doubles import AffineRobot

#: tests/cpu_time.py: ``--cpu-durations N`` / ``--cpu-json PATH`` (CPU seconds per test);
#: tests/xdist_schedule.py: how ``--dist loadgroup`` shares the tests between workers
pytest_plugins = ["cpu_time", "xdist_schedule"]


@pytest.fixture(autouse=True, scope="session")
def _work_in_a_temporary_folder(tmp_path_factory: pytest.TempPathFactory):
    old = Path.cwd()
    os.chdir(tmp_path_factory.mktemp("cwd"))
    yield
    os.chdir(old)


@pytest.fixture(autouse=True)
def _doctest_names(doctest_namespace: dict) -> None:
    doctest_namespace["AffineRobot"] = AffineRobot
