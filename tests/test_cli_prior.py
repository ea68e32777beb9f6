"""benchmark --prior: residual models, the prior ranked beside them, recorded and used again."""

from __future__ import annotations

import json

import numpy as np
import pytest

from continuumlab.cli.app import run_cli
from continuumlab.experiments.loop_result import ClosedLoopResult
from continuumlab.models.zoo import load_model


@pytest.fixture(scope="module")
def prior_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("prior")
    data, bench = tmp / "d.parquet", tmp / "bench"
    # the data come from the prior robot itself: the prior alone is as good as the noise allows
    assert (
        run_cli(
            [
                "collect",
                "--preset",
                "ideal",
                "--segments",
                "1",
                "--step",
                "5",
                "--limit",
                "15",
                "--repeats",
                "3",
                "--no-progress",
                "--out",
                str(data),
            ]
        )
        == 0
    )
    assert run_cli(["benchmark", "--data", str(data), "--out", str(bench), "--models", "Ridge",
                    "--folds", "2", "--no-figures", "--prior", "ideal"]) == 0  # fmt: skip
    return tmp, data, bench


def test_prior_is_ranked_recorded_and_models_are_residuals(prior_run):
    _, _, bench = prior_run
    doc = json.loads((bench / "leaderboard.json").read_text())
    rows = {r["model"]: r for r in doc["models"]}
    assert set(rows) == {"Ridge", "prior:ideal"}
    assert doc["prior"]["name"] == "ideal" and doc["prior"]["schema_version"] == 1
    # reality == prior: its own inverse is within noise of the measurements
    assert rows["prior:ideal"]["mse_ratio_to_noise_floor"] < 2.0
    assert (bench / "prior.json").is_file()
    assert not (bench / "models" / "prior:ideal.skops").exists()
    residual = load_model(bench / "models" / "Ridge.skops")
    # the saved Ridge is the residual: small, not the ±10 mm tendon lengths of the map
    assert np.abs(residual.predict([[10.0, -10.0], [0.0, 12.0]])).max() < 0.5


def test_identify_and_validate_add_the_recorded_prior_back(prior_run, capsys):
    tmp, data, bench = prior_run
    ident, val = tmp / "ident", tmp / "val"
    assert run_cli(["identify", "--data", str(data), "--models", str(bench / "models"),
                    "--out", str(ident), "--grid-step", "5", "--no-figures"]) == 0  # fmt: skip
    tfs = json.loads((ident / "transfer_functions.json").read_text())
    assert "prior:ideal" in json.dumps(tfs)
    assert run_cli(["validate", "--tf", str(ident), "--models", str(bench / "models"),
                    "--out", str(val), "--preset", "ideal", "--segments", "1", "--random", "10",
                    "--draws", "1", "--no-figures"]) == 0  # fmt: skip
    result = ClosedLoopResult.load(val)
    # the ideal robot is the constant-curvature law: its prior is the baseline, exactly
    assert result.score("prior:ideal").rms_error_deg == pytest.approx(
        result.score("baseline").rms_error_deg, rel=1e-6
    )
    # the residual model with its prior added back drives the robot within the noise
    assert result.score("Ridge").rms_error_deg < 0.1
    capsys.readouterr()
    code = run_cli(["validate", "--tf", str(ident), "--models", str(bench / "models"),
                    "--out", str(tmp / "val2"), "--prior", "tensegrity-spine"])  # fmt: skip
    assert code == 2
    assert "residuals of another prior" in capsys.readouterr().err


def test_a_bad_prior_is_one_line(prior_run, capsys):
    tmp, data, _ = prior_run
    code = run_cli(["benchmark", "--data", str(data), "--out", str(tmp / "b2"), "--models",
                    "Ridge", "--prior", str(tmp / "missing.json")])  # fmt: skip
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "neither a preset" in err[0]
    assert not (tmp / "b2").exists()
