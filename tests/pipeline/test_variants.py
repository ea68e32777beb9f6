"""The design sweep inside ``continuumlab run``: ``[variants] vary`` / ``--vary``.

One small sweep (N = 1 and N = 2, a 20° grid to ±40°, two repeats, Ridge) is run
once for the module; the checks compare it with what is known without the
pipeline: the bend limit of 24° per segment bounds what N = 1 reaches, each
variant's dataset equals a direct collection on that robot, and the summary's
model figures equal that variant's own leaderboard.
"""

from __future__ import annotations

import json
import re
import tomllib

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from continuumlab.cli import app
from continuumlab.collection.collect import collect
from continuumlab.data.dataset import Dataset
from continuumlab.errors import DesignError
from continuumlab.pipeline.config import default_toml, resolve
from continuumlab.pipeline.runner import run_pipeline
from continuumlab.pipeline.stage import collection_noise, target_design
from continuumlab.pipeline.stages import default_stages
from continuumlab.robot.design import RobotDesign
from continuumlab.robot.simulator import Simulator

OVERRIDES = {
    "robot": {"segments": 2},
    "collect": {"step_deg": 20.0, "limit_deg": 40.0, "repeats": 2},
    "benchmark": {"folds": 2},
    "variants": {"vary": ["segments=1,2"], "models": ["Ridge"]},
    "run": {"workers": 1},
}
#: Per segment, the cone bend limit of the default robot [deg].
BEND_LIMIT_DEG = RobotDesign.preset("tensegrity-spine").bend_limit_deg


def _stages(*names):
    return [s for s in default_stages() if s.name in names]


@pytest.fixture(scope="module")
def sweep_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("variants_run")
    cfg = resolve(overrides=OVERRIDES)
    summary = run_pipeline(cfg, out, stages=_stages("variants", "report"), show_progress=False)
    return out, cfg, summary


def test_every_variant_has_a_dataset_a_benchmark_and_a_summary_row(sweep_run):
    out, _, summary = sweep_run
    assert summary.record("variants").status == "ran"
    table = pd.read_csv(out / "variants" / "summary.csv")
    assert list(table["variant"]) == ["segments=1", "segments=2"]
    for _, row in table.iterrows():
        board = json.loads(
            (
                out / "variants" / f"segments-{row['segments']}" / "benchmark" / "leaderboard.json"
            ).read_text(encoding="utf-8")
        )
        best = board["models"][0]
        assert row["best_model"] == best["model"] == "Ridge"
        assert row["best_mse_mm2"] == pytest.approx(best["mse"], rel=1e-5)
        assert row["best_over_floor"] == pytest.approx(best["mse_ratio_to_noise_floor"], rel=1e-5)
    assert (out / "variants" / "figures" / "variants.png").is_file()
    assert (out / "variants" / "figures" / "variants.svg").is_file()


def test_each_dataset_is_the_direct_collection_on_that_robot(sweep_run):
    out, cfg, _ = sweep_run
    for n in (1, 2):
        direct = collect(
            Simulator(RobotDesign.preset("tensegrity-spine", segments=n)),
            target_design(cfg),
            repeats=2,
            noise=collection_noise(cfg),
            seed=cfg.get("run", "seed"),
            progress=False,
        )
        stored = Dataset.load(out / "variants" / f"segments-{n}.parquet")
        pd.testing.assert_frame_equal(stored.frame, direct.frame, check_exact=True)


def test_one_segment_reaches_no_further_than_its_bend_limit(sweep_run):
    out, _, _ = sweep_run
    table = pd.read_csv(out / "variants" / "summary.csv").set_index("segments")
    # targets to ±40° in yaw and pitch: one 24° segment cannot reach the outer ones, two can
    assert table.loc[1, "reach_deg"] <= BEND_LIMIT_DEG + 0.5
    assert table.loc[2, "reach_deg"] > BEND_LIMIT_DEG + 5
    assert table.loc[1, "reachable_share"] < table.loc[2, "reachable_share"]


def test_the_report_shows_the_variants(sweep_run):
    out, _, _ = sweep_run
    html = (out / "report.html").read_text(encoding="utf-8")
    section = html[html.index('<section id="variants">') :]
    section = section[: section.index("</section>")]
    rows = re.findall(r'<tr[^>]*data-key="(segments=\d)"', section)
    assert rows == ["segments=1", "segments=2"]
    assert "data:image/png;base64," in section
    assert (out / "tables" / "variants.csv").is_file()


def test_a_rerun_reuses_it_and_a_new_model_list_reruns_it(sweep_run, tmp_path):
    import shutil

    out, cfg, _ = sweep_run
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    again = run_pipeline(cfg, copy, stages=_stages("variants", "report"), show_progress=False)
    assert again.record("variants").status == "reused"
    changed = resolve(
        overrides={**OVERRIDES, "variants": {**OVERRIDES["variants"], "models": ["Lasso"]}}
    )
    third = run_pipeline(changed, copy, stages=_stages("variants", "report"), show_progress=False)
    assert third.record("variants").status == "ran"
    table = pd.read_csv(copy / "variants" / "summary.csv")
    assert set(table["best_model"]) == {"Lasso"}


def test_without_vary_the_stage_is_skipped_and_says_why(tmp_path):
    cfg = resolve(overrides={"run": {"workers": 1}})
    summary = run_pipeline(cfg, tmp_path, stages=_stages("variants"), show_progress=False)
    record = summary.record("variants")
    assert record.status == "skipped" and "[variants] vary" in record.reason
    assert not (tmp_path / "variants").exists()


@pytest.mark.parametrize(
    "vary, words",
    [
        (["segments=0,2"], "segments"),
        (["stiffness=1,2"], "not a design parameter"),
        (["segments"], "NAME=V1,V2"),
        (["segments=2,2"], "listed twice"),
    ],
)
def test_a_bad_variant_fails_before_the_first_stage(tmp_path, vary, words):
    cfg = resolve(overrides={"variants": {"vary": vary}, "run": {"workers": 1}})
    with pytest.raises(DesignError, match=words):
        run_pipeline(cfg, tmp_path / "out", show_progress=False)
    assert not (tmp_path / "out").exists()


def test_cli_vary_option_fails_before_any_work(tmp_path):
    out = tmp_path / "out"
    result = CliRunner().invoke(
        app, ["run", "--quick", "--out", str(out), "--vary", "segments=0,2", "--no-progress"]
    )
    # a ContinuumLabError, which main() turns into one line and exit code 2
    assert isinstance(result.exception, DesignError), result.output
    assert "segments=0" in str(result.exception)
    assert not out.exists()


def test_the_default_file_documents_vary_and_reads_it_back(tmp_path):
    text = default_toml()
    assert "[variants]" in text and '# vary = ["segments=2,3,4", "tendon_radius_mm=30,38.2"]' in (
        text
    )
    path = tmp_path / "run.toml"
    path.write_text('[variants]\nvary = ["segments=2,3"]\nmodels = ["GPR", "Ridge"]\n')
    cfg = resolve(file=path)
    assert cfg.get("variants", "vary") == ["segments=2,3"]
    assert tomllib.loads(cfg.to_toml())["variants"]["models"] == ["GPR", "Ridge"]
    assert np.isfinite(default_stages()[-1].estimate_s(cfg))
