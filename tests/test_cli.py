"""End-to-end tests of the ``continuumlab`` command line, used the way a newcomer would.

Most tests drive :data:`continuumlab.cli.app` through Typer's ``CliRunner`` (fast,
in-process). ``CliRunner`` does not go through :func:`continuumlab.cli.main`, which
is what turns a :class:`~continuumlab.errors.ContinuumLabError` into one stderr line
and exit code 2; :func:`cli` below does that same mapping, and the subprocess tests
at the end check the real ``main()`` for both error paths (``fail()`` inside a
command, and a ``ContinuumLabError`` raised by the library).

Inputs are tiny (one or two segments, 3x3 grids, two repeats, two models, two
folds) so the whole file runs in well under a minute on two cores.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from continuumlab.cli import app, segment_counts
from continuumlab.errors import ContinuumLabError

RUNNER = CliRunner()

#: Columns of sweep.csv, in the documented order.
SWEEP_DOC_COLUMNS = ["segments", "axis", "target_deg", "alpha_deg", "beta_deg", "deviation_deg"]
#: Keys every model entry of leaderboard.json carries.
LEADERBOARD_MODEL_KEYS = {
    "model",
    "mse",
    "mae",
    "r2",
    "fit_seconds",
    "predict_us_per_sample",
    "predict_us_single",
    "mse_ratio_to_noise_floor",
}
LEADERBOARD_FILES = ("leaderboard.csv", "leaderboard.md", "leaderboard.tex", "leaderboard.json")


@dataclass
class Outcome:
    """What a user sees: the exit code and the two output streams."""

    exit_code: int
    stdout: str
    stderr: str


def cli(*args: object) -> Outcome:
    """Run ``continuumlab ARGS`` in-process, as the installed script would answer.

    A ``ContinuumLabError`` escaping the command becomes ``error: <message>`` and
    exit 2, exactly what ``main()`` does (checked for real by the subprocess tests).
    Any other exception is a crash the user would see as a traceback: it fails the
    test here with the original exception chained.
    """
    argv = [str(a) for a in args]
    result = RUNNER.invoke(app, argv)
    exc = result.exception
    if isinstance(exc, ContinuumLabError):
        return Outcome(2, result.stdout, f"error: {exc}\n")
    if exc is not None and not isinstance(exc, SystemExit):
        raise AssertionError(
            f"continuumlab {' '.join(argv)} crashed with {type(exc).__name__}: {exc}"
        ) from exc
    return Outcome(result.exit_code, result.stdout, result.stderr)


def assert_ok(out: Outcome) -> None:
    assert out.exit_code == 0, f"exit {out.exit_code}\nstdout:\n{out.stdout}\nstderr:\n{out.stderr}"


def assert_user_error(out: Outcome, *needles: str) -> str:
    """Exit 2, exactly one stderr line starting with 'error:', no traceback; returns it."""
    assert out.exit_code == 2, f"exit {out.exit_code}\nstdout:\n{out.stdout}\nstderr:\n{out.stderr}"
    lines = out.stderr.splitlines()
    assert len(lines) == 1, f"expected one stderr line, got {len(lines)}:\n{out.stderr}"
    line = lines[0]
    assert line.startswith("error: "), line
    assert "Traceback" not in out.stderr + out.stdout
    for needle in needles:
        assert needle in line, f"{needle!r} not in {line!r}"
    return line


def leftovers(folder: Path, stem: str) -> list[str]:
    """Names in ``folder`` that start with ``stem`` or ``.stem`` (atomic_path's temp files)."""
    if not folder.exists():
        return []
    return sorted(p.name for p in folder.iterdir() if p.name.lstrip(".").startswith(stem))


# ---------------------------------------------------------------------------
# test data written at run time
# ---------------------------------------------------------------------------

HEADER = "alpha,beta,L1,L2,L3"


def good_rows(n: int = 12) -> list[str]:
    """``n`` valid data rows with distinct (alpha, beta): ``n`` targets."""
    return [f"{i},{2 * i},{0.5 * i:.3f},{-0.25 * i:.3f},{-0.25 * i:.3f}" for i in range(n)]


def csv_text(rows: list[str], header: str = HEADER) -> str:
    return "\n".join([header, *rows]) + "\n"


def with_row(line: int, row: str) -> str:
    """The good CSV with the data row at editor line ``line`` (header = line 1) replaced."""
    rows = good_rows()
    rows[line - 2] = row
    return csv_text(rows)


@pytest.fixture(scope="module")
def coarse_dataset(tmp_path_factory) -> Path:
    """The brief's collect: one segment, 3x3 grid at ±45°, two repeats."""
    path = tmp_path_factory.mktemp("collect") / "d.parquet"
    out = cli(
        "collect",
        "--segments", "1", "--step", "45", "--limit", "45", "--repeats", "2",
        "--no-progress", "--out", path,
    )  # fmt: skip
    assert_ok(out)
    return path


@pytest.fixture(scope="module")
def benchmark_dataset(tmp_path_factory) -> Path:
    """A 5x5 grid at ±20° that one segment reaches everywhere (its bend limit is 24°)."""
    path = tmp_path_factory.mktemp("bench_data") / "g.parquet"
    out = cli(
        "collect",
        "--segments", "1", "--step", "10", "--limit", "20", "--repeats", "2",
        "--no-progress", "--out", path,
    )  # fmt: skip
    assert_ok(out)
    return path


@pytest.fixture(scope="module")
def benchmark_out(benchmark_dataset, tmp_path_factory) -> tuple[Path, Outcome]:
    out_dir = tmp_path_factory.mktemp("bench") / "B"
    out = cli(
        "benchmark", "--data", benchmark_dataset, "--models", "Ridge,GPR",
        "--folds", "2", "--out", out_dir,
    )  # fmt: skip
    return out_dir, out


# ---------------------------------------------------------------------------
# --help
# ---------------------------------------------------------------------------

COMMANDS = ("export-mjcf", "sweep", "collect", "inspect", "benchmark", "run")


def test_root_help_lists_every_command():
    out = cli("--help")
    assert_ok(out)
    for command in COMMANDS:
        assert command in out.stdout


@pytest.mark.parametrize(
    ("command", "options"),
    [
        ("export-mjcf", ["--output", "--segments", "--preset"]),
        ("sweep", ["--segments", "--step", "--limit", "--hold", "--out", "[deg]"]),
        ("collect", ["--segments", "--design", "--step", "--repeats", "--seed", "--workers",
                     "--out", "--progress"]),
        ("inspect", ["--inputs", "--outputs", "--drop-invalid", "--figures"]),
        ("benchmark", ["--data", "--models", "--folds", "--inputs", "--outputs", "--out",
                       "--seed"]),
        ("run", ["--out", "--segments", "--repeats", "--seed"]),
    ],
)  # fmt: skip
def test_command_help_mentions_key_options(command, options):
    out = cli(command, "--help")
    assert_ok(out)
    for option in options:
        assert option in out.stdout, f"{command} --help does not mention {option}"


def test_importing_the_cli_stays_light():
    """--help must stay fast: the stage modules (MuJoCo, torch, scikit-learn) load lazily."""
    code = (
        "import sys, continuumlab.cli; "
        "print(','.join(m for m in ('mujoco', 'torch', 'sklearn', 'pandas') if m in sys.modules))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True
    )
    assert done.stdout.strip() == ""


# ---------------------------------------------------------------------------
# export-mjcf
# ---------------------------------------------------------------------------


def test_export_mjcf_compiles_in_mujoco(tmp_path):
    import mujoco

    models = {}
    for n in (1, 2):
        path = tmp_path / f"robot{n}.xml"
        out = cli("export-mjcf", "--segments", n, "-o", path)
        assert_ok(out)
        assert str(path) in out.stdout
        models[n] = mujoco.MjModel.from_xml_path(str(path))
    for model in models.values():
        assert model.nu == 3  # one pull actuator per tendon
        # three spatial cables, plus the 12 fixed tendons of each vertebra's bend cone
        assert model.ntendon == 3 + 12 * (model.njnt // 3)
    # every segment has the same vertebrae: twice the segments, twice the joints
    assert models[2].njnt == 2 * models[1].njnt


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--segments", "0"], ["segments", "1 to 8", "0"]),
        (["--segments", "9"], ["segments", "1 to 8", "9"]),
    ],
)
def test_export_mjcf_bad_input_writes_nothing(tmp_path, args, needles):
    target = tmp_path / "new_folder" / "robot.xml"
    out = cli("export-mjcf", *args, "-o", target)
    assert_user_error(out, *needles)
    assert not target.parent.exists()


