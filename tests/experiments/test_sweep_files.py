"""The validation sweep's saved recordings (``trajectories.npz``) and deviation table."""

from __future__ import annotations

import types

import numpy as np
import pandas as pd
import pytest

from continuumlab.errors import ResultFileError
from continuumlab.experiments.sweep_files import SweepRecordings, load_deviations


def fake_result(counts=(1, 2), k=6, holds=4):
    """A SweepResult's shape: per N a trajectory of k samples over `holds` held targets."""
    runs = []
    for n in counts:
        m = 5 * n + 1
        rng = np.random.default_rng(n)
        traj = types.SimpleNamespace(
            t=np.linspace(0, 1, k),
            alpha=rng.normal(size=k),
            beta=rng.normal(size=k),
            command_index=np.repeat(np.arange(holds), k // holds + 1)[:k],
            backbone_mm=rng.normal(size=(k, m, 3)),
            end_poses=types.SimpleNamespace(backbone_mm=rng.normal(size=(holds, m, 3))),
        )
        targets = np.array([[-30.0, 0], [30.0, 0], [0, -30.0], [0, 30.0]])
        runs.append(types.SimpleNamespace(segments=n, trajectory=traj, targets=targets))
    return types.SimpleNamespace(runs=runs)


def test_round_trip(tmp_path):
    result = fake_result()
    rec = SweepRecordings.from_result(result)
    path = rec.save(tmp_path / "trajectories.npz")
    back = SweepRecordings.load(path)
    assert list(back.runs) == [1, 2]
    for run in result.runs:
        got = back.runs[run.segments]
        np.testing.assert_array_equal(got.t, run.trajectory.t)
        np.testing.assert_array_equal(got.end_backbone_mm, run.trajectory.end_poses.backbone_mm)
        # the moving backbones are kept in single precision (a picture, not a measurement)
        assert got.backbone_mm.dtype == np.float32
        np.testing.assert_allclose(got.backbone_mm, run.trajectory.backbone_mm, rtol=1e-6)
        assert got.axes.tolist() == ["yaw", "yaw", "pitch", "pitch"]
    with np.load(path) as z:
        assert int(z["schema_version"]) == 1


def test_to_frame_is_tidy_end_shapes(tmp_path):
    rec = SweepRecordings.from_result(fake_result(counts=(1,)))
    frame = rec.to_frame()
    m = 6
    assert len(frame) == 4 * m
    row = frame[(frame["hold"] == 2) & (frame["point"] == m - 1)].iloc[0]
    assert (row["axis"], row["target_alpha"], row["target_beta"]) == ("pitch", 0.0, -30.0)
    assert row["x_mm"] == rec.runs[1].end_backbone_mm[2, m - 1, 0]


def save_arrays(path, **arrays):
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def arrays_of(tmp_path):
    path = SweepRecordings.from_result(fake_result(counts=(1,))).save(tmp_path)
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


@pytest.mark.parametrize(
    "edit, needle",
    [
        (lambda a: a.pop("N1_targets"), "N = 1: no array 'N1_targets'"),
        (lambda a: a.update(N1_t=np.array(["a"] * 6)), "N1_t: expected 1-dimensional numbers"),
        (lambda a: a.update(N1_command_index=np.zeros(6)), "N1_command_index: expected"),
        (lambda a: a.update(schema_version=np.array(2)), "schema version 2; this continuumlab"),
        (lambda a: a.update(N1_colour=np.zeros(2)), "unknown array 'N1_colour'"),
        (lambda a: a.update(N1_alpha=np.zeros(5)), "inconsistent shapes (alpha and beta"),
        (lambda a: a.update(N1_command_index=np.full(6, 9)), "a hold number"),
        (lambda a: a.update(N1_t=np.array([{"x": 1}] * 6, dtype=object)), "not a sweep recording"),
    ],
)
def test_a_damaged_recording_is_one_line(tmp_path, edit, needle):
    arrays = arrays_of(tmp_path)
    edit(arrays)
    path = tmp_path / "damaged.npz"
    save_arrays(path, **arrays)
    with pytest.raises(ResultFileError) as err:
        SweepRecordings.load(path)
    line = str(err.value)
    assert line.startswith(f"{path}: ") and "\n" not in line and needle in line


def test_not_an_archive_and_a_file_from_before_versions(tmp_path):
    (tmp_path / "x.npz").write_bytes(b"not a zip")
    with pytest.raises(ResultFileError, match="not a sweep recording"):
        SweepRecordings.load(tmp_path / "x.npz")
    arrays = arrays_of(tmp_path)
    del arrays["schema_version"]  # written before versions: version 1
    save_arrays(tmp_path / "old.npz", **arrays)
    assert list(SweepRecordings.load(tmp_path / "old.npz").runs) == [1]


def test_deviations_are_checked(tmp_path):
    good = pd.DataFrame(
        {"segments": [1, 1], "axis": ["yaw", "pitch"], "rms_deg": [0.5, 0.7], "max_abs_deg": [1, 2]}
    )
    good.to_csv(tmp_path / "deviations.csv", index=False)
    back = load_deviations(tmp_path / "deviations.csv")
    assert back["rms_deg"].tolist() == [0.5, 0.7] and back["max_abs_deg"].dtype == float
    good.drop(columns="axis").to_csv(tmp_path / "deviations.csv", index=False)
    with pytest.raises(ResultFileError, match=r"deviations\.csv: no column 'axis'"):
        load_deviations(tmp_path / "deviations.csv")
    good.assign(segments=[-1, 1]).to_csv(tmp_path / "deviations.csv", index=False)
    with pytest.raises(ResultFileError, match="column 'segments': counts are whole numbers"):
        load_deviations(tmp_path / "deviations.csv")
