"""Torch model files (RNN, BNN): declared sizes checked before anything is built.

The issue's cases: a hand-edited ``RNN.json`` with a wrong-sized scaler loaded
and predicted 182 mm instead of 6.9 mm; tampered sizes raised OverflowError,
ZeroDivisionError or allocated 480 GB; deeply nested or 5,000-digit JSON
raised RecursionError / ValueError. Each is now a ModelError naming the file
and the field. "Forged" edits recompute ``description_sha256``, as someone
who meant it would, so the size checks behind the hash are tested too.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from continuumlab.errors import ModelError
from continuumlab.models import load_model, make_model, save_model
from continuumlab.models import zoo as zoo_module

FAST = {
    "RNN": {"max_epochs": 30, "window": 1, "hidden_size": 8},
    "BNN": {"max_epochs": 30, "n_samples": 20, "hidden_sizes": (8, 8)},
}


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """name -> (description path, original document, fitted model, X)."""
    rng = np.random.default_rng(7)
    X = rng.uniform(-90, 90, (60, 2))
    Y = np.column_stack([X[:, 0] / 1.5, X[:, 1] / 1.732 - X[:, 0] / 3, -X[:, 1] / 1.732])
    out = {}
    folder = tmp_path_factory.mktemp("torch")
    for name, params in FAST.items():
        model = make_model(name, **params).fit(X, Y)
        meta = save_model(model, folder / name)
        out[name] = (meta, json.loads(meta.read_text()), model, X)
    return out


def _write(meta, document, forge=True):
    if forge:
        document["description_sha256"] = zoo_module.description_sha256(document)
    meta.write_text(json.dumps(document))


@pytest.fixture
def copy_of(saved, tmp_path):
    """Copy one saved model into tmp_path: (meta path, fresh document)."""

    def make(name):
        meta, document, _, _ = saved[name]
        for suffix in (".json", ".pt"):
            target = tmp_path / meta.with_suffix(suffix).name
            target.write_bytes(meta.with_suffix(suffix).read_bytes())
        return tmp_path / meta.name, json.loads(json.dumps(document))

    return make


def test_hand_edited_scaler_of_the_wrong_size_is_refused(copy_of, saved):
    meta, document = copy_of("RNN")
    document["state"]["x_scaler"]["mean"].append(0.0)
    document["state"]["x_scaler"]["scale"].append(1.0)
    _write(meta, document, forge=False)
    with pytest.raises(ModelError, match="does not match its description_sha256"):
        load_model(meta)
    _write(meta, document, forge=True)
    with pytest.raises(ModelError, match=r"state\.x_scaler\.mean has 3 entries, the declared"):
        load_model(meta)


def test_an_edited_number_is_refused_by_the_description_hash(copy_of):
    meta, document = copy_of("RNN")
    document["state"]["y_scaler"]["mean"][0] += 0.25  # right size, wrong value: 0.25 mm off
    _write(meta, document, forge=False)
    with pytest.raises(ModelError, match="edited or damaged"):
        load_model(meta)


def test_reindented_file_still_loads(copy_of, saved):
    # The hash is over the canonical JSON: layout is not content.
    meta, document = copy_of("BNN")
    meta.write_text(json.dumps(document, indent=7, sort_keys=True))
    _, _, model, X = saved["BNN"]
    np.testing.assert_array_equal(load_model(meta).predict(X), model.predict(X))


def _state(key, value):
    return lambda d: d["state"].__setitem__(key, value)


def _param(key, value):
    return lambda d: d["params"].__setitem__(key, value)


@pytest.mark.parametrize(
    ("name", "tamper", "message"),
    [
        ("RNN", _state("window", 0), r"state\.window must be a whole number from 1"),
        ("RNN", _state("window", 3), "n_features_in 2 is not a multiple of state.window 3"),
        ("RNN", _state("window", 1e300), r"state\.window must be a whole number"),
        ("RNN", _state("n_features_in", 10**30), r"state\.n_features_in must be a whole number"),
        ("RNN", _state("n_features_in", "2"), r"state\.n_features_in must be a whole number"),
        ("RNN", _state("n_outputs", True), r"state\.n_outputs must be a whole number"),
        ("RNN", _state("n_outputs", 2), r"state\.y_scaler\.mean has 3 entries"),
        ("RNN", _state("single_output", True), "single_output is true but state.n_outputs is 3"),
        ("RNN", _state("best_epoch", "x"), r"state\.best_epoch must be a whole number"),
        ("RNN", _param("hidden_size", 10**12), r"params\.hidden_size must be a whole number"),
        ("RNN", _param("hidden_size", 9), r"tensor 'rnn\.weight_ih_l0' has shape \(24, 2\)"),
        ("RNN", _param("num_layers", 2), r"tensor 'rnn\.weight_ih_l1' is missing"),
        ("RNN", _param("cell", "lstm"), r"has shape \(24, 2\), the declared sizes give \(32, 2\)"),
        ("RNN", _param("cell", "transformer"), "cell must be one of"),
        ("RNN", _param("random_state", -1), r"params\.random_state must be a whole number"),
        ("RNN", _param("n_threads", 10**6), r"params\.n_threads must be a whole number"),
        ("RNN", _param("learning_rate", "fast"), r"params\.learning_rate must be a number"),
        ("BNN", _param("hidden_sizes", [10**6]), r"params\.hidden_sizes\[0\] must be a whole"),
        ("BNN", _param("hidden_sizes", "16"), r"params\.hidden_sizes must be a list"),
        ("BNN", _param("hidden_sizes", [9, 8]), r"tensor 'theta_loc' has shape"),
        ("BNN", _param("n_samples", 10**9), r"params\.n_samples must be a whole number"),
        (
            "BNN",
            lambda d: d["params"].update(hidden_sizes=[100_000], n_samples=10_000),
            "posterior draws",
        ),
        ("BNN", _param("prior_scale", float("nan")), r"params\.prior_scale must be finite"),
        (
            "BNN",
            lambda d: d["state"]["y_scaler"].__setitem__("scale", [1.0, 0.0, 1.0]),
            r"state\.y_scaler\.scale must be positive",
        ),
        (
            "BNN",
            lambda d: d["state"]["x_scaler"].__setitem__("mean", [1.0, float("inf")]),
            r"state\.x_scaler\.mean holds a non-finite number",
        ),
        ("BNN", lambda d: d["state"].pop("x_scaler"), "state has no 'x_scaler'"),
        ("BNN", _state("history", {"epoch": [1, 2], "val_mae": [1.0]}), "one entry per epoch"),
    ],
)
def test_tampered_sizes_are_refused_before_anything_is_built(copy_of, name, tamper, message):
    meta, document = copy_of(name)
    tamper(document)
    _write(meta, document)
    with pytest.raises(ModelError, match=message) as info:
        load_model(meta)
    text = str(info.value)
    assert text.startswith(f"{meta}: ") and "\n" not in text and len(text) < 400


@pytest.mark.parametrize(
    "text",
    [
        "[" * 10_000 + "]" * 10_000,
        '{"format": "continuumlab.model", "format_version": ' + "7" * 5000 + "}",
        '{"format": "continuumlab.model", "x": ' + "[" * 50 + "]" * 50 + "}",
        "\ufeff{",
        "",
    ],
    ids=["nested-10000", "5000-digits", "nested-50", "bom-then-broken", "empty"],
)
def test_deep_or_huge_json_is_refused_in_one_line(copy_of, text):
    meta, _ = copy_of("RNN")
    meta.write_text(text)
    with pytest.raises(ModelError, match="not a continuumlab model description") as info:
        load_model(meta)
    assert len(str(info.value)) < 300  # the 5,000 digits are not echoed


def test_a_byte_order_mark_is_accepted(copy_of, saved):
    meta, document = copy_of("RNN")
    meta.write_text("\ufeff" + json.dumps(document), encoding="utf-8")
    _, _, model, X = saved["RNN"]
    np.testing.assert_array_equal(load_model(meta).predict(X), model.predict(X))


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.__setitem__("head.bias", t["head.bias"].double()), "expected torch.float32"),
        (lambda t: t["head.bias"].__setitem__(0, float("nan")), "NaN or infinite"),
        (lambda t: t.__setitem__("extra", torch.zeros(10**3)), "unexpected tensor 'extra'"),
        (lambda t: t.__setitem__("skip.weight", torch.zeros(3, 5)), r"\(3, 5\)"),
    ],
)
def test_tensors_of_the_wrong_dtype_shape_or_value_are_refused(copy_of, edit, message):
    # A re-saved tensor file with its checksum forged in the description.
    meta, document = copy_of("RNN")
    pt = meta.with_suffix(".pt")
    tensors = torch.load(pt, weights_only=True)
    edit(tensors)
    torch.save(tensors, pt)
    document["tensors_sha256"] = zoo_module._sha256(pt)
    _write(meta, document)
    with pytest.raises(ModelError, match=message):
        load_model(meta)


def test_files_without_a_description_hash_still_load(copy_of, saved):
    # Files saved before the hash existed: the size checks still guard them.
    meta, document = copy_of("RNN")
    document.pop("description_sha256")
    _write(meta, document, forge=False)
    _, _, model, X = saved["RNN"]
    np.testing.assert_array_equal(load_model(meta).predict(X), model.predict(X))
