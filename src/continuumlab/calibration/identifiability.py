"""Which fitted parameters the data can tell apart, and their standard errors.

The Jacobian J of the weighted residuals with respect to the parameters on their
unit cube (:mod:`~continuumlab.calibration.parameters`) says what each parameter
does to the simulated poses. A parameter is **not identifiable** when its column
is (almost) a combination of the columns of parameters already kept: with the
columns scaled to unit length, when its distance from their span is below
:data:`MIN_DISTANCE` (0.1), i.e. when the other columns explain more than 99 %
of its effect (multiple correlation R² > 0.99; for two parameters, |corr| > 0.995);
or when its column is below :data:`MIN_EFFECT` of the largest (it changes nothing
measured). Parameters are taken in the order named, so the first of two
indistinguishable ones is kept and the second is held at its start value.

Standard errors are the usual linearised ones at the solution:
cov = (JᵀJ)⁻¹·s², s² = Σr² / (rows·outputs − parameters).

Examples
--------
Two parameters with proportional effects, and one of its own:

>>> J = np.array([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 1.0]])
>>> [f.identifiable for f in identifiable(J)]
[True, False, True]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

#: Smallest distance of a unit-length column from the span of the kept ones.
MIN_DISTANCE = 0.1
#: Smallest column norm, as a share of the largest, of a parameter that does something.
MIN_EFFECT = 1e-6

RULE = (
    "a parameter is not identifiable when its effect on the weighted residuals (its "
    "Jacobian column, scaled to unit length) lies within 0.1 of the span of the parameters "
    "named before it (the others explain more than 99 % of it: R² > 0.99), or is below 1e-6 "
    "of the largest effect; such a parameter is held at its start value and the others refitted"
)


@dataclass(frozen=True)
class Flag:
    """Identifiability of one parameter: ``identifiable`` and, when not, why."""

    identifiable: bool
    note: str = ""


def identifiable(J: NDArray[np.float64], names: list[str] | None = None) -> list[Flag]:
    """Flag the columns of ``J`` (rows: residuals, columns: parameters) by :data:`RULE`.

    Parameters
    ----------
    J : ndarray of shape (r, p)
    names : list of str, optional
        Parameter names, for the notes.
    """
    J = np.asarray(J, dtype=float)
    p = J.shape[1]
    names = names or [f"parameter {i + 1}" for i in range(p)]
    norms = np.linalg.norm(J, axis=0)
    largest = float(norms.max()) if p else 0.0
    kept: list[int] = []
    flags: list[Flag] = []
    for i in range(p):
        if largest == 0 or norms[i] <= MIN_EFFECT * largest:
            flags.append(Flag(False, "changes no measured output"))
            continue
        col = J[:, i] / norms[i]
        if kept:
            basis = J[:, kept] / norms[kept]
            coef, *_ = np.linalg.lstsq(basis, col, rcond=None)
            distance = float(np.linalg.norm(col - basis @ coef))
            if distance < MIN_DISTANCE:
                weights = np.abs(coef)
                like = [names[kept[j]] for j in np.argsort(-weights) if weights[j] > 0.1]
                flags.append(
                    Flag(
                        False,
                        f"its effect is {100 * (1 - distance**2):.2f} % that of "
                        f"{', '.join(like) or 'the others'}",
                    )
                )
                continue
        kept.append(i)
        flags.append(Flag(True))
    return flags


def standard_errors(J: NDArray[np.float64], residuals: NDArray[np.float64]) -> NDArray[np.float64]:
    """Linearised standard errors of the parameters of ``J``'s columns, shape (p,).

    NaN where JᵀJ is singular or there are no degrees of freedom left.
    """
    J = np.asarray(J, dtype=float)
    r = np.asarray(residuals, dtype=float).ravel()
    dof = len(r) - J.shape[1]
    if dof <= 0 or J.shape[1] == 0:
        return np.full(J.shape[1], np.nan)
    s2 = float(r @ r) / dof
    try:
        cov = np.linalg.inv(J.T @ J) * s2
    except np.linalg.LinAlgError:
        return np.full(J.shape[1], np.nan)
    return np.sqrt(np.clip(np.diag(cov), 0.0, None))
