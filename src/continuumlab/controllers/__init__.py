"""continuumlab.controllers: target angles (n, 2) in degrees -> tendon commands (n, 3) in mm."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from continuumlab import lazy

if TYPE_CHECKING:
    from continuumlab.controllers.base import Controller, Regressor
    from continuumlab.controllers.decoupled import DecoupledTransferFunction
    from continuumlab.controllers.model import ModelController
    from continuumlab.controllers.polynomial import (
        PolynomialTransferFunction,
        TransferFunctionError,
        monomial_exponents,
        term_names,
    )

# name -> submodule: each is imported on first use (continuumlab.lazy), so a worker
# process importing one submodule does not load them all
_WHERE = {
    "Controller": "base",
    "DecoupledTransferFunction": "decoupled",
    "ModelController": "model",
    "PolynomialTransferFunction": "polynomial",
    "Regressor": "base",
    "TransferFunctionError": "polynomial",
    "monomial_exponents": "polynomial",
    "term_names": "polynomial",
}

__all__ = [
    "Controller",
    "DecoupledTransferFunction",
    "ModelController",
    "PolynomialTransferFunction",
    "Regressor",
    "TransferFunctionError",
    "monomial_exponents",
    "term_names",
]


def __getattr__(name: str) -> Any:
    return lazy.attribute(__name__, _WHERE, name)


def __dir__() -> list[str]:
    return lazy.names(__name__, _WHERE)