# ---------------------------------------------------------------------------
# sweep
# ---------------------------------------------------------------------------


def test_sweep_writes_documented_csv_and_figures(tmp_path):
    out_dir = tmp_path / "D"
    # the space-separated list form from the README: --segments 1 2
    out = cli(
        "sweep", "--segments", "1", "2", "--step", "45", "--limit", "45", "--hold", "0.5",
        "--out", out_dir,
    )  # fmt: skip
    assert_ok(out)
    frame = pd.read_csv(out_dir / "sweep.csv")
    assert list(frame.columns[: len(SWEEP_DOC_COLUMNS)]) == SWEEP_DOC_COLUMNS
    # 2 robots x 2 axes x 3 targets (-45, 0, 45)
    assert len(frame) == 12
    assert sorted(frame["segments"].unique()) == [1, 2]
    for (_, axis), group in frame.groupby(["segments", "axis"]):
        assert axis in ("yaw", "pitch")
        assert sorted(group["target_deg"]) == [-45.0, 0.0, 45.0]
    # deviation = reached - desired along the swept axis (yaw -> alpha, pitch -> beta)
    yaw = frame["axis"] == "yaw"
    reached = np.where(yaw, frame["alpha_deg"], frame["beta_deg"])
    np.testing.assert_allclose(frame["deviation_deg"], reached - frame["target_deg"], atol=2e-4)
    for name in ("motion_N1.png", "motion_N2.png", "deviations.png"):
        png = out_dir / name
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
        assert png.stat().st_size > 10_000, f"{name} looks empty"


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--segments", "x"], ["--segments", "'x'"]),
        (["--segments", "1", "x"], ["--segments", "'x'"]),
        (["--segments", "1", "--step", "7"], ["step", "7"]),
        (["--segments", "1", "--step", "0"], ["step"]),
        (["--segments", "0", "--step", "45", "--limit", "45"], ["segments", "1 to 8"]),
        (["--segments", "1", "--step", "45", "--limit", "45", "--hold", "0"], ["hold"]),
    ],
)
def test_sweep_bad_input_writes_nothing(tmp_path, args, needles):
    out_dir = tmp_path / "D"
    out = cli("sweep", *args, "--out", out_dir)
    assert_user_error(out, *needles)
    assert not out_dir.exists()


