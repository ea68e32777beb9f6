"""The zoo: registry, estimator contract, accuracy against a known noise floor, persistence."""

from __future__ import annotations

import json

import numpy as np
import pytest
import skops.io as sio
import torch
from sklearn.base import clone
from sklearn.preprocessing import FunctionTransformer

from continuumlab.errors import ModelError
from continuumlab.models import (
    MODEL_NAMES,
    available_models,
    default_zoo,
    load_model,
    make_model,
    model_description,
    register_model,
    save_model,
)
from continuumlab.models import zoo as zoo_module

# Short trainings for the networks where a test only checks plumbing.
FAST = {
    "GB": {"n_estimators": 30},
    "BNN": {"max_epochs": 40, "n_samples": 30},
    "RNN": {"max_epochs": 40, "window": 1},
}


def write_forged(meta, document) -> None:
    """Write an edited description with a matching description_sha256 (as a forger would)."""
    document["description_sha256"] = zoo_module.description_sha256(document)
    meta.write_text(json.dumps(document))


def fast_model(name: str, seed: int = 0):
    return make_model(name, seed, **FAST.get(name, {}))


def plain_params(model) -> dict:
    """Every nested hyperparameter, with sub-estimators replaced by their class names."""

    def plain(value):
        if hasattr(value, "get_params"):
            return type(value).__name__
        if isinstance(value, list | tuple):
            return [plain(v) for v in value]
        return value

    return {key: plain(value) for key, value in model.get_params(deep=True).items()}


@pytest.fixture(scope="module")
def small_data():
    rng = np.random.default_rng(3)
    X = rng.uniform(-90, 90, (120, 2))
    Y = np.column_stack(
        [X[:, 0] / 1.5, X[:, 1] / 1.732 - X[:, 0] / 3, -X[:, 1] / 1.732 - X[:, 0] / 3]
    )
    Y += 0.01 * (X[:, :1] ** 2) / 90 + rng.normal(0, 0.1, Y.shape)
    return X, Y


def test_model_names_are_the_eight_in_order():
    assert MODEL_NAMES == ("RF", "GB", "Lasso", "Ridge", "SVR", "GPR", "BNN", "RNN")
    assert list(default_zoo()) == list(MODEL_NAMES)
    assert all(model_description(name) for name in MODEL_NAMES)


def test_ridge_recovers_a_known_linear_map_exactly():
    rng = np.random.default_rng(0)
    A = np.array([[1 / 1.5, 0.0], [-1 / 3, 1 / 1.732], [-1 / 3, -1 / 1.732]])
    offset = np.array([0.5, -1.25, 2.0])
    X = rng.uniform(-90, 90, (50, 2))
    model = make_model("Ridge", alpha=1e-10).fit(X, X @ A.T + offset)
    X_new = rng.uniform(-90, 90, (20, 2))
    np.testing.assert_allclose(model.predict(X_new), X_new @ A.T + offset, atol=1e-8)
    # Coefficients in degrees: the pipeline's standardisation undone by hand.
    scaler, ridge = model.named_steps["scale"], model.named_steps["ridge"]
    np.testing.assert_allclose(ridge.coef_ / scaler.scale_, A, atol=1e-10)


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_every_model_fits_predicts_and_clones(name, small_data):
    X, Y = small_data
    model = fast_model(name)
    assert model.fit(X, Y) is model
    pred = model.predict(X[:7])
    assert pred.shape == (7, 3) and np.isfinite(pred).all()
    twin = clone(model)
    assert set(twin.get_params(deep=True)) == set(model.get_params(deep=True))
    assert plain_params(twin) == plain_params(model)
    # A clone is unfitted: it must be fitted before predicting.
    with pytest.raises(Exception, match=r"(?i)fit"):
        twin.predict(X[:2])


