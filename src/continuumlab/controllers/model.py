"""Any fitted regression model as a controller: target angles -> tendon lengths.

:class:`ModelController` wraps an estimator with ``predict`` (a fitted
scikit-learn model, or one of continuumlab's networks), so the raw models run
in closed loop exactly as the identified polynomials do.

Examples
--------
>>> from sklearn.linear_model import LinearRegression
>>> X = np.array([[0.0, 0.0], [30.0, 0.0], [0.0, 30.0]])
>>> Y = X @ np.array([[1 / 1.5, -1 / 3, -1 / 3], [0.0, 1 / 1.732, -1 / 1.732]])
>>> ctrl = ModelController(LinearRegression().fit(X, Y), name="linear")
>>> ctrl([30.0, 0.0]).round(3)
array([ 20., -10., -10.])
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from sklearn.base import BaseEstimator
from sklearn.exceptions import NotFittedError
from sklearn.utils.validation import check_is_fitted

from continuumlab.controllers.base import Regressor
from continuumlab.errors import CommandError, ModelError

__all__ = ["ModelController"]


class ModelController:
    """A fitted estimator used as a static controller.

    Parameters
    ----------
    model : estimator
        Fitted; ``predict(X)`` maps (n, n_inputs · window) to (n, n_outputs).
    name : str
        Label in tables and legends (the leaderboard's model name, e.g. ``"GPR"``).
    n_inputs : int
        Angles per target (2: alpha, beta in degrees).

    Notes
    -----
    A model that reads a history of targets (a ``window`` hyperparameter, the
    RNN) is given the target repeated ``window`` times: a static command is a
    target the robot has been held at, the steady state of a trajectory that
    dwells there.
    """

    def __init__(self, model: Regressor, *, name: str = "model", n_inputs: int = 2) -> None:
        if not callable(getattr(model, "predict", None)):
            raise CommandError(f"{name}: a ModelController needs an estimator with predict()")
        if isinstance(n_inputs, bool) or not isinstance(n_inputs, int | np.integer) or n_inputs < 1:
            raise CommandError(
                f"{name}: n_inputs must be a positive whole number, got {n_inputs!r}"
            )
        self.model = model
        self.name = str(name)
        self.n_inputs = int(n_inputs)
        window = None
        get_params = getattr(model, "get_params", None)
        if callable(get_params):
            window = get_params().get("window")
        self.window = int(window) if isinstance(window, int | np.integer) and window > 1 else 1
        if isinstance(model, BaseEstimator):
            try:
                check_is_fitted(model)
            except NotFittedError:
                raise ModelError(f"{self.name}: the model is not fitted; fit it first") from None
            except TypeError:  # no fit method: scikit-learn cannot tell, predict will
                pass
        expected = getattr(model, "n_features_in_", None)
        if isinstance(expected, int | np.integer) and expected != self.n_inputs * self.window:
            raise ModelError(
                f"{self.name}: the model reads {expected} inputs, the controller gives "
                f"{self.n_inputs * self.window} ({self.n_inputs} angles x window {self.window})"
            )

    def __call__(self, targets: ArrayLike) -> NDArray[np.float64]:
        """Tendon lengths (mm), shape (n, n_outputs) or (n_outputs,), for targets (deg)."""
        try:
            arr = np.asarray(targets, dtype=float)
        except (TypeError, ValueError) as exc:
            raise CommandError(f"targets must be numbers: {exc}") from None
        single = arr.ndim == 1
        arr = arr[None, :] if single else arr
        if arr.ndim != 2 or arr.shape[1] != self.n_inputs:
            raise CommandError(
                f"targets must have shape (n, {self.n_inputs}) in degrees, got {np.shape(targets)}"
            )
        if not np.isfinite(arr).all():
            raise CommandError("targets must be finite numbers")
        features = np.tile(arr, (1, self.window)) if self.window > 1 else arr
        try:
            out = np.asarray(self.model.predict(features), dtype=float)
        except (TypeError, ValueError) as exc:
            raise ModelError(
                f"{self.name}: predict gave no array of numbers ({type(exc).__name__}: {exc})"
            ) from None
        if out.ndim not in (1, 2) or out.shape[0] != len(arr) or out.size == 0:
            raise ModelError(
                f"{self.name}: predict gave shape {out.shape} for {len(arr)} target(s)"
            )
        out = out.reshape(len(arr), -1)
        if not np.isfinite(out).all():
            raise ModelError(f"{self.name}: the model predicts a non-finite tendon length")
        return out[0] if single else out

    def __repr__(self) -> str:
        return f"ModelController(name={self.name!r}, model={type(self.model).__name__})"
