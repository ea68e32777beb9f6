"""What one command costs, counted rather than timed, and the one definition of "best".

A wall-clock latency measured in Python during a run says as much about the
machine's load as about the controller (one model's single query measured 909 µs
on a calm machine and 23,620 µs under load). Whether a controller fits a control
loop is therefore judged by :func:`operation_count`: the floating-point
operations (multiply, add, compare, one ``exp`` counted as 20) of one evaluation,
read from the controller's form:

* a polynomial: one product per monomial, then a multiply-add per term and output;
* the paper's decoupled law: its five multiply-adds;
* a kernel model (GP, SVR): a kernel evaluation per stored point, ``3 d + 20``,
  and a multiply-add per output;
* a tree: one comparison per level of its depth;
* anything else (a network, a scaler, a linear map): two operations per number
  it stores, times the posterior draws of a Bayesian network or the window of a
  recurrent one (each stored number is read once per draw or step);
* pipelines, ensembles and per-output wrappers: the sum of their parts.

:data:`OPERATION_BUDGET` is a 1 kHz loop on a core that does 10⁹ floating-point
operations per second (one desktop core, or a fast microcontroller's FPU), with no
margin; :data:`BEST_RULE` says how "best" is chosen, in one sentence, and every
place that names a best (``closed_loop.json``, the leaderboard once ranked by
the closed loop, the compact controller's source, the recommendation, the run
summary) uses it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

__all__ = ["BEST_RULE", "OPERATION_BUDGET", "operation_count"]

#: Operations one command may cost: a 1 kHz loop on a 1 GFLOP/s core.
OPERATION_BUDGET = 1_000_000

#: Operations counted for one exponential (a kernel evaluation's ``exp``).
EXP_OPERATIONS = 20

#: The one definition of "best", as the README and the report state it.
BEST_RULE = (
    "The best controller is the one with the lowest mean RMS tip-angle error in closed "
    "loop on unseen targets (random targets off the training targets, averaged over "
    "independent draws), among the controllers whose command costs at most "
    f"{OPERATION_BUDGET:,} floating-point operations (counted from the controller's form, "
    "never timed, so the choice does not depend on the machine's load); refined "
    "controllers, fitted on the targets they are scored on, are not candidates."
)

# Nesting deeper than this is not a model any more (a cycle, a huge object graph).
_MAX_DEPTH = 12


def operation_count(controller: Any) -> int:
    """Floating-point operations of one command of ``controller`` (see the module docstring).

    Parameters
    ----------
    controller : callable
        A controller (:class:`~continuumlab.controllers.PolynomialTransferFunction`,
        :class:`~continuumlab.controllers.DecoupledTransferFunction`,
        :class:`~continuumlab.controllers.ModelController`, a corrected
        controller) or a fitted estimator.

    Returns
    -------
    int

    Examples
    --------
    >>> from continuumlab.controllers.decoupled import DecoupledTransferFunction
    >>> operation_count(DecoupledTransferFunction())
    10
    >>> from sklearn.linear_model import LinearRegression
    >>> X = np.random.default_rng(0).normal(size=(20, 2))
    >>> operation_count(LinearRegression().fit(X, X @ [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]))
    18
    """
    from continuumlab.controllers.decoupled import DecoupledTransferFunction
    from continuumlab.controllers.model import ModelController
    from continuumlab.controllers.polynomial import PolynomialTransferFunction
    from continuumlab.experiments.refinement import CorrectedController

    if isinstance(controller, PolynomialTransferFunction):
        terms, outputs = len(controller.terms), len(controller.outputs)
        return terms + 2 * terms * outputs
    if isinstance(controller, DecoupledTransferFunction):
        return 10  # five multiply-adds
    if isinstance(controller, CorrectedController):
        return operation_count(controller.base) + operation_count(controller.correction)
    if isinstance(controller, ModelController):
        return _estimator_cost(controller.model, 0)
    return _estimator_cost(controller, 0)


def _estimator_cost(obj: Any, depth: int) -> int:
    """Operations of one prediction of a fitted estimator (recursive over its parts)."""
    if depth > _MAX_DEPTH:
        return 0
    tree = getattr(obj, "tree_", None)
    if tree is not None and hasattr(tree, "max_depth"):
        return 2 * int(tree.max_depth) + int(getattr(tree, "n_outputs", 1))
    steps = getattr(obj, "steps", None)
    if isinstance(steps, list) and all(isinstance(s, tuple) and len(s) == 2 for s in steps):
        return sum(_estimator_cost(step, depth + 1) for _, step in steps)
    stored = getattr(obj, "X_train_", None)
    if stored is None:
        stored = getattr(obj, "support_vectors_", None)
    if isinstance(stored, np.ndarray) and stored.ndim == 2:
        n, d = stored.shape
        outputs = _outputs(obj)
        return int(n * (3 * d + EXP_OPERATIONS + 2 * outputs))
    coef, intercept = getattr(obj, "coef_", None), getattr(obj, "intercept_", None)
    if isinstance(coef, np.ndarray) and intercept is not None:
        # a linear model: a multiply-add per coefficient and an add per intercept, two
        # operations each as below; its diagnostics (singular_, rank_) are not evaluated
        return int(2 * (coef.size + np.size(intercept))) * _repeats(obj)
    cost = 0
    for name, value in vars(obj).items() if hasattr(obj, "__dict__") else ():
        if name.endswith("_") and not name.startswith("_"):
            cost += _value_cost(value, depth + 1)
    return cost * _repeats(obj)


def _value_cost(value: Any, depth: int) -> int:
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            return sum(_value_cost(v, depth) for v in value.ravel())
        return 2 * int(value.size) if np.issubdtype(value.dtype, np.number) else 0
    if _is_tensor(value):
        return 2 * int(value.numel())
    if _is_module(value):
        return 2 * int(sum(p.numel() for p in value.parameters()))
    if isinstance(value, list | tuple):
        return sum(_value_cost(v, depth) for v in value)
    if hasattr(value, "fit") or hasattr(value, "transform") or hasattr(value, "mean"):
        return _estimator_cost(value, depth)
    return 0


def _repeats(obj: Any) -> int:
    """How often a prediction reads each stored number: posterior draws, recurrent steps."""
    factor = 1
    for name in ("n_samples", "window_"):
        value = getattr(obj, name, None)
        if isinstance(value, int | np.integer) and not isinstance(value, bool) and value > 1:
            factor *= int(value)
    return factor


def _outputs(obj: Any) -> int:
    alpha = getattr(obj, "alpha_", None)
    if isinstance(alpha, np.ndarray) and alpha.ndim == 2:
        return int(alpha.shape[1])
    return 1


def _is_tensor(value: Any) -> bool:
    return type(value).__module__.startswith("torch") and hasattr(value, "numel")


def _is_module(value: Any) -> bool:
    return hasattr(value, "parameters") and callable(value.parameters) and _torch_like(value)


def _torch_like(value: Any) -> bool:
    return any(c.__module__.startswith("torch") for c in type(value).__mro__)


def within_budget(operations: float, budget: float = OPERATION_BUDGET) -> bool:
    """Whether a command of ``operations`` fits the budget (NaN never does)."""
    return math.isfinite(operations) and operations <= budget


def candidates(names: Iterable[str], refined: Iterable[str]) -> list[str]:
    """The controllers that may be "best": all but the refined ones."""
    skip = set(refined)
    return [n for n in names if n not in skip]
