"""identify.export: headers of colliding names, strict JSON of the reports."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest

from continuumlab.controllers import PolynomialTransferFunction
from continuumlab.identify.export import transfer_functions_document, write_c_headers

GCC = shutil.which("gcc")
needs_gcc = pytest.mark.skipif(GCC is None, reason="gcc is not installed")
C_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion"]


def _function(name: str = "f") -> PolynomialTransferFunction:
    return PolynomialTransferFunction.from_degree(2, np.arange(18.0).reshape(3, 6), name=name)


@needs_gcc
def test_headers_of_colliding_identifiers_do_not_overwrite(tmp_path):
    functions = {"a": _function(name="poly2:GPR"), "b": _function(name="poly2_GPR")}
    functions["c"] = _function(name="POLY2_gpr")
    paths = write_c_headers(functions, tmp_path)
    assert [p.name for p in paths] == ["poly2_GPR.h", "poly2_GPR_2.h", "POLY2_gpr_3.h"]
    includes = "".join(f'#include "{p.name}"\n' for p in paths)
    (tmp_path / "all.c").write_text(includes + "int main(void) { return 0; }\n")
    done = subprocess.run(
        [GCC, *C_FLAGS, "-o", str(tmp_path / "all"), str(tmp_path / "all.c")],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr


def test_document_reports_are_strict_json():
    doc = transfer_functions_document(
        {"f": _function()},
        reports={"f": {"test_mse": np.float64("nan"), "r2": np.array([1.0, np.inf])}},
        extra={"noise": (np.int64(2), float("-inf"))},
    )
    text = json.dumps(doc, allow_nan=False)
    back = json.loads(text)
    assert back["functions"]["f"]["test_mse"] is None
    assert back["functions"]["f"]["r2"] == [1.0, None]
    assert back["noise"] == [2, None]
