"""A fitted tree's node arrays checked before scikit-learn's compiled code walks them.

A decision tree whose child index points past its last node makes
``predict`` read memory it does not own and kill the process (a segfault); a
child that points back to its parent makes it loop for ever. :func:`check_tree`
(a fitted tree's ``tree_``: random forests, gradient boosting, any tree) and
:func:`check_tree_predictor` (histogram gradient boosting's node arrays) refuse
such arrays with a :class:`~continuumlab.errors.ModelError`; the rest of a loaded
model is :mod:`continuumlab.models.integrity`'s. Both read public attributes
only (no private scikit-learn module is imported), so a scikit-learn upgrade that
moves its internals does not break loading.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import numpy as np

from continuumlab.errors import ModelError

__all__ = ["check_tree", "check_tree_predictor"]

#: Fields of a histogram gradient boosting node array that the checks and ``predict`` read.
_PREDICTOR_FIELDS = (
    "value",
    "feature_idx",
    "num_threshold",
    "left",
    "right",
    "depth",
    "is_leaf",
    "is_categorical",
    "bitset_idx",
)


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


def _whole(tree: Any, name: str, where: str) -> int:
    """A count the tree declares (``node_count``, ``capacity``...): a whole number."""
    value = getattr(tree, name, None)
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ModelError(f"{where}: {name} must be a whole number, got {value!r:.60}")
    return int(value)


def check_tree(tree: Any, where: str) -> None:
    """Refuse a fitted tree (a ``tree_``) that could crash, hang or mislead ``predict``.

    Read through the tree's public attributes only (``node_count``, ``capacity``,
    ``children_left``, ``children_right``, ``feature``, ``threshold``, ``value``,
    ``max_depth``, ``n_features``, ``n_outputs``, ``n_classes``, ``max_n_classes``).
    ``node_count`` is compared with ``capacity`` (the rows the loaded node array
    really holds) before any array is read, since the arrays are views
    ``node_count`` rows long on memory of ``capacity`` rows (scikit-learn's
    unpickling clamps it today; the check keeps that promise if it ever stops).

    Raises
    ------
    ModelError
        A ``node_count`` past the node array, out-of-range or repeated children,
        a cycle, unreachable nodes, a split feature outside ``[0, n_features)``,
        a non-finite threshold or value, a ``max_depth`` that is not the tree's
        depth, or a value array of the wrong shape.
    """
    n, capacity = _whole(tree, "node_count", where), _whole(tree, "capacity", where)
    if n < 1 or n > capacity:
        raise ModelError(f"{where}: node_count {n} does not match its node array ({capacity} rows)")
    n_features, n_outputs = _whole(tree, "n_features", where), _whole(tree, "n_outputs", where)
    if n_features < 1 or n_outputs < 1:
        raise ModelError(f"{where}: n_features {n_features} and n_outputs {n_outputs} must be >= 1")
    n_classes = np.asarray(getattr(tree, "n_classes", None))
    max_classes = _whole(tree, "max_n_classes", where)
    if (
        n_classes.shape != (n_outputs,)
        or n_classes.dtype.kind not in "iu"
        or max_classes < 1
        or int(n_classes.max()) > max_classes
    ):
        raise ModelError(f"{where}: n_classes {n_classes.tolist()} does not fit n_outputs")
    values = getattr(tree, "value", None)
    if not isinstance(values, np.ndarray) or values.shape != (n, n_outputs, max_classes):
        got = getattr(values, "shape", None)
        raise ModelError(
            f"{where}: value has shape {got}, expected {(n, n_outputs, max_classes)} "
            "(node_count, n_outputs, max_n_classes)"
        )
    if not np.isfinite(values).all():
        raise ModelError(f"{where}: value holds NaN or infinite numbers")
    arrays = {}
    for name in ("children_left", "children_right", "feature", "threshold"):
        array = getattr(tree, name, None)
        if not isinstance(array, np.ndarray) or array.shape != (n,):
            raise ModelError(f"{where}: {name} must be an array of node_count {n} numbers")
        arrays[name] = array
    left = arrays["children_left"].astype(np.int64)
    right = arrays["children_right"].astype(np.int64)
    depth = _check_topology(left, right, where)
    split = left != -1
    feature = arrays["feature"][split]
    if feature.size and (feature.min() < 0 or feature.max() >= n_features):
        node = int(
            np.flatnonzero(split)[np.flatnonzero((feature < 0) | (feature >= n_features))[0]]
        )
        raise ModelError(
            f"{where}: node {node} splits on feature {int(arrays['feature'][node])}, "
            f"outside [0, {n_features})"
        )
    threshold = arrays["threshold"][split]
    if not np.isfinite(threshold).all():
        node = int(np.flatnonzero(split)[np.flatnonzero(~np.isfinite(threshold))[0]])
        raise ModelError(f"{where}: node {node} has a non-finite threshold")
    max_depth = _whole(tree, "max_depth", where)
    if max_depth != int(depth.max()):
        raise ModelError(
            f"{where}: max_depth {max_depth} is not the tree's depth {int(depth.max())}"
        )


def check_tree_predictor(predictor: Any, where: str) -> None:
    """The same checks for a histogram gradient boosting ``TreePredictor``'s node array."""
    nodes = getattr(predictor, "nodes", None)
    if not isinstance(nodes, np.ndarray) or nodes.ndim != 1 or nodes.size < 1:
        raise ModelError(f"{where}: nodes must be a non-empty node array")
    missing = sorted(set(_PREDICTOR_FIELDS) - set(nodes.dtype.names or ()))
    if missing:
        raise ModelError(f"{where}: the node array lacks the fields {', '.join(missing)}")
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