def test_uncertainty_models_return_std_in_mm(small_data):
    X, Y = small_data
    for name in ("GPR", "BNN"):
        mean, std = fast_model(name).fit(X, Y).predict(X[:5], return_std=True)
        assert mean.shape == std.shape == (5, 3)
        # Noise is 0.1 mm on outputs of tens of mm: a std in mm is well below 1 mm
        # for GPR; the briefly trained BNN is looser but must not be in std units.
        assert (std > 0).all() and std.max() < 10, name


def test_best_model_reaches_the_noise_floor(synthetic_map):
    """On the default grid (361 targets x 5 repeats) with Gaussian noise sigma = 0.1 mm,
    test MSE = sigma^2 + model error: the best model must be within 1.2 sigma^2."""
    data = synthetic_map(step=10, repeats=5, sigma=0.1, seed=0)
    train, test = data.split(test_share=0.2, seed=1)
    ratios, truth_ratios = {}, {}
    for name in ("GPR", "SVR"):
        pred = make_model(name).fit(data.X[train], data.Y[train]).predict(data.X[test])
        ratios[name] = np.mean((pred - data.Y[test]) ** 2) / data.sigma**2
        truth_ratios[name] = np.mean((pred - data.F[test]) ** 2) / data.sigma**2
    best = min(ratios, key=ratios.get)
    # 1080 test residuals: the noise part alone scatters by about +-5 % around 1.
    assert 0.85 < ratios[best] < 1.2, ratios
    # Against the noise-free truth the model error itself is a small part of sigma^2.
    assert truth_ratios[best] < 0.2, truth_ratios
    # Linear models cannot follow the curvature: far above the floor (the test can fail
    # in the other direction too, if the map were accidentally linear).
    ridge = make_model("Ridge").fit(data.X[train], data.Y[train]).predict(data.X[test])
    assert np.mean((ridge - data.Y[test]) ** 2) / data.sigma**2 > 10


@pytest.mark.parametrize("name", ["RF", "GB", "GPR", "SVR"])
def test_same_seed_same_predictions(name, small_data):
    X, Y = small_data
    a = make_model(name, seed=7).fit(X, Y).predict(X)
    b = make_model(name, seed=7).fit(X, Y).predict(X)
    np.testing.assert_array_equal(a, b)


def test_seed_is_honoured(small_data):
    X, Y = small_data
    a = make_model("RF", seed=1).fit(X, Y).predict(X)
    b = make_model("RF", seed=2).fit(X, Y).predict(X)
    assert not np.array_equal(a, b)


def test_unknown_model_lists_the_known_names():
    with pytest.raises(ModelError) as err:
        make_model("XGBoost")
    for name in MODEL_NAMES:
        assert name in str(err.value)
    with pytest.raises(ModelError, match="known models"):
        default_zoo(names=["GB", "nope"])


def test_names_are_case_insensitive_and_params_resolve():
    assert list(default_zoo(names=["gpr", "GB", "gb"])) == ["GB", "GPR"]
    assert make_model("svr", C=3.0).get_params()["regressor__svr__estimator__C"] == 3.0
    assert make_model("BNN", max_epochs=3).max_epochs == 3
    with pytest.raises(ModelError, match="no parameter 'colour'"):
        make_model("GB", colour="red")


def test_register_model_joins_the_zoo(monkeypatch, small_data):
    monkeypatch.setattr(zoo_module, "_REGISTRY", dict(zoo_module._REGISTRY))
    from sklearn.neighbors import KNeighborsRegressor

    register_model("KNN", lambda seed: KNeighborsRegressor(n_neighbors=3), "3 nearest neighbours")
    assert available_models()[-1] == "KNN"
    assert model_description("knn") == "3 nearest neighbours"
    X, Y = small_data
    assert make_model("KNN").fit(X, Y).predict(X[:2]).shape == (2, 3)
    assert "KNN" in default_zoo(names=["KNN"])
    with pytest.raises(ModelError, match="already registered"):
        register_model("knn", lambda seed: KNeighborsRegressor(), "again")
    with pytest.raises(ModelError, match="letters, digits"):
        register_model("bad name", lambda seed: KNeighborsRegressor(), "space")


