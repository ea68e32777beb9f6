"""Loaded .skops models are checked before anything runs them (models/integrity.py).

The issue's case: a random forest whose child index is 1e9 segfaulted Python on
``predict``. Its reproduction runs in a subprocess (a crash fails the test there
instead of killing pytest), together with random edits of tree arrays, in
tests/properties/test_model_properties.py; here every kind of damage is refused
in process, before any prediction could run.
"""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import skops.io as sio
from sklearn.ensemble import GradientBoostingRegressor, HistGradientBoostingRegressor

from continuumlab.errors import ModelError
from continuumlab.models import load_model, make_model, save_model
from continuumlab.models.integrity import check_loaded_model
from model_files import SkopsFile, edit_tree


@pytest.fixture(scope="module")
def data():
    rng = np.random.default_rng(5)
    X = rng.uniform(-90, 90, (80, 2))
    Y = np.column_stack([X[:, 0] / 1.5, X[:, 1] / 1.732 - X[:, 0] / 3, -X[:, 1] / 1.732])
    return X, Y + rng.normal(0, 0.1, Y.shape)


@pytest.fixture(scope="module")
def forest_file(data, tmp_path_factory):
    X, Y = data
    model = make_model("RF", n_estimators=3).fit(X, Y)
    return save_model(model, tmp_path_factory.mktemp("rf") / "RF"), model


def _set(field, index, value):
    def edit(nodes):
        nodes[field][index] = value

    return edit


def _cycle(nodes):
    split = np.flatnonzero(nodes["left_child"] != -1)
    nodes["left_child"][split[1]] = split[0]  # a child that points back up the tree


def _shared_child(nodes):
    split = np.flatnonzero(nodes["left_child"] != -1)
    nodes["right_child"][split[0]] = nodes["left_child"][split[0]]


def _feature_of_first_split(value):
    def edit(nodes):
        nodes["feature"][np.flatnonzero(nodes["left_child"] != -1)[0]] = value

    return edit


def _one_child(nodes):
    leaf = np.flatnonzero(nodes["left_child"] == -1)[0]
    nodes["left_child"][leaf] = len(nodes) - 1


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (_set("left_child", 0, 10**9), "node 0 has left child 1000000000"),
        (_set("right_child", 0, -7), "node 0 has right child -7"),
        (_cycle, "a child must be numbered after its parent"),
        (_shared_child, "parents"),
        (_one_child, "has one child"),
        (_feature_of_first_split(10**9), "splits on feature 1000000000, outside"),
        (_feature_of_first_split(-3), "splits on feature -3"),
        (_set("threshold", 0, np.nan), "non-finite threshold"),
        (_set("threshold", 0, np.inf), "non-finite threshold"),
    ],
)
def test_damaged_tree_is_refused_on_load(forest_file, tmp_path, edit, message):
    path, _ = forest_file
    bad = edit_tree(path, tmp_path / "RF_bad.skops", edit)
    with pytest.raises(ModelError, match=message) as info:
        load_model(bad)
    assert str(bad) in str(info.value) and "\n" not in str(info.value)


def test_untouched_rewrite_still_loads(forest_file, data, tmp_path):
    # The editing helper itself changes nothing: the refusals above are the edits'.
    path, model = forest_file
    same = edit_tree(path, tmp_path / "RF_same.skops", lambda nodes: None)
    np.testing.assert_array_equal(load_model(same).predict(data[0]), model.predict(data[0]))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("max_depth", "1000000000000", "max_depth 1000000000000 is not the tree's depth"),
        ("max_depth", "1", "max_depth 1 is not the tree's depth"),
        ("node_count", "2", "node_count|not a readable"),
    ],
)
def test_tree_sizes_that_disagree_are_refused(forest_file, tmp_path, field, value, message):
    path, _ = forest_file
    f = SkopsFile(path)
    entry = f.trees()[0]["content"]["content"][field]
    entry.update(content=value, __id__=987654321)  # a fresh id: skops memoises by id
    with pytest.raises(ModelError, match=message):
        load_model(f.write(tmp_path / "RF_bad.skops"))


# -- estimators whose arrays disagree with n_features_in_ (checked on the objects) ------


_FITTED: dict = {}


def _fitted(name, data, **params):
    """A fitted model, fitted once per module (the tests damage deep copies of it)."""
    key = (name, tuple(sorted(params.items())))
    if key not in _FITTED:
        X, Y = data
        _FITTED[key] = make_model(name, **params).fit(X, Y)
    return _FITTED[key]


def _damage(model, path, value):
    """Set ``path`` (attribute names and indices) of a deep copy of ``model`` to ``value``."""
    model = copy.deepcopy(model)
    obj = model
    for step in path[:-1]:
        obj = obj[step] if isinstance(step, int) else getattr(obj, step)
    setattr(obj, path[-1], value(getattr(obj, path[-1])))
    return model


