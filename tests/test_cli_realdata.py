"""The command line on a real robot's own CSV (issue 9): groups, order, units, both directions."""

from __future__ import annotations

import json
import re

import numpy as np
import pandas as pd
import pytest

from realdata import tracker_repeats
from test_cli import cli

pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")


@pytest.fixture
def own_csv(tmp_path):
    """Measured yaw/pitch (0.01 deg tracker noise) and commanded cables, 5 readings a pose."""
    frame, pose = tracker_repeats(n_poses=30, output_noise=0.02)
    frame["pose"] = pose
    frame["run"] = np.tile(np.arange(5), 30)
    frame["t"] = np.repeat(np.arange(30), 5) * 0.5
    path = tmp_path / "robot.csv"
    frame.to_csv(path, index=False)
    return path


def test_inspect_shows_the_repeats_it_found_and_the_tolerance(own_csv):
    done = cli("inspect", own_csv, "--inputs", "yaw,pitch", "--outputs", "c1,c2,c3")
    assert done.exit_code == 0, done.stderr
    assert "inputs within an estimated tolerance" in done.stdout
    assert "repeat tolerance (estimated)" in done.stdout and "deg" in done.stdout
    named = cli(
        "inspect",
        own_csv,
        "--inputs",
        "yaw,pitch",
        "--outputs",
        "c1,c2,c3",
        "--groups",
        "pose",
        "--order",
        "run,t",
        "--output-units",
        "mm",
    )
    assert named.exit_code == 0, named.stderr
    assert "column 'pose'" in named.stdout and "yes (run, t)" in named.stdout
    assert "range c1 (mm)" in named.stdout


def test_benchmark_both_directions_with_the_users_units(own_csv, tmp_path):
    inverse = cli(
        "benchmark",
        "--data",
        own_csv,
        "--out",
        tmp_path / "inv",
        "--inputs",
        "yaw,pitch",
        "--outputs",
        "c1,c2,c3",
        "--output-units",
        "mm",
        "--groups",
        "pose",
        "--order",
        "run,t",
        "--models",
        "Ridge,RNN",
        "--folds",
        "2",
        "--no-figures",
    )
    assert inverse.exit_code == 0, inverse.stderr
    doc = json.loads((tmp_path / "inv" / "leaderboard.json").read_text())
    assert doc["units"] == {"yaw": "deg", "pitch": "deg", "c1": "mm", "c2": "mm", "c3": "mm"}
    assert doc["grouping"] == "column 'pose'" and set(doc["skipped"]) == set()
    forward = cli(
        "benchmark",
        "--data",
        own_csv,
        "--out",
        tmp_path / "fwd",
        "--direction",
        "forward",
        "--inputs",
        "c1,c2,c3",
        "--outputs",
        "yaw,pitch",
        "--input-units",
        "mm",
        "--models",
        "Ridge",
        "--folds",
        "2",
    )
    assert forward.exit_code == 0, forward.stderr
    doc = json.loads((tmp_path / "fwd" / "leaderboard.json").read_text())
    assert doc["inputs"] == ["c1", "c2", "c3"] and doc["units"]["yaw"] == "deg"
    assert "MSE in deg²" in forward.stdout
    assert (tmp_path / "fwd" / "figures" / "predictions_Ridge.png").is_file()


def test_benchmark_refuses_a_leaking_split_when_asked(own_csv, tmp_path):
    done = cli(
        "benchmark",
        "--data",
        own_csv,
        "--out",
        tmp_path / "o",
        "--inputs",
        "yaw,pitch",
        "--outputs",
        "c1,c2,c3",
        "--groups",
        "t_not_there",
        "--models",
        "Ridge",
    )
    assert done.exit_code == 2 and "t_not_there" in done.stderr
    bad = cli("benchmark", "--data", own_csv, "--out", tmp_path / "o", "--on-leak", "maybe")
    assert bad.exit_code == 2 and "--on-leak" in bad.stderr
    assert "'group', 'refuse', 'warn'" in bad.stderr  # the choices, as --help lists them


# --- issue 13: bad data files and column choices, as the user meets them on the command line


def _law_csv(path, l_value=None, n_poses=12, readings=4):
    """(alpha, beta) -> the paper's tendon law, 4 readings a pose; L columns = l_value if given."""
    rng = np.random.default_rng(1)
    t = np.repeat(rng.uniform(-40, 40, (n_poses, 2)), readings, axis=0)
    a, b = t.T
    law = np.c_[a / 1.5, b / 1.732 - a / 3, -b / 1.732 - a / 3]
    L = law + rng.normal(0, 0.02, law.shape) if l_value is None else np.full(law.shape, l_value)
    frame = pd.DataFrame({"alpha": a, "beta": b, "L1": L[:, 0], "L2": L[:, 1], "L3": L[:, 2]})
    frame["target_id"] = np.repeat(np.arange(n_poses), readings)
    frame["step"] = np.arange(len(frame))
    frame.to_csv(path, index=False)
    return path


