"""Faults in a collection's checkpoint (issue 13, row C): kills, damaged and edited chunks.

Every fault either resumes to exactly the rows of an uninterrupted collection
or is refused with one line that names the checkpoint folder and says to delete
it; an edited chunk's values never reach the dataset.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile

import numpy as np
import pandas as pd
import pytest

from continuumlab.collection.checkpoint import MANIFEST, Checkpoint
from continuumlab.collection.collect import collect
from continuumlab.collection.designs import GridDesign
from continuumlab.collection.noise import Noise
from continuumlab.errors import DatasetError
from doubles import AffineRobot

DESIGN = GridDesign(step_deg=15)  # 169 targets: three chunks of targets, then rows
KW = dict(repeats=2, seed=4, noise=Noise(0.05, 0.01), progress=False)


def _robot(**kw):
    return AffineRobot(gain=[[0.9, 0.1], [-0.05, 0.95]], offset_deg=[-2.0, 1.0], limit_deg=70, **kw)


@pytest.fixture(scope="module")
def whole():
    """The uninterrupted collection's rows, and how many settles it took (the kill points)."""
    robot = _robot()
    frame = collect(robot, DESIGN, **KW).frame
    return frame, robot.settled


@pytest.fixture
def full(whole):
    return whole[0]


@pytest.fixture
def finished(tmp_path):
    ckpt = tmp_path / "ckpt"
    collect(_robot(), DESIGN, checkpoint=ckpt, **KW)
    return ckpt


def _chunks(ckpt):
    return sorted(p for p in ckpt.glob("[!.]*.npz"))


def _refused(ckpt, match):
    with pytest.raises(DatasetError) as exc:
        collect(_robot(), DESIGN, checkpoint=ckpt, **KW)
    msg = str(exc.value)
    assert "\n" not in msg and msg.startswith(f"{ckpt}: damaged checkpoint")
    assert f"delete the folder {ckpt}" in msg and match in msg, msg
    return msg


def test_every_chunk_has_its_hash_in_the_manifest(finished):
    doc = json.loads((finished / MANIFEST).read_text())
    chunks = _chunks(finished)
    assert len(chunks) >= 4 and set(doc["chunks"]) == {p.name for p in chunks}
    for p in chunks:
        assert doc["chunks"][p.name] == hashlib.sha256(p.read_bytes()).hexdigest()


@pytest.mark.parametrize("which", [0, -1])
def test_an_edited_chunk_is_refused_and_its_values_never_used(finished, which):
    path = _chunks(finished)[which]
    with np.load(path) as z:
        arrays = {k: z[k].copy() for k in z.files}
    name = next(k for k, v in arrays.items() if v.dtype.kind == "f")
    arrays[name].flat[0] += 1.0  # a plausible edit: a valid file with one changed value
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    path.write_bytes(buf.getvalue())
    _refused(finished, f"{path.name} was changed")


@pytest.mark.parametrize(
    "damage",
    [
        lambda raw: raw[: len(raw) // 2],  # truncated (a full disk, a copy cut short)
        lambda raw: b"",  # emptied
        lambda raw: raw[:100] + bytes(b ^ 0xFF for b in raw[100:500]) + raw[500:],  # flipped
        lambda raw: b"not a zip file at all",
    ],
)
def test_a_damaged_chunk_is_refused(finished, damage):
    path = _chunks(finished)[1]
    path.write_bytes(damage(path.read_bytes()))
    _refused(finished, "was changed")


def test_a_chunk_that_matches_its_hash_but_does_not_load_is_refused(finished):
    # the manifest rewritten too (by hand, or a tool): the chunk is hashed as listed,
    # but np.load fails (BadZipFile): still one line, naming the folder
    path = _chunks(finished)[0]
    path.write_bytes(b"PK\x03\x04 but no zip archive")
    doc = json.loads((finished / MANIFEST).read_text())
    doc["chunks"][path.name] = hashlib.sha256(path.read_bytes()).hexdigest()
    (finished / MANIFEST).write_text(json.dumps(doc))
    assert not zipfile.is_zipfile(path)
    _refused(finished, "BadZipFile")


def test_a_chunk_that_matches_its_hash_but_misses_an_array_is_refused(finished):
    # a valid npz, hashed as listed, without one of the arrays its phase's chunks hold
    path = _chunks(finished)[0]
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files[1:]}
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    path.write_bytes(buffer.getvalue())
    doc = json.loads((finished / MANIFEST).read_text())
    doc["chunks"][path.name] = hashlib.sha256(path.read_bytes()).hexdigest()
    (finished / MANIFEST).write_text(json.dumps(doc))
    _refused(finished, "chunks hold different arrays")


@pytest.mark.parametrize(
    "manifest, match",
    [
        ("{not json", "unreadable manifest.json"),
        ("[1, 2]", "manifest.json is not a JSON object"),
        ("[" * 100_000, "unreadable manifest.json"),
        ('{"digest": "x", "chunks": ["a"]}', "malformed chunk hashes"),
    ],
)
def test_a_damaged_manifest_is_refused(finished, manifest, match):
    (finished / MANIFEST).write_text(manifest)
    _refused(finished, match)


def test_a_deleted_chunk_is_computed_again(finished, full):
    _chunks(finished)[2].unlink()
    again = collect(_robot(), DESIGN, checkpoint=finished, **KW)
    pd.testing.assert_frame_equal(again.frame, full, check_exact=True)


@pytest.mark.parametrize("seed", range(10))
def test_killed_at_a_random_point_resumes_to_the_same_rows(tmp_path, whole, seed, monkeypatch):
    """A kill after a random number of settles, then one between a chunk and its hash."""
    full, settles = whole
    stop_at = int(np.random.default_rng(seed).integers(1, settles))

    def interrupt(settled):
        if settled >= stop_at:
            raise KeyboardInterrupt

    ckpt = tmp_path / "ckpt"
    with pytest.raises(KeyboardInterrupt):
        collect(_robot(on_settle=interrupt), DESIGN, checkpoint=ckpt, **KW)
    assert not list(ckpt.glob(".*"))  # no half-written temporary file left
    # second kill: after the next chunk is in place, before its hash is recorded (the
    # manifest exists already, so the first manifest write of this run is that one)
    original = Checkpoint._write_manifest

    def killed_writing_manifest(self):
        monkeypatch.setattr(Checkpoint, "_write_manifest", original)
        raise KeyboardInterrupt

    monkeypatch.setattr(Checkpoint, "_write_manifest", killed_writing_manifest)
    try:
        collect(_robot(), DESIGN, checkpoint=ckpt, **KW)
    except KeyboardInterrupt:
        pass
    monkeypatch.setattr(Checkpoint, "_write_manifest", original)
    resumed = collect(_robot(), DESIGN, checkpoint=ckpt, **KW)
    pd.testing.assert_frame_equal(resumed.frame, full, check_exact=True)