def test_segment_counts_accepts_spaces_and_commas():
    # Click hands the first value to the option and the rest as extra arguments.
    assert segment_counts(["1"], ["2", "3"]) == [1, 2, 3]
    assert segment_counts(["1,2,3,4"], []) == [1, 2, 3, 4]


# ---------------------------------------------------------------------------
# collect and inspect
# ---------------------------------------------------------------------------


def test_collect_writes_parquet_with_every_target_and_repeat(coarse_dataset):
    frame = pd.read_parquet(coarse_dataset)
    # 3 x 3 grid targets, 2 repeats each; unreachable targets are kept, not dropped
    assert len(frame) == 18
    assert frame["target_id"].nunique() == 9
    assert frame.groupby("target_id")["repeat"].apply(lambda r: sorted(r) == [0, 1]).all()
    assert sorted(set(frame["target_alpha"])) == [-45.0, 0.0, 45.0]
    assert not Path(str(coarse_dataset) + ".partial").exists()  # checkpoint removed


def test_inspect_prints_rows_targets_and_noise_floor(coarse_dataset):
    out = cli("inspect", coarse_dataset)
    assert_ok(out)
    text = out.stdout
    lines = {line.split("│")[1].strip(): line for line in text.splitlines() if "│" in line}
    assert lines["rows"].split("│")[2].strip() == "18"
    assert lines["targets"].split("│")[2].strip() == "9"
    floor = [key for key in lines if key.startswith("noise floor")]
    assert floor, text
    value = float(lines[floor[0]].split("│")[2].split()[0])
    assert value > 0  # two repeats with measurement noise: a positive floor
    # a one-segment robot (24° bend limit) cannot reach ±45°: listed, not hidden
    assert "unreachable targets" in text


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--out", "{tmp}/x.csv"], ["x.csv", ".parquet"]),
        (["--repeats", "0", "--out", "{tmp}/x.parquet"], ["repeats", "0"]),
        (["--workers", "0", "--out", "{tmp}/x.parquet"], ["workers", "0"]),
        (["--segments", "0", "--out", "{tmp}/x.parquet"], ["segments", "1 to 8"]),
    ],
)
def test_collect_bad_input_writes_nothing(tmp_path, args, needles):
    args = [a.format(tmp=tmp_path) for a in args]
    base = ["--step", "45", "--limit", "45", "--no-progress"]
    if "--segments" not in args:
        base += ["--segments", "1"]
    out = cli("collect", *base, *args)
    assert_user_error(out, *needles)
    assert leftovers(tmp_path, "x.") == []  # neither the file, a temp file, nor a checkpoint