@pytest.mark.parametrize("command", ["inspect", "benchmark"])
def test_all_1e308_columns_are_refused_naming_the_column(tmp_path, command):
    path = _law_csv(tmp_path / "huge.csv", l_value=1e308)
    args = [path]
    if command == "benchmark":
        args = ["--data", path, "--out", tmp_path / "o", "--models", "Ridge"]
    done = cli(command, *args)
    assert done.exit_code == 2
    line = done.stderr.strip()
    assert "\n" not in line and "column 'L1'" in line and "beyond ±1e+38" in line
    assert "e+308" in line and len(line) < 300  # no 300-digit number anywhere
    assert not (tmp_path / "o").exists()


def test_values_at_the_limit_still_inspect_with_short_ranges(tmp_path):
    done = cli("inspect", _law_csv(tmp_path / "edge.csv", l_value=1e38))
    assert done.exit_code == 0, done.stderr
    assert "1e+38" in done.stdout and not re.search(r"\d{20}", done.stdout)


@pytest.mark.parametrize(
    "command", [["inspect"], ["benchmark", "--data"], ["identify", "--models", "m", "--data"]]
)
def test_a_folder_given_as_data_is_called_a_folder(tmp_path, command):
    done = (
        cli(*command, tmp_path, "--out", tmp_path / "o")
        if command != ["inspect"]
        else cli("inspect", tmp_path)
    )
    assert done.exit_code == 2 and "is a folder" in done.stderr, done.stderr


@pytest.mark.parametrize(
    "options, match",
    [
        (["--inputs", "target_id,step"], "'target_id', 'step' cannot be model inputs"),
        (["--outputs", "converged"], "'converged' cannot be model inputs or outputs"),
        (["--inputs", ""], "--inputs takes comma-separated names"),
        (["--outputs", " , "], "--outputs takes comma-separated names"),
        (["--inputs", "alpha,alpha"], "--inputs names a column twice"),
        (["--inputs", "alpha", "--outputs", "alpha"], "are inputs and outputs"),
    ],
)
@pytest.mark.parametrize("command", ["inspect", "benchmark"])
def test_column_choices_that_make_no_model_are_refused_before_any_work(
    tmp_path, command, options, match
):
    path = _law_csv(tmp_path / "d.csv")
    args = [path] if command == "inspect" else ["--data", path, "--out", tmp_path / "o"]
    done = cli(command, *args, *options)
    assert done.exit_code == 2 and match in done.stderr, done.stderr
    assert not (tmp_path / "o").exists()


def test_empty_datasets_say_empty_not_unreachable(tmp_path):
    header = tmp_path / "header.csv"
    header.write_text("alpha,beta,L1,L2,L3\n")
    done = cli("benchmark", "--data", header, "--out", tmp_path / "o")
    assert done.exit_code == 2 and "only a header line, no data rows" in done.stderr
    from continuumlab.data.dataset import Dataset

    ds = Dataset.from_csv(_law_csv(tmp_path / "d.csv"))
    Dataset(ds.frame.iloc[:0], ds.meta).save(tmp_path / "empty.parquet")
    for command in (["inspect"], ["benchmark", "--out", tmp_path / "o", "--data"]):
        done = cli(*command, tmp_path / "empty.parquet")
        assert done.exit_code == 2 and "the dataset is empty (0 rows)" in done.stderr
        assert "unreachable" not in done.stderr


def test_inspect_says_whether_the_file_was_verified(tmp_path):
    from continuumlab.data.dataset import Dataset

    path = Dataset.from_csv(_law_csv(tmp_path / "d.csv")).save(tmp_path / "d.parquet")
    done = cli("inspect", path)
    assert done.exit_code == 0 and "content hash verified" in done.stdout
    raw = bytearray(path.read_bytes())
    raw[200:600] = bytes(b ^ 0xFF for b in raw[200:600])  # inside alpha's pages
    path.write_bytes(bytes(raw))
    done = cli("inspect", path)
    assert done.exit_code == 2 and f"{path}: damaged" in done.stderr, done.stderr


def test_inspect_of_an_unreadable_file_is_one_line(tmp_path, monkeypatch):
    path = _law_csv(tmp_path / "d.csv")
    from pathlib import Path

    def denied(*_a, **_k):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(Path, "read_bytes", denied)  # as root, chmod 000 would still read
    done = cli("inspect", path)
    assert done.exit_code == 2 and "cannot read the file (Permission denied)" in done.stderr
