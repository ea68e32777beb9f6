"""Learning what a physics prior leaves out: the residual of the measurement from the prior.

:class:`PriorResidual` wraps any regressor: it fits ``Y - prior(X)`` and
predicts ``prior(X) + residual(X)``. With no estimator it is the prior alone
(the controller ``"prior:<name>"`` of the leaderboard). The prior is any
callable from inputs (n, 2) to outputs (n, k), e.g.
:class:`~continuumlab.collection.prior.PriorInverse`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator, RegressorMixin, clone

from continuumlab.errors import ModelError

__all__ = ["PriorResidual"]

Prior = Callable[[NDArray[np.float64]], NDArray[np.float64]]


class PriorResidual(RegressorMixin, BaseEstimator):
    """``prior(X) + estimator(X)``, the estimator fitted to ``Y - prior(X)``.

    Parameters
    ----------
    estimator : estimator or None
        The residual model (cloned on fit); None: the prior alone.
    prior : callable
        Inputs (n, d) -> outputs (n, k), the physics prior.

    Attributes
    ----------
    estimator_ : estimator or None
        The fitted residual model.

    Examples
    --------
    A known additive offset is recovered exactly by a linear residual:

    >>> from sklearn.linear_model import LinearRegression
    >>> X = np.random.default_rng(0).uniform(-1, 1, (20, 2))
    >>> prior = lambda X: np.column_stack([X[:, 0], X[:, 1]])
    >>> m = PriorResidual(LinearRegression(), prior).fit(X, prior(X) + [0.5, -0.25])
    >>> np.round(m.predict([[0.0, 0.0]]), 6).tolist()
    [[0.5, -0.25]]
    """

    def __init__(self, estimator: Any = None, prior: Prior | None = None) -> None:
        self.estimator = estimator
        self.prior = prior

    @classmethod
    def prefit(cls, residual: Any, prior: Prior) -> PriorResidual:
        """A fitted wrapper around an already fitted residual model (read from a file)."""
        model = cls(residual, prior)
        model.estimator_ = residual
        model.is_fitted_ = True
        return model

    def _prior(self, X: NDArray[np.float64]) -> NDArray[np.float64]:
        if self.prior is None:
            raise ModelError("PriorResidual needs a prior (a callable from inputs to outputs)")
        P = np.asarray(self.prior(X), dtype=float)
        return P.reshape(len(X), -1)

    def fit(self, X: ArrayLike, Y: ArrayLike) -> PriorResidual:
        X = np.asarray(X, dtype=float)
        Y = np.asarray(Y, dtype=float)
        P = self._prior(X)
        self.n_outputs_ = P.shape[1]
        self.estimator_ = None
        if self.estimator is not None:
            R = Y.reshape(P.shape) - P
            self.estimator_ = clone(self.estimator).fit(X, R)
        self.is_fitted_ = True
        return self

    def predict(self, X: ArrayLike) -> NDArray[np.float64]:
        X = np.asarray(X, dtype=float)
        P = self._prior(X)
        if self.estimator_ is None:
            return P
        return P + np.asarray(self.estimator_.predict(X), dtype=float).reshape(P.shape)
