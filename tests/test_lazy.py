"""Packages import their names on first use (continuumlab.lazy): a worker loads what it runs."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
import types

import pytest

HEAVY = ("sklearn", "torch", "pyro", "pandas", "matplotlib")


def _loaded_after_import(module: str) -> list[str]:
    code = (
        f"import sys, json; import {module}; "
        f"print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout)


@pytest.mark.parametrize(
    ("module", "allowed"),
    [
        # what a collection worker unpickles: NumPy and MuJoCo, not scikit-learn
        ("continuumlab.collection.tasks", ()),
        # the baseline law needs no learning library
        ("continuumlab.controllers.decoupled", ()),
        # a metric needs NumPy only, not the models' PyTorch and Pyro
        ("continuumlab.evaluate.metrics", ()),
        ("continuumlab.identify.export", ("sklearn",)),
    ],
)
def test_a_submodule_loads_without_its_siblings_libraries(module, allowed):
    assert [m for m in _loaded_after_import(module) if m not in allowed] == []


@pytest.mark.parametrize(
    ("package", "name", "module"),
    [
        ("continuumlab.evaluate", "benchmark", "continuumlab.evaluate.benchmark"),
        ("continuumlab.collection", "collect", "continuumlab.collection.collect"),
    ],
)
def test_an_export_named_like_its_submodule_stays_the_function(package, name, module):
    importlib.import_module(module)  # sets the package's attribute to the submodule...
    value = getattr(importlib.import_module(package), name)
    assert callable(value) and not isinstance(value, types.ModuleType)  # ...kept the function
    assert value is getattr(sys.modules[module], name)


@pytest.mark.parametrize("package", ["controllers", "evaluate", "models", "identify", "collection"])
def test_every_export_resolves_and_unknown_names_raise(package):
    pkg = importlib.import_module(f"continuumlab.{package}")
    for name in pkg.__all__:
        value = getattr(pkg, name)
        assert name.isupper() or value.__name__ == name  # constants have no __name__
        assert name in dir(pkg)
    with pytest.raises(AttributeError, match="no attribute 'not_an_export'"):
        pkg.not_an_export  # noqa: B018
    assert not hasattr(pkg, "not_an_export")
