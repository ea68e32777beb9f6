"""The saved forms of polynomial transfer functions, as versioned schemas.

Two files, each a :class:`~continuumlab.results.SavedResult` (the rules of
:mod:`continuumlab.results`: a version, strict types, one-line errors), raising
:class:`~continuumlab.controllers.terms.TransferFunctionError`:

* :class:`TransferFunctionFile`: one function, ``PolynomialTransferFunction.to_json``
  (``continuumlab export``'s JSON, a target correction). Unknown keys are refused.
* :class:`TransferFunctionsFile`: every function of an identification,
  ``DIR/identify/transfer_functions.json`` (written by
  :func:`continuumlab.identify.export.transfer_functions_document`, read by
  :func:`~continuumlab.identify.export.load_transfer_functions` and
  :meth:`Identification.load <continuumlab.identify.identification.Identification.load>`).
  Unknown keys are refused in a function's entry; at the top level they are
  kept, since an identification records free-form facts about how it was made
  (``split``, ``grid``, ``compact_rule``, ...: ``Identification.info``).

Both existed before versions were written: a file without ``schema_version`` is
version 1. ``transfer_functions.json`` version 2 keys its functions by the names
users see (``"poly2:GPR"``, ``"poly2:direct"``, ``"compact:GPR"``); version 1 keyed
them by model (``"GPR"``, ``"direct"``) and is still read, its keys, ``best`` and
``compacts`` turned into those names (:meth:`TransferFunctionsFile.upgrade`).

What the schema cannot say (a term's name parses, one coefficient per term)
:meth:`PolynomialTransferFunction.from_dict
<continuumlab.controllers.polynomial.PolynomialTransferFunction.from_dict>` checks.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, JsonValue

from continuumlab.controllers.terms import TransferFunctionError
from continuumlab.results import SavedResult

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["FunctionEntry", "TransferFunctionFile", "TransferFunctionsFile"]

Name = Annotated[str, Field(max_length=200)]
Coefficients = Annotated[dict[str, list[float]], Field(min_length=1)]


class Units(BaseModel):
    """Units of a function's inputs and outputs (default: degrees in, mm out)."""

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)

    inputs: Annotated[str, Field(max_length=40)] = "deg"
    outputs: Annotated[str, Field(max_length=40)] = "mm"


class TransferFunctionFile(SavedResult):
    """One polynomial transfer function (``PolynomialTransferFunction.to_json``).

    Attributes
    ----------
    type : "PolynomialTransferFunction"
    name : str
    inputs, outputs : list of str
        Input names (``alpha``, ``beta``), output names (``L1`` …).
    units : Units
    terms : list of str
        Term names (``"1"``, ``"alpha"``, ``"alpha*beta"``, ``"beta^2"``, ...).
    coefficients : dict of str to list of float
        Per output, one coefficient per term, in ``terms`` order.
    """

    VERSION = 1
    UNVERSIONED_IS = 1
    FILE = "transfer_function.json"
    WHAT = "transfer-function file"
    ERROR = TransferFunctionError

    type: Literal["PolynomialTransferFunction"] = "PolynomialTransferFunction"
    name: Name = "polynomial"
    inputs: list[str] = Field(default_factory=lambda: ["alpha", "beta"])
    outputs: list[str] | None = None
    units: Units = Units()
    terms: list[str]
    coefficients: Coefficients


class FunctionEntry(BaseModel):
    """One function of ``transfer_functions.json`` and how it does (all figures optional).

    Attributes
    ----------
    coefficients : dict of str to list of float
        Per output, in the order of the file's ``terms`` (or the entry's own).
    terms : list of str, optional
        The entry's own terms (a compact or a sparse function).
    name : str, optional
        The function's name as users see it (``"poly2:GPR"``).
    degree : int, optional
    kind, source : str, optional
        ``direct`` / ``distilled`` / ``compact``; the model it was distilled from.
    fidelity_r2, fidelity_mse, test_mse, mse_ratio_to_noise_floor, model_test_mse : float or None
        The figures of :class:`~continuumlab.identify.identification.FunctionReport`
        (mm² for the MSEs; None where there is none).
    test_mse_per_output : dict of str to float or None, optional
    """

    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)

    coefficients: Coefficients
    terms: list[str] | None = None
    name: Name | None = None
    degree: Annotated[int, Field(ge=0, le=32)] | None = None
    inputs: list[str] | None = None
    outputs: list[str] | None = None
    kind: str | None = None
    source: str | None = None
    fidelity_r2: float | None = None
    fidelity_mse: float | None = None
    test_mse: float | None = None
    test_mse_per_output: dict[str, float | None] | None = None
    mse_ratio_to_noise_floor: float | None = None
    model_test_mse: float | None = None


