"""A package's names imported on first use (PEP 562), so that a process loads only what it uses.

A worker process that unpickles one task (a collection chunk, a closed-loop
settle) imports the module of the function it runs, and with it every parent
package's ``__init__``. An ``__init__`` that imported all of its names eagerly
made such a worker load scikit-learn (``controllers``), or PyTorch and Pyro
(``evaluate``, ``models``), for a task that needs NumPy and MuJoCo only: seconds
per worker. A package using this module names where each of its exports lives
and imports it when it is first asked for; ``from package import name`` and
``package.name`` work as before, and type checkers and the API reference read
the names from the package's ``if TYPE_CHECKING:`` imports.

Usage, in a package's ``__init__.py``::

    _WHERE = {"Noise": "noise", "collect": "collect"}  # name -> submodule

    def __getattr__(name: str) -> Any:
        return lazy.attribute(__name__, _WHERE, name)

    def __dir__() -> list[str]:
        return lazy.names(__name__, _WHERE)

    lazy.keep_functions(__name__, _WHERE)
"""

from __future__ import annotations

import importlib
import sys
import types
from collections.abc import Mapping
from typing import Any

__all__ = ["attribute", "keep_functions", "names"]


def attribute(package: str, where: Mapping[str, str], name: str) -> Any:
    """The export ``name`` of ``package``, imported from its submodule ``where[name]``.

    Raises
    ------
    AttributeError
        ``name`` is not one of the package's exports (as ``getattr`` expects, so
        that ``hasattr`` and ``from package import submodule`` work).
    """
    if name not in where:
        raise AttributeError(f"module {package!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{package}.{where[name]}"), name)
    setattr(sys.modules[package], name, value)  # asked once: a plain attribute after
    return value


def names(package: str, where: Mapping[str, str]) -> list[str]:
    """What ``dir(package)`` lists: its attributes so far and every export."""
    return sorted({*vars(sys.modules[package]), *where})


def keep_functions(package: str, where: Mapping[str, str]) -> None:
    """Keep an export that shares its name with its submodule the export.

    Importing ``package.collect`` makes Python set the package's attribute
    ``collect`` to that submodule; for an export ``collect`` defined in it
    (``where["collect"] == "collect"``), the package's attribute stays the
    function, whenever the submodule is first imported.
    """
    shadowed = frozenset(k for k, v in where.items() if k == v)

    class LazyPackage(types.ModuleType):
        def __setattr__(self, key: str, value: Any) -> None:
            if key in shadowed and isinstance(value, types.ModuleType):
                value = getattr(value, key)
            super().__setattr__(key, value)

    sys.modules[package].__class__ = LazyPackage
