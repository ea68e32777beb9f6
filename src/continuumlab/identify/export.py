"""Files of identified transfer functions: JSON, Markdown, LaTeX and C headers.

``transfer_functions.json`` holds every function of an identification::

    {"schema_version": 2,
     "terms": ["1", "alpha", "beta", "alpha^2", "alpha*beta", "beta^2"],
     "inputs": ["alpha", "beta"], "outputs": ["L1", "L2", "L3"],
     "functions": {"poly2:direct": {"coefficients": {"L1": [...], "L2": [...], "L3": [...]},
                                    "name": "poly2:direct", "fidelity_r2": null, ...},
                   "poly2:GPR": {...}, "compact:GPR": {...}, ...}}

Functions are keyed by their names, the names users see everywhere (the closed
loop, the report, ``--functions``); version 1 files, keyed by model (``"GPR"``),
are read too (:class:`~continuumlab.controllers.transfer_function_files.TransferFunctionsFile`).

Coefficients are in the order of ``terms``; a function with terms of its own
(the compact controller, a sparse fit) carries its own ``terms`` list, which
then applies to it alone.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from continuumlab.controllers.codegen import ExportLimits, unique_stems
from continuumlab.controllers.polynomial import (
    PolynomialTransferFunction,
    TransferFunctionError,
    parse_json,
)
from continuumlab.controllers.transfer_function_files import TransferFunctionsFile
from continuumlab.io import atomic_path, jsonable

__all__ = [
    "equations_latex",
    "equations_markdown",
    "load_transfer_functions",
    "read_transfer_functions",
    "transfer_functions_document",
    "write_c_headers",
]


def transfer_functions_document(
    functions: Mapping[str, PolynomialTransferFunction],
    reports: Mapping[str, Mapping[str, Any]] | None = None,
    extra: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """The content of ``transfer_functions.json``.

    Parameters
    ----------
    functions : mapping of str to PolynomialTransferFunction
        By name (``"poly2:direct"``, ``"poly2:GPR"``, ``"compact:GPR"``): each key
        must be its function's ``name``.
    reports : mapping of str to mapping, optional
        Per key, figures to write beside the coefficients (``fidelity_r2``,
        ``test_mse``, ...). NaN is written as null.
    extra : mapping, optional
        More top-level entries (noise floor, best, domain).
    """
    if not functions:
        raise TransferFunctionError("no transfer functions to write")
    first = next(iter(functions.values()))
    shared = list(first.terms)
    doc: dict[str, Any] = {
        "schema_version": TransferFunctionsFile.VERSION,
        "terms": shared,
        "inputs": list(first.inputs),
        "outputs": list(first.outputs),
        "functions": {},
    }
    for key, tf in functions.items():
        if key != tf.name:
            raise TransferFunctionError(
                f"function {tf.name!r} is filed under {key!r}: key every function by its name"
            )
        entry: dict[str, Any] = {
            "coefficients": {
                o: [float(c) for c in row]
                for o, row in zip(tf.outputs, tf.coefficients, strict=True)
            }
        }
        if list(tf.terms) != shared:
            entry["terms"] = list(tf.terms)
        entry["name"] = tf.name
        entry["degree"] = tf.degree
        for k, v in (reports or {}).get(key, {}).items():
            entry[k] = jsonable(v)
        doc["functions"][key] = entry
    for k, v in (extra or {}).items():
        doc[k] = jsonable(v)
    return doc


def read_transfer_functions(
    doc: Any, where: str = "transfer_functions.json"
) -> dict[str, PolynomialTransferFunction]:
    """Functions of a parsed ``transfer_functions.json`` document (current layout), by name.

    Raises
    ------
    TransferFunctionError
        Not an object with ``functions``, a function whose ``name`` is not its key,
        or a function with unknown terms, the wrong number of coefficients, or
        non-numbers (the message names the key).
    """
    if not isinstance(doc, Mapping) or not isinstance(doc.get("functions"), Mapping):
        raise TransferFunctionError(f"{where}: expected an object with a 'functions' object")
    if not doc["functions"]:
        raise TransferFunctionError(f"{where}: 'functions' is empty")
    terms = doc.get("terms")
    out: dict[str, PolynomialTransferFunction] = {}
    if len(doc["functions"]) > 10_000:
        raise TransferFunctionError(f"{where}: more than 10000 functions")
    for key, entry in doc["functions"].items():
        if not isinstance(entry, Mapping):
            raise TransferFunctionError(f"{where}: function {key!r} is not an object")
        spec = dict(entry)
        for k in ("inputs", "outputs"):
            if k not in spec and k in doc:
                spec[k] = doc[k]
        label = entry.get("name", key)
        if not isinstance(label, str):
            raise TransferFunctionError(f"{where}: {key!r}: 'name' must be a string")
        if label != key:
            raise TransferFunctionError(
                f"{where}: function {key!r} is named {label!r}; a function's key is its name"
            )
        out[str(key)] = PolynomialTransferFunction.from_dict(
            spec, terms=terms, name=label, where=f"{where}: {key!r}"
        )
    return out


def load_transfer_functions(
    path: str | os.PathLike[str],
) -> tuple[dict[str, PolynomialTransferFunction], dict[str, Any]]:
    """Read ``transfer_functions.json``: the functions by name, and the whole document
    (without its ``schema_version``, in the current layout), checked against
    :class:`~continuumlab.controllers.transfer_function_files.TransferFunctionsFile`.

    Raises
    ------
    TransferFunctionError
        The file is missing, not JSON, of another schema version, or malformed
        (see :func:`read_transfer_functions`).
    """
    p = Path(path)
    if p.is_dir():
        p = p / "transfer_functions.json"
    try:
        text = p.read_text(encoding="utf-8-sig")  # a byte-order mark is no error
    except FileNotFoundError:
        raise TransferFunctionError(f"{p}: no such file") from None
    except UnicodeDecodeError as exc:
        raise TransferFunctionError(f"{p}: not UTF-8 text ({exc.reason})") from None
    except OSError as exc:
        raise TransferFunctionError(f"{p}: cannot be read ({exc.strerror or exc})") from None
    doc = parse_json(text, str(p))
    # the version first (a newer layout is named as such), the schema after the
    # functions' own checks (their messages name the term or the output)
    body = TransferFunctionsFile.check_version(doc, where=str(p))  # a version 1 upgraded
    functions = read_transfer_functions(body, where=str(p))
    TransferFunctionsFile.from_document(
        {"schema_version": TransferFunctionsFile.VERSION, **body}, where=str(p)
    )
    return functions, body


def equations_markdown(
    functions: Mapping[str, PolynomialTransferFunction],
    reports: Mapping[str, Mapping[str, Any]] | None = None,
    floor_mse: float | None = None,
) -> str:
    """The equations of every function as Markdown, the paper's way, with their figures."""
    lines = ["# Identified transfer functions", ""]
    lines.append(
        "Static maps from target yaw α and pitch β (deg) to tendon length changes "
        "L1..L3 (mm). Distilled functions are fitted to each model's own predictions "
        "on a dense grid over the reachable domain; `direct` is fitted to the training "
        "measurements. Test MSE is on the benchmark's held-out targets."
    )
    if floor_mse is not None:
        lines.append(f"Noise floor of the held-out rows: {floor_mse:.4g} mm².")
    lines.append("")
    for key, tf in functions.items():
        rep = (reports or {}).get(key, {})
        lines.append(f"## {tf.name} (degree {tf.degree}, {len(tf.terms)} terms)")
        lines.append("")
        facts = []
        if rep.get("fidelity_r2") is not None and math.isfinite(rep["fidelity_r2"]):
            facts.append(f"fidelity R² {rep['fidelity_r2']:.6f}")
        if rep.get("test_mse") is not None:
            facts.append(f"test MSE {rep['test_mse']:.4g} mm²")
        ratio = rep.get("mse_ratio_to_noise_floor")
        if ratio is not None and math.isfinite(ratio):
            facts.append(f"{ratio:.3g} × noise floor")
        if facts:
            lines += ["; ".join(facts), ""]
        lines += ["```", *tf.equations(), "```", ""]
    return "\n".join(lines)


