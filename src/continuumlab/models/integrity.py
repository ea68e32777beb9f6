"""Checks that a model read from a ``.skops`` file is whole before anything runs it.

skops refuses every type that is not on the trusted list, but a trusted type can
still carry arrays that disagree with each other: a decision tree whose child
index points past its last node makes scikit-learn's compiled ``predict`` read
memory it does not own and kill the process (a segfault), a child that points
back to its parent makes it loop for ever, a linear model whose intercept has one
entry broadcasts it silently over three tendons. :func:`check_loaded_model` walks
the loaded object and checks every fitted array against the sizes the estimator
declares (``n_features_in_``, node counts, support vectors), then runs one
prediction on a row of zeros, so a file that passes cannot crash, hang or
mis-broadcast later.

What is checked (everything else a trusted type holds is left to scikit-learn's
own checks, which raise Python exceptions rather than crash):

* every decision tree's ``tree_`` (random forests, gradient boosting, any tree):
  children in ``[1, node_count)`` or both ``-1`` (a leaf), each child numbered
  after its parent and every node but the root with exactly one parent (so the
  tree is acyclic and every node is reached from the root), split features in
  ``[0, n_features)``, finite thresholds and values, ``max_depth`` equal to the
  real depth, value shape ``(node_count, n_outputs, max_n_classes)``;
* histogram gradient boosting's predictors' node arrays, the same way;
* tree ensembles: members agree with the ensemble's input and output counts,
  gradient boosting's ``(n_estimators_, n_trees_per_iteration_)`` grid;
* scalers, linear models (``coef_``, ``intercept_``), support vector machines
  (support vectors, dual coefficients, intercepts), Gaussian processes
  (training inputs, ``alpha_``, Cholesky factor, the sparse posterior's factors),
  multi-output wrappers, pipelines and target transformers.

Everything is read through the estimators' public classes and attributes (the
trees' node arrays through :class:`~sklearn.tree.BaseDecisionTree`'s ``tree_`` and
its public ``children_left``, ``feature``, ... arrays, see
:mod:`continuumlab.models.tree_structure`), never through scikit-learn's private
modules, so that an upgrade that moves them does not break loading; which types a
file may hold at all is skops' trusted-type list
(:func:`continuumlab.models.load_model` passes ``trusted=``, and
``skops.io.get_untrusted_types`` names what a file would need).
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Iterator
from typing import Any

import numpy as np
from sklearn.base import BaseEstimator
from sklearn.compose import TransformedTargetRegressor
from sklearn.ensemble import (
    BaseEnsemble,
    GradientBoostingClassifier,
    GradientBoostingRegressor,
    HistGradientBoostingClassifier,
    HistGradientBoostingRegressor,
)
from sklearn.exceptions import NotFittedError
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.multioutput import MultiOutputRegressor
from sklearn.pipeline import Pipeline
from sklearn.preprocessing import StandardScaler
from sklearn.svm import SVC, SVR, NuSVC, NuSVR, OneClassSVM
from sklearn.tree import BaseDecisionTree, DecisionTreeRegressor
from sklearn.utils.validation import check_is_fitted

from continuumlab.errors import ModelError
from continuumlab.models.gpr import IndependentGPRegressor, SparsePosterior
from continuumlab.models.tree_structure import check_tree, check_tree_predictor

__all__ = ["check_loaded_model", "probe_prediction"]

#: Support vector machines by how libsvm stores them: one machine (regression, one
#: class) or one per pair of classes (classification).
_ONE_MACHINE_SVMS = (SVR, NuSVR, OneClassSVM)
_PAIRWISE_SVMS = (SVC, NuSVC)

#: Most objects the walk visits: far above the zoo's largest model (GB: 1,200
#: trees), low enough that a file of millions of nested lists is refused quickly.
_MAX_OBJECTS = 1_000_000


def check_loaded_model(model: Any, where: str) -> None:
    """Refuse a loaded model whose fitted arrays are inconsistent.

    Parameters
    ----------
    model : estimator
        What ``skops.io.load`` returned.
    where : str
        The file, for the messages.

    Raises
    ------
    ModelError
        One line naming the file, the part of the model (e.g.
        ``estimators_[3].tree_``) and what is wrong.
    """
    # Every structure first: a test prediction may only run once nothing can crash it.
    wrappers = []
    for label, obj in _walk(model, "model"):
        _check_one(obj, f"{where}: {label}")
        if isinstance(obj, TransformedTargetRegressor):
            wrappers.append((label, obj))
    for label, obj in wrappers:
        _check_target_transformer(obj, f"{where}: {label}")
    probe_prediction(model, where)


# -- the walk over the loaded object ------------------------------------------------


def _walk(root: Any, label: str) -> Iterator[tuple[str, Any]]:
    """Every estimator, tree and dataclass reachable from ``root``, with a path label."""
    seen: set[int] = set()
    stack: list[tuple[str, Any]] = [(label, root)]
    while stack:
        label, obj = stack.pop()
        if id(obj) in seen or obj is None or isinstance(obj, str | bytes | int | float | bool):
            continue
        seen.add(id(obj))
        if len(seen) > _MAX_OBJECTS:
            raise ModelError(f"{label}: the model holds more than {_MAX_OBJECTS} objects")
        if isinstance(obj, np.ndarray):
            if obj.dtype == object:
                for index in np.ndindex(obj.shape):
                    stack.append((f"{label}[{', '.join(map(str, index))}]", obj[index]))
            continue
        if isinstance(obj, list | tuple):
            stack.extend((f"{label}[{i}]", v) for i, v in enumerate(obj))
            continue
        if isinstance(obj, dict):
            stack.extend((f"{label}[{k!r}]", v) for k, v in obj.items())
            continue
        yield label, obj
        attrs = getattr(obj, "__dict__", None)
        if isinstance(attrs, dict):
            stack.extend((f"{label}.{k}", v) for k, v in attrs.items())


def _check_one(obj: Any, where: str) -> None:
    if isinstance(obj, BaseEstimator) and not _is_fitted(obj):
        return  # a template (RF's estimator_, a wrapper's estimator): predict never runs it
    # Trees are reached through the estimators that run them (a decision tree's
    # tree_, histogram boosting's predictors): every tree compiled code walks is one.
    if isinstance(obj, BaseDecisionTree):
        _check_decision_tree(obj, where)
    elif isinstance(obj, GradientBoostingRegressor | GradientBoostingClassifier):
        _check_gradient_boosting(obj, where)
    elif isinstance(obj, HistGradientBoostingRegressor | HistGradientBoostingClassifier):
        _check_hist_gradient_boosting(obj, where)
    elif isinstance(obj, BaseEnsemble | MultiOutputRegressor):
        _check_members(obj, where)
    elif isinstance(obj, StandardScaler):
        _check_scaler(obj, where)
    elif isinstance(obj, (*_ONE_MACHINE_SVMS, *_PAIRWISE_SVMS)):
        _check_svm(obj, where)
    elif isinstance(obj, GaussianProcessRegressor):
        _check_gaussian_process(obj, where)
    elif isinstance(obj, IndependentGPRegressor):
        _check_independent_gp(obj, where)
    elif isinstance(obj, SparsePosterior):
        _check_sparse_posterior(obj, where)
    elif isinstance(obj, Pipeline):
        _check_pipeline(obj, where)
    elif isinstance(obj, BaseEstimator) and hasattr(obj, "coef_"):
        _check_linear(obj, where)


# -- small helpers ---------------------------------------------------------------------


def _is_fitted(est: Any) -> bool:
    try:
        check_is_fitted(est)
    except NotFittedError:
        return False
    except Exception:  # a broken __sklearn_is_fitted__: check it like a fitted one
        return True
    return True


def _count(obj: Any, name: str, where: str, low: int = 0) -> int:
    """A declared count (``n_features_in_``, ``node_count``): a whole number >= low."""
    value = getattr(obj, name, None)
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ModelError(f"{where}.{name} must be a whole number >= {low}, got {value!r}")
    return int(value)


def _array(obj: Any, name: str, where: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """A fitted float array of the given shape, finite."""
    value = getattr(obj, name, None)
    if not isinstance(value, np.ndarray) or value.dtype.kind not in "fi":
        raise ModelError(f"{where}.{name} must be a numeric array, got {type(value).__name__}")
    if shape is not None and value.shape != shape:
        raise ModelError(f"{where}.{name} has shape {value.shape}, expected {shape}")
    if value.size and not np.isfinite(value).all():
        raise ModelError(f"{where}.{name} holds NaN or infinite values")
    return value


def _finite_number(obj: Any, name: str, where: str, positive: bool = False) -> float:
    value: Any = getattr(obj, name, None)
    if isinstance(value, np.ndarray) and value.shape in ((), (1,)):
        value = value.reshape(()).item()
    ok = isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool)
    number = float(value) if ok else math.nan
    if not math.isfinite(number) or (positive and number <= 0):
        kind = "a positive finite number" if positive else "a finite number"
        raise ModelError(f"{where}.{name} must be {kind}, got {value!r:.60}")
    return number


def _n_features(obj: Any, where: str) -> int:
    return _count(obj, "n_features_in_", where, low=1)


def _same_inputs(member: Any, n_features: int, where: str) -> None:
    got = getattr(member, "n_features_in_", n_features)
    if got != n_features:
        raise ModelError(f"{where}.n_features_in_ is {got!r}, its ensemble has {n_features}")


def _check_decision_tree(est: Any, where: str) -> None:
    tree = getattr(est, "tree_", None)
    if tree is None:
        raise ModelError(f"{where}: a fitted decision tree needs tree_")
    check_tree(tree, f"{where}.tree_")
    n_features = _n_features(est, where)
    if int(tree.n_features) != n_features:
        raise ModelError(
            f"{where}.tree_ has n_features {int(tree.n_features)}, the tree {n_features}"
        )
    n_outputs = _count(est, "n_outputs_", where, low=1)
    if int(tree.n_outputs) != n_outputs:
        raise ModelError(f"{where}.tree_ has n_outputs {int(tree.n_outputs)}, the tree {n_outputs}")


def _members(est: Any, where: str) -> list[Any]:
    members = getattr(est, "estimators_", None)
    if isinstance(members, np.ndarray) and members.dtype == object:
        members = list(members.ravel())
    if not isinstance(members, list) or not members:
        raise ModelError(f"{where}.estimators_ must be a non-empty list of fitted estimators")
    return members


def _check_members(est: Any, where: str) -> None:
    n_features = _n_features(est, where)
    n_outputs = getattr(est, "n_outputs_", None)
    for i, member in enumerate(_members(est, where)):
        _same_inputs(member, n_features, f"{where}.estimators_[{i}]")
        if n_outputs is not None and getattr(member, "n_outputs_", n_outputs) != n_outputs:
            raise ModelError(
                f"{where}.estimators_[{i}] has n_outputs_ {member.n_outputs_}, "
                f"the ensemble {n_outputs}"
            )


def _check_gradient_boosting(est: Any, where: str) -> None:
    n_features = _n_features(est, where)
    grid = getattr(est, "estimators_", None)
    per_stage = _count(est, "n_trees_per_iteration_", where, low=1)
    n_stages = _count(est, "n_estimators_", where, low=1)
    if not isinstance(grid, np.ndarray) or grid.shape != (n_stages, per_stage):
        raise ModelError(
            f"{where}.estimators_ must be a grid of shape (n_estimators_, "
            f"n_trees_per_iteration_) = {(n_stages, per_stage)}, "
            f"got {getattr(grid, 'shape', type(grid).__name__)}"
        )
    for index in np.ndindex(grid.shape):
        member = grid[index]
        label = f"{where}.estimators_[{index[0]}, {index[1]}]"
        if not isinstance(member, DecisionTreeRegressor):
            raise ModelError(f"{label} is a {type(member).__name__}, not a regression tree")
        _same_inputs(member, n_features, label)
        if member.n_outputs_ != 1:
            raise ModelError(f"{label} has {member.n_outputs_} outputs, a boosting stage has 1")
    init = getattr(est, "init_", None)
    if init != "zero":
        constant = getattr(init, "constant_", None)
        if not isinstance(constant, np.ndarray) or constant.size != per_stage:
            raise ModelError(f"{where}.init_ must predict {per_stage} value(s) per row")
        _array(init, "constant_", f"{where}.init_")


def _check_hist_gradient_boosting(est: Any, where: str) -> None:
    n_features = _n_features(est, where)
    per_stage = _count(est, "n_trees_per_iteration_", where, low=1)
    predictors = getattr(est, "_predictors", None)
    if not isinstance(predictors, list) or not all(
        isinstance(stage, list) and len(stage) == per_stage for stage in predictors
    ):
        raise ModelError(f"{where}._predictors must hold {per_stage} tree(s) per iteration")
    _array(est, "_baseline_prediction", where, (1, per_stage))
    for i, stage in enumerate(predictors):
        for k, predictor in enumerate(stage):
            check_tree_predictor(predictor, f"{where}._predictors[{i}][{k}]")
            nodes = predictor.nodes
            split = ~nodes["is_leaf"].astype(bool)
            if split.any() and int(nodes["feature_idx"][split].max()) >= n_features:
                raise ModelError(
                    f"{where}._predictors[{i}][{k}]: a split feature is outside [0, {n_features})"
                )


# -- scalers, linear models, kernels ------------------------------------------------


def _check_scaler(est: Any, where: str) -> None:
    n = _n_features(est, where)
    for name in ("mean_", "var_", "scale_"):
        if getattr(est, name, None) is not None:
            _array(est, name, where, (n,))
    scale = getattr(est, "scale_", None)
    if scale is not None and (scale <= 0).any():
        raise ModelError(f"{where}.scale_ must be positive")


def _check_linear(est: Any, where: str) -> None:
    n = _n_features(est, where)
    coef = _array(est, "coef_", where)
    if coef.ndim not in (1, 2) or coef.shape[-1] != n:
        raise ModelError(
            f"{where}.coef_ has shape {coef.shape}, expected (n_features_in_,) = ({n},) "
            f"or (n_outputs, {n})"
        )
    intercept = getattr(est, "intercept_", 0.0)
    if isinstance(intercept, np.ndarray):
        expected = coef.shape[:-1]
        if intercept.shape != expected and not (coef.ndim == 1 and intercept.shape == (1,)):
            raise ModelError(
                f"{where}.intercept_ has shape {intercept.shape}, expected {expected} "
                f"for coef_ of shape {coef.shape}"
            )
        _array(est, "intercept_", where)
    else:
        _finite_number(est, "intercept_", where)


def _check_svm(est: Any, where: str) -> None:
    n = _n_features(est, where)
    support = getattr(est, "support_", None)
    shape_fit = getattr(est, "shape_fit_", None)
    if not isinstance(shape_fit, tuple) or len(shape_fit) != 2 or shape_fit[1] != n:
        raise ModelError(f"{where}.shape_fit_ must be (n_samples, {n}), got {shape_fit!r}")
    if not isinstance(support, np.ndarray) or support.ndim != 1 or support.dtype != np.int32:
        raise ModelError(f"{where}.support_ must be a 1-D int32 array")
    m = len(support)
    if m and (support.min() < 0 or support.max() >= int(shape_fit[0])):
        raise ModelError(f"{where}.support_ indexes rows outside the training set")
    vectors = _array(est, "support_vectors_", where, (m, n))
    n_support = getattr(est, "_n_support", None)
    if isinstance(est, _ONE_MACHINE_SVMS):
        rows, pairs, counts = 1, 1, 2
    else:  # a classifier: one machine per pair of classes, support vectors by class
        k = len(getattr(est, "classes_", ()))
        rows, pairs, counts = k - 1, k * (k - 1) // 2, k
        if k < 2 or not isinstance(n_support, np.ndarray) or int(n_support.sum()) != m:
            raise ModelError(f"{where}._n_support must count the {m} support vectors by class")
    if not isinstance(n_support, np.ndarray) or n_support.shape != (counts,):
        raise ModelError(f"{where}._n_support must be an array of {counts} counts")
    if (n_support < 0).any():
        raise ModelError(f"{where}._n_support must not be negative")
    for name in ("dual_coef_", "_dual_coef_"):
        _array(est, name, where, (rows, m))
    for name in ("intercept_", "_intercept_"):
        _array(est, name, where, (pairs,))
    if vectors.dtype != np.float64:
        raise ModelError(f"{where}.support_vectors_ must be float64, got {vectors.dtype}")
    for name in ("_probA", "_probB"):
        prob = getattr(est, name, np.empty(0))
        if not isinstance(prob, np.ndarray) or prob.size not in (0, pairs):
            raise ModelError(f"{where}.{name} must be empty or hold {pairs} numbers")
    if getattr(est, "_gamma", None) is not None:
        _finite_number(est, "_gamma", where, positive=True)


def _check_kernel(kernel: Any, n_features: int, where: str) -> None:
    """Hyperparameters finite; anisotropic length scales one per input."""
    theta = getattr(kernel, "theta", None)
    if not isinstance(theta, np.ndarray) or not np.isfinite(theta).all():
        raise ModelError(f"{where}: kernel hyperparameters must be finite numbers")
    for name, value in kernel.get_params(deep=True).items():
        if name.endswith("length_scale"):
            scale = np.atleast_1d(np.asarray(value, dtype=float))
            if scale.shape not in ((1,), (n_features,)) or not (scale > 0).all():
                raise ModelError(
                    f"{where}: {name} must be one positive number or {n_features} of them"
                )


def _check_gaussian_process(est: Any, where: str) -> None:
    n_features = _n_features(est, where)
    X = _array(est, "X_train_", where)
    if X.ndim != 2 or X.shape[1] != n_features or X.shape[0] < 1:
        raise ModelError(f"{where}.X_train_ has shape {X.shape}, expected (n, {n_features})")
    n = X.shape[0]
    y = _array(est, "y_train_", where)
    if y.shape[:1] != (n,) or y.ndim > 2:
        raise ModelError(f"{where}.y_train_ has shape {y.shape}, X_train_ has {n} rows")
    _array(est, "alpha_", where, y.shape)
    L = _array(est, "L_", where, (n, n))
    if not np.array_equal(L, np.tril(L)) or (np.diag(L) <= 0).any():
        raise ModelError(f"{where}.L_ must be a lower Cholesky factor with a positive diagonal")
    k_shape = y.shape[1:]
    for name in ("_y_train_mean", "_y_train_std"):
        value = np.asarray(getattr(est, name, None), dtype=float)
        if value.shape not in (k_shape, ()) or not np.isfinite(value).all():
            raise ModelError(f"{where}.{name} must be finite of shape {k_shape}")
    _check_kernel(getattr(est, "kernel_", None), n_features, f"{where}.kernel_")


def _check_independent_gp(est: Any, where: str) -> None:
    n_features = _n_features(est, where)
    scaler = getattr(est, "scaler_", None)
    if getattr(scaler, "n_features_in_", None) != n_features:
        raise ModelError(f"{where}.scaler_ must standardise {n_features} inputs")
    exact, sparse = getattr(est, "estimators_", None), getattr(est, "sparse_", None) or []
    if not isinstance(exact, list) or not isinstance(sparse, list):
        raise ModelError(f"{where}: estimators_ and sparse_ must be lists")
    per_output = sparse or exact
    if not per_output:
        raise ModelError(f"{where}: no fitted posterior (estimators_ and sparse_ are empty)")
    if bool(getattr(est, "single_output_", False)) and len(per_output) != 1:
        raise ModelError(f"{where}: single_output_ is set but it holds {len(per_output)} outputs")
    for i, gp in enumerate(exact):
        _same_inputs(gp, n_features, f"{where}.estimators_[{i}]")
        if np.asarray(gp.y_train_).ndim != 1:
            raise ModelError(f"{where}.estimators_[{i}] must model one output")
    for i, post in enumerate(sparse):
        inducing = getattr(post, "inducing", None)
        if not isinstance(inducing, np.ndarray) or inducing.ndim != 2:
            raise ModelError(f"{where}.sparse_[{i}].inducing must be an (m, d) array")
        if inducing.shape[1] != n_features:
            raise ModelError(
                f"{where}.sparse_[{i}].inducing has {inducing.shape[1]} columns, "
                f"the model {n_features} inputs"
            )


def _check_sparse_posterior(post: Any, where: str) -> None:
    inducing = _array(post, "inducing", where)
    if inducing.ndim != 2 or inducing.shape[0] < 1:
        raise ModelError(f"{where}.inducing has shape {inducing.shape}, expected (m, d)")
    m = inducing.shape[0]
    for name in ("chol_uu", "chol"):
        factor = _array(post, name, where, (m, m))
        if not np.array_equal(factor, np.tril(factor)) or (np.diag(factor) <= 0).any():
            raise ModelError(f"{where}.{name} must be a lower Cholesky factor")
    _array(post, "weights", where, (m,))
    _finite_number(post, "noise", where, positive=True)
    _finite_number(post, "y_mean", where)
    _finite_number(post, "y_std", where, positive=True)
    _check_kernel(post.signal, inducing.shape[1], f"{where}.signal")


# -- wrappers -------------------------------------------------------------------------


def _check_pipeline(est: Any, where: str) -> None:
    steps = getattr(est, "steps", None)
    if not isinstance(steps, list) or not steps:
        raise ModelError(f"{where}.steps must be a non-empty list")
    for (name, step), (next_name, following) in itertools.pairwise(steps):
        # A scaler keeps the number of columns: the next step must expect as many.
        if isinstance(step, StandardScaler):
            want = getattr(step, "n_features_in_", None)
            got = getattr(following, "n_features_in_", want)
            if got != want:
                raise ModelError(
                    f"{where}: step {next_name!r} expects {got} inputs, step {name!r} gives {want}"
                )


def _check_target_transformer(est: Any, where: str) -> None:
    regressor, transformer = getattr(est, "regressor_", None), getattr(est, "transformer_", None)
    if regressor is None or transformer is None:
        raise ModelError(f"{where}: a fitted target transformer needs regressor_ and transformer_")
    width = _probe_width(regressor, f"{where}.regressor_")
    if width is not None and getattr(transformer, "n_features_in_", width) != width:
        raise ModelError(
            f"{where}.transformer_ maps {transformer.n_features_in_} outputs, "
            f"the regressor predicts {width}"
        )


def _probe_width(est: Any, where: str) -> int | None:
    """Number of outputs of one prediction on a row of zeros (None: no declared inputs)."""
    out = probe_prediction(est, where)
    return None if out is None else (1 if out.ndim == 1 else out.shape[1])


def probe_prediction(est: Any, where: str) -> np.ndarray | None:
    """One prediction on a row of zeros: it runs, has one row, and is finite.

    Returns the prediction, or None for an estimator without ``n_features_in_``.

    Raises
    ------
    ModelError
        The prediction fails, has another shape, or is not finite.
    """
    n = getattr(est, "n_features_in_", None)
    if not isinstance(n, int | np.integer) or isinstance(n, bool) or n < 1:
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # feature-name and convergence chatter
            out = np.asarray(est.predict(np.zeros((1, int(n)))), dtype=float)
    except Exception as exc:  # scikit-learn's own checks: a Python error, never a crash
        raise ModelError(
            f"{where}: a test prediction fails ({type(exc).__name__}: {exc})"
        ) from None
    if out.ndim not in (1, 2) or out.shape[0] != 1:
        raise ModelError(f"{where}: a test prediction of one row has shape {out.shape}")
    if not np.isfinite(out).all():
        raise ModelError(f"{where}: a test prediction at zero inputs is not finite")
    return out
