"""End to end: ``continuumlab run --quick`` writes every artifact, and they agree.

The run itself is the session fixture ``quick_run`` (tests/conftest.py), shared
with the browser test of the report.
"""

from __future__ import annotations

import json
import re
import shutil
import tomllib
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from continuumlab.cli import app
from continuumlab.controllers.transfer_function_files import TransferFunctionsFile
from continuumlab.data.summary import DatasetSummary
from continuumlab.pipeline.config import resolve
from continuumlab.pipeline.runner import run_pipeline
from continuumlab.pipeline.stages import default_stages
from continuumlab.report.html import SECTIONS
from continuumlab.report.run_files import RunRecord

RUNNER = CliRunner()
MODELS = ["Ridge", "GB", "GPR", "RNN"]
#: Leaderboard columns that depend only on the data, the split and the seeds (not on timing).
DETERMINISTIC = [
    "mse",
    "mae",
    "r2",
    "max_error",
    "cv_mse",
    "cv_mse_std",
    "mse_ratio_to_noise_floor",
]


class Tables(HTMLParser):
    """Cells of every <table id=...> of a page, and the text of every <script id=...>."""

    def __init__(self):
        super().__init__()
        self.tables, self.scripts, self.ids = {}, {}, set()
        self._table = self._script = None
        self._row = self._cell = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if "id" in a:
            self.ids.add(a["id"])
        if tag == "table" and "id" in a:
            self._table = a["id"]
            self.tables[self._table] = []
        elif tag == "tr" and self._table:
            self._row = []
        elif tag in ("td", "th") and self._row is not None:
            self._cell = ""
        elif tag == "script" and "id" in a:
            self._script = a["id"]
            self.scripts[self._script] = ""

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell is not None:
            self._row.append(self._cell.strip())
            self._cell = None
        elif tag == "tr" and self._row is not None:
            self.tables[self._table].append(self._row)
            self._row = None
        elif tag == "table":
            self._table = None
        elif tag == "script":
            self._script = None

    def handle_data(self, data):
        if self._cell is not None:
            self._cell += data
        if self._script:
            self.scripts[self._script] += data


def parse(page: Path) -> Tables:
    p = Tables()
    p.feed(page.read_text(encoding="utf-8"))
    return p


def test_every_artifact_is_there(quick_run):
    out = quick_run
    expected = [
        "config.toml",
        "environment.json",
        "run.json",
        "robot.json",
        "robot_poses.json",
        "sweep/sweep.csv",
        "sweep/deviations.csv",
        "sweep/deviations.png",
        "sweep/motion_N1.png",
        "sweep/motion_N2.png",
        "sweep/trajectories.npz",
        "data.parquet",
        "data/workspace.png",
        "data/data_collection.png",
        "data/summary.json",
        "benchmark/leaderboard.json",
        "benchmark/leaderboard.csv",
        "benchmark/test_predictions.csv",
        "benchmark/figures/accuracy_vs_time.png",
        "benchmark/figures/epochs_RNN.png",
        "animation/sweep.gif",
        "identify/transfer_functions.json",
        "closed_loop/closed_loop.json",
        "animation/sweep_comparison.csv",
        "report/figures/robot.png",
        "report/figures/surfaces.png",
        "tables/leaderboard.csv",
        "tables/robot_parameters.csv",
        "report.html",
    ]
    expected += [f"benchmark/figures/predictions_{m}.png" for m in MODELS]
    missing = [f for f in expected if not (out / f).is_file()]
    assert not missing
    pngs = [p for p in out.rglob("*.png")]
    assert len(pngs) >= sum(f.endswith(".png") for f in expected)
    # a quick look draws PNGs only ([report] svg = false; the default run's SVG copies
    # are checked on the own-data run below)
    assert not list(out.rglob("*.svg"))
    assert not list(out.rglob(".*.tmp")) and not (out / "data.parquet.partial").exists()


def test_saved_config_is_the_quick_config(quick_run):
    saved = tomllib.loads((quick_run / "config.toml").read_text())
    expected = resolve(quick=True, overrides={"benchmark": {"models": MODELS}})
    for section, values in expected.values.items():
        for key, value in values.items():
            if value is not None:
                assert saved[section][key] == value, (section, key)
    assert saved["robot"]["segments"] == 2


def test_report_leaderboard_equals_leaderboard_json(quick_run):
    """The page's leaderboard is leaderboard.json ranked by the closed loop (the one "best")."""
    from continuumlab.evaluate.leaderboard import Leaderboard
    from continuumlab.experiments.loop_result import ClosedLoopResult

    loop = ClosedLoopResult.load(quick_run / "closed_loop")
    ranked = Leaderboard.load(quick_run / "benchmark").ranked_by_closed_loop(*loop.model_scores())
    board = json.loads(json.dumps(ranked.to_json_dict()))
    assert board["best"] == loop.best_model and board["ranked_by"] == "closed_loop_rms_unseen"
    page = parse(quick_run / "report.html")
    rows = page.tables["leaderboard-table"]
    header, body = rows[0], rows[1:]
    assert [r[0] for r in body] == [m["model"] for m in board["models"]]
    assert sorted(r[0] for r in body) == sorted(MODELS)
    mse = header.index("test MSE (mm²)")
    for r, m in zip(body, board["models"], strict=True):
        assert float(r[mse]) == pytest.approx(m["mse"], rel=1e-3)
    assert json.loads(page.scripts["leaderboard-data"]) == board
    # the table's CSV is the page's table
    csv = pd.read_csv(quick_run / "tables" / "leaderboard.csv", dtype=str, keep_default_na=False)
    assert csv.columns.tolist() == header and csv.to_numpy().tolist() == body