def equations_latex(functions: Mapping[str, PolynomialTransferFunction]) -> str:
    """Every function's equations as a LaTeX fragment (one ``equation*`` each)."""
    parts = ["% Identified transfer functions (alpha, beta in deg; L in mm). Generated."]
    for key, tf in functions.items():
        label = key.replace("_", r"\_").replace("&", r"\&").replace("%", r"\%")
        parts.append(f"% {tf.name}, degree {tf.degree}")
        parts.append(rf"\paragraph{{{label}}}")
        parts.append("\\begin{equation*}\n" + tf.to_latex() + "\n\\end{equation*}")
    return "\n".join(parts) + "\n"


def write_c_headers(
    functions: Mapping[str, PolynomialTransferFunction],
    folder: str | os.PathLike[str],
    limits: ExportLimits | None = None,
) -> list[Path]:
    """One self-contained C header per function, ``folder/<identifier>.h``; atomic writes.

    With ``limits`` (the valid region stored with the functions, a stroke) every
    function clamps as the safety envelope does and returns the flags of what it
    clamped (see :func:`continuumlab.controllers.codegen.c_header`).

    Two functions whose names give the same identifier (``poly2:GPR`` and
    ``poly2_GPR``, or ``GPR`` and ``gpr`` on a case-insensitive disk) get distinct
    files and functions (``poly2_GPR`` and ``poly2_GPR_2``), never one over the other.
    """
    written = []
    stems = unique_stems([tf.identifier() for tf in functions.values()])
    for tf, stem in zip(functions.values(), stems, strict=True):
        path = Path(folder) / f"{stem}.h"
        with atomic_path(path) as tmp:
            tmp.write_text(tf.to_c(stem, limits), encoding="utf-8")
        written.append(path)
    return written