MALFORMED = {
    "missing_column": (
        csv_text([r.rsplit(",", 1)[0] for r in good_rows()], header="alpha,beta,L1,L2"),
        ["missing", "'L3'"],
    ),
    "non_numeric": (with_row(4, "2,4,abc,-0.5,-0.5"), ["line 4", "'L1'", "'abc'"]),
    "nan_row": (with_row(5, "nan,6,1.5,-0.75,-0.75"), ["line 5", "'alpha'", "NaN"]),
    "infinite": (with_row(3, "1,2,inf,-0.25,-0.25"), ["line 3", "'L1'", "infinite"]),
    "empty_file": ("", ["empty"]),
    "header_only": (HEADER + "\n", ["header", "no data rows"]),
    "binary_junk": (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\x00\x01", ["binary"]),
    "not_utf8": (HEADER.encode() + b"\n\xff\xfe,1,2,3,4\n", ["UTF-8", "line 2"]),
    "ragged_row": (with_row(6, "4,8,2.0,-1.0,-1.0,99"), ["line 6", "6 field(s)", "5"]),
    "duplicated_column": (csv_text(good_rows(), header="alpha,beta,L1,L1,L3"), ["duplicated"]),
    "too_few_rows": (csv_text(good_rows(4)), ["4 valid row(s)", "at least 10"]),
}


@pytest.mark.parametrize("kind", sorted(MALFORMED))
def test_inspect_malformed_csv_names_the_problem(tmp_path, kind):
    content, needles = MALFORMED[kind]
    path = tmp_path / f"{kind}.csv"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    out = cli("inspect", path)
    assert_user_error(out, path.name, *needles)
    assert out.stdout == ""  # no summary of a file that failed


def test_inspect_drop_invalid_says_how_many(tmp_path):
    path = tmp_path / "one_bad.csv"
    path.write_text(with_row(4, "2,4,abc,-0.5,-0.5"))
    assert_user_error(cli("inspect", path), "--drop-invalid")  # refuses without the flag
    out = cli("inspect", "--drop-invalid", path)
    assert_ok(out)
    assert "dropped 1 invalid row" in out.stderr
    lines = {line.split("│")[1].strip(): line for line in out.stdout.splitlines() if "│" in line}
    assert lines["rows"].split("│")[2].strip() == "11"  # 12 rows, one dropped


def test_inspect_user_csv_with_custom_columns(tmp_path):
    path = tmp_path / "mine.csv"
    path.write_text(csv_text(good_rows(), header="yaw,pitch,a,b,c"))
    assert_user_error(cli("inspect", path), "'alpha'", "'yaw'")  # default names absent
    out = cli("inspect", path, "--inputs", "yaw,pitch", "--outputs", "a,b,c")
    assert_ok(out)
    assert "range yaw" in out.stdout and "range c" in out.stdout
    # the repeated form reads the same columns
    again = cli("inspect", path, "--inputs", "yaw", "--inputs", "pitch",
                "--outputs", "a", "--outputs", "b", "--outputs", "c")  # fmt: skip
    assert_ok(again)
    assert again.stdout == out.stdout


def test_inspect_missing_file(tmp_path):
    assert_user_error(cli("inspect", tmp_path / "nothere.parquet"), "nothere.parquet", "no such")


def test_inspect_damaged_parquet(tmp_path):
    path = tmp_path / "junk.parquet"
    path.write_bytes(b"PAR1 this is not really parquet")
    assert_user_error(cli("inspect", path), "junk.parquet", "Parquet")


# ---------------------------------------------------------------------------
# benchmark
# ---------------------------------------------------------------------------


def test_benchmark_writes_leaderboard_files(benchmark_out):
    out_dir, out = benchmark_out
    assert_ok(out)
    for name in LEADERBOARD_FILES:
        assert (out_dir / name).stat().st_size > 0, name
    doc = json.loads((out_dir / "leaderboard.json").read_text())
    floor = doc["noise_floor_mse"]
    assert floor is None or isinstance(floor, float)
    assert floor is not None and floor > 0  # the data has two repeats per target
    assert [m["model"] for m in doc["models"]] in (["Ridge", "GPR"], ["GPR", "Ridge"])
    for entry in doc["models"]:
        assert LEADERBOARD_MODEL_KEYS <= set(entry), LEADERBOARD_MODEL_KEYS - set(entry)
        # overall figures are the mean over the outputs, per-output ones beside them
        per_output = [entry[f"mse_{o}"] for o in ("L1", "L2", "L3")]
        assert entry["mse"] == pytest.approx(np.mean(per_output), rel=1e-9)
        assert entry["mse_ratio_to_noise_floor"] == pytest.approx(entry["mse"] / floor, rel=1e-9)
        assert entry["fit_seconds"] > 0 and entry["predict_us_single"] > 0
    board = pd.read_csv(out_dir / "leaderboard.csv")
    assert sorted(board["model"]) == ["GPR", "Ridge"]
    md = (out_dir / "leaderboard.md").read_text()
    tex = (out_dir / "leaderboard.tex").read_text()
    for name in ("Ridge", "GPR"):
        assert name in md and name in tex
    assert "\\begin{tabular}" in tex
    saved = {p.stem for p in (out_dir / "models").iterdir()}
    assert {"Ridge", "GPR"} <= saved
    assert "Ridge" in out.stdout and "GPR" in out.stdout  # the leaderboard is printed


def test_benchmark_unknown_model_lists_known_and_writes_nothing(benchmark_dataset, tmp_path):
    from continuumlab.models.zoo import MODEL_NAMES

    out_dir = tmp_path / "B"
    out = cli("benchmark", "--data", benchmark_dataset, "--models", "Nope", "--out", out_dir)
    assert_user_error(out, "--models", "Nope", *MODEL_NAMES)
    assert not out_dir.exists()


def test_benchmark_models_come_from_the_zoo_registry(benchmark_dataset, tmp_path, monkeypatch):
    from sklearn.neighbors import KNeighborsRegressor

    from continuumlab.models import zoo

    monkeypatch.setattr(zoo, "_REGISTRY", dict(zoo._REGISTRY))
    zoo.register_model("KNN", lambda seed: KNeighborsRegressor(3), "3 nearest neighbours")
    out_dir = tmp_path / "B"
    out = cli(
        "benchmark", "--data", benchmark_dataset, "--models", "knn,Ridge", "--folds", 2,
        "--no-figures", "--out", out_dir,
    )  # fmt: skip
    assert out.exit_code == 0, out.stderr
    models = {m["model"] for m in json.loads((out_dir / "leaderboard.json").read_text())["models"]}
    assert models == {"KNN", "Ridge"}


@pytest.mark.parametrize(
    ("args", "needles"),
    [
        (["--folds", "1"], ["--folds", ">= 2", "1"]),
        (["--test-size", "1.5"], ["--test-size", "1.5"]),
        (["--inputs", "yaw,pitch"], ["'yaw'", "'pitch'"]),
        (["--inputs", "alpha,alpha"], ["--inputs", "twice"]),
    ],
)
def test_benchmark_bad_options_write_nothing(benchmark_dataset, tmp_path, args, needles):
    out_dir = tmp_path / "B"
    out = cli(
        "benchmark", "--data", benchmark_dataset, "--models", "Ridge", *args, "--out", out_dir
    )
    assert_user_error(out, *needles)
    assert not out_dir.exists()


def test_benchmark_bad_data_writes_nothing(coarse_dataset, tmp_path):
    out_dir = tmp_path / "B"
    missing = tmp_path / "nothere.parquet"
    assert_user_error(
        cli("benchmark", "--data", missing, "--models", "Ridge", "--out", out_dir),
        "--data",
        "no such file",
    )
    # the coarse dataset reaches a single target: too little to split by target
    assert_user_error(
        cli("benchmark", "--data", coarse_dataset, "--models", "Ridge", "--folds", "2",
            "--out", out_dir),
        "too little data",
    )  # fmt: skip
    bad = tmp_path / "bad.csv"
    bad.write_text(with_row(4, "2,4,abc,-0.5,-0.5"))
    assert_user_error(
        cli("benchmark", "--data", bad, "--models", "Ridge", "--out", out_dir), "line 4", "'L1'"
    )
    assert not out_dir.exists()


def test_benchmark_user_csv_with_custom_columns(tmp_path):
    """A user's own file: yaw/pitch -> a/b/c, a known linear map, known noise."""
    rng = np.random.default_rng(0)
    sigma = 0.05  # mm, the encoder noise of this made-up robot
    grid = np.array([-30.0, -10.0, 10.0, 30.0])
    yaw, pitch = (g.ravel() for g in np.meshgrid(grid, grid, indexing="ij"))
    yaw, pitch = np.repeat(yaw, 2), np.repeat(pitch, 2)  # two measurements per target
    exact = np.column_stack([0.6 * yaw, -0.3 * yaw + 0.5 * pitch, -0.3 * yaw - 0.5 * pitch])
    measured = exact + rng.normal(0.0, sigma, exact.shape)
    frame = pd.DataFrame({"yaw": yaw, "pitch": pitch, "a": measured[:, 0]})
    frame["b"], frame["c"] = measured[:, 1], measured[:, 2]
    frame["operator"] = "me"  # an extra column a real file may carry: ignored
    data = tmp_path / "mine.csv"
    frame.to_csv(data, index=False, float_format="%.17g")
    out_dir = tmp_path / "B"
    out = cli(
        "benchmark", "--data", data, "--inputs", "yaw,pitch", "--outputs", "a,b,c",
        "--models", "Ridge", "--folds", "2", "--out", out_dir, "--no-figures",
    )  # fmt: skip
    assert_ok(out)
    doc = json.loads((out_dir / "leaderboard.json").read_text())
    assert doc["inputs"] == ["yaw", "pitch"] and doc["outputs"] == ["a", "b", "c"]
    assert doc["n_targets"] == 16  # rows with identical inputs are repeats of one target
    # the floor from 16 pairs of repeats, and a linear model on a linear map, both near σ²
    assert 0.4 * sigma**2 < doc["noise_floor_mse"] < 2.5 * sigma**2
    (ridge,) = doc["models"]
    assert ridge["mse"] < 3 * sigma**2
    assert {"mse_a", "mse_b", "mse_c"} <= set(pd.read_csv(out_dir / "leaderboard.csv").columns)


# ---------------------------------------------------------------------------
# Click's own usage errors (wrong type, missing option, extra argument)
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["export-mjcf", "--segments", "x", "-o", "robot.xml"], "--segments"),
        (["collect", "--segments", "1", "2"], "unexpected extra argument"),
        (["benchmark", "--data", "d.parquet"], "--out"),
        (["inspect"], "Missing argument"),
        (["nope"], "No such command"),
        # a value outside the declared choices, which --help lists
        (["export-mjcf", "--preset", "nope", "-o", "r.xml"], "'nope' is not one of"),
        (["collect", "--design", "nope", "--out", "x.parquet"], "'nope' is not one of 'grid'"),
    ],
)
def test_usage_errors_exit_2_without_traceback(tmp_path, monkeypatch, args, needle):
    """Click prints its usage block (several lines) and 'Error: ...'; never a traceback."""
    monkeypatch.chdir(tmp_path)
    out = cli(*args)
    assert out.exit_code == 2
    assert "Traceback" not in out.stderr + out.stdout
    assert out.stderr.splitlines()[-1].startswith("Error:")
    assert needle in out.stderr
    assert list(tmp_path.iterdir()) == []