def test_report_agrees_with_the_other_artifacts(quick_run):
    page = parse(quick_run / "report.html")
    assert set(SECTIONS) <= page.ids
    dev = pd.read_csv(quick_run / "sweep" / "deviations.csv")
    table = page.tables["deviations"][1:]
    assert [float(r[2]) for r in table] == pytest.approx(dev["rms_deg"].tolist(), abs=0.006)
    summary = DatasetSummary.load(quick_run / "data" / "summary.json")
    rows = dict(page.tables["data-summary"][1:])
    assert (
        rows["rows"] == str(summary.rows) == str(len(pd.read_parquet(quick_run / "data.parquet")))
    )
    stages = [r[0] for r in page.tables["stages"][1:]]
    assert stages == [s.title for s in default_stages()]
    text = (quick_run / "report.html").read_text()
    # self-contained: no markup loads anything from elsewhere (the browser test also
    # checks that the page makes no request at all; plotly.js holds URLs as strings)
    text = re.sub(r"<script>.*?</script>", "", text, flags=re.S)
    assert not re.search(r"""(src|href)=["']?(https?:)?//""", text)
    assert "<link" not in text


def test_report_equations_and_closed_loop_equal_their_files(quick_run):
    text = (quick_run / "report.html").read_text()
    saved = TransferFunctionsFile.load(quick_run / "identify")
    names = re.findall(r'<div class="function" data-name="([^"]+)">', text)
    assert names == [f.name or k for k, f in saved.functions.items()]
    equations = re.findall(r'<p class="equation">(.*?)</p>', text)
    assert len(equations) == sum(len(f.coefficients) for f in saved.functions.values())
    loop = json.loads((quick_run / "closed_loop" / "closed_loop.json").read_text())
    rows = parse(quick_run / "report.html").tables["closed-loop-table"][1:]
    shown = {r[0]: float(r[1]) for r in rows}
    assert shown == pytest.approx({c["name"]: c["rms_error_deg"] for c in loop["controllers"]},
                                  rel=1e-3)  # fmt: skip
    assert [r[0] for r in rows] == sorted(shown, key=shown.__getitem__)  # lowest error first
    assert loop["best"] in shown and "lowest mean RMS tip-angle error in closed loop" in text


def test_the_best_model_sweeps_no_worse_than_the_baseline(quick_run):
    """Inside the collected targets the learned map corrects what the baseline misses."""
    from continuumlab.report.run_files import AnimationSummary

    doc = AnimationSummary.load(quick_run / "animation")  # written through its schema
    rms = doc.rms_deviation_deg
    assert doc.best in rms
    assert rms[doc.best] < rms["baseline"]


def test_rerun_reuses_every_stage(quick_run, tmp_path):
    out = tmp_path / "again"
    shutil.copytree(quick_run, out)
    result = RUNNER.invoke(
        app, ["run", "--quick", "--out", str(out), "--models", ",".join(MODELS), "--no-progress"]
    )
    assert result.exit_code == 0, result.output
    assert "reused" in result.output
    status = {s.name: s.status for s in RunRecord.load(out).stages}
    assert status.pop("variants") == "skipped"  # no [variants] vary in --quick
    assert status.pop("calibrate") == "skipped"  # no measured data to calibrate to
    assert set(status.values()) == {"reused"}


def test_interrupted_run_resumes_to_the_same_results(quick_run, tmp_path):
    """Interrupted in the benchmark, then resumed: the same leaderboard as without a break.

    The run starts from a copy of the finished quick run whose benchmark was
    never finished (its manifest and files gone), with the animation switched
    off and two of the four models, to keep the test short: the split and the
    seeds are the same, so their rows must equal the uninterrupted run's.
    """
    models = ["Ridge", "GB"]
    cfg = resolve(
        quick=True, overrides={"benchmark": {"models": models}, "report": {"animation": False}}
    )
    out = tmp_path / "resumed"
    shutil.copytree(quick_run, out)
    for name in ("benchmark", "identify", "closed_loop", "animation", "report"):
        (out / ".stages" / f"{name}.json").unlink()
    shutil.rmtree(out / "benchmark")

    def interrupted(ctx):
        raise KeyboardInterrupt

    broken = [
        _replace(s, run=interrupted) if s.name == "benchmark" else s for s in default_stages()
    ]
    with pytest.raises(KeyboardInterrupt):
        run_pipeline(cfg, out, stages=broken, show_progress=False)
    assert not (out / ".stages" / "benchmark.json").exists()
    summary = run_pipeline(cfg, out, show_progress=False)
    assert [r.status for r in summary.records] == [
        "skipped", "reused", "reused", "ran", "ran", "ran", "skipped", "skipped", "ran"
    ]  # fmt: skip
    a = pd.read_csv(out / "benchmark" / "leaderboard.csv", index_col=0)
    b = pd.read_csv(quick_run / "benchmark" / "leaderboard.csv", index_col=0)
    pd.testing.assert_frame_equal(a.loc[models, DETERMINISTIC], b.loc[models, DETERMINISTIC])
    preds = [pd.read_csv(d / "benchmark" / "test_predictions.csv") for d in (out, quick_run)]
    cols = ["row", "alpha", "beta", "L1", "L2", "L3"] + [
        f"{m}_L{j}" for m in models for j in (1, 2, 3)
    ]
    np.testing.assert_allclose(preds[0][cols], preds[1][cols], rtol=1e-7, atol=1e-9)
    # the data of the first attempt were kept, not collected again
    assert (out / "data.parquet").read_bytes() == (quick_run / "data.parquet").read_bytes()


