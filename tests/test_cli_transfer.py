"""The ``identify`` and ``validate`` commands, end to end on a one-segment robot."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from continuumlab.cli import app
from continuumlab.controllers.transfer_function_files import TransferFunctionsFile
from continuumlab.errors import ContinuumLabError

RUNNER = CliRunner()
PAPER_TERMS = ["1", "alpha", "beta", "alpha^2", "alpha*beta", "beta^2"]


def cli(*args: object) -> tuple[int, str, str]:
    """Exit code, stdout, stderr, with ContinuumLabError mapped as ``main()`` maps it."""
    result = RUNNER.invoke(app, [str(a) for a in args])
    exc = result.exception
    if isinstance(exc, ContinuumLabError):
        return 2, result.stdout, f"error: {exc}\n"
    if exc is not None and not isinstance(exc, SystemExit):
        raise AssertionError(f"crashed: {type(exc).__name__}: {exc}") from exc
    return result.exit_code, result.stdout, result.stderr


def ok(out: tuple[int, str, str]) -> str:
    assert out[0] == 0, f"exit {out[0]}\n{out[1]}\n{out[2]}"
    return out[1]


def user_error(out: tuple[int, str, str], *needles: str) -> None:
    code, stdout, stderr = out
    assert code == 2, f"exit {code}\n{stdout}\n{stderr}"
    lines = stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), stderr
    assert "Traceback" not in stdout + stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("transfer")
    data = root / "d.parquet"
    ok(cli("collect", "--segments", "1", "--step", "10", "--limit", "20", "--repeats", "2",
           "--no-progress", "--out", data))  # fmt: skip
    ok(cli("benchmark", "--data", data, "--models", "Ridge,SVR", "--folds", "2",
           "--no-figures", "--out", root / "B"))  # fmt: skip
    return {"root": root, "data": data, "models": root / "B" / "models"}


@pytest.fixture(scope="module")
def identified(pipeline) -> Path:
    out = pipeline["root"] / "I"
    stdout = ok(cli("identify", "--data", pipeline["data"], "--models", pipeline["models"],
                    "--grid-step", "4", "--out", out))  # fmt: skip
    assert "poly2:SVR" in stdout
    return out


def test_identify_writes_the_documented_folder(identified, pipeline):
    doc = TransferFunctionsFile.load(identified)
    assert doc.terms == PAPER_TERMS
    assert list(doc.functions)[:1] == ["poly2:direct"]
    assert {"poly2:Ridge", "poly2:SVR", "compact:Ridge", "compact:SVR"} <= set(doc.functions)
    assert all(entry.name == key for key, entry in doc.functions.items())
    direct = doc.functions["poly2:direct"]
    assert direct.fidelity_r2 is None and direct.test_mse is not None and direct.test_mse > 0
    svr_r2 = doc.functions["poly2:SVR"].fidelity_r2
    assert svr_r2 is not None and 0.9 < svr_r2 <= 1.0
    for key in ("equations.md", "equations.tex", "c/poly2_direct.h", "c/poly2_SVR.h"):
        assert (identified / key).is_file(), key
    for stem in ("surfaces_baseline", "surfaces_best", "surfaces_difference", "test_mse"):
        for suffix in (".png", ".svg"):
            assert (identified / "figures" / f"{stem}{suffix}").stat().st_size > 1000
    # the held-out targets are the benchmark's: same test rows, same noise floor
    board = json.loads((pipeline["models"].parent / "leaderboard.json").read_text())
    assert doc.noise_floor_mse == pytest.approx(board["noise_floor_mse"], rel=1e-9)
    kept = doc.model_extra or {}  # the identification's free-form facts
    assert kept["split"]["n_test"] == board["n_test"]
    split = pd.read_csv(pipeline["models"].parent / "split.csv")
    assert kept["split"]["n_train"] == int((split["part"] == "train").sum())


def test_identify_refuses_models_without_the_benchmarks_split(pipeline, tmp_path):
    import shutil

    bench = tmp_path / "B"
    shutil.copytree(pipeline["models"].parent, bench)
    (bench / "split.csv").unlink()
    user_error(cli("identify", "--data", pipeline["data"], "--models", bench / "models",
                   "--out", tmp_path / "I"), "split")  # fmt: skip
    assert not (tmp_path / "I").exists()


def test_validate_writes_closed_loop_json_and_figures(identified, pipeline):
    out = pipeline["root"] / "V"
    stdout = ok(cli("validate", "--tf", identified / "transfer_functions.json",
                    "--models", pipeline["models"], "--segments", "1", "--random", "6",
                    "--draws", "2", "--refine", "1", "--out", out))  # fmt: skip
    assert "best:" in stdout
    doc = json.loads((out / "closed_loop.json").read_text())
    names = [c["name"] for c in doc["controllers"]]
    assert names[0] == "baseline"
    tf_doc = TransferFunctionsFile.load(identified)
    assert set(tf_doc.compacts or {}) == {"Ridge", "SVR"}
    assert {"poly2:direct", "poly2:SVR", "compact:SVR", "compact:Ridge", "Ridge", "SVR"} <= set(
        names
    )
    keys = {"name", "rms_error_deg", "rms_ci95_low_deg", "operations_per_command", "load_average"}
    assert all(keys <= set(c) for c in doc["controllers"])
    assert doc["best"] in names and doc["compact"] == f"compact:{doc['best_model']}"
    assert all(c["n_targets"] == 12 and c["n_draws"] == 2 for c in doc["controllers"])
    # the unseen targets keep away from every target the benchmark trained on
    frame = pd.read_csv(out / "per_target.csv")
    assert len(frame) == len(names) * (38 + 12)
    unseen = frame[frame["set"].str.startswith("unseen")][["target_alpha", "target_beta"]]
    training = pd.DataFrame((tf_doc.model_extra or {})["training_targets_deg"]).to_numpy()
    gaps = ((unseen.to_numpy()[:, None, :] - training[None]) ** 2).sum(axis=2) ** 0.5
    assert gaps.min() >= 0.5
    for stem in ("before_after", "error_vs_angle", "error_vs_bend", "errors", "refinement"):
        assert (out / "figures" / f"{stem}.png").stat().st_size > 1000


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda d: d.update(terms=PAPER_TERMS[:5]), "6 coefficients for 5 terms"),
        (lambda d: d.update(terms=["1", "alpha", "beta", "alpha^2", "alpha*gamma", "beta^2"]),
         "'gamma'"),
        (lambda d: d.update(functions=[]), "'functions'"),
    ],
)  # fmt: skip
def test_validate_bad_transfer_function_file_is_exit_2(identified, tmp_path, edit, needle):
    doc = json.loads((identified / "transfer_functions.json").read_text())
    edit(doc)
    bad = tmp_path / "tf.json"
    bad.write_text(json.dumps(doc))
    user_error(cli("validate", "--tf", bad, "--segments", "1", "--out", tmp_path / "V"), needle)
    assert not (tmp_path / "V").exists()


def test_validate_scores_a_users_targets(identified, pipeline, tmp_path):
    targets = tmp_path / "targets.csv"
    pd.DataFrame({"alpha": [3.0, -7.5, 12.0], "beta": [1.0, 4.0, -9.0]}).to_csv(targets)
    out = tmp_path / "V"
    # the scores, not the figures (test_validate_writes_closed_loop_json_and_figures)
    ok(cli("validate", "--tf", identified, "--segments", "1", "--refine", "0",
           "--data", targets, "--no-figures", "--out", out))  # fmt: skip
    doc = json.loads((out / "closed_loop.json").read_text())
    assert {c["n_targets"] for c in doc["controllers"]} == {3}
    frame = pd.read_csv(out / "per_target.csv")
    mine = frame[(frame["set"] == "your targets") & (frame["controller"] == "baseline")]
    assert sorted(mine["target_alpha"]) == [-7.5, 3.0, 12.0]
    bad = tmp_path / "bad.csv"
    pd.DataFrame({"yaw": [1.0]}).to_csv(bad)
    user_error(cli("validate", "--tf", identified, "--segments", "1", "--data", bad,
                   "--out", tmp_path / "W"), "needs columns alpha, beta")  # fmt: skip


def test_validate_not_json_and_missing_file(tmp_path):
    bad = tmp_path / "tf.json"
    bad.write_text("{oops")
    user_error(cli("validate", "--tf", bad, "--out", tmp_path / "V"), "not valid JSON")
    user_error(cli("validate", "--tf", tmp_path / "none.json", "--out", tmp_path / "V"),
               "no such file")  # fmt: skip


def test_identify_bad_options_are_exit_2(pipeline, tmp_path):
    user_error(cli("identify", "--data", pipeline["data"], "--models", pipeline["models"],
                   "--degree", "two", "--out", tmp_path / "I"), "--degree")  # fmt: skip
    user_error(cli("identify", "--data", pipeline["data"], "--models", tmp_path / "nowhere",
                   "--out", tmp_path / "I"), "--models")  # fmt: skip
    user_error(cli("identify", "--data", tmp_path / "none.parquet", "--models",
                   pipeline["models"], "--out", tmp_path / "I"), "--data")  # fmt: skip
    assert not (tmp_path / "I").exists()
