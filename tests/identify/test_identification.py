"""identify(): the whole identification on a synthetic robot with a known law."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sklearn.linear_model import LinearRegression
from sklearn.neighbors import KNeighborsRegressor
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import PolynomialFeatures

from continuumlab.controllers import PolynomialTransferFunction, TransferFunctionError
from continuumlab.data import Dataset
from continuumlab.evaluate import split_by_target
from continuumlab.identify import Identification, identify, load_transfer_functions
from continuumlab.identify.identification import FunctionReport

PAPER_TERMS = ["1", "alpha", "beta", "alpha^2", "alpha*beta", "beta^2"]
NOISE_MM = 0.02


def law(X):
    """A quadratic robot: baseline plus gravity-like terms (mm)."""
    a, b = X[:, 0], X[:, 1]
    return np.column_stack(
        [a / 1.5 + 2e-4 * a * b, b / 1.732 - a / 3 + 1e-3 * b**2, -b / 1.732 - a / 3 + 1.0]
    )


@pytest.fixture(scope="module")
def dataset():
    rng = np.random.default_rng(0)
    axis = np.arange(-90.0, 91.0, 15.0)
    targets = np.array(np.meshgrid(axis, axis)).reshape(2, -1).T
    X = np.repeat(targets, 3, axis=0)
    Y = law(X) + rng.normal(0, NOISE_MM, (len(X), 3))
    return Dataset.from_arrays(X, Y)


@pytest.fixture(scope="module")
def split(dataset):
    return split_by_target(dataset.usable().groups, folds=5, test_size=0.2, seed=0)


@pytest.fixture(scope="module")
def fitted(dataset, split):
    clean = dataset.usable()
    X, Y = clean.X[split.train], clean.Y[split.train]
    return {
        "quadratic": make_pipeline(PolynomialFeatures(2), LinearRegression()).fit(X, Y),
        "KNN": KNeighborsRegressor(n_neighbors=9).fit(X, Y),
    }


@pytest.fixture(scope="module")
def ident(dataset, fitted, split):
    return identify(dataset, fitted, split=split, grid_step_deg=5.0)


def test_direct_fit_recovers_the_law_and_sits_at_the_noise_floor(ident):
    direct = ident.functions["poly2:direct"]
    assert list(direct.terms) == PAPER_TERMS
    expected = [[0, 1 / 1.5, 0, 0, 2e-4, 0], [0, -1 / 3, 1 / 1.732, 0, 0, 1e-3],
                [1.0, -1 / 3, -1 / 1.732, 0, 0, 0]]  # fmt: skip
    np.testing.assert_allclose(direct.coefficients, expected, atol=3e-3)
    # the law is in the model class: the held-out MSE is the noise (0.02² mm²)
    assert ident.reports["poly2:direct"].test_mse == pytest.approx(NOISE_MM**2, rel=0.3)
    assert 0.7 < ident.reports["poly2:direct"].mse_ratio_to_noise_floor < 1.4


def test_each_model_is_distilled_with_its_fidelity(ident):
    quad, knn = ident.functions["poly2:quadratic"], ident.functions["poly2:KNN"]
    assert quad.name == "poly2:quadratic" and knn.name == "poly2:KNN"
    # a quadratic model distils exactly into a quadratic; KNN's steps do not
    assert ident.reports["poly2:quadratic"].fidelity_r2 == pytest.approx(1.0, abs=1e-10)
    assert ident.reports["poly2:KNN"].fidelity_r2 < ident.reports["poly2:quadratic"].fidelity_r2
    assert not np.allclose(quad.coefficients, knn.coefficients, atol=1e-4)
    assert ident.reports["poly2:direct"].fidelity_r2 is None
    assert ident.fidelity_r2["poly2:KNN"] == ident.reports["poly2:KNN"].fidelity_r2
    assert ident.test_mse["poly2:KNN"] == ident.reports["poly2:KNN"].test_mse
    # every dictionary is keyed by the names users see: the functions' own names
    assert set(ident.functions) == {"poly2:direct", "poly2:quadratic", "poly2:KNN",
                                    "compact:quadratic", "compact:KNN"}  # fmt: skip
    assert all(key == tf.name for key, tf in ident.functions.items())
    assert ident.reports.keys() == ident.functions.keys() == ident.controllers.keys()
    assert ident.best in ident.functions and ident.to_frame().index.tolist() == list(
        ident.functions
    )


def test_every_model_gets_a_compact_controller_near_the_noise_floor(ident):
    assert ident.compacts == {"quadratic": "compact:quadratic", "KNN": "compact:KNN"}
    rep = ident.reports["compact:quadratic"]
    assert rep.kind == "compact" and rep.source == "quadratic"
    assert rep.mse_ratio_to_noise_floor < 1.5
    assert ident.reports["compact:KNN"].source == "KNN"


def test_held_out_targets_are_the_given_splits(dataset, fitted, split):
    """Test MSE is computed on exactly the rows the split holds out."""
    clean = dataset.usable()
    ident = identify(dataset, fitted, split=split, grid_step_deg=5.0, compact=False)
    tf = ident.functions["poly2:KNN"]
    mse = np.mean((tf(clean.X[split.test]) - clean.Y[split.test]) ** 2)
    assert ident.reports["poly2:KNN"].test_mse == pytest.approx(mse, rel=1e-12)
    assert ident.info["split"]["n_test"] == len(split.test)
    # the training targets the closed loop keeps away from: one per training target
    assert len(ident.info["training_targets_deg"]) == len(np.unique(clean.groups[split.train]))


def test_a_split_of_other_data_is_refused(dataset, fitted):
    from continuumlab.errors import DatasetError

    other = split_by_target(np.repeat(np.arange(30), 2), folds=5, test_size=0.2, seed=0)
    with pytest.raises(DatasetError, match="60 rows but these data have 507 usable rows"):
        identify(dataset, fitted, split=other, compact=False)


def test_identify_holds_out_exactly_the_benchmarks_rows_after_the_guard_merges():
    """60 poses read 5 times, one id per reading: the leakage guard merges the readings
    into poses and splits again; identify's held-out rows are that split's, not a split
    of the raw ids (which would put most readings of a test pose into training)."""
    from sklearn.neighbors import KNeighborsRegressor

    from continuumlab.evaluate import benchmark
    from realdata import tracker_repeats

    frame, pose = tracker_repeats(n_poses=60, readings=5)
    X, Y = frame[["yaw", "pitch"]].to_numpy(), frame[["c1", "c2", "c3"]].to_numpy()
    data = Dataset.from_arrays(X, Y, target_id=np.arange(len(X)))  # one id per reading
    board = benchmark(data, {"KNN": KNeighborsRegressor(3)}, folds=3, progress=False)
    assert any("near-duplicates were joined" in n for n in board.notes)
    test = board.split.test
    naive = split_by_target(np.arange(len(X)), folds=3, test_size=0.2, seed=0).test
    assert np.intersect1d(pose[test], pose[board.split.train]).size == 0
    assert np.isin(pose[naive], pose[np.setdiff1d(np.arange(len(X)), naive)]).mean() > 0.5
    ident = identify(data, board.fitted, split=board.split, grid_step_deg=5.0, compact=False)
    assert np.array_equal(test, board.test_rows)
    mse = np.mean((ident.functions["poly2:KNN"](X[test]) - Y[test]) ** 2)
    assert ident.reports["poly2:KNN"].test_mse == pytest.approx(mse, rel=1e-12)
    assert ident.info["split"]["n_test"] == len(test) == board.info["n_test"]


def test_degree_can_be_chosen_by_cross_validation(dataset, fitted, split):
    ident = identify(dataset, fitted, split=split, degree="cv", grid_step_deg=5.0, compact=False)
    assert ident.info["degree_selection"]["degree"] == 2
    assert ident.functions["poly2:direct"].degree == 2


def test_save_writes_the_documented_files_and_loads_back_identical(ident, tmp_path):
    written = ident.save(tmp_path)
    names = {p.relative_to(tmp_path).as_posix() for p in written}
    assert {"transfer_functions.json", "equations.md", "equations.tex"} <= names
    assert {
        "c/poly2_direct.h",
        "c/poly2_KNN.h",
        "c/compact_quadratic.h",
        "c/compact_KNN.h",
    } <= names
    doc = json.loads((tmp_path / "transfer_functions.json").read_text())
    assert doc["terms"] == PAPER_TERMS
    assert doc["schema_version"] == 2
    assert set(doc["functions"]) == {"poly2:direct", "poly2:quadratic", "poly2:KNN",
                                     "compact:quadratic", "compact:KNN"}  # fmt: skip
    assert all(entry["name"] == key for key, entry in doc["functions"].items())
    entry = doc["functions"]["poly2:direct"]
    assert entry["fidelity_r2"] is None and entry["test_mse"] > 0
    assert [len(entry["coefficients"][o]) for o in ("L1", "L2", "L3")] == [6, 6, 6]
    back = Identification.load(tmp_path)
    for key, tf in ident.functions.items():
        assert back.functions[key] == tf
    assert back.best == ident.best and back.compacts == ident.compacts
    assert back.reports == ident.reports
    assert "L1 = " in (tmp_path / "equations.md").read_text()


def test_a_version_1_identification_loads_keyed_by_the_names(ident, tmp_path):
    """Version 1 keyed functions by model ("KNN", "direct"); loaded, it is the same
    identification as the current file gives: the same keys, best, compacts, reports."""
    ident.save(tmp_path)
    path = tmp_path / "transfer_functions.json"
    doc = json.loads(path.read_text())
    old = {k: (e["source"] if e["kind"] == "distilled" else k.removeprefix("poly2:"))
           for k, e in doc["functions"].items()}  # fmt: skip
    assert old["poly2:direct"] == "direct" and old["poly2:KNN"] == "KNN"
    doc["functions"] = {old[k]: e for k, e in doc["functions"].items()}
    doc.update(schema_version=1, best=old[doc["best"]])
    path.write_text(json.dumps(doc))
    back = Identification.load(tmp_path)
    assert back.functions == ident.functions and list(back.functions) == list(ident.functions)
    assert back.best == ident.best and back.compacts == ident.compacts
    assert back.reports == ident.reports


def test_an_identification_keyed_by_another_name_is_refused():
    tf = PolynomialTransferFunction.from_degree(1, np.ones((3, 3)), name="poly1:GPR")
    report = FunctionReport("distilled", "GPR", None, None, 0.0, {}, None)
    with pytest.raises(TransferFunctionError, match="'poly1:GPR' is filed under 'GPR'"):
        Identification(functions={"GPR": tf}, reports={"GPR": report}, noise_floor_mse=None,
                       best="GPR")  # fmt: skip


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (lambda d: d.update(terms=["1", "alpha", "gamma", "a", "b", "c"]), "'gamma'"),
        (lambda d: d.update(terms=PAPER_TERMS[:5]), "6 coefficients for 5 terms"),
        (lambda d: d["functions"]["poly2:KNN"]["coefficients"].pop("L2"), "L2"),
        (lambda d: d.pop("functions"), "'functions'"),
    ],
)
def test_wrong_terms_or_malformed_file_is_a_clear_error(ident, tmp_path, edit, needle):
    ident.save(tmp_path)
    path = tmp_path / "transfer_functions.json"
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(TransferFunctionError, match=needle) as info:
        load_transfer_functions(path)
    assert str(path) in str(info.value)


def test_not_json_is_a_clear_error(tmp_path):
    path = tmp_path / "transfer_functions.json"
    path.write_text("{not json")
    with pytest.raises(TransferFunctionError, match="not valid JSON"):
        load_transfer_functions(path)
    with pytest.raises(TransferFunctionError, match="no such file"):
        load_transfer_functions(tmp_path / "missing.json")


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[" * 10_000 + "]" * 10_000, "nested too deeply"),
        ('{"functions": ' + "9" * 5000 + "}", "4300 digits"),
        ('{"functions": ' + "[" * 40 + "]" * 40 + "}", "nested deeper than 32"),
    ],
    ids=["nested-10000", "5000-digits", "nested-40"],
)
def test_deep_or_huge_json_is_one_line(tmp_path, text, needle):
    path = tmp_path / "transfer_functions.json"
    path.write_text(text)
    with pytest.raises(TransferFunctionError, match=needle) as info:
        load_transfer_functions(path)
    assert str(info.value).startswith(str(path)) and len(str(info.value)) < 300


@pytest.mark.parametrize(
    ("edit", "needle"),
    [
        (
            lambda d: d.update(noise_floor_mse="low"),
            "noise_floor_mse: Input should be a valid number",
        ),
        (
            lambda d: d.update(noise_floor_mse=10**400),
            "noise_floor_mse: Input should be a valid number",
        ),
        (
            lambda d: d["functions"]["poly2:KNN"].update(test_mse="x"),
            "functions.poly2:KNN.test_mse: Input should be a valid number",
        ),
        (
            lambda d: d["functions"]["poly2:KNN"].update(test_mse_per_output=[1]),
            "test_mse_per_output",
        ),
        (
            lambda d: d["functions"]["poly2:KNN"].update(kind=3),
            "functions.poly2:KNN.kind: Input should be a valid string",
        ),
        (lambda d: d["functions"]["poly2:KNN"].update(name={"a": 1}), "'name' must be a string"),
    ],
)
def test_malformed_figures_are_one_line_on_load(ident, tmp_path, edit, needle):
    ident.save(tmp_path)
    path = tmp_path / "transfer_functions.json"
    doc = json.loads(path.read_text())
    edit(doc)
    path.write_text(json.dumps(doc))
    with pytest.raises(TransferFunctionError, match=needle):
        Identification.load(tmp_path)


def test_best_or_compact_of_the_wrong_type_falls_back(ident, tmp_path):
    # A list where a key belongs used to raise TypeError (unhashable); it names no function.
    ident.save(tmp_path)
    path = tmp_path / "transfer_functions.json"
    doc = json.loads(path.read_text())
    doc.update(best=["poly2:direct"], compacts={"a": 1})
    path.write_text("\ufeff" + json.dumps(doc), encoding="utf-8")  # and a byte-order mark
    loaded = Identification.load(tmp_path)
    assert loaded.best == next(iter(loaded.functions)) and loaded.compacts == {}
