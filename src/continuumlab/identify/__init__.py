"""continuumlab.identify: polynomial transfer functions from measurements and models.

>>> from continuumlab.identify import identify, fit_polynomial, distill
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from continuumlab import lazy

if TYPE_CHECKING:
    from continuumlab.identify.export import (
        equations_latex,
        equations_markdown,
        load_transfer_functions,
        read_transfer_functions,
        transfer_functions_document,
        write_c_headers,
    )
    from continuumlab.identify.identification import FunctionReport, Identification, identify
    from continuumlab.identify.polynomial import (
        DegreeSelection,
        Distillation,
        distill,
        fit_polynomial,
        reachable_grid,
        select_degree,
    )

# name -> submodule: each is imported on first use (continuumlab.lazy), so a worker
# process importing one submodule does not load them all
_WHERE = {
    "DegreeSelection": "polynomial",
    "Distillation": "polynomial",
    "FunctionReport": "identification",
    "Identification": "identification",
    "distill": "polynomial",
    "equations_latex": "export",
    "equations_markdown": "export",
    "fit_polynomial": "polynomial",
    "identify": "identification",
    "load_transfer_functions": "export",
    "reachable_grid": "polynomial",
    "read_transfer_functions": "export",
    "select_degree": "polynomial",
    "transfer_functions_document": "export",
    "write_c_headers": "export",
}

__all__ = [
    "DegreeSelection",
    "Distillation",
    "FunctionReport",
    "Identification",
    "distill",
    "equations_latex",
    "equations_markdown",
    "fit_polynomial",
    "identify",
    "load_transfer_functions",
    "reachable_grid",
    "read_transfer_functions",
    "select_degree",
    "transfer_functions_document",
    "write_c_headers",
]


def __getattr__(name: str) -> Any:
    return lazy.attribute(__name__, _WHERE, name)


def __dir__() -> list[str]:
    return lazy.names(__name__, _WHERE)
