"""Variant sweeps: every combination, one dataset each, a summary with known answers, resume."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from continuumlab.collection.designs import GridDesign
from continuumlab.collection.inverse import BASELINE
from continuumlab.collection.noise import Noise
from continuumlab.collection.variants import (
    MANIFEST,
    SUMMARY,
    collect_variants,
    load_variant_set,
    parse_vary,
)
from continuumlab.data.dataset import Dataset
from continuumlab.errors import ContinuumLabError, DesignError
from continuumlab.robot.design import RobotDesign
from doubles import AffineRobot


def test_every_combination_in_order_typed_like_the_parameter():
    vs = parse_vary(["segments=2,3,4", "tendon_radius_mm=30,38.2"], RobotDesign())
    assert [v.design.segments for v in vs] == [2, 2, 3, 3, 4, 4]
    assert [v.design.tendon_radius_mm for v in vs] == [30.0, 38.2] * 3
    assert all(isinstance(v.design.segments, int) for v in vs)
    assert vs[0].slug == "segments-2_tendon_radius_mm-30.0"
    assert len({v.slug for v in vs}) == 6
    # the rest of the design is the base's
    base = RobotDesign.preset("ideal")
    (v,) = parse_vary(["gravity=true"], base)
    assert v.design.replace(gravity=False) == base


@pytest.mark.parametrize(
    ("spec", "match"),
    [
        ("segments", "NAME=V1"),
        ("legs=2,3", "not a design parameter"),
        ("segments=2.5", "whole numbers"),
        ("segments=2,2", "twice"),
        ("gravity=maybe", "true or false"),
        ("tendon_radius_mm=wide", "numbers"),
        ("segments=9", "segments"),  # out of the design's range: named by the design
    ],
)
def test_bad_vary_options_are_one_readable_error(spec, match):
    with pytest.raises(DesignError, match=match):
        parse_vary([spec], RobotDesign())


def _affine(design: RobotDesign) -> AffineRobot:
    # a stand-in whose gain follows the tendon radius: the paper's law is exact at 38.2 mm
    return AffineRobot(gain=np.eye(2) * design.tendon_radius_mm / 38.2)


def test_one_dataset_per_variant_and_a_summary_with_known_answers(tmp_path):
    vs = parse_vary(["tendon_radius_mm=30,38.2"], RobotDesign())
    design = GridDesign(step_deg=10, alpha_range_deg=(-40, 40), beta_range_deg=(-40, 40))
    sigma = 0.05
    table = collect_variants(
        vs, design, tmp_path, repeats=3, noise=Noise(0.0, sigma), progress=False, simulator=_affine
    )
    assert list(table["variant"]) == ["tendon_radius_mm=30.0", "tendon_radius_mm=38.2"]
    assert (tmp_path / SUMMARY).is_file() and (tmp_path / MANIFEST).is_file()
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / SUMMARY)[["variant"]], table[["variant"]])
    for (_, row), v in zip(table.iterrows(), vs, strict=True):
        ds = Dataset.load(tmp_path / row["file"])
        assert len(ds) == 81 * 3 and ds.meta["design"]["gain"][0][0] == pytest.approx(
            v.design.tendon_radius_mm / 38.2
        )
        # baseline error: lengths are BASELINE @ (a / g), the law predicts BASELINE @ a
        g = v.design.tendon_radius_mm / 38.2
        clean = ds.X @ BASELINE.T * (1 / g - 1)
        expected = np.sqrt(np.mean(clean**2) + sigma**2)  # plus the encoder noise
        assert row["baseline_rmse_mm"] == pytest.approx(expected, rel=0.05)
        assert row["noise_floor_mse_mm2"] == pytest.approx(sigma**2, rel=0.25)
        assert row["reachable_share"] == 1.0
        assert row["reach_deg"] == pytest.approx(np.hypot(40, 40), abs=0.1)
    assert table["baseline_rmse_mm"].iloc[1] < 2 * sigma < table["baseline_rmse_mm"].iloc[0]

    # the set, as benchmark and validate read it
    got = load_variant_set(tmp_path)
    assert [g[0] for g in got] == [v.name for v in vs]
    assert [g[3] for g in got] == [v.design for v in vs]
    assert load_variant_set(tmp_path / MANIFEST) == got

    # a second run with the same arguments collects nothing again
    calls = []

    def counting(d):
        calls.append(d)
        return _affine(d)

    again = collect_variants(
        vs, design, tmp_path, repeats=3, noise=Noise(0.0, sigma), progress=False, simulator=counting
    )
    assert calls == []
    pd.testing.assert_frame_equal(again.drop(columns="seconds"), table.drop(columns="seconds"))
    # other arguments: collected again
    collect_variants(vs[:1], design, tmp_path, repeats=2, progress=False, simulator=counting)
    assert len(calls) == 1


def test_an_unfinished_or_foreign_set_is_refused(tmp_path):
    with pytest.raises(ContinuumLabError, match="not a variant set"):
        load_variant_set(tmp_path)
    (tmp_path / MANIFEST).write_text(json.dumps({"variants": [], "complete": False}))
    with pytest.raises(ContinuumLabError, match="did not finish"):
        load_variant_set(tmp_path)


def test_cli_collect_vary_on_a_local_dask_cluster(tmp_path):
    from typer.testing import CliRunner

    from continuumlab.cli import app

    pytest.importorskip("distributed")
    out = tmp_path / "sweep"
    args = ["collect", "--preset", "ideal", "--step", "45", "--limit", "45", "--repeats", "2"]
    args += ["--vary", "segments=1,2", "--out", str(out), "--no-progress"]
    res = CliRunner().invoke(app, [*args, "--scheduler", "local", "--workers", "2"])
    assert res.exit_code == 0, res.output
    assert "Dask at tcp://127.0.0.1:" in res.output
    names = sorted(p.name for p in out.glob("*.parquet"))
    assert names == ["segments-1.parquet", "segments-2.parquet"]
    # the same bytes serially
    serial = tmp_path / "serial"
    res = CliRunner().invoke(app, [*args[:-3], "--out", str(serial), "--no-progress"])
    assert res.exit_code == 0, res.output
    for name in names:
        assert (out / name).read_bytes() == (serial / name).read_bytes()
    # a .parquet name is one dataset: refused with --vary
    res = CliRunner().invoke(app, [*args[:-3], "--out", str(tmp_path / "x.parquet")])
    assert res.exit_code == 2 and "folder" in res.output


def test_cli_validate_every_variant_of_a_set(tmp_path):
    from typer.testing import CliRunner

    from continuumlab.cli import app

    out = tmp_path / "sweep"
    args = ["collect", "--preset", "ideal", "--step", "45", "--limit", "45", "--repeats", "1"]
    res = CliRunner().invoke(app, [*args, "--vary", "segments=1,2", "--out", str(out)])
    assert res.exit_code == 0, res.output
    # the paper's law as the one transfer function to drive every variant with
    terms = ["1", "alpha", "beta", "alpha^2", "alpha*beta", "beta^2"]
    law = {"L1": [0, 1 / 1.5, 0, 0, 0, 0], "L2": [0, -1 / 3, 1 / 1.732, 0, 0, 0]}
    law["L3"] = [0, -1 / 3, -1 / 1.732, 0, 0, 0]
    tf = tmp_path / "tf.json"
    tf.write_text(json.dumps({"terms": terms, "functions": {"paper": {"coefficients": law}}}))
    validate = ["validate", "--tf", str(tf), "--variants", str(out), "--random", "3"]
    validate += ["--refine", "0", "--no-figures", "--out", str(tmp_path / "V")]
    res = CliRunner().invoke(app, validate)
    assert res.exit_code == 0, res.output
    summary = pd.read_csv(tmp_path / "V" / SUMMARY)
    assert list(summary["variant"]) == ["segments=1", "segments=2"]
    for slug in ("segments-1", "segments-2"):
        doc = json.loads((tmp_path / "V" / slug / "closed_loop.json").read_text())
        assert {c["name"] for c in doc["controllers"]} >= {"baseline"}
    # the paper's law is the baseline itself: the same error on each robot
    np.testing.assert_allclose(summary["baseline_rms_deg"], summary["best_rms_deg"], rtol=1e-9)


def test_cli_benchmark_every_variant_of_a_set(tmp_path):
    """benchmark DATA=a variant set: one leaderboard per variant, each on its own data."""
    from typer.testing import CliRunner

    from continuumlab.cli import app

    out = tmp_path / "sweep"
    args = ["collect", "--preset", "ideal", "--step", "15", "--limit", "45", "--repeats", "2"]
    res = CliRunner().invoke(app, [*args, "--vary", "segments=1,2", "--out", str(out)])
    assert res.exit_code == 0, res.output
    bench = ["benchmark", "--data", str(out), "--models", "Ridge", "--folds", "2"]
    res = CliRunner().invoke(app, [*bench, "--no-figures", "--out", str(tmp_path / "B")])
    assert res.exit_code == 0, res.output
    for _, slug, path, _ in load_variant_set(out):
        board = json.loads((tmp_path / "B" / slug / "leaderboard.json").read_text())
        # each leaderboard was fitted on its own variant's rows
        assert board["n_train"] + board["n_test"] == len(Dataset.load(path).usable())