# ---------------------------------------------------------------------------
# the real script: main() maps errors to one line and exit code 2
# ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        # ContinuumLabError raised by the library, mapped by main()
        (["inspect", "bad.csv"], "line 4"),
        (["export-mjcf", "--segments", "0", "-o", "robot.xml"], "1 to 8"),
        # fail() inside the command: typer.Exit(2) after one line
        (["sweep", "--segments", "x", "--out", "D"], "--segments"),
        # a value outside an option's declared choices: Click's usage error, one line
        (["collect", "--design", "spiral", "-o", "d.parquet"], "'grid', 'sobol', 'lhs'"),
    ],
)
def test_script_exit_code_and_one_line_stderr(tmp_path, args, needle):
    (tmp_path / "bad.csv").write_text(with_row(4, "2,4,abc,-0.5,-0.5"))
    done = subprocess.run(
        [sys.executable, "-m", "continuumlab.cli", *args],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode == 2, done.stderr
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("error: ") and needle in lines[0]
    assert "Traceback" not in done.stderr + done.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv"]  # nothing written


# ---------------------------------------------------------------------------
# output paths that cannot be written, and error advice that must be followable
# ---------------------------------------------------------------------------


def test_export_mjcf_onto_a_folder_is_a_clear_error(tmp_path):
    folder = tmp_path / "robot.xml"
    folder.mkdir()
    assert_user_error(cli("export-mjcf", "--segments", "1", "-o", folder), "robot.xml")
    assert list(folder.iterdir()) == []


def test_benchmark_out_onto_a_file_is_a_clear_error(benchmark_dataset, tmp_path):
    target = tmp_path / "B"
    target.write_text("my notes\n")
    out = cli(
        "benchmark", "--data", benchmark_dataset, "--models", "Ridge", "--folds", "2",
        "--out", target, "--no-figures",
    )  # fmt: skip
    assert_user_error(out, str(target))
    assert target.read_text() == "my notes\n"


def test_benchmark_error_advice_can_be_followed(tmp_path):
    bad = tmp_path / "one_bad.csv"
    bad.write_text(with_row(4, "2,4,abc,-0.5,-0.5"))
    out_dir = tmp_path / "B"
    line = assert_user_error(cli("benchmark", "--data", bad, "--models", "Ridge", "--out", out_dir))
    # Either the advice is not given, or following it works.
    assert "--drop-invalid" not in line or (
        cli(
            "benchmark", "--data", bad, "--models", "Ridge", "--folds", "2", "--out", out_dir,
            "--no-figures", "--drop-invalid",
        ).exit_code == 0
    )  # fmt: skip


def test_benchmark_empty_model_name_message_talks_about_models(benchmark_dataset, tmp_path):
    out_dir = tmp_path / "B"
    out = cli("benchmark", "--data", benchmark_dataset, "--models", "Ridge,,GPR", "--out", out_dir)
    line = assert_user_error(out, "--models")
    assert "column" not in line and "alpha,beta" not in line
    assert not out_dir.exists()


# ---------------------------------------------------------------------------
# design files: `design` writes one, `--robot` reads it
# ---------------------------------------------------------------------------


def test_design_file_drives_the_robot_of_every_command(tmp_path):
    import mujoco

    path = tmp_path / "robot.json"
    out = cli("design", "--segments", "2", "-o", path)
    assert out.exit_code == 0, out.stderr
    params = json.loads(path.read_text())
    assert params["segments"] == 2 and params["tendon_radius_mm"] == 38.2
    params["vertebrae_per_segment"] = 3
    path.write_text(json.dumps(params))
    xml = tmp_path / "r.xml"
    assert cli("export-mjcf", "--robot", path, "-o", xml).exit_code == 0
    model = mujoco.MjModel.from_xml_path(str(xml))
    # 2 segments x 3 vertebrae, three hinges each: the file, not the preset, decided
    assert model.njnt == 2 * 3 * 3
    # --segments still overrides the file's N
    assert cli("export-mjcf", "--robot", path, "--segments", "1", "-o", xml).exit_code == 0
    assert mujoco.MjModel.from_xml_path(str(xml)).njnt == 1 * 3 * 3


@pytest.mark.parametrize(
    ("text", "needle"),
    [('{"segments": 2,}', "not valid JSON at line 1"), ('{"colour": 1}', "unknown design")],
)
def test_bad_design_file_is_one_line_and_writes_nothing(tmp_path, text, needle):
    path = tmp_path / "robot.json"
    path.write_text(text)
    out_dir = tmp_path / "sweep"
    assert_user_error(cli("sweep", "--robot", path, "--out", out_dir), "robot.json", needle)
    assert not out_dir.exists()