class TransferFunctionsFile(SavedResult):
    """Every function of an identification: ``DIR/identify/transfer_functions.json``.

    Attributes
    ----------
    terms : list of str, optional
        The terms every function uses unless its entry has its own.
    inputs, outputs : list of str
    functions : dict of str to FunctionEntry
        By the function's name (``"poly2:direct"``, ``"poly2:GPR"``, ``"compact:GPR"``);
        an entry's ``name``, where written, is its key.
    noise_floor_mse : float or None
        Noise floor of the held-out rows, mm².
    best : str or None
        Name of the function with the lowest test error (``Identification.load`` falls
        back to the first function for anything else, so any JSON value passes here).
    compacts : dict of str to str, or None
        Source model -> name of its compact controller (``"GPR": "compact:GPR"``).
    reachable_hull_deg : list of [alpha, beta], optional
        Corners of the reachable domain (the closed loop draws its targets inside).
    """

    model_config = ConfigDict(extra="allow")

    VERSION = 2
    UNVERSIONED_IS = 1
    READS_VERSIONS = frozenset({1})
    FILE = "transfer_functions.json"
    WHAT = "transfer-functions file"
    ERROR = TransferFunctionError

    terms: list[str] | None = None
    inputs: list[str] = Field(default_factory=lambda: ["alpha", "beta"])
    outputs: list[str] = Field(default_factory=lambda: ["L1", "L2", "L3"])
    functions: Annotated[dict[str, FunctionEntry], Field(min_length=1, max_length=10_000)]
    noise_floor_mse: float | None = None
    best: JsonValue = None
    compacts: JsonValue = None
    reachable_hull_deg: list[Annotated[list[float], Field(min_length=2, max_length=2)]] | None = (
        None
    )

    @classmethod
    def upgrade(cls, body: dict[str, Any], version: int, *, where: str) -> dict[str, Any]:
        """Version 1 (functions keyed ``"GPR"``, ``"direct"``) keyed by their names.

        Each function's new key is its entry's ``name`` (its old key where it has
        none); ``best`` and the values of ``compacts`` follow their functions. A
        malformed document is passed on unchanged for the checks to name.

        Raises
        ------
        TransferFunctionError
            Two functions of the same name (one would hide the other).
        """
        functions = body.get("functions")
        if version != 1 or not isinstance(functions, Mapping):
            return body
        renamed: dict[str, Any] = {}
        new_key: dict[str, str] = {}
        for key, entry in functions.items():
            name = entry.get("name", key) if isinstance(entry, Mapping) else key
            name = name if isinstance(name, str) else key
            if name in renamed:
                raise cls.ERROR(
                    f"{where}: functions {_old_key(new_key, name)!r} and {key!r} are both "
                    f"named {name!r}; rename one"
                )
            renamed[name], new_key[key] = entry, name
        out = {**body, "functions": renamed}
        if isinstance(body.get("best"), str):
            out["best"] = new_key.get(body["best"], body["best"])
        if isinstance(body.get("compacts"), Mapping):
            out["compacts"] = {
                m: new_key.get(k, k) if isinstance(k, str) else k
                for m, k in body["compacts"].items()
            }
        return out

    def to_frame(self) -> pd.DataFrame:
        """Tidy coefficients: one row per function, output and term.

        Columns: ``function`` (its name), ``output``, ``term``, ``coefficient``.
        """
        import pandas as pd

        rows = [
            {"function": key, "output": out, "term": term, "coefficient": c}
            for key, entry in self.functions.items()
            for out, coefs in entry.coefficients.items()
            for term, c in zip(entry.terms or self.terms or [], coefs, strict=False)
        ]
        return pd.DataFrame(rows, columns=["function", "output", "term", "coefficient"])


def _old_key(new_key: Mapping[str, str], name: str) -> str:
    """The old key that was given ``name`` (for the message naming both)."""
    return next(old for old, new in new_key.items() if new == name)
