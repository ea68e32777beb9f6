"""Learning what a physics prior leaves out: the residual of the measurement from the prior.

:class:`PriorResidual` wraps any regressor: it fits ``Y - prior(X)`` and
predicts ``prior(X) + residual(X)``. With no estimator it is the prior alone
(the controller ``"prior:<name>"`` of the leaderboard). The prior is any
callable from inputs (n, 2) to outputs (n, k), e.g.
:class:`~continuumlab.collection.prior.PriorInverse`. With ``select=True`` the
residual is kept only if held-out data show it helps (the one-standard-error
rule); the prior's outputs for the training rows can be given as measured
(``fit(..., prior_outputs=)``, e.g. replayed along the collection's paths).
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
    select : bool, default False
        Keep the residual only where held-out data say it helps: :meth:`fit` with
        ``groups`` (e.g. the target of each row, so that the repeats of a target are
        never split) scores the prior alone and prior + residual on ``folds``
        group-wise folds of the training data and keeps the residual only if it
        lowers the held-out MSE by more than one standard error of the paired
        per-group difference (the one-standard-error rule: the simpler model, the
        prior alone, unless the data show better). A prior that is already as good
        as the data can tell (a calibrated one) is then not made worse by a
        residual that fits only the scatter of the measurements.
    folds : int, default 5
        Group-wise folds of the selection (at most the number of groups).

    Attributes
    ----------
    estimator_ : estimator or None
        The fitted residual model (None: the prior alone, also when not selected).
    selection_ : dict or None
        With ``select``: held-out MSE of ``prior`` and ``prior+residual``, the
        standard error of their difference, the groups and folds, and ``kept``.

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

    def __init__(
        self,
        estimator: Any = None,
        prior: Prior | None = None,
        *,
        select: bool = False,
        folds: int = 5,
    ) -> None:
        self.estimator = estimator
        self.prior = prior
        self.select = select
        self.folds = folds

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

    def fit(
        self,
        X: ArrayLike,
        Y: ArrayLike,
        prior_outputs: ArrayLike | None = None,
        groups: ArrayLike | None = None,
    ) -> PriorResidual:
        """Fit the residual ``Y - P``, ``P`` the prior's outputs for these rows.

        Parameters
        ----------
        X : array_like of shape (n, d)
        Y : array_like of shape (n, k)
        prior_outputs : array_like of shape (n, k), optional
            What the prior gives for each row *measured the way the row was*, e.g.
            :meth:`~continuumlab.collection.prior.PriorInverse.along_paths` for
            rows collected along paths on a robot with friction; default
            ``prior(X)``. Prediction always adds ``prior(X)``: the residual is then
            what the physics leaves out, and the prior alone answers for the
            history (a controller commanding from rest gets the prior's solve from
            rest, not the data's average over predecessors).
        groups : array_like of shape (n,), optional
            The group of each row (its target), for ``select``; required then.

        Raises
        ------
        ModelError
            ``prior_outputs`` of the wrong shape or not finite; ``select`` without
            ``groups``, or with fewer than two groups.
        """
        X = np.asarray(X, dtype=float)
        Y = np.asarray(Y, dtype=float)
        if prior_outputs is None:
            P = self._prior(X)
        else:  # no solve at the inputs: the caller has the prior's outputs of these rows
            P = np.asarray(prior_outputs, dtype=float)
            if P.ndim != 2 or len(P) != len(X) or not np.isfinite(P).all():
                raise ModelError(
                    f"prior_outputs must be finite, shape ({len(X)}, k) for {len(X)} input "
                    f"rows, got shape {P.shape}"
                )
        self.n_outputs_ = P.shape[1]
        self.estimator_ = None
        self.selection_: dict[str, Any] | None = None
        if self.estimator is not None:
            R = Y.reshape(P.shape) - P
            if self.select:
                self.selection_ = self._held_out(X, R, groups)
                if not self.selection_["kept"]:
                    self.is_fitted_ = True
                    return self
            self.estimator_ = clone(self.estimator).fit(X, R)
        self.is_fitted_ = True
        return self

    def _held_out(
        self, X: NDArray[np.float64], R: NDArray[np.float64], groups: ArrayLike | None
    ) -> dict[str, Any]:
        """The one-standard-error choice between the prior alone and prior + residual.

        Out-of-fold, the prior alone errs by ``R`` itself and prior + residual by
        ``R - residual(X)``; both are averaged per group, and the residual is kept
        when the mean paired difference exceeds its standard error.
        """
        from sklearn.model_selection import GroupKFold

        if groups is None:
            raise ModelError("PriorResidual(select=True) needs groups (the target of each row)")
        g = np.asarray(groups)
        if g.shape != (len(X),):
            raise ModelError(f"groups must have one entry per row ({len(X)}), got {g.shape}")
        names, g = np.unique(g, return_inverse=True)
        if len(names) < 2:
            raise ModelError("PriorResidual(select=True) needs at least two groups to hold out")
        folds = min(int(self.folds), len(names))
        fitted = np.empty_like(R)
        for train, test in GroupKFold(n_splits=folds).split(X, R, g):
            model = clone(self.estimator).fit(X[train], R[train])
            fitted[test] = np.asarray(model.predict(X[test]), dtype=float).reshape(R[test].shape)
        count = np.bincount(g).astype(float)

        def per_group(sq: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.bincount(g, weights=sq.mean(axis=1)) / count

        prior_err, resid_err = per_group(R**2), per_group((R - fitted) ** 2)
        diff = prior_err - resid_err  # > 0 where the residual helps
        se = float(diff.std(ddof=1) / np.sqrt(len(diff)))
        return {
            "prior_mse": float(prior_err.mean()),
            "prior_residual_mse": float(resid_err.mean()),
            "difference_se": se,
            "groups": len(names),
            "folds": folds,
            "kept": bool(diff.mean() > se),
        }

    def predict(self, X: ArrayLike) -> NDArray[np.float64]:
        X = np.asarray(X, dtype=float)
        P = self._prior(X)
        if self.estimator_ is None:
            return P
        return P + np.asarray(self.estimator_.predict(X), dtype=float).reshape(P.shape)
