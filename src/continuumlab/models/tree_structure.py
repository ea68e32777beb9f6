"""A fitted tree's node arrays checked before scikit-learn's compiled code walks them.

A decision tree whose child index points past its last node makes
``predict`` read memory it does not own and kill the process (a segfault); a
child that points back to its parent makes it loop for ever. :func:`check_tree`
(for :class:`sklearn.tree._tree.Tree`: random forests, gradient boosting, any
tree) and :func:`check_tree_predictor` (histogram gradient boosting) refuse such
arrays with a :class:`~continuumlab.errors.ModelError`; the rest of a loaded
model is :mod:`continuumlab.models.integrity`'s.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from continuumlab.errors import ModelError

__all__ = ["check_tree", "check_tree_predictor"]


def _check_topology(left: np.ndarray, right: np.ndarray, where: str) -> np.ndarray:
    """Children of a binary tree stored as arrays; return each node's depth.

    A split node has both children in ``(own index, n)``; a leaf has none (the
    caller passes -1 for both). Children numbered after their parent make every
    path strictly increasing, so there is no cycle; with exactly one parent for
    every node but the root, following parents from any node ends at the root,
    so every node is reached.
    """
    n = len(left)
    index = np.arange(n)
    split = left != -1
    if not np.array_equal(split, right != -1):
        node = int(np.flatnonzero(split != (right != -1))[0])
        raise ModelError(f"{where}: node {node} has one child (a leaf needs -1 for both)")
    for side, child in (("left", left), ("right", right)):
        bad = split & ((child <= index) | (child >= n))
        if bad.any():
            node = int(np.flatnonzero(bad)[0])
            raise ModelError(
                f"{where}: node {node} has {side} child {int(child[node])}; a child must be "
                f"numbered after its parent and below node_count {n}"
            )
    parents = np.bincount(np.concatenate([left[split], right[split]]), minlength=n)
    if n and (parents[0] != 0 or (parents[1:] != 1).any()):
        node = int(np.flatnonzero(parents != np.r_[0, np.ones(n - 1, int)])[0])
        raise ModelError(
            f"{where}: node {node} has {int(parents[node])} parents; a tree gives every node "
            "but the root exactly one"
        )
    depth = np.zeros(n, dtype=np.int64)
    # Children come after parents, so one pass in index order fills every depth.
    for level_nodes in _levels(left, right, split):
        kids = np.concatenate([left[level_nodes], right[level_nodes]])
        depth[kids] = np.repeat(depth[level_nodes], 2) + 1
    return depth


def _levels(left: np.ndarray, right: np.ndarray, split: np.ndarray) -> Iterator[np.ndarray]:
    """The split nodes of each level, root first (a breadth-first walk, vectorised)."""
    frontier = np.array([0]) if len(left) else np.array([], dtype=np.int64)
    while frontier.size:
        frontier = frontier[split[frontier]]
        if not frontier.size:
            return
        yield frontier
        frontier = np.concatenate([left[frontier], right[frontier]])


def check_tree(tree: Any, where: str) -> None:
    """Refuse a :class:`sklearn.tree._tree.Tree` that could crash, hang or mislead ``predict``.

    Raises
    ------
    ModelError
        Out-of-range or repeated children, a cycle, unreachable nodes, a split
        feature outside ``[0, n_features)``, a non-finite threshold or value, a
        ``max_depth`` that is not the tree's depth, or a value array of the wrong shape.
    """
    state = tree.__getstate__()
    nodes, values = state.get("nodes"), state.get("values")
    n = int(state.get("node_count", -1))
    n_features, n_outputs = int(tree.n_features), int(tree.n_outputs)
    if n < 1 or not isinstance(nodes, np.ndarray) or nodes.shape != (n,):
        raise ModelError(f"{where}: node_count {n} does not match its node array")
    if n_features < 1 or n_outputs < 1:
        raise ModelError(f"{where}: n_features {n_features} and n_outputs {n_outputs} must be >= 1")
    n_classes = np.asarray(tree.n_classes)
    max_classes = int(tree.max_n_classes)
    if n_classes.shape != (n_outputs,) or max_classes < 1 or int(n_classes.max()) > max_classes:
        raise ModelError(f"{where}: n_classes {n_classes.tolist()} does not fit n_outputs")
    if not isinstance(values, np.ndarray) or values.shape != (n, n_outputs, max_classes):
        got = getattr(values, "shape", None)
        raise ModelError(
            f"{where}: value has shape {got}, expected {(n, n_outputs, max_classes)} "
            "(node_count, n_outputs, max_n_classes)"
        )
    if not np.isfinite(values).all():
        raise ModelError(f"{where}: value holds NaN or infinite numbers")
    left, right = nodes["left_child"].astype(np.int64), nodes["right_child"].astype(np.int64)
    depth = _check_topology(left, right, where)
    split = left != -1
    feature = nodes["feature"][split]
    if feature.size and (feature.min() < 0 or feature.max() >= n_features):
        node = int(
            np.flatnonzero(split)[np.flatnonzero((feature < 0) | (feature >= n_features))[0]]
        )
        raise ModelError(
            f"{where}: node {node} splits on feature {int(nodes['feature'][node])}, "
            f"outside [0, {n_features})"
        )
    threshold = nodes["threshold"][split]
    if not np.isfinite(threshold).all():
        node = int(np.flatnonzero(split)[np.flatnonzero(~np.isfinite(threshold))[0]])
        raise ModelError(f"{where}: node {node} has a non-finite threshold")
    if int(state.get("max_depth", -1)) != int(depth.max()):
        raise ModelError(
            f"{where}: max_depth {state.get('max_depth')!r} is not the tree's depth "
            f"{int(depth.max())}"
        )


def check_tree_predictor(predictor: Any, where: str) -> None:
    """The same checks for a histogram gradient boosting ``TreePredictor``'s node array."""
    nodes = getattr(predictor, "nodes", None)
    if not isinstance(nodes, np.ndarray) or nodes.ndim != 1 or nodes.size < 1:
        raise ModelError(f"{where}: nodes must be a non-empty node array")
    leaf = nodes["is_leaf"].astype(bool)
    left = np.where(leaf, -1, nodes["left"].astype(np.int64))
    right = np.where(leaf, -1, nodes["right"].astype(np.int64))
    depth = _check_topology(left, right, where)
    if not np.isfinite(nodes["value"][leaf]).all():
        raise ModelError(f"{where}: a leaf value is NaN or infinite")
    if np.isnan(nodes["num_threshold"][~leaf]).any():
        raise ModelError(f"{where}: a split has a NaN threshold")
    if (nodes["feature_idx"][~leaf] < 0).any():
        raise ModelError(f"{where}: a split has a negative feature index")
    if not np.array_equal(nodes["depth"], depth):
        raise ModelError(f"{where}: the nodes' depths do not match the tree")
    categorical = ~leaf & nodes["is_categorical"].astype(bool)
    for name in ("binned_left_cat_bitsets", "raw_left_cat_bitsets"):
        bitsets = getattr(predictor, name, None)
        rows = bitsets.shape[0] if isinstance(bitsets, np.ndarray) and bitsets.ndim == 2 else 0
        if categorical.any() and int(nodes["bitset_idx"][categorical].max()) >= rows:
            raise ModelError(f"{where}: a categorical split points past {name}")