def _replace(stage, **changes):
    import dataclasses

    return dataclasses.replace(stage, **changes)


def test_own_data_skips_the_simulator_and_says_so(quick_run, tmp_path):
    """--data: a user's CSV with their own column names; the report says what was skipped."""
    frame = pd.read_parquet(quick_run / "data.parquet")
    csv = tmp_path / "my_robot.csv"
    frame[["alpha", "beta", "L1", "L2", "L3"]].rename(
        columns={"alpha": "yaw", "beta": "pitch", "L1": "l1", "L2": "l2", "L3": "l3"}
    ).to_csv(csv, index=False)
    out = tmp_path / "mine"
    args = ["run", "--data", str(csv), "--inputs", "yaw,pitch", "--outputs", "l1,l2,l3"]
    args += ["--models", "Ridge", "--folds", "2", "--out", str(out), "--no-progress"]
    result = RUNNER.invoke(app, args)
    assert result.exit_code == 0, result.output
    status = {s.name: s.status for s in RunRecord.load(out).stages}
    assert status == {
        "calibrate": "skipped",  # not asked for (--calibrate)
        "sweep": "skipped",
        "data": "ran",
        "benchmark": "ran",
        "identify": "ran",
        "closed_loop": "skipped",
        "variants": "skipped",
        "animation": "skipped",
        "report": "ran",
    }
    assert RunRecord.load(out).mode == "measured"
    assert not (out / "sweep").exists() and not (out / "robot.json").exists()
    # the default run ([report] svg = true): every figure also as SVG
    pngs = list(out.rglob("*.png"))
    assert pngs and [p for p in pngs if not p.with_suffix(".svg").is_file()] == []
    board = json.loads((out / "benchmark" / "leaderboard.json").read_text())
    assert board["inputs"] == ["yaw", "pitch"] and [m["model"] for m in board["models"]] == [
        "Ridge"
    ]
    text = (out / "report.html").read_text()
    assert "Learned from your own measurements" in text
    assert "the simulator stages (validation sweep, animation) were skipped" in text


def test_missing_own_data_is_a_clear_error(tmp_path):
    result = RUNNER.invoke(
        app, ["run", "--data", str(tmp_path / "nope.csv"), "--out", str(tmp_path / "o")]
    )
    assert "no such file" in str(result.exception)


def test_report_command_rebuilds_the_page(quick_run, tmp_path):
    out = tmp_path / "rebuilt"
    shutil.copytree(quick_run, out)
    (out / "report.html").unlink()
    result = RUNNER.invoke(app, ["report", str(out)])
    assert result.exit_code == 0, result.output
    assert (
        parse(out / "report.html").tables["leaderboard-table"]
        == parse(quick_run / "report.html").tables["leaderboard-table"]
    )


def test_own_data_takes_groups_and_units(quick_run, tmp_path):
    """--groups and --input-units reach the benchmark: its leaderboard says so."""
    frame = pd.read_parquet(quick_run / "data.parquet")
    frame = frame[frame["reachable"]][["target_id", "alpha", "beta", "L1", "L2", "L3"]]
    csv = tmp_path / "tracked.csv"
    frame.rename(columns={"target_id": "pose"}).to_csv(csv, index=False)
    out = tmp_path / "grouped"
    args = ["run", "--data", str(csv), "--groups", "pose", "--input-units", "deg"]
    args += ["--output-units", "mm", "--on-leak", "refuse"]
    args += ["--models", "Ridge", "--folds", "2", "--out", str(out), "--no-progress"]
    result = RUNNER.invoke(app, args)
    assert result.exit_code == 0, result.output
    board = json.loads((out / "benchmark" / "leaderboard.json").read_text())
    assert "pose" in json.dumps(board["grouping"])
    # as many targets as poses in the file, however noisy their readings
    assert board["n_test"] + board["n_train"] == len(frame)
    cfg = (out / "config.toml").read_text()
    assert 'groups = "pose"' in cfg and 'on_leak = "refuse"' in cfg
