"""Job sizes: every command estimates its job before starting and refuses one too big.

Each hostile job here would run for hours or exhaust memory; the command must stop
at once (exit 2, one line with the estimate and the option that raises the limit)
and write nothing.
"""

from __future__ import annotations

import contextlib
import time

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from continuumlab.cli.app import run_cli
from continuumlab.collection.designs import GridDesign
from continuumlab.errors import ContinuumLabError
from continuumlab.jobsize import (
    DEFAULT_MAX_ROWS,
    MAX_ROWS_VAR,
    JobSize,
    JobTooLarge,
    check_job,
    check_table_file,
    grid_targets,
    vary_count,
)

MANY = ",".join(str(30 + k / 1000) for k in range(1280))  # 1,280 tendon radii


@pytest.mark.parametrize(("step", "limit"), [(10, 90), (0.1, 90), (7, 40), (45, 90), (180, 90)])
def test_grid_estimate_is_the_designs_own_count(step, limit):
    if step >= 1:
        assert grid_targets(step, limit) == len(
            GridDesign(step, (-limit, limit), (-limit, limit)).targets()
        )
    else:  # too big to build: the axis formula alone
        assert grid_targets(step, limit) == 1801**2


def test_estimate_and_limit():
    job = JobSize(targets=3_272_481, repeats=100)
    with pytest.raises(JobTooLarge) as info:
        check_job(job, "collect", max_rows=DEFAULT_MAX_ROWS)
    text = str(info.value)
    assert "327,248,100 rows" in text and "--max-rows 327248100" in text and "GB" in text
    assert "\n" not in text
    assert check_job(job, "collect", max_rows=job.rows) is job  # the user raised it
    assert vary_count(["segments=2,3,4", "tendon_radius_mm=30,38.2"]) == 6


@pytest.mark.parametrize("bad", [0, -5, True, 1.5])
def test_a_bad_limit_is_refused(bad):
    with pytest.raises(ContinuumLabError, match="--max-rows"):
        check_job(JobSize(1), "collect", max_rows=bad)


@pytest.mark.parametrize("value", ["abc", "0", "-3", "1e6"])
def test_a_bad_environment_limit_is_refused(value, monkeypatch):
    monkeypatch.setenv(MAX_ROWS_VAR, value)
    with pytest.raises(ContinuumLabError, match=MAX_ROWS_VAR):
        check_job(JobSize(1), "collect")


def _refused(args, tmp_path, needle, env=None):
    """``continuumlab ARGS`` in ``tmp_path``, in this process through run_cli (what the
    script runs; a real process adds only its start-up): refused at once."""
    started = time.process_time()
    with contextlib.chdir(tmp_path), CliRunner().isolation(env=env) as (_, err, _):
        code = run_cli(args)
        stderr = err.getvalue().decode()
    assert code == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "rows" in lines[0], stderr
    assert "--max-rows" in lines[0] or MAX_ROWS_VAR in lines[0]
    assert sorted(p.name for p in tmp_path.iterdir() if p.name != "big.csv") == []
    # refused at once: CPU seconds, not wall seconds, so a busy machine does not fail it
    # (each hostile job would take hours of CPU; the first call imports the command's
    # modules, a few seconds)
    assert time.process_time() - started < 60


HOSTILE = {
    "grid 0.1 x 100": (["collect", "--step", "0.1", "--repeats", "100"], "3,243,601 targets"),
    # --samples stops at 100,000 ([collect] samples); repeats make the job too big
    "sobol 1e5 x 100": (
        ["collect", "--design", "sobol", "--samples", "100000", "--repeats", "100"],
        "100,000 targets",
    ),
    "lhs 1e5 x 50": (
        ["collect", "--design", "lhs", "--samples", "100000", "--repeats", "50"],
        "100,000 targets",
    ),
    "trajectory 0.2": (["collect", "--design", "trajectory", "--step", "0.2"], "targets"),
    "vary 1.28M": (
        [
            "collect",
            "--vary",
            f"tendon_radius_mm={MANY}",
            "--vary",
            "segments=" + ",".join(str(k % 8 + 1) for k in range(1000)),
            "--out",
            "sweep",
        ],
        "1,280,000 variants",
    ),
    "run quick, tiny limit": (["run", "--quick", "--out", "r", "--max-rows", "10"], "run:"),
    "run vary": (
        [
            "run",
            "--quick",
            "--out",
            "r",
            "--vary",
            f"tendon_radius_mm={MANY}",
            "--vary",
            "segments=" + ",".join(str(k % 8 + 1) for k in range(1000)),
        ],
        "sweep",
    ),
}


@pytest.mark.parametrize("case", list(HOSTILE))
def test_a_hostile_job_is_refused_before_any_work(tmp_path, case):
    args, needle = HOSTILE[case]
    _refused([*args, "--no-progress"] if args[0] == "collect" else args, tmp_path, needle)


def test_the_environment_lowers_the_limit_for_collect(tmp_path):
    env = {MAX_ROWS_VAR: "100"}  # added to this process's environment while it runs
    _refused(["collect", "--step", "10", "--no-progress"], tmp_path, "1,805 rows", env=env)


def test_benchmark_on_a_huge_csv_is_refused_before_reading_it(tmp_path):
    big = tmp_path / "big.csv"
    with open(big, "wb") as fh:  # a sparse 200 MB file: reading it would take minutes
        fh.write(b"alpha,beta,L1,L2,L3\n")
        fh.truncate(200_000_000)
    _refused(["benchmark", "--data", str(big), "--out", "b"], tmp_path, "5,000,000 rows")


def test_a_parquet_file_is_sized_from_its_footer(tmp_path, monkeypatch):
    path = tmp_path / "d.parquet"
    pd.DataFrame(np.zeros((1000, 5)), columns=["alpha", "beta", "L1", "L2", "L3"]).to_parquet(path)
    assert check_table_file(path, "--data") == 1000
    monkeypatch.setenv(MAX_ROWS_VAR, "999")
    with pytest.raises(JobTooLarge, match="1,000 rows"):
        check_table_file(path, "--data")


def test_benchmark_takes_max_rows(tmp_path):
    small = tmp_path / "small.csv"
    rows = np.random.default_rng(0).normal(size=(40, 5))
    pd.DataFrame(rows, columns=["alpha", "beta", "L1", "L2", "L3"]).to_csv(small, index=False)
    # a file of about 40 rows against a limit of 10: refused before it is read, naming the option
    work = tmp_path / "work"  # nothing may be written there
    work.mkdir()
    _refused(["benchmark", "--data", str(small), "--max-rows", "10", "--out", "b"], work,
             "--max-rows")  # fmt: skip
    _refused(["benchmark", "--data", str(small), "--max-rows", "0", "--out", "b"], work,
             "--max-rows must be a whole number")  # fmt: skip


@pytest.mark.parametrize("design", ["sobol", "lhs"])
def test_a_billion_samples_are_refused_by_their_range(tmp_path, design):
    # in-process too: the script's exit code as a shell sees it is tested once, for every
    # kind of user error, in tests/test_entry_points.py
    with contextlib.chdir(tmp_path), CliRunner().isolation() as (_, err, _):
        code = run_cli(["collect", "--design", design, "--samples", "1000000000", "--no-progress"])
        stderr = err.getvalue().decode()
    assert code == 2
    (line,) = stderr.strip().splitlines()
    assert "--samples" in line and "100000" in line
    assert list(tmp_path.iterdir()) == []
