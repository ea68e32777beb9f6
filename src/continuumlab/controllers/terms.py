"""The terms of a polynomial transfer function: monomials of the inputs, by name.

``alpha^2*beta`` is the monomial α²β; a term list in this form is what the JSON
files carry, and :func:`monomial_exponents` orders every term up to a degree the
way the paper prints them (by total degree, then the first input's power).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuumlab.errors import ContinuumLabError

#: Highest power of an input in a term a file may name. Degree 6 already fits the
#: default robot to its noise floor; 32 leaves room and keeps 90**32 (1.4e62) finite.
MAX_POWER = 32

#: Most terms one transfer function may have (degree 32 in two inputs has 561).
MAX_TERMS = 10_000


class TransferFunctionError(ContinuumLabError, ValueError):
    """A transfer-function file or specification is malformed: unknown or repeated
    terms, coefficient lists of the wrong length, non-numbers, missing keys."""


def monomial_exponents(degree: int, n_inputs: int = 2) -> NDArray[np.int64]:
    """Exponents of every monomial up to ``degree``, in the library's term order.

    Graded by total degree; within one degree the first input's power falls
    (then the second's, ...), so degree 2 in (α, β) is 1, α, β, α², αβ, β².

    Parameters
    ----------
    degree : int
        Highest total degree, >= 0.
    n_inputs : int
        Number of inputs, >= 1.

    Returns
    -------
    ndarray of int, shape (n_terms, n_inputs)

    Examples
    --------
    >>> monomial_exponents(2).tolist()
    [[0, 0], [1, 0], [0, 1], [2, 0], [1, 1], [0, 2]]
    """
    if isinstance(degree, bool) or not isinstance(degree, int | np.integer) or degree < 0:
        raise TransferFunctionError(f"degree must be a whole number >= 0, got {degree!r}")
    if degree > MAX_POWER:
        raise TransferFunctionError(f"degree must be at most {MAX_POWER}, got {degree}")
    if isinstance(n_inputs, bool) or not isinstance(n_inputs, int | np.integer) or n_inputs < 1:
        raise TransferFunctionError(f"a polynomial needs at least one input, got {n_inputs!r}")

    def of_total(total: int, k: int) -> list[list[int]]:
        if k == 1:
            return [[total]]
        return [[p, *rest] for p in range(total, -1, -1) for rest in of_total(total - p, k - 1)]

    rows = [e for d in range(int(degree) + 1) for e in of_total(d, n_inputs)]
    return np.array(rows, dtype=np.int64).reshape(-1, n_inputs)


def term_names(exponents: ArrayLike, inputs: Sequence[str] = ("alpha", "beta")) -> list[str]:
    """Names of monomials: ``"1"``, ``"alpha"``, ``"alpha^2"``, ``"alpha*beta"``, ...

    Examples
    --------
    >>> term_names([[0, 0], [2, 1]])
    ['1', 'alpha^2*beta']
    """
    names = []
    for row in np.asarray(exponents, dtype=np.int64).reshape(-1, len(inputs)):
        parts = [
            name if p == 1 else f"{name}^{p}" for name, p in zip(inputs, row, strict=True) if p
        ]
        names.append("*".join(parts) if parts else "1")
    return names


def parse_terms(terms: Sequence[str], inputs: Sequence[str]) -> NDArray[np.int64]:
    """Exponents of named terms (the inverse of :func:`term_names`).

    Raises
    ------
    TransferFunctionError
        A term that names an unknown input, has a bad power, or repeats.
    """
    index = {name: j for j, name in enumerate(inputs)}
    if len(terms) > MAX_TERMS:
        raise TransferFunctionError(f"{len(terms)} terms; at most {MAX_TERMS} are read")
    rows = []
    for term in terms:
        if not isinstance(term, str) or not term.strip() or len(term) > 1000:
            shown = repr(term) if len(repr(term)) <= 60 else repr(term)[:60] + "..."
            raise TransferFunctionError(f"term {shown} is not a monomial name such as 'alpha^2'")
        row = [0] * len(inputs)
        if term.strip() != "1":
            for factor in term.replace(" ", "").split("*"):
                name, _, power = factor.partition("^")
                if name not in index:
                    raise TransferFunctionError(
                        f"term {term!r} names {name!r}, which is not an input "
                        f"(inputs: {', '.join(inputs)})"
                    )
                # ASCII digits only: str.isdigit() also takes '²' and other scripts' digits.
                if power and not (power.isascii() and power.isdigit()):
                    raise TransferFunctionError(
                        f"term {term[:60]!r}: power {power[:20]!r} is not a whole number"
                    )
                if power and (len(power) > 3 or int(power) > MAX_POWER):
                    raise TransferFunctionError(
                        f"term {term[:60]!r}: power {power[:20]} is above {MAX_POWER}"
                    )
                row[index[name]] += int(power) if power else 1
        if max(row, default=0) > MAX_POWER:
            raise TransferFunctionError(f"term {term[:60]!r}: a power is above {MAX_POWER}")
        rows.append(row)
    exps = np.array(rows, dtype=np.int64).reshape(-1, len(inputs))
    if len({tuple(r) for r in exps.tolist()}) != len(exps):
        raise TransferFunctionError(f"terms repeat a monomial: {list(terms)}")
    return exps