# -- persistence -----------------------------------------------------------------


@pytest.mark.parametrize("name", MODEL_NAMES)
def test_save_load_round_trip_is_exact(name, small_data, tmp_path):
    X, Y = small_data
    model = fast_model(name).fit(X, Y)
    written = save_model(model, tmp_path / "models" / name)
    expected_suffix = ".json" if name in ("BNN", "RNN") else ".skops"
    assert written.suffix == expected_suffix and written.is_file()
    if name in ("BNN", "RNN"):
        assert (tmp_path / "models" / f"{name}.pt").is_file()
    loaded = load_model(written)
    assert type(loaded) is type(model)
    np.testing.assert_array_equal(loaded.predict(X), model.predict(X))
    assert loaded.get_params(deep=False).keys() == model.get_params(deep=False).keys()
    if name in ("GPR", "BNN"):
        for got, want in zip(
            loaded.predict(X, return_std=True), model.predict(X, return_std=True), strict=True
        ):
            np.testing.assert_array_equal(got, want)
    if name in ("BNN", "RNN"):
        assert loaded.history_ == model.history_
        assert loaded.get_params(deep=False) == model.get_params(deep=False)
    # The stem alone finds the model too.
    np.testing.assert_array_equal(
        load_model(tmp_path / "models" / name).predict(X[:3]), model.predict(X[:3])
    )


def test_tampered_skops_file_is_refused(small_data, tmp_path):
    X, Y = small_data
    path = save_model(fast_model("GB").fit(X, Y), tmp_path / "GB")
    raw = bytearray(path.read_bytes())
    middle = len(raw) // 2
    raw[middle : middle + 64] = b"\x00" * 64
    path.write_bytes(bytes(raw))
    with pytest.raises(ModelError, match=r"GB\.skops"):
        load_model(path)


def test_foreign_files_are_refused(tmp_path):
    (tmp_path / "a.skops").write_text("this is not a model")
    with pytest.raises(ModelError, match="not a readable"):
        load_model(tmp_path / "a.skops")
    (tmp_path / "b.json").write_text(json.dumps({"hello": "world"}))
    with pytest.raises(ModelError, match="not a continuumlab model"):
        load_model(tmp_path / "b.json")
    with pytest.raises(ModelError, match="no model file"):
        load_model(tmp_path / "missing")
    # A valid skops file of something that is not a model.
    sio.dump({"coefficients": [1, 2, 3]}, tmp_path / "c.skops")
    with pytest.raises(ModelError, match="not a fitted model"):
        load_model(tmp_path / "c.skops")


def test_skops_file_with_untrusted_type_is_refused(tmp_path):
    # np.exp inside a transformer is fine for skops, but an arbitrary callable
    # from another module is a type we never listed.
    risky = FunctionTransformer(func=json.loads)
    sio.dump(risky, tmp_path / "risky.skops")
    with pytest.raises(ModelError, match="untrusted types"):
        load_model(tmp_path / "risky.skops")


def test_tampered_or_swapped_torch_files_are_refused(small_data, tmp_path):
    X, Y = small_data
    meta = save_model(fast_model("RNN").fit(X, Y), tmp_path / "RNN")
    pt = meta.with_suffix(".pt")
    original = pt.read_bytes()

    # One changed byte in the tensors: the checksum in the JSON no longer matches.
    raw = bytearray(original)
    raw[-20] ^= 0xFF
    pt.write_bytes(bytes(raw))
    with pytest.raises(ModelError, match="SHA-256"):
        load_model(meta)

    # A tensor file that carries a pickled object, with a forged checksum: weights_only refuses.
    torch.save({"payload": FunctionTransformer()}, pt)
    document = json.loads(meta.read_text())
    document["tensors_sha256"] = zoo_module._sha256(pt)
    write_forged(meta, document)
    with pytest.raises(ModelError, match="not a tensor file"):
        load_model(meta)

    # A JSON that names a class that is not ours.
    pt.write_bytes(original)
    document["tensors_sha256"] = zoo_module._sha256(pt)
    document["class"] = "subprocess.Popen"
    write_forged(meta, document)
    with pytest.raises(ModelError, match="unknown model class"):
        load_model(meta)

    # Restored correctly, it loads again (the checks above were not always failing).
    document["class"] = "RNNRegressor"
    write_forged(meta, document)
    assert load_model(meta).predict(X[:2]).shape == (2, 3)


