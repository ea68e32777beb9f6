"""The report reads saved results only through their owners' ``load`` (issue 23)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from continuumlab.controllers.polynomial import PolynomialTransferFunction
from continuumlab.controllers.terms import TransferFunctionError
from continuumlab.data.dataset import Dataset
from continuumlab.data.summary import DatasetSummary
from continuumlab.errors import ResultFileError
from continuumlab.identify.identification import FunctionReport, Identification
from continuumlab.report.sections import data_section, equations_section


def identification() -> Identification:
    # L1 = 1 + 2 α, L2 = −β, L3 = 0.5 α β: known equations to find on the page
    direct = PolynomialTransferFunction(
        [[0, 0], [1, 0], [0, 1], [1, 1]],
        [[1.0, 2.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 0.0, 0.0, 0.5]],
        name="direct",
    )
    report = FunctionReport(
        kind="direct",
        source="measurements",
        fidelity_r2=None,
        fidelity_mse=None,
        test_mse=0.0123,
        test_mse_per_output={"L1": 0.01, "L2": 0.02, "L3": 0.0069},
        mse_ratio_to_noise_floor=1.23,
    )
    return Identification(
        functions={"direct": direct},
        reports={"direct": report},
        noise_floor_mse=0.01,
        best="direct",
    )


def test_equations_come_from_the_saved_identification(tmp_path):
    identification().save(tmp_path / "identify")
    files: list = []
    section = equations_section(tmp_path, files)
    assert section["terms"] == ["1", "alpha", "beta", "alpha*beta"]
    (fn,) = section["functions"]
    assert fn["name"] == "direct"
    assert fn["equations"] == ["L1 = 1 + 2 α", "L2 = −1 β", "L3 = 0.5 α·β"]
    assert (fn["test_mse"], fn["ratio"], fn["fidelity_r2"]) == ("0.0123", "1.23", "–")
    with open(tmp_path / "tables" / "transfer_functions.csv", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["function", "output", "term", "coefficient"]
    assert ["direct", "L1", "alpha", "2"] in rows and len(rows) == 1 + 3 * 4


def test_a_damaged_identification_stops_the_report_with_one_line(tmp_path):
    identification().save(tmp_path / "identify")
    path = tmp_path / "identify" / "transfer_functions.json"
    doc = json.loads(path.read_text())
    doc["schema_version"] = 3
    path.write_text(json.dumps(doc))
    with pytest.raises(TransferFunctionError, match=r"transfer_functions.json: .*version 3"):
        equations_section(tmp_path, [])


def test_the_data_section_reads_the_saved_summary(tmp_path):
    X = np.repeat([[0.0, 0.0], [10.0, 5.0]], 2, axis=0)
    Y = np.repeat([[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]], 2, axis=0)
    Y += np.array([[0.1], [-0.1], [0.1], [-0.1]])  # ±0.1 mm on every output
    ds = Dataset.from_arrays(X, Y, target_id=[0, 0, 1, 1])
    DatasetSummary.of(ds).save(tmp_path / "data" / "summary.json")
    rows = dict(data_section(tmp_path, [])["rows"])
    assert rows["rows"] == "4" and rows["reachable targets"] == "2 (100.0%)"
    assert rows["range of alpha"] == "0.000 … 10.000"
    assert rows["noise floor MSE [mm²]"] == "0.02 (L1 0.02, L2 0.02, L3 0.02)"
    (tmp_path / "data" / "summary.json").write_text('{"rows": "four"}')
    with pytest.raises(ResultFileError, match=r"summary.json: rows: Input should be a valid"):
        data_section(tmp_path, [])
