"""continuumlab.controllers: target angles (n, 2) in degrees -> tendon commands (n, 3) in mm."""

from continuumlab.controllers.base import Controller, Regressor
from continuumlab.controllers.decoupled import DecoupledTransferFunction
from continuumlab.controllers.model import ModelController
from continuumlab.controllers.polynomial import (
    PolynomialTransferFunction,
    TransferFunctionError,
    monomial_exponents,
    term_names,
)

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