@pytest.mark.parametrize("name", ["GPR", "BNN", "RNN"])
def test_one_dimensional_target_gives_one_dimensional_predictions(name, small_data):
    # scikit-learn convention, which the custom estimators follow like the others.
    X, Y = small_data
    model = fast_model(name).fit(X, Y[:, 0])
    assert model.predict(X[:4]).shape == (4,)


@pytest.mark.parametrize("name", ["RNN", "BNN"])
@pytest.mark.parametrize(
    ("tamper", "message"),
    [
        (lambda d: d.update(tensors_file="sub/X.pt"), "bare name"),
        (lambda d: d.update(tensors_file="../X.pt"), "bare name"),
        (lambda d: d.update(tensors_file=7), "bare name"),
        (lambda d: d.update(params=[1, 2]), "'params' must be a JSON object"),
        (lambda d: d.update(state=5), "'state' must be a JSON object"),
        (lambda d: d["state"].update(history=[1]), "'history' must be a JSON object"),
        (lambda d: d["state"].update(history={"epoch": "abc"}), "'history' must be a JSON"),
        (lambda d: d["state"].update(x_scaler=[0.0]), "state.x_scaler must be an object"),
        (lambda d: d["state"].pop("n_outputs"), "state has no 'n_outputs'"),
        (lambda d: d["params"].update(no_such_param=1), "params.no_such_param is not a param"),
    ],
)
def test_tampered_torch_description_raises_model_error(name, tamper, message, small_data, tmp_path):
    X, Y = small_data
    meta = save_model(fast_model(name).fit(X[:40], Y[:40]), tmp_path / name)
    document = json.loads(meta.read_text())
    assert load_model(meta).predict(X[:2]).shape == (2, 3)  # untouched, it loads
    tamper(document)
    write_forged(meta, document)
    with pytest.raises(ModelError, match=message) as info:
        load_model(meta)
    assert str(meta) in str(info.value)  # the message names the file


@pytest.mark.parametrize("name", ["RNN", "BNN"])
def test_fit_and_predict_leave_the_callers_torch_random_state_alone(name, small_data):
    X, Y = small_data
    torch.manual_seed(123)
    expected = torch.rand(5)
    torch.manual_seed(123)
    model = fast_model(name).fit(X[:40], Y[:40])
    model.predict(X[:5])
    np.testing.assert_array_equal(torch.rand(5).numpy(), expected.numpy())


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: load_model(None), "a model path must be a non-empty path, got None"),
        (lambda: load_model(5), "a model path must be a non-empty path"),
        (lambda: load_model(""), "a model path must be a non-empty path"),
        (lambda: make_model("Ridge", seed="x"), "seed must be a whole number, got 'x'"),
        (lambda: make_model("Ridge", seed=1.5), "seed must be a whole number, got 1.5"),
        (lambda: save_model(make_model("RNN"), "unused/RNN"), "RNNRegressor .*it is not fitted"),
        (lambda: save_model(make_model("Ridge"), "unused/Ridge"), "Pipeline .*it is not fitted"),
    ],
)
def test_api_misuse_is_a_model_error(call, message):
    with pytest.raises(ModelError, match=message):
        call()


def test_a_skops_file_of_an_unfitted_model_is_refused(tmp_path):
    sio.dump(make_model("Ridge"), tmp_path / "Ridge.skops")
    with pytest.raises(ModelError, match="holds an unfitted Pipeline"):
        load_model(tmp_path / "Ridge.skops")
