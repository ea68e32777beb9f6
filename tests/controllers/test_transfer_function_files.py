"""The saved forms of transfer functions: one function's JSON and ``transfer_functions.json``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from continuumlab.controllers.polynomial import PolynomialTransferFunction
from continuumlab.controllers.terms import TransferFunctionError
from continuumlab.controllers.transfer_function_files import (
    TransferFunctionFile,
    TransferFunctionsFile,
)
from continuumlab.identify.export import load_transfer_functions, transfer_functions_document

TF = PolynomialTransferFunction.from_degree(2, np.arange(18.0).reshape(3, 6) / 7, name="poly2:KNN")


def test_one_function_round_trips_with_its_version():
    doc = json.loads(TF.to_json())
    assert doc["schema_version"] == TransferFunctionFile.VERSION == 1
    back = PolynomialTransferFunction.from_json(TF.to_json())
    assert back == TF and back.name == "poly2:KNN"
    np.testing.assert_array_equal(back.coefficients, TF.coefficients)  # every bit back
    schema = TransferFunctionFile.from_json(TF.to_json())
    assert (
        schema.terms == list(TF.terms) and schema.coefficients["L3"] == TF.coefficients[2].tolist()
    )


def test_a_function_file_written_before_versions_still_reads():
    doc = json.loads(TF.to_json())
    del doc["schema_version"]
    assert PolynomialTransferFunction.from_json(json.dumps(doc)) == TF


@pytest.mark.parametrize(
    "edit, needle",
    [
        (
            lambda d: d.update(schema_version=2),
            "schema version 2; this continuumlab reads version 1",
        ),
        (lambda d: d.update(offset_mm=1.0), "offset_mm: unknown key"),
        (lambda d: d.update(type="Spline"), "type: Input should be 'PolynomialTransferFunction'"),
        (lambda d: d.pop("coefficients"), "coefficients"),
        (lambda d: d["units"].update(angle="rad"), "units.angle: unknown key"),
    ],
)
def test_a_damaged_function_file_is_one_line(edit, needle):
    doc = json.loads(TF.to_json())
    edit(doc)
    with pytest.raises(TransferFunctionError) as err:
        PolynomialTransferFunction.from_json(json.dumps(doc))
    assert str(err.value).startswith("transfer function: ") and needle in str(err.value)


@pytest.fixture()
def saved(tmp_path):
    """A transfer_functions.json of two functions, one with terms of its own."""
    compact = PolynomialTransferFunction.from_degree(1, np.ones((3, 3)), name="compact:KNN")
    reports = {"poly2:KNN": {"kind": "distilled", "source": "KNN", "test_mse": float("nan")}}
    doc = transfer_functions_document(
        {"poly2:KNN": TF, "compact:KNN": compact},
        reports,
        {
            "best": "poly2:KNN",
            "compacts": {"KNN": "compact:KNN"},
            "noise_floor_mse": 0.01,
            "reachable_hull_deg": [[0, 0], [1, 0], [0, 1]],
        },
    )
    path = tmp_path / "transfer_functions.json"
    path.write_text(json.dumps(doc))
    return path


def test_the_set_round_trips_with_its_version(saved):
    raw = json.loads(saved.read_text())
    assert raw["schema_version"] == 2 and raw["functions"]["poly2:KNN"]["test_mse"] is None
    functions, doc = load_transfer_functions(saved)
    assert functions["poly2:KNN"] == TF and functions["compact:KNN"].degree == 1
    assert all(tf.name == key for key, tf in functions.items())  # keyed by the names
    assert "schema_version" not in doc  # the content; its version was checked
    schema = TransferFunctionsFile.load(saved)
    assert schema.functions["compact:KNN"].terms == ["1", "alpha", "beta"]
    assert schema.functions["poly2:KNN"].test_mse is None  # NaN was written as null
    assert schema.reachable_hull_deg == [[0, 0], [1, 0], [0, 1]]


@pytest.mark.parametrize(
    "edit, needle",
    [
        (lambda d: d.update(schema_version=7), "transfer-functions file of schema version 7"),
        (
            lambda d: d["functions"]["poly2:KNN"].update(colour="red"),
            "functions.poly2:KNN.colour: unknown key",
        ),
        (
            lambda d: d["functions"]["poly2:KNN"].update(fidelity_r2="high"),
            "functions.poly2:KNN.fidelity_r2",
        ),
        (
            lambda d: d["functions"]["poly2:KNN"].update(name="poly2:GPR"),
            "function 'poly2:KNN' is named 'poly2:GPR'; a function's key is its name",
        ),
        (lambda d: d.update(reachable_hull_deg=[[0, 0, 0]]), "reachable_hull_deg.0"),
        (lambda d: d.update(noise_floor_mse=[1]), "noise_floor_mse: Input should be a valid"),
        (lambda d: d.update(functions=[]), "'functions'"),
    ],
)
def test_a_damaged_set_is_one_line(saved, edit, needle):
    doc = json.loads(saved.read_text())
    edit(doc)
    saved.write_text(json.dumps(doc))
    with pytest.raises(TransferFunctionError) as err:
        load_transfer_functions(saved)
    line = str(err.value)
    assert line.startswith(f"{saved}: ") and "\n" not in line and needle in line


def test_extra_top_level_facts_are_kept(saved):
    """Policy: an identification's free-form facts (split, grid, ...) are kept, not refused."""
    doc = json.loads(saved.read_text())
    doc["grid"] = {"step_deg": 5.0, "points": 100}
    saved.write_text(json.dumps(doc))
    _, back = load_transfer_functions(saved)
    assert back["grid"] == {"step_deg": 5.0, "points": 100}