@pytest.mark.parametrize(
    ("name", "path", "value", "message"),
    [
        ("Ridge", ("steps", 1, 1, "coef_"), lambda c: c[:, :1], r"coef_ has shape \(3, 1\)"),
        ("Ridge", ("steps", 1, 1, "intercept_"), lambda c: c[:1], r"intercept_ has shape \(1,\)"),
        ("Ridge", ("steps", 0, 1, "mean_"), lambda m: m[:1], r"mean_ has shape \(1,\)"),
        ("Ridge", ("steps", 0, 1, "scale_"), lambda s: 0 * s, "scale_ must be positive"),
        ("Lasso", ("steps", 1, 1, "coef_"), lambda c: np.nan * c, "NaN or infinite"),
        (
            "SVR",
            ("regressor_", "steps", 1, 1, "estimators_", 0, "support_vectors_"),
            lambda v: v[:, :1],
            r"support_vectors_ has shape",
        ),
        (
            "SVR",
            ("regressor_", "steps", 1, 1, "estimators_", 0, "_dual_coef_"),
            lambda d: d[:, :2],
            r"_dual_coef_ has shape",
        ),
        (
            "SVR",
            ("transformer_", "scale_"),
            lambda s: s[:1],
            r"scale_ has shape \(1,\)",
        ),
        ("GPR", ("estimators_", 0, "X_train_"), lambda x: x[:, :1], r"X_train_ has shape"),
        ("GPR", ("estimators_", 1, "alpha_"), lambda a: a[:-1], r"alpha_ has shape"),
        ("GPR", ("estimators_", 2, "L_"), lambda L: L.T.copy(), "lower Cholesky factor"),
        ("GPR", ("scaler_", "mean_"), lambda m: m[:1], r"mean_ has shape"),
        ("RF", ("estimators_", 1, "n_features_in_"), lambda n: 5, "n_features_in_ is 5"),
        ("GB", ("estimators_", 0, "estimators_"), lambda e: e[:, [0, 0]], "grid of shape"),
    ],
)
def test_arrays_inconsistent_with_the_declared_sizes_are_refused(name, path, value, message, data):
    params = {"n_estimators": 5} if name in ("RF", "GB") else {}
    model = _fitted(name, data, **params)
    check_loaded_model(model, "f.skops")  # the undamaged model passes
    with pytest.raises(ModelError, match=message) as info:
        check_loaded_model(_damage(model, path, value), "f.skops")
    assert str(info.value).startswith("f.skops: ")


def test_wrong_sized_ridge_intercept_in_a_file_is_refused(data, tmp_path):
    # One intercept for three tendons would broadcast silently: the same offset on all.
    model = _damage(_fitted("Ridge", data), ("steps", 1, 1, "intercept_"), lambda c: c[:1])
    sio.dump(model, tmp_path / "Ridge.skops")
    with pytest.raises(ModelError, match=r"Ridge\.skops: .*intercept_ has shape"):
        load_model(tmp_path / "Ridge.skops")


def test_gradient_boosting_and_histogram_trees_are_checked(data):
    X, Y = data
    gb = GradientBoostingRegressor(n_estimators=4, max_depth=2).fit(X, Y[:, 0])
    check_loaded_model(gb, "gb")
    bad = copy.deepcopy(gb)
    bad.init_.constant_ = np.zeros((1, 3))
    with pytest.raises(ModelError, match="init_ must predict 1"):
        check_loaded_model(bad, "gb")

    hgb = HistGradientBoostingRegressor(max_iter=5, max_leaf_nodes=4).fit(X, Y[:, 0])
    check_loaded_model(hgb, "hgb")
    for field, value, message in [
        ("left", 10**6, "a child must be numbered after its parent"),
        ("feature_idx", 7, r"outside \[0, 2\)"),
        ("num_threshold", np.nan, "NaN threshold"),
    ]:
        bad = copy.deepcopy(hgb)
        nodes = bad._predictors[0][0].nodes
        nodes[field][np.flatnonzero(nodes["is_leaf"] == 0)[0]] = value
        with pytest.raises(ModelError, match=message):
            check_loaded_model(bad, "hgb")


def test_sparse_gaussian_process_posterior_is_checked(data):
    model = _fitted("GPR", data, max_exact_rows=40, n_inducing=12)
    check_loaded_model(model, "gpr")
    for attr, value, message in [
        ("inducing", lambda z: z[:, :1], "inducing has 1 columns"),
        ("weights", lambda w: w[:-1], r"weights has shape"),
        ("noise", lambda n: -1.0, "noise must be a positive finite number"),
    ]:
        bad = _damage(model, ("sparse_", 0, attr), value)
        with pytest.raises(ModelError, match=message):
            check_loaded_model(bad, "gpr")


def test_every_builtin_skops_model_round_trips_through_the_checks(data, tmp_path):
    # The checks refuse nothing that save_model writes (the round trip of test_zoo
    # covers exact predictions; here, every scikit-learn model with default sizes).
    X, _ = data
    for name in ("RF", "GB", "Lasso", "Ridge", "SVR", "GPR"):
        params = {"n_estimators": 10} if name in ("RF", "GB") else {}
        model = _fitted(name, data, **params)
        loaded = load_model(save_model(model, tmp_path / name))
        np.testing.assert_array_equal(loaded.predict(X[:5]), model.predict(X[:5]))


def test_trusted_type_with_a_huge_tree_size_in_the_schema_is_refused(forest_file, tmp_path):
    path, _ = forest_file
    f = SkopsFile(path)
    args = f.trees()[0]["__reduce__"]["args"]["content"]
    args[2].update(content="1000000", __id__=123456789)  # n_outputs, past n_classes' length
    with pytest.raises(ModelError, match=r"not a readable \.skops model file"):
        load_model(f.write(tmp_path / "RF_bad.skops"))
    assert json.loads(f.files["schema.json"])  # the edit was written as valid JSON


def test_the_checks_import_no_private_scikit_learn_module():
    # Loading must survive a scikit-learn upgrade that moves its internals: the
    # checks go through public classes and attributes only.
    import ast
    import importlib

    for name in ("integrity", "tree_structure"):
        module = importlib.import_module(f"continuumlab.models.{name}")
        tree = ast.parse(open(module.__file__, encoding="utf-8").read())
        for node in ast.walk(tree):
            names = (
                [node.module or ""]
                if isinstance(node, ast.ImportFrom)
                else [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else []
            )
            for imported in names:
                parts = imported.split(".")
                assert not (parts[0] == "sklearn" and any(p.startswith("_") for p in parts)), (
                    f"{name}.py imports {imported}"
                )
