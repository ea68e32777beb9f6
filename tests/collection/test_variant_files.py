"""A variant set's files as schemas: ``variants.json`` (versioned) and ``summary.csv``."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from continuumlab.collection.variant_files import VariantManifest, VariantSummary
from continuumlab.collection.variants import load_variant_set
from continuumlab.errors import DatasetError
from continuumlab.robot.design import RobotDesign


def manifest(tmp_path, complete=True) -> VariantManifest:
    entries = []
    for n in (2, 3):
        design = RobotDesign.preset(segments=n)
        (tmp_path / f"segments-{n}.parquet").write_bytes(b"")
        entries.append(
            {
                "name": f"segments={n}",
                "slug": f"segments-{n}",
                "changes": {"segments": n},
                "file": f"segments-{n}.parquet",
                "design": design.to_dict(),
                "seconds": 1.5,
            }
        )
    return VariantManifest.model_validate(
        {
            "axes": {"segments": [2, 3]},
            "doe": {"kind": "grid", "limit_deg": 60.0, "step_deg": 30.0},
            "repeats": 3,
            "noise": {"kind": "gaussian", "angle_deg": 0.1, "length_mm": 0.0, "seed": None},
            "seed": 0,
            "variants": entries,
            "complete": complete,
        }
    )


def test_manifest_round_trip_and_the_variants_it_lists(tmp_path):
    m = manifest(tmp_path)
    path = m.save(tmp_path)
    assert path.name == "variants.json" and json.loads(path.read_text())["schema_version"] == 1
    assert VariantManifest.load(path) == m
    got = load_variant_set(tmp_path)
    assert [(name, slug) for name, slug, _, _ in got] == [
        ("segments=2", "segments-2"),
        ("segments=3", "segments-3"),
    ]
    assert got[1][3] == RobotDesign.preset(segments=3)
    frame = m.to_frame()
    assert frame.columns.tolist() == ["name", "slug", "file", "seconds", "segments"]
    assert frame["segments"].tolist() == [2, 3]


@pytest.mark.parametrize(
    "edit, needle",
    [
        (lambda d: d.update(repeats="3"), "repeats: Input should be a valid integer"),
        (lambda d: d.pop("seed"), "seed: missing key"),
        (lambda d: d.update(schema_version=2), "variant manifest of schema version 2"),
        (lambda d: d.update(owner="me"), "owner: unknown key"),
        (lambda d: d["variants"][0].update(file="../../etc/x.parquet"), "variants.0.file"),
        (lambda d: d["variants"][1].pop("design"), "variants.1.design: missing key"),
    ],
)
def test_a_damaged_manifest_is_one_line(tmp_path, edit, needle):
    path = manifest(tmp_path).save(tmp_path)
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(DatasetError) as err:
        load_variant_set(tmp_path)
    assert str(err.value).startswith(f"{path}: ") and needle in str(err.value)


def test_a_manifest_written_before_versions_reads_and_an_unfinished_one_is_named(tmp_path):
    path = manifest(tmp_path).save(tmp_path)
    doc = json.loads(path.read_text())
    del doc["schema_version"]
    path.write_text(json.dumps(doc))
    assert len(load_variant_set(tmp_path)) == 2
    manifest(tmp_path, complete=False).save(tmp_path)
    with pytest.raises(DatasetError, match="did not finish"):
        load_variant_set(tmp_path)
    path.write_text("[" * 40 + "]" * 40)
    with pytest.raises(DatasetError, match="nested deeper than 32 levels"):
        load_variant_set(tmp_path)


def table() -> pd.DataFrame:
    return pd.DataFrame(
        {
            "variant": ["segments=2", "segments=3", "segments=4"],
            "file": ["segments-2.parquet", "segments-3.parquet", "segments-4.parquet"],
            "segments": [2, 3, 4],
            "rows": [30, 30, 30],
            "targets": [10, 10, 10],
            "reachable_share": [1.0, 0.9, 0.8],
            "reach_deg": [85.0, 80.0, 70.0],
            "baseline_rmse_mm": [0.5, 1.5, 2.5],
            "noise_floor_mse_mm2": [0.01, 0.02, 0.03],
            "settles_per_target": [3.0, 3.0, 4.0],
            "seconds": [1.0, 2.0, 3.0],
            "best_model": ["GPR", "KNN", None],
            "best_mse_mm2": [0.03, 0.03, np.nan],
            "best_over_floor": [3.0, 1.5, np.nan],
        }
    )


def test_summary_round_trip_and_its_facts(tmp_path):
    path = VariantSummary(table()).save(tmp_path / "summary.csv")
    back = VariantSummary.load(tmp_path)
    pd.testing.assert_frame_equal(back.to_frame(), VariantSummary(table()).to_frame())
    assert back.parameters == ["segments"] and back.has_best
    # 1.5× its floor beats 3×; the unbenchmarked variant (NaN) is no candidate
    assert back.closest_to_floor() == "segments=3"
    assert path.read_text().splitlines()[0].startswith("variant,file,segments,rows")


@pytest.mark.parametrize(
    "edit, needle",
    [
        (lambda t: t.drop(columns="reach_deg"), "no column 'reach_deg'"),
        (lambda t: t.assign(reach_deg=["far", 1, 2]), "column 'reach_deg', row 2: 'far'"),
        (lambda t: t.assign(rows=[1.5, 2, 3]), "column 'rows': counts are whole numbers"),
    ],
)
def test_a_damaged_summary_is_one_line(tmp_path, edit, needle):
    edit(table()).to_csv(tmp_path / "summary.csv", index=False)
    with pytest.raises(DatasetError) as err:
        VariantSummary.load(tmp_path / "summary.csv")
    assert str(err.value).startswith(str(tmp_path / "summary.csv")) and needle in str(err.value)
    (tmp_path / "summary.csv").write_bytes(b"\xff\xfe\x00bad")
    with pytest.raises(DatasetError, match="not a CSV table"):
        VariantSummary.load(tmp_path / "summary.csv")