def _version_1(doc: dict) -> dict:
    """The same set as version 1 wrote it: keyed by model ("KNN", "compact"), best and
    compacts by those keys."""
    old = {"poly2:KNN": "KNN", "compact:KNN": "compact"}
    doc = dict(doc, schema_version=1, best="KNN", compacts={"KNN": "compact"})
    doc["functions"] = {old[k]: v for k, v in doc["functions"].items()}
    return doc


@pytest.mark.parametrize("versioned", [True, False])
def test_a_version_1_file_reads_keyed_by_the_names(saved, versioned):
    """Version 1 keyed the functions by model; read, they are keyed by their names, and
    best and compacts follow (a file without schema_version is version 1 too)."""
    current = load_transfer_functions(saved)
    doc = _version_1(json.loads(saved.read_text()))
    if not versioned:
        del doc["schema_version"]
    saved.write_text(json.dumps(doc))
    functions, back = load_transfer_functions(saved)
    assert functions == current[0] and list(functions) == ["poly2:KNN", "compact:KNN"]
    assert back["best"] == "poly2:KNN" and back["compacts"] == {"KNN": "compact:KNN"}
    assert TransferFunctionsFile.load(saved).functions.keys() == functions.keys()


def test_a_version_1_file_without_names_keeps_its_keys(saved):
    """An entry without a name (an old hand-written file) keeps its key as its name."""
    doc = _version_1(json.loads(saved.read_text()))
    for entry in doc["functions"].values():
        del entry["name"]
    saved.write_text(json.dumps(doc))
    functions, back = load_transfer_functions(saved)
    assert {k: f.name for k, f in functions.items()} == {"KNN": "KNN", "compact": "compact"}
    assert back["best"] == "KNN"


def test_a_version_1_file_of_two_functions_of_one_name_is_refused(saved):
    doc = _version_1(json.loads(saved.read_text()))
    doc["functions"]["compact"]["name"] = "poly2:KNN"
    saved.write_text(json.dumps(doc))
    with pytest.raises(TransferFunctionError, match="'KNN' and 'compact' are both named"):
        load_transfer_functions(saved)


def test_the_set_as_a_tidy_frame(saved):
    frame = TransferFunctionsFile.load(saved).to_frame()
    assert frame.columns.tolist() == ["function", "output", "term", "coefficient"]
    assert len(frame) == 3 * 6 + 3 * 3  # KNN: 6 terms, compact: its own 3
    knn = frame[frame["function"] == "poly2:KNN"]
    row = knn[(knn["output"] == "L2") & (knn["term"] == "beta")]
    assert row["coefficient"].item() == TF.coefficients[1][2]
    assert set(frame[frame["function"] == "compact:KNN"]["term"]) == {"1", "alpha", "beta"}
