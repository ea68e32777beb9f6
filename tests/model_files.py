"""Editing saved model files the way a careless or hostile user would (for tests)."""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np


class SkopsFile:
    """The parts of a ``.skops`` file: its ``schema.json`` and its ``.npy`` arrays.

    Trees are found in the schema (``__class__ == "Tree"``); :meth:`tree_nodes`
    gives a tree's node array (a structured numpy array) to edit and
    :meth:`write` puts everything back into a valid zip, so the edit reaches
    the loader rather than zip's own CRC check.
    """

    def __init__(self, path: Path):
        with zipfile.ZipFile(path) as z:
            self.files = {n: z.read(n) for n in z.namelist()}
        self.schema = json.loads(self.files["schema.json"])

    def find(self, cls: str) -> list[dict[str, Any]]:
        found: list[dict[str, Any]] = []
        stack: list[Any] = [self.schema]
        while stack:
            node = stack.pop()
            if isinstance(node, dict):
                if node.get("__class__") == cls:
                    found.append(node)
                stack.extend(node.values())
            elif isinstance(node, list):
                stack.extend(node)
        return found

    def array(self, node: dict[str, Any]) -> np.ndarray:
        return np.load(io.BytesIO(self.files[node["file"]]))

    def set_array(self, node: dict[str, Any], value: np.ndarray) -> None:
        buf = io.BytesIO()
        np.save(buf, value)
        self.files[node["file"]] = buf.getvalue()

    def trees(self) -> list[dict[str, Any]]:
        return self.find("Tree")

    def tree_nodes(self, tree: dict[str, Any]) -> np.ndarray:
        return self.array(tree["content"]["content"]["nodes"])

    def set_tree_nodes(self, tree: dict[str, Any], nodes: np.ndarray) -> None:
        self.set_array(tree["content"]["content"]["nodes"], nodes)

    def write(self, path: Path) -> Path:
        self.files["schema.json"] = json.dumps(self.schema).encode()
        with zipfile.ZipFile(path, "w") as z:
            for name, data in self.files.items():
                z.writestr(name, data)
        return path


def edit_tree(src: Path, dst: Path, edit: Callable[[np.ndarray], None], tree: int = 0) -> Path:
    """Copy a ``.skops`` model with ``edit(nodes)`` applied to one tree's node array."""
    f = SkopsFile(src)
    node = f.trees()[tree]
    nodes = f.tree_nodes(node)
    edit(nodes)
    f.set_tree_nodes(node, nodes)
    return f.write(dst)
