"""Polynomial transfer functions: target angles -> tendon lengths, with named terms.

A :class:`PolynomialTransferFunction` is a *static* map from target tip angles
(α, β in degrees) to tendon length changes (L1, L2, L3 in mm), one polynomial per
output, as the paper's "transfer function identification" prints them. It is not
a Laplace-domain LTI object (it has no dynamics, poles or zeros): "transfer
function" is the paper's word for the command law.

Terms are monomials named ``"1"``, ``"alpha"``, ``"beta"``, ``"alpha^2"``,
``"alpha*beta"``, ``"beta^2"``, ... (graded by total degree; within one degree
the first input's power falls), so degree 2 in (α, β) has exactly the paper's six
terms {1, α, β, α², αβ, β²}. Any degree, any number of inputs and outputs.

Examples
--------
>>> tf = PolynomialTransferFunction.from_degree(
...     1, [[0.0, 1 / 1.5, 0.0], [0.0, -1 / 3, 1 / 1.732], [0.0, -1 / 3, -1 / 1.732]]
... )
>>> tf.terms
('1', 'alpha', 'beta')
>>> tf([90.0, 0.0]).round(3)
array([ 60., -30., -30.])
>>> tf.equations()[0]
'L1 = 0.0000 + (0.6667) α + (0.0000) β'
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.controllers import codegen
from continuumlab.controllers.terms import (
    MAX_POWER,
    TransferFunctionError,
    monomial_exponents,
    parse_terms,
    term_names,
)
from continuumlab.controllers.transfer_function_files import TransferFunctionFile
from continuumlab.errors import CommandError
from continuumlab.io import JSONDocumentError, load_json_text

__all__ = [
    "PolynomialTransferFunction",
    "TransferFunctionError",
    "monomial_exponents",
    "term_names",
]

#: Symbols the equations use for the usual input names.
_SYMBOLS = {"alpha": "α", "beta": "β", "gamma": "γ"}
_LATEX = {"alpha": r"\alpha", "beta": r"\beta", "gamma": r"\gamma"}
_SUPERSCRIPTS = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")
_IDENTIFIER = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


class PolynomialTransferFunction:
    """A static polynomial map from target angles to tendon lengths.

    Not a Laplace-domain LTI object: there are no dynamics; ``__call__`` maps a
    target (α, β) in degrees to tendon length changes (L1, L2, L3) in mm through
    one polynomial per output. Coefficients are in the raw units: mm per degree
    to the power of the term.

    Parameters
    ----------
    exponents : array_like of int, shape (n_terms, n_inputs)
        Powers of each input in each term (see :func:`monomial_exponents`).
    coefficients : array_like of shape (n_outputs, n_terms)
        Coefficient of each term in each output's polynomial.
    inputs : sequence of str
        Input names (default ``("alpha", "beta")``, degrees).
    outputs : sequence of str
        Output names (default ``("L1", "L2", "L3")``, mm).
    name : str
        Label in tables, legends and file names (e.g. ``"poly2:GPR"``).
    units : (str, str)
        Units of the inputs and of the outputs (default degrees in, mm out), carried
        into the JSON so a file says what its numbers mean.

    Attributes
    ----------
    terms : tuple of str
        Term names in coefficient order.
    degree : int
        Highest total degree of a term.
    """

    def __init__(
        self,
        exponents: ArrayLike,
        coefficients: ArrayLike,
        *,
        inputs: Sequence[str] = ("alpha", "beta"),
        outputs: Sequence[str] = ("L1", "L2", "L3"),
        name: str = "polynomial",
        units: tuple[str, str] = ("deg", "mm"),
    ) -> None:
        for label, names in (("input", inputs), ("output", outputs)):
            if isinstance(names, str) or not isinstance(names, Sequence):
                raise TransferFunctionError(
                    f"{label} names must be a sequence of strings, got {type(names).__name__}"
                )
        if not isinstance(units, Sequence) or isinstance(units, str) or len(units) != 2:
            raise TransferFunctionError(f"units must be (input unit, output unit), got {units!r}")
        self.units = (str(units[0]), str(units[1]))
        self.inputs = tuple(str(i) for i in inputs)
        self.outputs = tuple(str(o) for o in outputs)
        for label, names in (("input", self.inputs), ("output", self.outputs)):
            if not names or len(set(names)) != len(names):
                raise TransferFunctionError(f"{label} names must be distinct and non-empty")
            bad = [n for n in names if not _IDENTIFIER.match(n)]
            if bad:
                raise TransferFunctionError(f"{label} name {bad[0]!r} is not an identifier")
        try:
            exps = np.asarray(exponents, dtype=np.int64)
            coef = np.array(coefficients, dtype=float)
        except (TypeError, ValueError, OverflowError) as exc:
            raise TransferFunctionError(
                f"exponents and coefficients must be arrays of numbers ({exc})"
            ) from None
        if exps.ndim != 2 or exps.shape[1] != len(self.inputs) or (exps < 0).any():
            raise TransferFunctionError(
                f"exponents must be whole numbers >= 0 of shape (n_terms, {len(self.inputs)}), "
                f"got shape {exps.shape}"
            )
        if len({tuple(r) for r in exps.tolist()}) != len(exps):
            raise TransferFunctionError("exponents repeat a monomial")
        if exps.size and int(exps.max()) > MAX_POWER:
            raise TransferFunctionError(f"exponents above {MAX_POWER} are not supported")
        if coef.shape != (len(self.outputs), len(exps)):
            raise TransferFunctionError(
                f"coefficients must have shape ({len(self.outputs)}, {len(exps)}) "
                f"(outputs x terms), got {coef.shape}"
            )
        if not np.isfinite(coef).all():
            raise TransferFunctionError("coefficients must be finite numbers")
        self.exponents = exps
        self.coefficients = coef
        self.name = str(name)
        self.terms = tuple(term_names(exps, self.inputs))
        self.degree = int(exps.sum(axis=1).max()) if len(exps) else 0
        self._max_power = exps.max(axis=0) if len(exps) else np.zeros(len(self.inputs), int)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_degree(
        cls,
        degree: int,
        coefficients: ArrayLike,
        *,
        inputs: Sequence[str] = ("alpha", "beta"),
        outputs: Sequence[str] = ("L1", "L2", "L3"),
        name: str = "polynomial",
    ) -> PolynomialTransferFunction:
        """The full polynomial of ``degree`` with the given coefficients (outputs x terms)."""
        return cls(
            monomial_exponents(degree, len(inputs)),
            coefficients,
            inputs=inputs,
            outputs=outputs,
            name=name,
        )

    @classmethod
    def from_terms(
        cls,
        terms: Sequence[str],
        coefficients: ArrayLike,
        *,
        inputs: Sequence[str] = ("alpha", "beta"),
        outputs: Sequence[str] = ("L1", "L2", "L3"),
        name: str = "polynomial",
    ) -> PolynomialTransferFunction:
        """Build from term names such as ``["1", "alpha", "alpha*beta"]``."""
        return cls(
            parse_terms(terms, inputs), coefficients, inputs=inputs, outputs=outputs, name=name
        )

    # ------------------------------------------------------------------ evaluation
    def features(self, targets: ArrayLike) -> NDArray[np.float64]:
        """Value of every term at each target, shape (n, n_terms)."""
        arr, _ = self._check(targets)
        return self._features(arr)

    def _features(self, arr: NDArray[np.float64]) -> NDArray[np.float64]:
        # Powers by repeated multiplication (as the C export does), gathered per term.
        n, k = arr.shape
        cols = np.ones((n, len(self.exponents)))
        for j in range(k):
            top = int(self._max_power[j])
            if top == 0:
                continue
            powers = np.empty((top + 1, n))
            powers[0] = 1.0
            for p in range(1, top + 1):
                powers[p] = powers[p - 1] * arr[:, j]
            cols *= powers[self.exponents[:, j]].T
        return cols

    def __call__(self, targets: ArrayLike) -> NDArray[np.float64]:
        """Tendon lengths for targets.

        Parameters
        ----------
        targets : array_like of shape (n, n_inputs) or (n_inputs,)
            Target angles (deg).

        Returns
        -------
        ndarray of shape (n, n_outputs) or (n_outputs,)
            Tendon length changes (mm).
        """
        arr, single = self._check(targets)
        out = self._features(arr) @ self.coefficients.T
        return out[0] if single else out

    def _check(self, targets: ArrayLike) -> tuple[NDArray[np.float64], bool]:
        k = len(self.inputs)
        try:
            arr = np.asarray(targets, dtype=float)
        except (TypeError, ValueError) as exc:
            raise CommandError(f"targets must be numbers of shape (n, {k}): {exc}") from None
        single = arr.ndim == 1
        if single:
            arr = arr[None, :]
        if arr.ndim != 2 or arr.shape[1] != k:
            raise CommandError(
                f"targets must have shape (n, {k}) ({', '.join(self.inputs)} in degrees), "
                f"got {np.shape(targets)}"
            )
        bad = ~np.isfinite(arr)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            raise CommandError(f"targets row {row}, column {self.inputs[col]} is not finite")
        return arr, single

    # ------------------------------------------------------------------ text exports
    def equations(self, digits: int = 4) -> list[str]:
        """One line per output, as the paper prints them.

        ``L1 = 1.0197 + (0.1833) α + (−0.0700) β + ...``: fixed ``digits`` decimals,
        or ``digits`` significant figures in scientific notation for a coefficient
        too small to show that way (high powers of degrees are tiny).
        """
        lines = []
        for out, row in zip(self.outputs, self.coefficients, strict=True):
            parts = []
            for exps, c in zip(self.exponents, row, strict=True):
                number = _number(c, digits)
                parts.append(number if not exps.any() else f"({number}) {self._symbol(exps)}")
            lines.append(f"{out} = " + " + ".join(parts))
        return lines

    def _symbol(self, exps: NDArray[np.int64]) -> str:
        return "".join(
            _SYMBOLS.get(n, n) + (str(p).translate(_SUPERSCRIPTS) if p > 1 else "")
            for n, p in zip(self.inputs, exps, strict=True)
            if p
        )

    def to_latex(self, digits: int = 4) -> str:
        r"""The equations as a LaTeX ``aligned`` block (no surrounding ``$$``)."""
        rows = []
        for out, row in zip(self.outputs, self.coefficients, strict=True):
            lhs = re.sub(r"^([A-Za-z]+)(\d+)$", r"\1_{\2}", out)
            parts = []
            for k, (exps, c) in enumerate(zip(self.exponents, row, strict=True)):
                number = _latex_number(abs(c), digits)
                sign = "-" if c < 0 else ("+" if k else "")
                mono = r"\,".join(
                    _LATEX.get(n, rf"\mathrm{{{n}}}") + (f"^{{{p}}}" if p > 1 else "")
                    for n, p in zip(self.inputs, exps, strict=True)
                    if p
                )
                body = number if not mono else rf"{number}\,{mono}"
                parts.append(f"{sign} {body}".strip() if k else f"{sign}{body}")
            rows.append(rf"{lhs} &= " + " ".join(parts))
        return "\\begin{aligned}\n" + " \\\\\n".join(rows) + "\n\\end{aligned}"

    def _repr_latex_(self) -> str:
        return "$$" + self.to_latex() + "$$"

    def __repr__(self) -> str:
        return (
            f"PolynomialTransferFunction(name={self.name!r}, degree={self.degree}, "
            f"terms={len(self.terms)}, inputs={self.inputs}, outputs={self.outputs})"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, PolynomialTransferFunction):
            return NotImplemented
        return (
            self.name == other.name
            and self.inputs == other.inputs
            and self.outputs == other.outputs
            and self.units == other.units
            and np.array_equal(self.exponents, other.exponents)
            and np.array_equal(self.coefficients, other.coefficients)
        )

    __hash__ = None  # type: ignore[assignment]

    # ------------------------------------------------------------------ JSON
    def to_dict(self) -> dict[str, Any]:
        """Plain data: name, inputs, outputs, terms, coefficients per output (term order)."""
        return {
            "type": "PolynomialTransferFunction",
            "name": self.name,
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "units": {"inputs": self.units[0], "outputs": self.units[1]},
            "terms": list(self.terms),
            "coefficients": {
                o: [float(c) for c in row]
                for o, row in zip(self.outputs, self.coefficients, strict=True)
            },
        }

    def to_json(self) -> str:
        """JSON text of :meth:`to_dict` with its schema version (floats written exactly:
        loads back identical); the schema is
        :class:`~continuumlab.controllers.transfer_function_files.TransferFunctionFile`."""
        return TransferFunctionFile.model_validate(self.to_dict()).to_json()

    @classmethod
    def from_dict(
        cls,
        doc: Mapping[str, Any],
        *,
        terms: Sequence[str] | None = None,
        name: str | None = None,
        where: str = "transfer function",
    ) -> PolynomialTransferFunction:
        """Read :meth:`to_dict`'s data; ``terms`` is used when ``doc`` has none of its own.

        Raises
        ------
        TransferFunctionError
            Missing keys, unknown terms, coefficient lists of the wrong length.
        """
        if not isinstance(doc, Mapping):
            raise TransferFunctionError(f"{where}: expected an object, got {type(doc).__name__}")
        own_terms = doc.get("terms", terms)
        if own_terms is None:
            raise TransferFunctionError(f"{where}: no 'terms' list")
        if isinstance(own_terms, str) or not isinstance(own_terms, Sequence):
            raise TransferFunctionError(f"{where}: 'terms' must be a list of term names")
        coefficients = doc.get("coefficients")
        if not isinstance(coefficients, Mapping) or not coefficients:
            raise TransferFunctionError(
                f"{where}: 'coefficients' must map each output (L1, L2, ...) to a list"
            )
        outputs = _names(doc.get("outputs", list(coefficients)), "outputs", where)
        missing = [o for o in outputs if o not in coefficients]
        if missing:
            raise TransferFunctionError(f"{where}: no coefficients for output {missing[0]!r}")
        inputs = _names(doc.get("inputs", ["alpha", "beta"]), "inputs", where)
        units = doc.get("units", {})
        if not isinstance(units, Mapping) or not all(
            isinstance(units.get(k, ""), str) and len(units.get(k, "")) <= 40
            for k in ("inputs", "outputs")
        ):
            raise TransferFunctionError(
                f"{where}: 'units' must map inputs and outputs to short unit names"
            )
        unit_pair = (str(units.get("inputs", "deg")), str(units.get("outputs", "mm")))
        label = name if name is not None else doc.get("name", "polynomial")
        if not isinstance(label, str) or len(label) > 200:
            raise TransferFunctionError(
                f"{where}: 'name' must be a string of at most 200 characters"
            )
        exps = _parse_terms_in(own_terms, inputs, where)
        rows = []
        for o in outputs:
            row = coefficients[o]
            if isinstance(row, str | bytes) or not isinstance(row, Sequence):
                raise TransferFunctionError(f"{where}: coefficients of {o} must be a list")
            if len(row) != len(exps):
                shown = ", ".join(own_terms) if len(own_terms) <= 12 else f"{len(own_terms)} terms"
                raise TransferFunctionError(
                    f"{where}: {o} has {len(row)} coefficients for {len(exps)} terms ({shown})"
                )
            if not all(isinstance(c, int | float) and not isinstance(c, bool) for c in row):
                raise TransferFunctionError(f"{where}: coefficients of {o} must be numbers")
            values = [_finite_float(c) for c in row]
            if not all(math.isfinite(c) for c in values):
                raise TransferFunctionError(f"{where}: coefficients of {o} must be finite")
            rows.append(values)
        try:
            return cls(
                exps,
                rows,
                inputs=inputs,
                outputs=outputs,
                name=label,
                units=unit_pair,
            )
        except TransferFunctionError as exc:
            raise TransferFunctionError(f"{where}: {exc}") from None

    @classmethod
    def from_json(cls, text: str) -> PolynomialTransferFunction:
        """Read :meth:`to_json`'s text.

        Raises
        ------
        TransferFunctionError
            Not JSON (also: nested too deeply, an integer of thousands of digits),
            of another schema version, not a transfer function (see
            :meth:`from_dict`), or with a key the schema does not know.
        """
        where = "transfer function"
        doc = parse_json(text, where)
        TransferFunctionFile.check_version(doc, where=where)
        tf = cls.from_dict(doc, where=where)
        TransferFunctionFile.from_document(doc, where=where)  # types and unknown keys
        return tf

    # ------------------------------------------------------------------ code exports
    def identifier(self) -> str:
        """A C/Python identifier made from the name (``"poly2:GPR"`` -> ``"poly2_GPR"``)."""
        ident = re.sub(r"[^A-Za-z0-9_]", "_", self.name).strip("_") or "transfer_function"
        return ident if not ident[0].isdigit() else f"tf_{ident}"

    def to_python(
        self, function_name: str | None = None, limits: codegen.ExportLimits | None = None
    ) -> str:
        """Source of a self-contained Python function (plain floats, no imports).

        ``def name(alpha, beta): ... return (L1, L2, L3)``; ``exec`` it or paste it.
        Keywords, builtins and colliding names are renamed, the docstring lists them
        (see :mod:`continuumlab.controllers.codegen`). With ``limits`` (the valid
        region, the stroke) it clamps as the safety envelope does and returns
        ``((L1, L2, L3), flags)``.
        """
        return codegen.python_source(self, self.identifier(), function_name, limits)

    def to_c(
        self, function_name: str | None = None, limits: codegen.ExportLimits | None = None
    ) -> str:
        """A self-contained C header: one ``static inline`` function in double, one in float.

        ``int NAME(double alpha, double beta, double out[3])`` and ``NAME_f`` with
        floats; no allocation, no library calls, powers by multiplication. Compiles
        with ``gcc -Wall -Werror`` (C99 or later). With ``limits`` it clamps the
        target onto the valid region and the lengths to the stroke and returns
        the flags of what it clamped (0: nothing); see
        :func:`continuumlab.controllers.codegen.c_header`.
        """
        return codegen.c_header(self, self.identifier(), function_name, limits)


def parse_json(text: Any, where: str) -> Any:
    """Parse the text of a transfer-function file; every failure is one line.

    Deep nesting, 4,300-digit integers and bad bytes are refused by
    :func:`continuumlab.io.load_json_text`, as a :class:`TransferFunctionError`
    naming ``where``.
    """
    if not isinstance(text, str | bytes | bytearray):
        raise TransferFunctionError(f"{where}: expected JSON text, got {type(text).__name__}")
    try:
        return load_json_text(text)
    except JSONDocumentError as exc:
        raise TransferFunctionError(f"{where}: {exc}; not a transfer-function file") from None


def _names(value: Any, key: str, where: str) -> tuple[str, ...]:
    """Input or output names from a file: a list of strings (identifiers, checked later)."""
    if isinstance(value, str) or not isinstance(value, Sequence) or len(value) > 1000:
        raise TransferFunctionError(f"{where}: {key!r} must be a list of names")
    bad = [v for v in value if not isinstance(v, str) or len(v) > 100]
    if bad:
        raise TransferFunctionError(
            f"{where}: {key!r} must be a list of names, got {str(bad[0])[:40]!r}"
        )
    return tuple(value)


def _finite_float(c: float) -> float:
    """``float(c)``, with integers too large for a double as infinity (then refused)."""
    try:
        return float(c)
    except OverflowError:
        return math.inf


def _parse_terms_in(terms: Sequence[str], inputs: Sequence[str], where: str) -> NDArray[np.int64]:
    try:
        return parse_terms(list(terms), inputs)
    except TransferFunctionError as exc:
        raise TransferFunctionError(f"{where}: {exc}") from None


def _number(c: float, digits: int) -> str:
    """Paper style: fixed decimals; scientific when the fixed form would hide the value."""
    c = float(c)
    if c != 0 and abs(c) < 10.0 ** (2 - digits):
        mantissa, exponent = f"{c:.{digits - 1}e}".split("e")
        text = f"{mantissa}×10{_superscript(int(exponent))}"
    else:
        text = f"{c:.{digits}f}"
    return text.replace("-", "−")


def _superscript(n: int) -> str:
    return ("⁻" if n < 0 else "") + str(abs(n)).translate(_SUPERSCRIPTS)


def _latex_number(c: float, digits: int) -> str:
    if c != 0 and abs(c) < 10.0 ** (2 - digits):
        mantissa, exponent = f"{c:.{digits - 1}e}".split("e")
        return rf"{mantissa}\times 10^{{{int(exponent)}}}"
    return f"{c:.{digits}f}"
