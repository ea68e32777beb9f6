"""load_model_once: a run's stages read each saved fit once, and never a stale one."""

from __future__ import annotations

import os

import numpy as np
import pytest
from sklearn.linear_model import Ridge

from continuumlab.errors import ModelError
from continuumlab.models import save_model
from continuumlab.models.zoo import load_model_once


def _data(seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-40, 40, (30, 2))
    return X, X @ rng.normal(size=(2, 3))


def test_an_unchanged_file_is_read_once_and_predicts_as_saved(tmp_path):
    X, Y = _data(0)
    model = Ridge(alpha=1e-6).fit(X, Y)
    save_model(model, tmp_path / "Ridge")
    first = load_model_once(tmp_path / "Ridge")
    assert load_model_once(tmp_path / "Ridge") is first
    np.testing.assert_array_equal(first.predict(X), model.predict(X))


def test_a_file_written_again_is_read_again(tmp_path):
    X, Y = _data(1)
    save_model(Ridge().fit(X, Y), tmp_path / "Ridge")
    old = load_model_once(tmp_path / "Ridge")
    other = Ridge().fit(X, -Y)  # another map: a stale model would predict the sign wrong
    path = save_model(other, tmp_path / "Ridge")
    st = path.stat()  # even within the clock's resolution: the time is moved on explicitly
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    new = load_model_once(tmp_path / "Ridge")
    assert new is not old
    np.testing.assert_allclose(new.predict(X), other.predict(X))


def test_a_missing_or_damaged_file_is_still_an_error(tmp_path):
    with pytest.raises(ModelError, match="no model file"):
        load_model_once(tmp_path / "nope")
    X, Y = _data(2)
    path = save_model(Ridge().fit(X, Y), tmp_path / "Ridge")
    load_model_once(tmp_path / "Ridge")
    path.write_bytes(b"not a zip")
    with pytest.raises(ModelError, match="not a readable"):
        load_model_once(tmp_path / "Ridge")


def test_a_model_just_saved_is_given_back_without_reading_until_rewritten(tmp_path):
    from continuumlab.models.zoo import remember_saved_model

    X, Y = _data(3)
    model = Ridge().fit(X, Y)
    save_model(model, tmp_path / "Ridge")
    remember_saved_model(tmp_path / "Ridge", model)
    assert load_model_once(tmp_path / "Ridge") is model  # the fitted object, not a reread
    other = Ridge().fit(X, -Y)
    path = save_model(other, tmp_path / "Ridge")  # written again, not remembered
    st = path.stat()
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    reread = load_model_once(tmp_path / "Ridge")
    assert reread is not model
    np.testing.assert_allclose(reread.predict(X), other.predict(X))
